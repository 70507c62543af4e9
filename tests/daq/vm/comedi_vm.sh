#!/usr/bin/env bash
# The Comedi backend against a real Comedi driver: Debian's kernel boots in qemu with the
# kernel's comedi_test driver (a card that makes known waveforms: a sawtooth on channel 0, a
# square wave on channel 1, 0 V elsewhere), `radar serve --comedi` runs inside it beyond
# loopback, and `radar record` on this machine records the stream through qemu's port
# forwarding, with the server's token (seen from the guest, it comes from beyond loopback). Every sample is checked to the count against the driver's own formula, so a
# lost, doubled or reordered sample, a wrong channel map or a wrong scale fails. The
# config errors a card gives (a rate it cannot run, a channel or a range it lacks) are
# checked to name the field, and SIGTERM to stop the server with exit 0.
#
# Not one of ctest's tests (tests/daq/*.sh are; this is in vm/): it needs what the README's
# set-up does not install, and `.ci/run` runs it as a step of its own.
# Needs qemu-system-x86_64 and network access to Debian's archive (apt-get download of the
# kernel and busybox-static, cached in WORK_DIR). No root, no KVM: qemu emulates.
# Usage: comedi_vm.sh RADAR_BINARY [WORK_DIR]
set -uo pipefail

radar=$(readlink -f "${1:?usage: comedi_vm.sh RADAR_BINARY [WORK_DIR]}")
work=$(mkdir -p "${2:-$(dirname "$radar")/comedi-vm}" && readlink -f "${2:-$(dirname "$radar")/comedi-vm}")
py=/usr/bin/python3
qemu_pid=
trap '[[ -n $qemu_pid ]] && kill $qemu_pid 2>/dev/null' EXIT
fail() { echo "FAIL: $*" >&2; [[ -f $work/console.log ]] && tail -40 "$work/console.log" >&2; exit 1; }
command -v qemu-system-x86_64 >/dev/null || fail "qemu-system-x86_64 not found (apt-get install qemu-system-x86)"

# The waveforms: 1 V, a 20 ms period; 3 receivers at 166.667 kHz (a 6 us scan: comedi_test
# converts one channel per whole microsecond, so 6 channels cannot run at 200 kHz).
amplitude_uv=1000000 period_us=20000 scan_us=6 seconds=3

# --- the guest's kernel, modules and busybox, from Debian's archive (once) ---------------
if [[ ! -f $work/vmlinuz || ! -f $work/busybox ]]; then
  (cd "$work" && rm -rf deb x && mkdir deb x &&
    kernel=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/ {print $2; exit}') &&
    [[ -n $kernel ]] && cd deb && apt-get download -q "$kernel" busybox-static >/dev/null 2>&1 &&
    for d in *.deb; do dpkg-deb -x "$d" ../x; done) || fail "apt-get download of the kernel and busybox-static"
  modules=$(ls -d "$work"/x/lib/modules/*/kernel)
  mkdir -p "$work/modules"
  for m in net/core/failover drivers/net/net_failover drivers/virtio/virtio drivers/virtio/virtio_ring \
           drivers/virtio/virtio_pci_legacy_dev drivers/virtio/virtio_pci_modern_dev drivers/virtio/virtio_pci \
           drivers/net/virtio_net drivers/comedi/comedi drivers/comedi/drivers/comedi_test; do
    cp "$modules/$m.ko"* "$work/modules/" || fail "module $m not in the kernel package"
  done
  cp "$work"/x/bin/busybox "$work/busybox.tmp" && cp "$(ls "$work"/x/boot/vmlinuz-* | head -1)" "$work/vmlinuz" &&
    mv "$work/busybox.tmp" "$work/busybox" && rm -rf "$work/deb" "$work/x" || fail "unpacking the packages"
fi

# --- the initramfs: busybox, radar with its shared libraries, the configs, /init ---------
root=$work/root
rm -rf "$root" && mkdir -p "$root"/{bin,dev,proc,sys,tmp,modules}
cp "$work/busybox" "$root/bin/busybox" && cp "$work"/modules/*.ko "$root/modules/" && cp "$radar" "$root/bin/radar"
for lib in $(ldd "$radar" | grep -o '/[^ ]*'); do mkdir -p "$root$(dirname "$lib")" && cp -L "$lib" "$root$lib"; done

# 16 MiB of kernel buffer (8 s): an emulated machine pauses for longer than a real one.
config() {  # config NAME RATE_HZ CHANNELS RANGE
  cat >"$root/$1.json" <<EOF
{"channels": $3, "range_v": $4, "sample_rate_hz": $2, "block_samples": 2000, "buffer_bytes": 16777216,
 "setup": {"carrier_frequency_hz": 1e10, "description": "comedi_test in qemu",
           "geometry": {"tx": [1.4, 0.0, 0.9], "rx": [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]}}}
EOF
}
rate=$($py -c "print(repr(1e6 / $scan_us))")
config good "$rate" "[[2, 3], [0, 1], [4, 5]]" "[-2, 2]"  # receiver 1 holds the two waveforms
config rate200k 200000 "[[0, 1], [2, 3], [4, 5]]" "[-2, 2]"
config channel9 "$rate" "[[0, 1], [2, 3], [4, 9]]" "[-2, 2]"
config range20 "$rate" "[[0, 1], [2, 3], [4, 5]]" "[-20, 20]"
sed 's/"buffer_bytes": 16777216/"buffer_bytes": 65536/' "$root/good.json" >"$root/small.json"

cat >"$root/init" <<EOF
#!/bin/busybox sh
/bin/busybox --install -s /bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev; mount -t tmpfs tmp /tmp
for m in failover net_failover virtio_ring virtio virtio_pci_legacy_dev virtio_pci_modern_dev virtio_pci virtio_net comedi; do
  insmod /modules/\$m.ko || echo "guest: insmod \$m failed"
done
insmod /modules/comedi_test.ko amplitude=$amplitude_uv period=$period_us
ip link set lo up; ip addr add 10.0.2.15/24 dev eth0; ip link set eth0 up
for i in 1 2 3 4 5 6 7 8 9 10; do [ -e /dev/comedi0 ] && break; sleep 0.5; done
echo "guest: \$(ls /dev/comedi0 2>&1)"
for c in rate200k channel9 range20; do
  radar serve --comedi /dev/comedi0 --comedi-config /\$c.json --port 5020 >/tmp/out 2>/tmp/err
  echo "guest: case \$c exit=\$? err=\$(head -1 /tmp/err)"
done
# A server stopped for 1 s while the card runs on: a 64 KiB buffer (33 ms) overflows.
radar serve --comedi /dev/comedi0 --comedi-config /small.json --port 5022 >/tmp/out 2>/tmp/err &
pid=\$!
(sleep 20; kill -KILL \$pid 2>/dev/null) &
sleep 1; kill -STOP \$pid; sleep 1; kill -CONT \$pid; wait \$pid
echo "guest: case overrun exit=\$? err=\$(grep -m1 overrun /tmp/err)"
radar serve --comedi /dev/null --comedi-config /good.json --port 5020 >/tmp/out 2>/tmp/err
echo "guest: case not-comedi exit=\$? err=\$(head -1 /tmp/err)"
radar serve --comedi /dev/comedi0 --comedi-config /good.json --bind 0.0.0.0 --token vm --port 5020 2>/tmp/serve.err &
pid=\$!
echo "guest: serving"
nc -l -p 5021 </dev/null >/dev/null
kill -TERM \$pid; wait \$pid
echo "guest: serve exit=\$? err=\$(head -1 /tmp/serve.err)"
poweroff -f
EOF
chmod +x "$root/init"
(cd "$root" && find . | "$work/busybox" cpio -o -H newc 2>/dev/null) >"$work/initrd.cpio" || fail "making the initramfs"

# --- boot, record from outside, check every sample -----------------------------------------
ports=$($py -c "
import socket
ss = [socket.socket() for _ in range(2)]
for s in ss: s.bind(('127.0.0.1', 0))
print(*[s.getsockname()[1] for s in ss])")
read -r port done_port <<<"$ports"
rm -f "$work/console.log"
qemu-system-x86_64 -cpu max -smp 2 -m 1024 -display none -no-reboot -serial "file:$work/console.log" \
  -kernel "$work/vmlinuz" -initrd "$work/initrd.cpio" -append "console=ttyS0 quiet panic=-1" \
  -netdev "user,id=n0,hostfwd=tcp:127.0.0.1:$port-:5020,hostfwd=tcp:127.0.0.1:$done_port-:5021" \
  -device virtio-net-pci,netdev=n0 &
qemu_pid=$!
for _ in $(seq 600); do grep -q "guest: serving" "$work/console.log" 2>/dev/null && break; sleep 0.5; done
grep -q "guest: serving" "$work/console.log" || fail "the guest did not start serving"
sleep 2  # the server's listen, after the line above
start=$(date +%s.%N)
RADAR_TOKEN=vm "$radar" record --host 127.0.0.1 --port "$port" --seconds $seconds -o "$work/comedi.h5" --force >"$work/record.out" 2>&1 ||
  fail "record: $(cat "$work/record.out")"
echo "record: $(tail -1 "$work/record.out") in $($py -c "print(round($(date +%s.%N) - $start, 1))") s"
"$py" -c "import socket; socket.create_connection(('127.0.0.1', $done_port)).close()"
for _ in $(seq 120); do kill -0 $qemu_pid 2>/dev/null || break; sleep 0.5; done
qemu_pid=

grep "guest: case" "$work/console.log"
expect() { grep -q "guest: case $1 exit=$2 err=.*$3" "$work/console.log" || fail "case $1: want exit $2 and '$3'"; }
expect rate200k 2 "comedi.sample_rate_hz = 200000: the card's nearest rate for 6 channels is 166666.667 Hz"
expect channel9 2 "comedi.channels: channel 9 does not exist (subdevice 0 has 8)"
expect range20 2 "comedi.range_v: no range of channel 0 holds \[-20, 20\] V"
expect overrun 1 "radar: error: the source failed: /dev/comedi0: buffer overrun: samples were lost (raise comedi.buffer_bytes"
expect not-comedi 2 "/dev/null: cannot open: not a Comedi device"
grep -q "guest: serve exit=0" "$work/console.log" || fail "serve after SIGTERM: $(grep 'serve exit' "$work/console.log")"
! grep -qi "segfault\|Oops\|BUG:\|call trace" "$work/console.log" || fail "the guest's kernel or radar crashed"

"$py" - "$work/comedi.h5" $amplitude_uv $period_us $scan_us $seconds <<'PY' || fail "the recording"
import sys, h5py, numpy as np
path, amp_uv, period, scan, seconds = sys.argv[1], *map(int, sys.argv[2:])
with h5py.File(path, "r") as f:
    assert f.attrs["format"] == "radar-iq" and int(f.attrs["recording_complete"]) == 1
    rate = float(f.attrs["sample_rate_hz"])
    assert abs(rate - 1e6 / scan) < 1e-6, rate
    assert f["gaps"].shape[0] == 0, "gaps"
    iq = f["iq"][...].astype(np.int64)
    scale = float(f["iq"].attrs["scale"])
n = iq.shape[0]
assert iq.shape == (round(seconds * rate), 3, 2), iq.shape
assert abs(scale - 10 / 65535) < 1e-15, f"scale {scale}: the +-5 V range holds [-2, 2]"
# comedi_test's codes (drivers/comedi/drivers/comedi_test.c), maxdata 65535, range +-5 V:
# the sawtooth at time t in its period is t*2a/P + 32767 - a, a = 65535*amp/10 V, the square
# wave 32767 -+ a; channel 1 is converted 1 us after channel 0, then 1 us per channel.
a = 65535 * amp_uv // 10_000_000
raw = iq + 32768  # counts are centred on the midpoint (maxdata + 1) / 2
k = np.arange(n, dtype=np.int64)
saw = lambda t: (t % period) * (2 * a) // period + 32767 - a
t0 = [t for t in range(period) if np.array_equal(saw(t + scan * k[:4000]), raw[:4000, 1, 0])]
assert len(t0) >= 1, "channel 0 is not comedi_test's sawtooth at 1 us per conversion"
t = t0[0] + scan * k
bad = np.flatnonzero(saw(t) != raw[:, 1, 0])
assert bad.size == 0, f"sawtooth differs at {bad.size} samples, first {bad[:5]}: lost or doubled samples"
square = np.where((t + 1) % period < period // 2, 32767 - a, 32767 + a)
assert np.array_equal(square, raw[:, 1, 1]), "channel 1 is not the square wave one conversion later"
assert (raw[:, [0, 2], :] == 32767).all(), "channels 2-5 are not comedi_test's flat 0 V"
print(f"comedi recording: {n} samples at {rate:.3f} Hz, every sample as the driver made it "
      f"(sawtooth +-{a * scale:.4f} V, period {period / 1e3:g} ms)")
PY
echo "comedi_vm: ok"
