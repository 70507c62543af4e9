# Sourced by the CLI test scripts (not a test: ctest runs tests/cli/*.sh). From the script's
# arguments RADAR_BINARY SOURCE_DIR sets radar and src, makes tmp (removed at exit), and
# defines the checks the scripts share.
set -uo pipefail
script=$(basename "$0")
radar=${1:?usage: $script RADAR_BINARY SOURCE_DIR}
src=${2:?usage: $script RADAR_BINARY SOURCE_DIR}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# Runs the command; its exit code must be CODE and its stderr must name NEEDLE.
run_expecting() {
  local code=$1 needle=$2
  shift 2
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  [[ $rc == "$code" ]] || fail "'$*' exited $rc, expected $code: $(cat "$tmp/err")"
  grep -qF -- "$needle" "$tmp/err" || fail "'$*': stderr does not name '$needle': $(cat "$tmp/err")"
}

# expect CODE FILE-THAT-MUST-NOT-EXIST NEEDLE -- command...: a few lines on stderr (NEEDLE a regex).
expect() {
  local code=$1 absent=$2 needle=$3
  shift 4
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  [[ $rc == "$code" ]] || fail "'$*' exited $rc, expected $code: $(cat "$tmp/err")"
  [[ -z "$absent" || ! -e "$absent" ]] || fail "'$*' left $absent behind"
  [[ $(wc -l <"$tmp/err") -le 3 ]] || fail "'$*' printed more than a few lines on stderr"
  grep -q -- "$needle" "$tmp/err" || fail "'$*': stderr does not name '$needle': $(cat "$tmp/err")"
}

# expect_one_line CODE NEEDLE -- command...: exactly one line on stderr, which contains NEEDLE,
# and no $tmp/x.h5 left behind.
expect_one_line() {
  local code=$1 needle=$2
  shift 3
  run_expecting "$code" "$needle" "$@"
  [[ $(wc -l <"$tmp/err") == 1 ]] || fail "'$*' printed other than one line on stderr: $(cat "$tmp/err")"
  [[ ! -e "$tmp/x.h5" ]] || fail "'$*' left x.h5 behind"
}

# No temporary output (.NAME.tmp-*) left in $tmp.
no_temporaries() { ! ls -A "$tmp" | grep -q '^\.' || fail "a temporary file was left: $(ls -A "$tmp")"; }
