#!/usr/bin/python3
"""Makes a binary PLY mesh that needs repair, for benchmarks of the input repair.

  scripts/break-ply.py IN.ply OUT.ply [--twins N] [--fins N] [--fin-reach K] [--seed S]

Appends to IN's faces N flipped twins of random faces (the same corners wound the other way)
and N fins (a face on a random face's edge, wound as that face, to a corner of a face at most K
faces on in the file, 64 by default: a third face on the edge, or two alike; faces near in a
scan's file are near in space, and a fin to anywhere would be a triangle across the whole
scan), each copying its source face's other face properties. The faces must be the last element, little-endian, a `list uchar int|uint` first, after
elements of fixed-size properties only.
Uses numpy (Debian's python3-numpy; run with /usr/bin/python3).
"""
import argparse
import os
import shutil
import sys

import numpy as np

SCALARS = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2",
           "int16": "<i2", "ushort": "<u2", "uint16": "<u2", "int": "<i4", "int32": "<i4",
           "uint": "<u4", "uint32": "<u4", "float": "<f4", "float32": "<f4",
           "double": "<f8", "float64": "<f8"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--twins", type=int, default=100000)
    ap.add_argument("--fins", type=int, default=100000)
    ap.add_argument("--fin-reach", type=int, default=64)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    with open(a.input, "rb") as f:
        header = b""
        while not header.endswith(b"end_header\n"):
            line = f.readline()
            if not line:
                sys.exit(f"{a.input}: no end_header")
            header += line
    lines = header.decode("ascii").split("\n")
    if "format binary_little_endian 1.0" not in lines:
        sys.exit(f"{a.input}: not binary_little_endian")
    elements = [l.split() for l in lines if l.startswith("element ")]
    if not elements or elements[-1][1] != "face":
        sys.exit(f"{a.input}: faces are not the last element")
    faces = int(elements[-1][2])
    props, in_face, skip, record, count = [], False, 0, 0, 0
    for l in lines:
        w = l.split()
        if w[:1] == ["element"]:
            skip += record * count
            in_face, record, count = w[1] == "face", 0, int(w[2])
        elif w[:1] == ["property"] and in_face:
            props.append(w)
        elif w[:1] == ["property"]:
            if w[1] == "list":
                sys.exit(f"{a.input}: a list property before the faces")
            record += np.dtype(SCALARS[w[1]]).itemsize
    first = props[0]
    if first[:2] != ["property", "list"] or first[2] not in ("uchar", "uint8") or \
            first[3] not in ("int", "uint", "int32", "uint32"):
        sys.exit(f"{a.input}: the faces' first property is not a list uchar int")
    fields = [("n", "u1"), ("v", SCALARS[first[3]], (3,))]
    for p in props[1:]:
        if p[1] == "list":
            sys.exit(f"{a.input}: a second list property on faces")
        fields.append((p[2], SCALARS[p[1]]))
    dtype = np.dtype(fields)
    size = dtype.itemsize * faces
    data = np.memmap(a.input, dtype=dtype, mode="r", offset=len(header) + skip, shape=(faces,))
    if (data["n"][: min(faces, 1000)] != 3).any():
        sys.exit(f"{a.input}: faces that are not triangles")
    rng = np.random.default_rng(a.seed)
    twins = np.array(data[rng.integers(0, faces, a.twins)])
    twins["v"] = twins["v"][:, [0, 2, 1]]
    at = rng.integers(0, faces, a.fins)
    fins = np.array(data[at])
    near = (at + rng.integers(1, a.fin_reach + 1, a.fins)) % faces
    fins["v"][:, 2] = np.array(data["v"][near, 0])
    out_header = header.decode("ascii").replace(
        f"element face {faces}\n", f"element face {faces + a.twins + a.fins}\n")
    with open(a.input, "rb") as src, open(a.output, "wb") as dst:
        dst.write(out_header.encode("ascii"))
        src.seek(len(header))
        shutil.copyfileobj(src, dst, 16 << 20)
        if src.tell() - len(header) != skip + size:
            dst.close()
            os.remove(a.output)
            sys.exit(f"{a.input}: not the size its header says")
        dst.write(twins.tobytes())
        dst.write(fins.tobytes())
    print(f"{a.output}: {faces} faces + {a.twins} flipped twins + {a.fins} fins")


if __name__ == "__main__":
    main()
