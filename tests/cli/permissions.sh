#!/usr/bin/env bash
# Permission denied: an unreadable input and an output directory without write permission
# are bad input (exit 2, one line naming the file and the reason, nothing left behind), for
# the commands that read recordings and those that write files. Run as root (CI), the
# commands run as the unprivileged user nobody, for whom the permissions hold.
# Usage: permissions.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

as_user=()
if [[ $(id -u) == 0 ]]; then
  as_user=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  chmod 755 "$tmp"
fi
cp "$src/data-samples/drop_h20cm.h5" "$tmp/in.h5"
cp "$src/data-samples/drop_h20cm.json" "$tmp/scene.json"  # the checkout may be closed to nobody
cp "$src/data-samples/drop_h20cm.h5" "$tmp/locked.h5"
chmod 644 "$tmp/in.h5" "$tmp/scene.json"
chmod 000 "$tmp/locked.h5"
mkdir "$tmp/ro" "$tmp/rw"
chmod 555 "$tmp/ro"
chmod 777 "$tmp/rw"
"${as_user[@]}" test -r "$tmp/locked.h5" && fail "the permissions do not hold for $(id -un): cannot test"

expect_one_line 2 "locked.h5: cannot open: Permission denied" -- "${as_user[@]}" "$radar" process "$tmp/locked.h5" -o "$tmp/rw/x.h5"
expect_one_line 2 "locked.h5: cannot open: Permission denied" -- "${as_user[@]}" "$radar" info "$tmp/locked.h5"
expect_one_line 2 "ro/x.h5: cannot write in directory" -- "${as_user[@]}" "$radar" process "$tmp/in.h5" -o "$tmp/ro/x.h5"
expect_one_line 2 "ro/x.csv: cannot write in directory" -- "${as_user[@]}" "$radar" process "$tmp/in.h5" -o "$tmp/rw/x.h5" --csv "$tmp/ro/x.csv"
expect_one_line 2 "ro/x.h5: cannot write in directory" -- "${as_user[@]}" "$radar" sim "$tmp/scene.json" -o "$tmp/ro/x.h5"
# A campaign finds its folder unwritable before it processes a run (no result anywhere); a
# folder it cannot make is one line too; radar plot the same.
expect_one_line 2 "ro/campaign.csv: cannot write in directory" -- "${as_user[@]}" "$radar" analyze campaign "$tmp/in.h5" -o "$tmp/ro" --no-plots
expect_one_line 2 "ro/c: cannot create the folder: Permission denied" -- "${as_user[@]}" "$radar" analyze campaign "$tmp/in.h5" -o "$tmp/ro/c"
"$radar" process "$tmp/in.h5" -o "$tmp/result.h5" -q && chmod 644 "$tmp/result.h5" || fail "process"
expect_one_line 2 "ro/iq.png: cannot write in directory" -- "${as_user[@]}" "$radar" plot "$tmp/result.h5" -o "$tmp/ro"
expect_one_line 2 "ro/figs: cannot create the folder: Permission denied" -- "${as_user[@]}" "$radar" plot "$tmp/result.h5" -o "$tmp/ro/figs"
[[ -z $(ls -A "$tmp/ro") && -z $(ls -A "$tmp/rw") ]] || fail "files left behind: $(ls -A "$tmp/ro" "$tmp/rw")"
echo "permissions.sh: all checks passed"
