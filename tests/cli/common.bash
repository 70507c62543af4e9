# Sourced by the CLI test scripts (not a test: ctest runs tests/cli/*.sh). From the script's
# arguments RADAR_BINARY SOURCE_DIR sets radar and src, makes tmp (removed at exit), and
# defines fail MESSAGE and expect CODE FILE-THAT-MUST-NOT-EXIST NEEDLE -- command...
script=$(basename "$0")
radar=${1:?usage: $script RADAR_BINARY SOURCE_DIR}
src=${2:?usage: $script RADAR_BINARY SOURCE_DIR}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The command exits with CODE, leaves no FILE behind (unless ""), and says NEEDLE in a few
# lines on stderr.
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
