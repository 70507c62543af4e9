#!/usr/bin/env python3
"""Writes the seed corpora of tests/fuzz/corpus/ (docs/fuzzing.md): a few valid and a few bad
inputs per target. Run from anywhere; the committed files are its output (plus the regression
inputs the fuzzers found, named regress-*, which this script leaves alone)."""
import json
import os
import struct
import zlib

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))


def put(target, name, data):
    d = os.path.join(here, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# --- protocol: the first byte chooses the piece size the stream is fed in (docs/protocol.md)
def frame(ftype, payload, seq=0, version=1, crc_ok=True, length=None):
    head = b"RDRS" + struct.pack("<HHIQ", version, ftype, len(payload) if length is None else length, seq)
    crc = zlib.crc32(head + payload)
    return head + payload + struct.pack("<I", crc if crc_ok else crc ^ 1)


def data_frame(seq, n, receivers=3, int16=True):
    meta = struct.pack("<QqIHBB", seq * n, 1_700_000_000_000_000_000 + seq, n, receivers, 1 if int16 else 2, 0)
    samples = bytes((i * 7 + seq) & 0xFF for i in range(n * receivers * 2 * (2 if int16 else 4)))
    return frame(2, meta + samples, seq)


scene = json.load(open(os.path.join(root, "data-samples", "drop_h20cm.json")))
hello = {"protocol_version": 1, "toolkit_version": "0.1.0", "source": "simulate:drop_h20cm.json",
         "block_samples": 64, "start_time": "2026-01-01T00:00:00Z", "scale": 3e-5, "setup": scene}
hello_int16 = dict(hello, setup=dict(scene, sample_type="int16"))
end = frame(6, b'{"reason": "end of replay"}')
put("protocol", "stream-int16", b"\x00" + frame(1, json.dumps(hello_int16).encode()) +
    data_frame(0, 4) + data_frame(1, 4) + end)
put("protocol", "stream-float32-bytewise", b"\x00" + frame(1, json.dumps(hello).encode()) +
    data_frame(7, 2, int16=False) + end)
put("protocol", "control-reply", b"\x07" + frame(4, b'{"command": "status", "token": "x"}') +
    frame(5, b'{"ok": true, "status": "idle"}') + frame(3, b'{"notice": "drop"}'))
put("protocol", "garbage-then-frame", b"\x03" + b"RDR\x00RDRSxx" + b"\xff" * 17 + data_frame(3, 1))
put("protocol", "bad-crc-then-good", b"\x3f" + frame(3, b"{}", crc_ok=False) + frame(3, b"{}"))
put("protocol", "bad-version-type-length", b"\x01" + frame(3, b"{}", version=2) + frame(9, b"{}") +
    frame(3, b"{}", length=0xFFFFFFFF) + frame(6, b"{}"))
put("protocol", "data-short-meta", b"\x00" + frame(2, b"\x01\x02\x03"))
put("protocol", "hello-not-object", b"\x00" + frame(1, b"[1, 2]") + frame(1, b'{"protocol_version": 1}'))

# --- scene_json
put("scene_json", "drop_h20cm.json", open(os.path.join(root, "data-samples", "drop_h20cm.json")).read())
put("scene_json", "rig.json", open(os.path.join(root, "data-samples", "rig.json")).read())
put("scene_json", "minimal.json", '{"geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]}}')
put("scene_json", "constants.json", json.dumps(dict(scene, scene=dict(
    scene["scene"], receiver_constants=[{"gain": 1.1, "skew_deg": 5}, None, {"gain": 1.2, "skew_deg": 10}],
    motion_model="vertical", lateral_drift=True))))
put("scene_json", "bad-syntax.json", '{"geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]')
put("scene_json", "bad-overflow.json", '{"sample_rate_hz": 1e999, "geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]}}')
put("scene_json", "bad-types.json", '{"seed": -1, "sample_type": "int8", "geometry": {"tx": [0, 0], "rx": {}}}')

# --- geometry_json
rx = [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]
geo = {"format": "radar-geometry", "version": 1, "tx_m": [1.4, 0.0, 0.9], "rx_m": rx,
       "tx_sigma_m": [1e-4, 1e-4, 1e-4], "rx_sigma_m": [[1e-4, 1e-4, 1e-4], [1e-4, None, 1e-4], [1e-4, 1e-4, 1e-4]],
       "receivers": [{"gain": 1.1, "gain_sigma": 1e-3, "skew_deg": 5.0, "skew_sigma_deg": 0.05},
                     {"gain": 0.85, "gain_sigma": None, "skew_deg": -8.0, "skew_sigma_deg": None},
                     {"gain": 1.2, "gain_sigma": 1e-3, "skew_deg": 10.0, "skew_sigma_deg": 0.05}],
       "fit": {"cost": 1.0}, "provenance": {"command_line": "radar calibrate ..."}}
put("geometry_json", "calib.json", json.dumps(geo, indent=1))
names = ["tx.x", "tx.y", "tx.z", "rx[0].x", "rx[0].y", "rx[0].z"]
put("geometry_json", "covariance.json", json.dumps({
    "format": "radar-geometry", "version": 1, "tx_m": [0, 0, 1], "rx_m": [[1, 0, 1]],
    "covariance_m2": {"parameters": names, "matrix": [[1e-8 if i == j else (None if 5 in (i, j) else 0)
                                                       for j in range(6)] for i in range(6)]}}))
put("geometry_json", "bad-asymmetric.json", json.dumps({
    "tx_m": [0, 0, 1], "rx_m": [[1, 0, 1]],
    "covariance_m2": {"parameters": names, "matrix": [[1 if j == 0 and i == 1 else 0 for j in range(6)] for i in range(6)]}}))
put("geometry_json", "bad-version.json", '{"format": "radar-geometry", "version": 2, "tx_m": [0, 0, 1], "rx_m": []}')

# --- import_setup
setup = {"geometry": {"tx": [1.4, 0.0, 0.9], "rx": rx},
         "scene": {"initial_position_m": [0.0, 0.0, 0.205], "bed_surface_z_m": 0.0, "projectile_radius_m": 0.005},
         "sample_rate_hz": 200000, "carrier_frequency_hz": 1e10, "start_time": "2023-11-02T14:05:00Z",
         "description": "run 17, h = 20 cm"}
put("import_setup", "lab.json", json.dumps(setup, indent=1))
put("import_setup", "bad-key.json", '{"geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]}, "samplerate": 5e4}')
put("import_setup", "bad-rate.json", '{"geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]}, "sample_rate_hz": -1}')
put("import_setup", "no-rx.json", '{"geometry": {"tx": [0, 0, 1], "rx": []}}')


# --- import_csv: 7 option bytes (header, delimiter, time column, rate, receivers - 1, column
# map, block size - 1; see fuzz_import_csv.cpp), then the file.
def opts(header=0, delim=0, time=0, rate=0, receivers=1, columns=0, block=3):
    return bytes([header, delim, time, rate, receivers - 1, columns, block])


put("import_csv", "header-time", opts(time=2) + b"t,I0,Q0\n0,0.1,0.2\n0.001,0.15,0.25\n0.002,0.2,0.1\n0.003,0.0,0.0\n")
put("import_csv", "noheader-3rx", opts(rate=1, receivers=3) + b"# comment\n1,2,3,4,5,6\n\n1.5,2,3,4,5,6e-3\n+1,-2,3,4,5,6\n")
put("import_csv", "semicolon-names", opts(delim=2, columns=2, receivers=2, rate=2) +
    b"\xef\xbb\xbfi0;Q0;I1;q1\r\n1;2;3;4\r\n5;6;7;8\r\n")
put("import_csv", "tab-index-columns", opts(delim=3, columns=1, rate=1, header=2) + b"9\t1\t2\n9\t3\t4\n")
put("import_csv", "whitespace-from-1", opts(delim=4, rate=1, receivers=2) + b"I1  Q1 I2\tQ2\n 1 2  3 4\n")
put("import_csv", "bad-decimal-comma", opts(delim=2, rate=1) + b"I0;Q0\n0,1;0,2\n")
put("import_csv", "bad-fields", opts(rate=1) + b"I0,Q0\n1,2\n1,2,3\n")
put("import_csv", "bad-time-step", opts(time=1) + b"0,1,2\n1,1,2\n3,1,2\n")

# --- recording: a description, not a file (fuzz_recording.cpp); zeros describe a valid
# recording with no samples, the others choose sizes, types and awkward values.
put("recording", "nominal-empty", b"")
put("recording", "nominal-zeros", bytes(64))
put("recording", "five-samples", bytes(20) + bytes([5, 2, 0]) + bytes(40) + bytes(range(0, 250, 3)))
put("recording", "awkward-values", bytes([0, 0, 0, 170, 0, 200, 0, 0, 1, 1, 1, 0, 1, 250, 1, 1, 1, 3, 5, 1]) +
    bytes(range(150, 256)) * 2)
put("recording", "truth-and-gaps", bytes([0] * 30 + [1, 0, 0, 1, 1, 1] + [255] * 4 + [1] * 40))

# The target also parses the whole input (after the first byte) as a hello: a raw one.
put("protocol", "raw-hello-json", b"\x00" + json.dumps(hello_int16).encode())

# --- dem_dump: the first byte chooses --timestep (odd) or none; then a dump custom text.
dem_header = "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n-0.01 0.01\n-0.01 0.01\n0 0.06\n"
dem_atoms = "1 1 0.001 0.002 0.0015 0 0 -0.1 0.0015 1.3e-06\n2 2 -0.001 0 0.03 0 0 -1 0.005 0.004\n"
dem_frame = dem_header.format(step=100, n=2) + "ITEM: ATOMS id type x y z vx vy vz radius mass\n" + dem_atoms
put("dem_dump", "two-frames", b"\x01" + (dem_frame + "\n" + dem_frame.replace("100", "200", 1)).encode())
put("dem_dump", "time-no-mass-scaled", b"\x00" + ("ITEM: TIME\n0.5\nITEM: UNITS\nsi\n" + dem_header.format(step=7, n=1) +
    "ITEM: ATOMS vz xs ys zs type id radius vx vy\n-1 0.5 0.5 0.1 1 9 0.0015 0 0\n").encode())
put("dem_dump", "bad-count", b"\x01" + dem_frame.replace("ATOMS\n2", "ATOMS\n3").encode())
put("dem_dump", "bad-truncated", b"\x01" + dem_frame[:-30].encode())
put("dem_dump", "bad-missing-radius", b"\x01" + dem_frame.replace(" radius", " r").encode())

# --- websocket: a client's frames after the upgrade (fuzz_websocket.cpp), masked as a
# browser sends them, or not (a protocol violation the server must refuse).
def ws_frame(payload, opcode=1, fin=True, mask=b"\x11\x22\x33\x44", length=None):
    n = len(payload) if length is None else length
    head = bytes([(0x80 if fin else 0) | opcode])
    m = 0x80 if mask else 0
    if n < 126:
        head += bytes([m | n])
    elif n < 65536:
        head += bytes([m | 126]) + struct.pack(">H", n)
    else:
        head += bytes([m | 127]) + struct.pack(">Q", n)
    if not mask:
        return head + payload
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def cmd(**kw):
    return json.dumps(kw).encode()


put("websocket", "commands", ws_frame(cmd(command="trigger", token="fuzz-token")) +
    ws_frame(cmd(command="record_start")) + ws_frame(cmd(command="record_stop", token="fuzz-tokeN")))
put("websocket", "fragmented-with-ping", ws_frame(b'{"command":"rec', fin=False) + ws_frame(b"hi", opcode=9) +
    ws_frame(b'ord_stop","token":"fuzz-token"}', opcode=0))
put("websocket", "not-json-and-nested", ws_frame(b"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[") + ws_frame(b'{"command":7}'))
put("websocket", "bad-unmasked", ws_frame(cmd(command="trigger"), mask=b""))
put("websocket", "bad-oversized", ws_frame(b"x" * 10, length=1 << 20))
put("websocket", "close", ws_frame(struct.pack(">H", 1000) + b"bye", opcode=8))

# --- trajectory_csv: the first byte chooses the contact height (odd: 0.105 m, even: none);
# then a trajectory CSV (docs/analysis.md "Intruder trajectories from CSV").
put("trajectory_csv", "depth-si", b"\x00" + b"time_s,depth_m\n0,-0.001\n0.001,0.002\n0.002,0.0035\n")
put("trajectory_csv", "bracket-ms-crlf-bom", b"\x00" + "\ufeff# DEM run 7\r\n\"t [ms]\" ; depth [mm] ; v (mm/s) ; "
    "x_mm;note\r\n0;-1,5;2300;0;a\r\n\r\n0.5;0.5;2290;0.1;b\r\n".replace(",", ".").encode())
put("trajectory_csv", "z-vz-tab", b"\x01" + b"t_s\tz_m\tvz_m/s\ty [m]\n0\t0.11\t-2\t0\n1e-3\t0.108\t-2.1\t0\n2e-3\t0.104\t-1.9\t1e-4\n")
put("trajectory_csv", "bad-z-no-contact", b"\x00" + b"time_s,height_mm\n0,110\n1,100\n")
put("trajectory_csv", "bad-no-unit", b"\x00" + b"time,depth_m\n0,0\n1,1\n")
put("trajectory_csv", "bad-time-back", b"\x00" + b"time_s,depth_m\n0,0\n1,1\n0.5,2\n")
put("trajectory_csv", "bad-both-depth-z", b"\x01" + b"time_s,depth_m,z_m,vz_mps,v_mps\n0,0,0,0,0\n")
put("trajectory_csv", "bad-fields", b"\x00" + b"time_s,depth_m\n0,0\n1,1,1\n")

# --- campaign_table: a campaign.csv as `radar analyze campaign` writes it (the whole input).
table_head = ("run,source,h_m,impact_speed_mps,impact_speed_sigma_mps,z_max_m,z_max_sigma_m,H_m,gamma_kg_per_m,"
              "gamma_sigma,kappa_n_per_m,kappa_sigma,status,trajectory_csv\n")
table_row = '"day1/drop-001.h5",radar,0.2,1.98093,0.000412,0.0412,0.0003,0.2412,0.0102,0.0004,3.1,0.2,"ok","drop-001-model.csv"\n'
put("campaign_table", "two-rows", table_head + table_row +
    '"dem, ""run"" 2.csv",csv,0.09,1.3,0,0.03,0,0.12,0.01,0,2,0,"ok","../job2/dem-model.csv"\n')
put("campaign_table", "failed-dem-crlf", (table_head + '"r.h5",dem,0,0,0,0,0,0,0,0,0,0,"failed: no impact",""\n'
    + "\n").replace("\n", "\r\n"))
put("campaign_table", "bad-header", table_head.replace("H_m", "h2_m") + table_row)
put("campaign_table", "bad-number", table_head + table_row.replace("1.98093", "1,98"))
put("campaign_table", "bad-nan", table_head + table_row.replace("1.98093", "nan"))
put("campaign_table", "bad-open-quote", table_head + table_row.replace('"ok"', '"ok'))
