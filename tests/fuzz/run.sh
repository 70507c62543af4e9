#!/usr/bin/env bash
# Runs every libFuzzer target of BUILD_DIR (a -DRADAR_FUZZ=ON build) for SECONDS each on a
# copy of its seed corpus, after replaying the committed corpus (regression). Fails if any
# target crashes, reports a sanitizer error, breaks a property, leaks, times out or runs out
# of memory; the input that did so is left in BUILD_DIR/fuzz-findings/<target>/.
#   tests/fuzz/run.sh BUILD_DIR SECONDS [TARGET...]
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: run.sh BUILD_DIR SECONDS [TARGET...]}
seconds=${2:?usage: run.sh BUILD_DIR SECONDS [TARGET...]}
shift 2
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(protocol scene_json geometry_json import_setup import_csv recording dem_dump websocket trajectory_csv campaign_table)
# -timeout: no input may take 10 s (the slowest, an HDF5 write and read back, take ~1 ms);
# -rss_limit_mb: an allocation driven by a length field in the input is a finding, not a hang.
limits=(-timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -max_len=8192)
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$here/../lsan.supp:print_suppressions=0"
failed=()
for t in "${targets[@]}"; do
  bin=$build/tests/fuzz/fuzz_$t
  corpus=$here/corpus/$t
  [[ -x $bin ]] || { echo "run.sh: $bin: missing (configure with -DRADAR_FUZZ=ON and build)"; failed+=("$t"); continue; }
  findings=$build/fuzz-findings/$t work=$build/fuzz-corpus/$t
  rm -rf "$work" && mkdir -p "$work" "$findings" && cp "$corpus"/* "$work"/
  dict=()
  [[ -f $here/$t.dict ]] && dict=(-dict="$here/$t.dict")
  echo "== $t: replaying $(ls "$corpus" | wc -l) committed inputs"
  if ! "$bin" "${limits[@]}" -artifact_prefix="$findings/" "$corpus"/* >"$build/fuzz-$t-replay.log" 2>&1; then
    tail -40 "$build/fuzz-$t-replay.log"; failed+=("$t (replay)"); continue
  fi
  echo "== $t: fuzzing for $seconds s"
  if ! "$bin" "${limits[@]}" "${dict[@]}" -max_total_time="$seconds" -print_final_stats=1 \
      -artifact_prefix="$findings/" "$work" >"$build/fuzz-$t.log" 2>&1; then
    tail -60 "$build/fuzz-$t.log"; failed+=("$t"); continue
  fi
  grep -E "stat::number_of_executed_units|cov:" "$build/fuzz-$t.log" | tail -2
done
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "run.sh: findings in: ${failed[*]} (inputs in $build/fuzz-findings/; docs/fuzzing.md: reproducing)"
  exit 1
fi
echo "run.sh: no findings"
