#!/usr/bin/env bash
# Installs the browser tests' driver (playwright-core, pinned by package-lock.json) into
# DIR, not the source tree; skipped when DIR already holds that version. It drives Debian's
# chromium (apt-get install chromium): playwright downloads no browser of its own.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
dir=${1:?usage: setup.sh DIR}
command -v npm >/dev/null || { echo "browser tests: npm not found (Node.js 20 and npm; on Debian: apt-get install nodejs npm)" >&2; exit 1; }
[ -x /usr/bin/chromium ] || { echo "browser tests: /usr/bin/chromium not found (apt-get install chromium)" >&2; exit 1; }
mkdir -p "$dir"
want=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["packages"]["node_modules/playwright-core"]["version"])' "$here/package-lock.json")
have=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["version"])' "$dir/node_modules/playwright-core/package.json" 2>/dev/null || true)
if [ "$have" = "$want" ] && cmp -s "$here/package-lock.json" "$dir/package-lock.json"; then
  echo "browser tests: playwright-core $have already in $dir"
  exit 0
fi
cp "$here/package.json" "$here/package-lock.json" "$dir/"
(cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
echo "browser tests: playwright-core $want installed in $dir"
