#!/usr/bin/env bash
# The installed toolkit works alone (docs/install.md): `cmake --install` into a temporary
# prefix, the prefix moved elsewhere, then, with the source and build trees hidden (a mount
# namespace lays an empty tmpfs over each), the installed radar simulates, processes, draws
# and reports, runs a campaign with its figures, serves its simulator to a recorder; the
# Python module processes from the prefix; a consumer project builds against the installed
# CMake package and runs; `cpack -G DEB` makes a Debian package of Debian's runtime packages.
# Usage: install.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(realpath "${1:?usage: install.sh BUILD_DIR SOURCE_DIR}")
src=$(realpath "${2:?usage: install.sh BUILD_DIR SOURCE_DIR}")
tmp=$(mktemp -d /tmp/radar-install.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/prefix" >"$tmp/install.log" || fail "cmake --install: $(tail -3 "$tmp/install.log")"
for f in bin/radar lib/libradar_core.a lib/libradar_daq.a lib/libradar_calibration.a \
         include/radar/libradar/process/pipeline.h include/radar/libradar/base/version.h include/radar/daq/protocol.h \
         include/radar/calibration/calibrate.h lib/cmake/radar/radarConfig.cmake lib/cmake/radar/radarTargets.cmake \
         share/radar/scripts/result_figures.py share/radar/data-samples/drop_h20cm.json share/radar/data-samples/rig.json \
         share/radar/frontends/ni_frontend.py; do
  [[ -e "$tmp/prefix/$f" ]] || fail "not installed: $f"
done
ls "$tmp/prefix"/lib/python3.*/dist-packages/radar*.so >/dev/null 2>&1 || fail "the Python module is not installed"
mv "$tmp/prefix" "$tmp/moved"  # relocatable: nothing refers to where it was installed
p="$tmp/moved"
cp -r "$src/tests/consumer" "$tmp/consumer"

# Everything below runs with $src and $build out of reach (where a mount namespace is allowed).
cat >"$tmp/alone.sh" <<SH
set -euo pipefail
fail() { echo "FAIL: \$*" >&2; exit 1; }
cd "$tmp"
[[ ! -e "$src/README.md" && ! -e "$build/CMakeCache.txt" ]] || echo "note: the source and build trees stay visible"
radar="$p/bin/radar"
"\$radar" --version | grep -q "^radar [0-9.]* (commit " || fail "--version: \$("\$radar" --version)"
"\$radar" sim "$p/share/radar/data-samples/drop_h20cm.json" -o run.h5 >/dev/null || fail sim
"\$radar" process run.h5 -o result.h5 >out.txt 2>err.txt || fail "process: \$(cat err.txt)"
grep -q "^impact speed 1.98" out.txt || fail "process printed: \$(cat out.txt)"
"\$radar" plot result.h5 -o figs >/dev/null 2>err.txt || fail "plot: \$(cat err.txt)"
[[ -s figs/iq.png && -s figs/motion.png ]] || fail "plot drew no figures"
"\$radar" report result.h5 -o report.html >/dev/null 2>err.txt || fail "report: \$(cat err.txt)"
grep -q 'data:image/png;base64' report.html || fail "report holds no figure"
"\$radar" analyze campaign run.h5 -o campaign -q 2>err.txt || fail "campaign: \$(cat err.txt)"
[[ -s campaign/campaign.csv && -s campaign/trajectories.png ]] || fail "campaign: no table or figures (\$(cat err.txt))"
"\$radar" serve --simulate --port 0 --drop-every 0 >serve.out 2>serve.err &
serve=\$!
for _ in \$(seq 100); do grep -q " on 127.0.0.1:" serve.out && break; sleep 0.1; done
port=\$(sed -n 's/.* on 127\.0\.0\.1:\([0-9]*\)\$/\1/p' serve.out)
[[ -n \$port ]] || fail "serve --simulate: \$(cat serve.out serve.err)"
"\$radar" record --port "\$port" --seconds 0.5 -o served.h5 >/dev/null 2>err.txt || fail "record: \$(cat err.txt)"
kill \$serve && wait \$serve || true
"\$radar" info served.h5 | grep -q "N = 100000, 0.5 s" || fail "the served recording: \$("\$radar" info served.h5)"
PYTHONPATH="$(echo "$p"/lib/python3.*/dist-packages)" /usr/bin/python3 -c "
import radar
r = radar.process('run.h5', mode='accurate')
assert abs(r['impact']['speed_mps'] - 1.98091) < 2e-3, r['impact']
print('python', radar.__version__, radar.__commit__)" >py.txt 2>err.txt || fail "python: \$(cat err.txt)"
cmake -S consumer -B consumer-build -DCMAKE_PREFIX_PATH="$p" -DCMAKE_BUILD_TYPE=Release >consumer.log 2>&1 ||
  fail "consumer configure: \$(tail -20 consumer.log)"
cmake --build consumer-build -j2 >>consumer.log 2>&1 || fail "consumer build: \$(grep -m5 -i error consumer.log)"
consumer-build/consumer run.h5 >consumer.txt 2>err.txt || fail "consumer: \$(cat err.txt)"
grep -q "impact speed 1.98" consumer.txt || fail "consumer printed: \$(cat consumer.txt)"
SH
if unshare -m --propagation private true 2>/dev/null; then
  # the build tree first: it may lie inside the source tree
  unshare -m --propagation private bash -c "mount -t tmpfs none '$build' && mount -t tmpfs none '$src' && bash '$tmp/alone.sh'"
else
  echo "note: no mount namespace here (not root): the trees are not hidden" >&2
  bash "$tmp/alone.sh"
fi

# The Debian package: the same tree under /usr, depending on Debian's runtime packages.
cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/deb" >"$tmp/cpack.log" 2>&1 || fail "cpack: $(tail -5 "$tmp/cpack.log")"
deb=$(ls "$tmp"/deb/radar_*.deb) || fail "no .deb: $(tail -5 "$tmp/cpack.log")"
depends=$(dpkg-deb -f "$deb" Depends)
# Debian's Ceres is a static library: its SuiteSparse (libcholmod) is what the package needs of it.
for d in libfftw3 libhdf5 libcholmod libfmt python3-numpy; do [[ $depends == *$d* ]] || fail "Depends lacks $d: $depends"; done
dpkg-deb -c "$deb" >"$tmp/contents"
for f in ./usr/bin/radar ./usr/share/radar/scripts/result_figures.py ./usr/lib/python3/dist-packages/radar \
         ./usr/lib/cmake/radar/radarConfig.cmake; do
  grep -q " $f" "$tmp/contents" || fail "the package lacks $f"
done
echo "installed, moved, run alone; consumer built; $(basename "$deb"): Depends: $depends"
