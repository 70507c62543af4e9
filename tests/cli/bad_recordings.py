#!/usr/bin/python3
"""Writes a set of defective recordings, each made from a good one (SAMPLE) by one defect,
into DIR: the inputs of bad_recordings.sh and of docs/reliability.md's table.

Usage: bad_recordings.py SAMPLE.h5 DIR
Each file is named after its defect; the list is printed, one name a line."""
import os
import shutil
import sys

import h5py
import numpy as np

sample, out = sys.argv[1], sys.argv[2]
made = []


def copy(name):
    path = os.path.join(out, name + ".h5")
    shutil.copy(sample, path)
    made.append(name)
    return h5py.File(path, "r+")


def replace(f, name, data, **attrs):
    del f[name]
    d = f.create_dataset(name, data=data)
    d.attrs.update(attrs)


def raw(name, data):
    with open(os.path.join(out, name + ".h5"), "wb") as fh:
        fh.write(data)
    made.append(name)


whole = open(sample, "rb").read()
raw("not_hdf5", b"time,i,q\n0,0.1,0.2\n")
raw("empty", b"")
raw("truncated", whole[: len(whole) // 2])
with copy("missing_iq") as f:
    del f["iq"]
with copy("misnamed_iq") as f:
    f.move("iq", "IQ")
with copy("missing_sample_rate") as f:
    del f.attrs["sample_rate_hz"]
with copy("string_sample_rate") as f:
    f.attrs["sample_rate_hz"] = "200k"
with copy("iq_two_dimensional") as f:
    replace(f, "iq", f["iq"][:, :, 0])
with copy("iq_three_components") as f:
    iq = f["iq"][:]
    replace(f, "iq", np.concatenate([iq, iq[:, :, :1]], axis=2))
with copy("iq_float64") as f:
    replace(f, "iq", f["iq"][:].astype(np.float64))
with copy("iq_int32") as f:
    replace(f, "iq", (f["iq"][:] * 1e4).astype(np.int32))
with copy("int16_without_scale") as f:
    replace(f, "iq", np.round(f["iq"][:] * 1e4).astype(np.int16))
with copy("wrong_format") as f:
    f.attrs["format"] = "radar-result"
with copy("future_version") as f:
    f.attrs["format_version"] = 2
with copy("no_samples") as f:
    del f["iq"]
    f.create_dataset("iq", shape=(0, 3, 2), dtype=np.float32)
with copy("zero_sample_rate") as f:
    f.attrs["sample_rate_hz"] = 0.0
with copy("negative_sample_rate") as f:
    f.attrs["sample_rate_hz"] = -200e3
with copy("nan_sample_rate") as f:
    f.attrs["sample_rate_hz"] = float("nan")
with copy("no_geometry") as f:
    del f["geometry"]
with copy("coincident_receivers") as f:
    f["geometry/rx"][1] = f["geometry/rx"][0]
with copy("receiver_on_transmitter") as f:
    f["geometry/tx"][...] = f["geometry/rx"][2]
with copy("nan_geometry") as f:
    f["geometry/rx"][1, 2] = float("nan")
with copy("geometry_rows_mismatch") as f:
    replace(f, "geometry/rx", f["geometry/rx"][:2])
with copy("missing_scene") as f:
    del f["scene"]
with copy("scene_missing_attribute") as f:
    del f["scene"].attrs["bed_surface_z_m"]
with copy("one_receiver") as f:
    replace(f, "iq", f["iq"][:, :1, :])
    replace(f, "geometry/rx", f["geometry/rx"][:1])
    del f["truth"]
with copy("nan_samples_long") as f:  # 0.1 s of one receiver lost: beyond bridging
    f["iq"][30000:50000, 1, :] = float("nan")
with copy("inf_sample") as f:  # one conversion lost in the motion: bridged
    f["iq"][30000, 0, 0] = float("inf")
with copy("nan_samples_short") as f:  # 10 samples (50 us) of one receiver in the fall: bridged
    f["iq"][35000:35010, 1, :] = float("nan")
with copy("clipped_hard") as f:  # full scale at half the amplitude: most of each circle clipped
    s = 0.25 / 32767
    replace(f, "iq", np.clip(np.round(f["iq"][:] / s), -32768, 32767).astype(np.int16), scale=s)
with copy("clipped_slightly") as f:  # full scale just inside the largest excursion
    iq = f["iq"][:]
    s = 0.985 * np.abs(iq).max() / 32767
    replace(f, "iq", np.clip(np.round(iq / s), -32768, 32767).astype(np.int16), scale=s)
print("\n".join(made))
