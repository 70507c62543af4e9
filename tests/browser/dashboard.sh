#!/usr/bin/env bash
# The dashboard end to end in headless chromium: `radar serve --simulate --dashboard`, a
# drop triggered from the page and its impact speed read there, the I/Q circles checked on
# screenshots, a recording made with Record/Stop and opened by `radar info`. The server
# wants its token from every browser (--token-on-loopback, the path of one beyond loopback):
# the page opened once with ?token= drops it from its address, and works on after a reload.
# usage: dashboard.sh RADAR SOURCE_DIR NODE_DIR (setup.sh installed playwright-core there)
set -euo pipefail
radar=$1 src=$2 node_dir=$3
work=$(mktemp -d)
serve_pid=
cleanup() { [ -n "$serve_pid" ] && kill "$serve_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; [ -f "$work/serve.log" ] && sed 's/^/  serve: /' "$work/serve.log" >&2; exit 1; }

mkdir "$work/rec" "$work/shots"
# The bundled scene dropped from 0.8 m, not 0.2 m: its fall tracked above 1 m/s lasts 0.3 s, not
# 0.1 s, so a page that is behind (its ticks then dropped) still sees a snapshot mid-fall.
/usr/bin/python3 - "$src/data-samples/drop_h20cm.json" "$work/drop_h80cm.json" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
scene["scene"]["initial_position_m"][2] += 0.6
json.dump(scene, open(sys.argv[2], "w"))
PY
# Drops on the page's trigger only: the one the test asks for.
printf 'page-token-7\n' > "$work/token"
chmod 600 "$work/token"
"$radar" serve --simulate "$work/drop_h80cm.json" --port 0 --dashboard 0 --record-dir "$work/rec" --drop-every 0 \
  --token-file "$work/token" --token-on-loopback >"$work/serve.log" 2>&1 &
serve_pid=$!
for _ in $(seq 100); do grep -q "dashboard on" "$work/serve.log" && break; sleep 0.1; done
url=$(grep -o 'http://127.0.0.1:[0-9]*/' "$work/serve.log") || fail "no dashboard address printed"
code=$(/usr/bin/python3 -c "import sys, urllib.request, urllib.error
try: print(urllib.request.urlopen(sys.argv[1]).status)
except urllib.error.HTTPError as e: print(e.code)" "$url") || fail "the page without the token"
[ "$code" = 401 ] || fail "the page without the token answered $code, not 401"
url="${url}?token=page-token-7"

seen=$(timeout 120 node "$src/tests/browser/dashboard.js" "$url" "$work/shots" "$node_dir/node_modules") || fail "the page did not do what it should"
echo "page: $seen"
/usr/bin/python3 - "$seen" <<'PY' || fail "the page's numbers"
import json, re, sys
s = json.loads(sys.argv[1])
assert not s["errors"], f"page errors: {s['errors']}"
m = re.match(r"([0-9.]+) ± ([0-9.]+) m/s", s["impact"])
assert m, f"impact shown as {s['impact']!r}"
# The scene falls 0.8 m: sqrt(2 g h) = 3.9618 m/s; the fast online path is within 1e-4.
assert abs(float(m.group(1)) - 3.9618) < 1e-3, s["impact"]
assert re.match(r"1 drops, 1 tracked", s["drops"]), s["drops"]
assert s["recording"].startswith("recorded "), s["recording"]
assert "token" not in s["address"] and "token" not in s["reloaded_address"], (s["address"], s["reloaded_address"])
print("impact", m.group(0), "| recording:", s["recording"])
PY
/usr/bin/python3 "$src/tests/browser/check_circles.py" "$work"/shots/iq-*.png || fail "the fitted I/Q circles"
/usr/bin/python3 "$src/tests/browser/check_circles.py" --live "$work"/shots/live-*.png || fail "the live I/Q circles mid-fall"

files=("$work"/rec/*.h5)
[ ${#files[@]} -eq 1 ] && [ -f "${files[0]}" ] || fail "expected one recording in the record directory, found: ${files[*]}"
info=$("$radar" info "${files[0]}") || fail "radar info cannot open the recording"
dur=$(echo "$info" | grep -oE '[0-9.]+ s' | head -1 | cut -d' ' -f1)
/usr/bin/python3 -c "import sys; sys.exit(0 if float('$dur') >= 1.2 else 1)" || fail "the recording holds $dur s, expected >= 1.2 (1.5 s between Record and Stop)"
echo "$info" | grep -q "radar-iq v1, complete" || fail "the recording is not complete: $info"
if echo "$info" | grep -q "^gaps"; then fail "the recording has gaps: $info"; fi
[ -n "${RADAR_KEEP_SHOTS:-}" ] && cp "$work"/shots/*.png "$RADAR_KEEP_SHOTS/"
echo "dashboard: ok (recording of $dur s)"
