#!/usr/bin/env python3
"""Compares two fused meshes written by `meshfuse fuse` as sets of faces.

A face is its corners' provenance (scan_id, source_vertex), rotated to start at the smallest
(the winding kept), and its scan_id (-1: created by merge). Two runs agree if the sets are
equal, whatever order their files list faces and vertices in (a tiled run writes tile by tile).
Prints the counts and, if they differ, how many kept and created faces are only in each file.
Exit status: 0 the same set, 1 different, 2 bad usage or a file it cannot read.

Usage: scripts/same-faces.py A.ply B.ply
"""
import struct
import sys

TYPES = {'char': 'b', 'uchar': 'B', 'short': 'h', 'ushort': 'H', 'int': 'i', 'uint': 'I',
         'float': 'f', 'double': 'd', 'int8': 'b', 'uint8': 'B', 'int16': 'h', 'uint16': 'H',
         'int32': 'i', 'uint32': 'I', 'float32': 'f', 'float64': 'd'}


def fail(message):
    print('same-faces: ' + message, file=sys.stderr)
    sys.exit(2)


def faces_of(path):
    try:
        data = open(path, 'rb').read()
    except OSError as e:
        fail(f'{path}: {e.strerror}')
    end = data.find(b'end_header\n')
    if not data.startswith(b'ply\n') or end < 0:
        fail(f'{path}: not a PLY file')
    header = data[:end].decode('ascii', 'replace').split('\n')
    fmt, elements = None, []
    for line in header:
        t = line.split()
        if not t:
            continue
        if t[0] == 'format':
            fmt = t[1]
        elif t[0] == 'element':
            elements.append((t[1], int(t[2]), []))
        elif t[0] == 'property':
            elements[-1][2].append(t[1:])
    if [e[0] for e in elements][:2] != ['vertex', 'face']:
        fail(f'{path}: expected a vertex and a face element, as meshfuse writes them')
    (_, nv, vprops), (_, nf, fprops) = elements[:2]
    vnames = [p[-1] for p in vprops]
    fnames = [p[-1] for p in fprops]
    for need in ('scan_id', 'source_vertex'):
        if need not in vnames:
            fail(f'{path}: vertices have no {need} (not a fused mesh)')
    if fnames != ['vertex_indices', 'scan_id'] or fprops[0][:1] != ['list']:
        fail(f'{path}: faces are not (vertex_indices, scan_id) as meshfuse writes them')
    i_scan, i_source = vnames.index('scan_id'), vnames.index('source_vertex')
    body = data[end + len('end_header\n'):]
    if fmt == 'ascii':
        lines = body.split(b'\n')
        gid = []
        for k in range(nv):
            v = lines[k].split()
            gid.append(int(v[i_scan]) << 32 | int(v[i_source]))
        rows = [lines[nv + k].split() for k in range(nf)]
        faces = [(tuple(int(x) for x in r[1:4]), int(r[4])) for r in rows]
    elif fmt in ('binary_little_endian', 'binary_big_endian'):
        order = '<' if fmt == 'binary_little_endian' else '>'
        vs = struct.Struct(order + ''.join(TYPES[p[0]] for p in vprops))
        gid = [v[i_scan] << 32 | v[i_source] for v in vs.iter_unpack(body[:nv * vs.size])]
        count, index = TYPES[fprops[0][1]], TYPES[fprops[0][2]]
        fs = struct.Struct(order + count + index * 3 + TYPES[fprops[1][0]])
        block = body[nv * vs.size:nv * vs.size + nf * fs.size]
        if len(block) != nf * fs.size:
            fail(f'{path}: truncated, or a face with other than three corners')
        faces = [((r[1], r[2], r[3]), r[4]) for r in fs.iter_unpack(block)]
    else:
        fail(f'{path}: unknown format {fmt}')
    # One integer a face: the three global ids (scan << 32 | source vertex), smallest first,
    # then scan_id + 1 (0: created).
    out = set()
    for (i, j, k), scan in faces:
        a, b, c = gid[i], gid[j], gid[k]
        if b < a and b < c:
            a, b, c = b, c, a
        elif c < a and c < b:
            a, b, c = c, a, b
        out.add((((a << 64 | b) << 64 | c) << 32) | (scan + 1))
    if len(out) != nf:
        fail(f'{path}: {nf - len(out)} faces listed twice')
    return out


def main():
    if len(sys.argv) != 3 or sys.argv[1] in ('-h', '--help'):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) == 2 else 2)
    a, b = faces_of(sys.argv[1]), faces_of(sys.argv[2])
    only_a, only_b = a - b, b - a
    print(f'{sys.argv[1]}: {len(a)} faces; {sys.argv[2]}: {len(b)} faces')
    if not only_a and not only_b:
        print('the same set of faces')
        sys.exit(0)
    for name, only in ((sys.argv[1], only_a), (sys.argv[2], only_b)):
        created = sum(1 for f in only if f & 0xffffffff == 0)
        print(f'only in {name}: {len(only)} ({created} created, {len(only) - created} kept)')
    sys.exit(1)


if __name__ == '__main__':
    main()
