#!/usr/bin/python3
"""Digest of a directory of outputs (tests/regression/README.md): one SHA-256 per HDF5
dataset and attribute, per JSON value and per CSV or text file, provenance left out.

    digest.py DIR -o DIGESTS.json       write the digests
    digest.py DIR --check DIGESTS.json  exit 1 naming every output that differs
"""
import argparse, hashlib, json, os, pathlib, sys

import h5py
import numpy as np

# Provenance: what a refactoring may change (the version, the command line, the effective
# options' spelling, paths of a temporary directory, the wall-clock time of generation; the
# input's identity, since a simulated input holds the toolkit's version and commit).
PROVENANCE = {"toolkit_version", "command_line", "options", "input_file", "start_time", "recording",
              "provenance", "source", "geometry_source_path", "input_size_bytes", "input_fnv1a64_ends"}


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:20]


# The last 8 bits of a double's 52-bit mantissa (2^-44 relative, 6e-14) are rounded away before
# hashing: the order of a vectorised reduction may depend on where the allocator put its data,
# so another build of the same code (the sanitizer build, another compiler's alignment) moves a
# few results by an ulp or two; a change meant to change results moves them by far more.
ROUNDED_BITS = 8


def rounded(a: np.ndarray) -> np.ndarray:
    if a.dtype != np.float64:
        return a
    bits = np.ascontiguousarray(a).view(np.uint64)
    half, mask = np.uint64(1 << (ROUNDED_BITS - 1)), np.uint64(~((1 << ROUNDED_BITS) - 1) & 0xFFFFFFFFFFFFFFFF)
    return (bits + half) & mask  # to the nearest: the carry goes into the exponent as rounding does


def value_digest(v) -> str:
    a = np.asarray(v)
    if a.dtype.kind in "OSU":  # strings: their UTF-8 text
        return sha("\x1f".join(x.decode() if isinstance(x, bytes) else str(x) for x in a.ravel()).encode())
    return sha(str(a.dtype.str).encode() + str(a.shape).encode() + np.ascontiguousarray(rounded(a)).tobytes())


def hdf5_digests(path: pathlib.Path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        def attrs(name, obj):
            for k, v in obj.attrs.items():
                if k not in PROVENANCE:
                    out[f"{name}@{k}"] = value_digest(v)
        attrs("/", f)
        def visit(name, obj):
            attrs(name, obj)
            if isinstance(obj, h5py.Dataset):
                out[name] = value_digest(obj[()])
        f.visititems(visit)
    return out


def json_digests(path: pathlib.Path) -> dict:
    doc = json.loads(path.read_text())
    if isinstance(doc, dict):
        for k in PROVENANCE:
            doc.pop(k, None)
    return {k: sha(json.dumps(v, sort_keys=True).encode()) for k, v in (doc.items() if isinstance(doc, dict) else [("", doc)])}


def text_digest(path: pathlib.Path) -> dict:
    lines = [l for l in path.read_text().splitlines() if not l.startswith("#")]
    return {"": sha("\n".join(lines).encode())}


def digests(directory: pathlib.Path) -> dict:
    out = {}
    for p in sorted(directory.rglob("*")):
        if not p.is_file():
            continue
        rel = str(p.relative_to(directory))
        if p.suffix == ".h5":
            out[rel] = hdf5_digests(p)
        elif p.suffix == ".json":
            out[rel] = json_digests(p)
        else:
            out[rel] = text_digest(p)
    return out


# The processor features that choose glibc's libm and Debian's BLAS code paths: results are
# bit-identical between machines that agree on these.
FEATURES = ("sse4_2", "avx", "avx2", "fma", "avx512f")
SKIP = 77  # ctest's SKIP_RETURN_CODE for this test


def machine_features() -> list:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                return [f for f in FEATURES if f in flags]
    except OSError:
        pass
    return ["unknown"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", type=pathlib.Path)
    ap.add_argument("-o", "--output", type=pathlib.Path)
    ap.add_argument("--check", type=pathlib.Path)
    a = ap.parse_args()
    d = digests(a.dir)
    if a.output:
        a.output.write_text(json.dumps({"machine_features": machine_features(), "files": d}, indent=1,
                                       sort_keys=True) + "\n")
    if a.check:
        reference = json.loads(a.check.read_text())
        if reference["machine_features"] != machine_features():
            print(f"regression: not compared: {a.check} was made on a processor with {reference['machine_features']}, "
                  f"this one has {machine_features()} (the last bits may differ); write a reference here to compare",
                  file=sys.stderr)
            sys.exit(SKIP)
        ref = reference["files"]
        bad = []
        for f in sorted(set(ref) | set(d)):
            if f not in d or f not in ref:
                bad.append(f"{f}: {'missing' if f not in d else 'not in the reference'}")
                continue
            for k in sorted(set(ref[f]) | set(d[f])):
                if ref[f].get(k) != d[f].get(k):
                    bad.append(f"{f}: {k or 'content'} differs" if k in ref[f] and k in d[f]
                               else f"{f}: {k} {'missing' if k not in d[f] else 'new'}")
        if bad:
            print(f"regression: {len(bad)} outputs differ from {a.check}:", file=sys.stderr)
            for b in (bad if os.environ.get("REGRESSION_ALL") else bad[:40]):
                print("  " + b, file=sys.stderr)
            sys.exit(1)
        print(f"regression: {sum(len(v) for v in d.values())} digests of {len(d)} files as in {a.check}")


if __name__ == "__main__":
    main()
