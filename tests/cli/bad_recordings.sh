#!/usr/bin/env bash
# radar process on every defective recording of bad_recordings.py (docs/reliability.md): each
# ends with exit code 2 (bad input) or 1 (valid but cannot be processed) and at most a few
# lines on stderr naming the file, in bounded time, leaving no output and the input as it
# was; those that can honestly be processed around their defect succeed, say so, and give
# finite numbers only.
# Usage: bad_recordings.sh RADAR_BINARY SOURCE_DIR
set -uo pipefail

source "$(dirname "$0")/common.bash"

bad="$tmp/bad"
mkdir "$bad"
/usr/bin/python3 "$src/tests/cli/bad_recordings.py" "$src/data-samples/drop_h20cm.h5" "$bad" >"$tmp/made" ||
  fail "bad_recordings.py failed"
(cd "$bad" && sha1sum -- *.h5) >"$tmp/sums"

out="$tmp/out.d"
mkdir "$out"
# check NAME CODE REGEX: `radar process NAME.h5` exits CODE within 60 s, stderr names the file
# and matches REGEX, nothing is left in the output directory.
check() {
  local name=$1 code=$2 needle=$3
  expect "$code" "" "$needle" -- timeout 60 "$radar" process "$bad/$name.h5" -o "$out/r.h5" --csv "$out/r.csv"
  grep -qF "$name.h5" "$tmp/err" || fail "$name: stderr does not name the file: $(cat "$tmp/err")"
  [[ -z $(ls -A "$out") ]] || fail "$name: left $(ls -A "$out") behind"
  checked+=("$name")
}
checked=()
check not_hdf5 2 "not an HDF5 file"
check empty 2 "empty file"
check truncated 2 "truncated"
check missing_iq 2 "/iq: missing"
check misnamed_iq 2 "/iq: missing"
check missing_sample_rate 2 "sample_rate_hz: missing"
check string_sample_rate 2 "sample_rate_hz: expected a number"
check iq_two_dimensional 2 "/iq: shape \[80000, 3\]"
check iq_three_components 2 "/iq: shape \[80000, 3, 3\]"
check iq_float64 2 "float32 or int16"
check iq_int32 2 "float32 or int16"
check int16_without_scale 2 "/iq attribute scale: missing"
check wrong_format 2 "format: \"radar-result\", expected \"radar-iq\""
check future_version 2 "unsupported format_version 2"
check no_samples 1 "no motion found (0 samples)"
check zero_sample_rate 2 "sample_rate_hz: 0 Hz"
check negative_sample_rate 2 "sample_rate_hz: -200000 Hz"
check nan_sample_rate 2 "sample_rate_hz: nan Hz"
check no_geometry 2 "/geometry: missing"
check coincident_receivers 2 "coincident antennas"
check receiver_on_transmitter 2 "coincident antennas"
check nan_geometry 2 "must be finite"
check geometry_rows_mismatch 2 "2 receivers, but /iq has 3"
check missing_scene 2 "/scene: missing"
check scene_missing_attribute 2 "bed_surface_z_m: missing"
check one_receiver 1 "needs at least 3"
check nan_samples_long 2 "sample 30000 receiver 1: not a finite number (a run of more than max_bridged_samples = 64)"
check clipped_hard 1 "receiver 0: .* clipped at the ADC's full scale"

# Processed around the defect: success, a warning that says what was done, finite numbers.
processed() {
  local name=$1 needle=$2
  timeout 60 "$radar" process "$bad/$name.h5" -o "$out/$name.h5" --csv "$out/$name.csv" >"$tmp/stdout" 2>"$tmp/err" ||
    fail "$name: $(cat "$tmp/err")"
  grep -q -- "$needle" "$tmp/err" || fail "$name: no warning '$needle': $(cat "$tmp/err")"
  grep -q "impact speed 1.98" "$tmp/stdout" || fail "$name: impact speed off: $(cat "$tmp/stdout")"
  ! grep -qiE "nan|inf" "$out/$name.csv" || fail "$name: non-finite numbers in the trajectory"
  checked+=("$name")
}
processed nan_samples_short "1 run of non-finite samples (10 samples.*at sample 35000 of receiver 1) bridged"
processed inf_sample "1 run of non-finite samples (1 sample.*at sample 30000 of receiver 0) bridged"
processed clipped_slightly "clipped at the ADC's full scale .*left out of its IQ fit"

expect 1 "$out/r.h5" "one_receiver.h5: 1 receiver(s)" -- "$radar" process --online "$bad/one_receiver.h5" -o "$out/r.h5"

# Calibration is stricter: its bundle fits every sample, none may be bridged or clipped.
calibrate() { "$radar" calibrate "$bad/$1.h5" -o "$out/g.json" --release-point 0,0,0.205; }
expect 2 "$out/g.json" "nan_samples_short.h5: /iq sample 35000 receiver 1: not a finite number" -- calibrate nan_samples_short
expect 1 "$out/g.json" "clipped_slightly.h5: receiver 2: .* clipped .*more than 0 %" -- calibrate clipped_slightly

# Every file made was checked, and none was modified.
for name in $(cat "$tmp/made"); do
  [[ " ${checked[*]} " == *" $name "* ]] || fail "$name.h5 was made but not checked"
done
(cd "$bad" && sha1sum --quiet -c "$tmp/sums") || fail "an input file was modified"

expect 2 "$bad/missing.h5" "missing.h5: cannot open: no such file" -- "$radar" process "$bad/missing.h5" -o "$out/r.h5"
cp "$src/data-samples/drop_h20cm.h5" "$tmp/input.h5"
before=$(sha1sum <"$tmp/input.h5")
expect 2 "" "input.h5: would overwrite the input" -- "$radar" process "$tmp/input.h5" -o "$tmp/input.h5"
expect 2 "" "would overwrite the input" -- "$radar" process "$tmp/input.h5" -o "$tmp/r.h5" --csv "$tmp/input.h5" --force
[[ $(sha1sum <"$tmp/input.h5") == "$before" ]] || fail "the input was modified"
[[ ! -e "$tmp/r.h5" ]] || fail "a refused run left its result behind"
no_temporaries
echo "bad_recordings.sh: ${#checked[@]} defective recordings and 2 bad invocations checked"
