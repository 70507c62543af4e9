#!/usr/bin/env bash
# radar bench --quick: runs, writes the Markdown and CSV tables with every rung of the ladder
# for every scene (error, efficiency, throughput), the Pareto PNG, and the side-by-side
# timing against the numpy reference, the batch rung's cost against the recording's length.
# Into a folder whose name holds a quote: the timed commands are argument vectors, no shell's.
# Usage: bench.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

radar=${1:?usage: bench.sh RADAR_BINARY SOURCE_DIR}
base=$(mktemp -d)
trap 'rm -rf "$base"' EXIT
tmp="$base/it's"  # a quote in every path: no shell may see them
fail() { echo "FAIL: $*" >&2; exit 1; }
mkdir -p "$tmp"

"$radar" bench --quick -o "$tmp/b" >"$tmp/out" 2>"$tmp/err" || fail "bench --quick: $(tail -3 "$tmp/err")"
for f in bench.md bench.csv pareto.png; do [[ -s "$tmp/b/$f" ]] || fail "no $f written"; done
[[ ! -e "$tmp/b/recordings" ]] || fail "the scratch recordings were left behind"
rungs=$(grep -c '^- `' "$tmp/b/bench.md")
scenes=$(cut -d, -f1 "$tmp/b/bench.csv" | tail -n +2 | sort -u | wc -l)
rows=$(tail -n +2 "$tmp/b/bench.csv" | wc -l)
[[ $rows -eq $((rungs * scenes)) ]] || fail "$rows rows for $rungs rungs x $scenes scenes"
# every row that worked has a throughput; the nominal scene's rungs all work
awk -F, 'NR > 1 && $1 == "nominal" && ($4 != 0 || $17 <= 0) { bad = 1 } END { exit bad }' "$tmp/b/bench.csv" ||
  fail "a rung failed or has no throughput on the nominal scene: $(grep nominal "$tmp/b/bench.csv")"
grep -A6 "against the recording's length" "$tmp/b/bench.md" | grep -q '^| 4rx | 4 | [0-9.]* | [0-9.]* | [0-9-]* | [0-9-]* |$' ||
  fail "no batch cost per drop and rate for 4 receivers: $(grep -A6 "recording's length" "$tmp/b/bench.md")"
grep -q "faster\*\*" "$tmp/b/bench.md" || fail "no side-by-side timing against numpy: $(tail -2 "$tmp/b/bench.md")"
# The acquisition's requirement is stated, held or not (a timing is no test's verdict here).
grep -Eq "^Nothing lost, with a recorder and a viewer .*\*\*(Holds|FAILS): (at least )?20 × real time with zero gaps" "$tmp/b/bench.md" ||
  fail "no statement of the 20 x real time, zero gaps requirement: $(grep -A2 'Streaming on loopback' "$tmp/b/bench.md")"
# The verdict follows from the numbers stated beside it (bench/stream.cpp): it holds exactly
# when both recorders had 0 gaps and the replay reached 20 x real time.
line=$(grep "^Nothing lost" "$tmp/b/bench.md")
gaps=$(grep -oE "the recorder [0-9]+ gaps" <<<"$line" | grep -oE "[0-9]+" | paste -sd+ | bc)
replay=$(grep -oE "waits for the recorder\) [0-9.]+ × real time" <<<"$line" | grep -oE "[0-9.]+ ×" | tr -d ' ×')
[[ -n $gaps && -n $replay ]] || fail "the requirement's line does not state its gaps and replay rate: $line"
# The rate is printed to a whole number: a printed 20 may be 19.6, either verdict then.
want=FAILS
[[ $gaps == 0 ]] && awk -v r="$replay" 'BEGIN { exit !(r == 20) }' && want="(Holds|FAILS)"
[[ $gaps == 0 ]] && awk -v r="$replay" 'BEGIN { exit !(r > 20) }' && want=Holds
grep -Eq "\*\*$want:" <<<"$line" || fail "verdict not $want for $gaps gaps and a replay at $replay x: $line"
exit 0
