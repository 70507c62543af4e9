# Sourced by the CLI tests (not a test itself: ctest runs tests/cli/*.sh): the arguments
# RADAR_BINARY SOURCE_DIR, a scratch directory removed on exit, and the checks they share.
set -uo pipefail

radar=${1:?usage: ${0##*/} RADAR_BINARY SOURCE_DIR}
src=${2:?usage: ${0##*/} RADAR_BINARY SOURCE_DIR}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# expect_one_line CODE NEEDLE -- command...: exits CODE with exactly one line on stderr, which
# contains NEEDLE, and leaves no $tmp/x.h5 behind.
expect_one_line() {
  local code=$1 needle=$2
  shift 3
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  [[ $rc == "$code" ]] || fail "'$*' exited $rc, expected $code: $(cat "$tmp/err")"
  [[ $(wc -l <"$tmp/err") == 1 ]] || fail "'$*' printed other than one line on stderr: $(cat "$tmp/err")"
  grep -qF -- "$needle" "$tmp/err" || fail "'$*': stderr does not name '$needle': $(cat "$tmp/err")"
  [[ ! -e "$tmp/x.h5" ]] || fail "'$*' left x.h5 behind"
}

# No temporary output (.NAME.tmp-*) left in $tmp.
no_temporaries() { ! ls -A "$tmp" | grep -q '^\.' || fail "a temporary file was left: $(ls -A "$tmp")"; }
