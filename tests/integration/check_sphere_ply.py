#!/usr/bin/python3
"""Runs `membrane-peer sphere --level 4 --to 7 -o OUT.ply` and reads the PLY back with a reader
of its own (no assimp), as a viewer would: header, counts, finite data, a closed and
consistently oriented surface facing outward, unit normals, points near the unit sphere."""
import math
import struct
import subprocess
import sys


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def read_ply(path):
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        fail("not a PLY file")
    header = data[:end].decode("ascii").splitlines()
    body = data[end + len(b"end_header\n"):]
    if "format binary_little_endian 1.0" not in header:
        fail("expected binary little-endian PLY, header: %r" % header[:3])
    elements, current = [], None
    for line in header:
        words = line.split()
        if words[0] == "element":
            current = {"name": words[1], "count": int(words[2]), "props": []}
            elements.append(current)
        elif words[0] == "property":
            current["props"].append(words[1:])
    sizes = {"float": "f", "float32": "f", "double": "d", "uchar": "B", "uint8": "B", "int": "i", "int32": "i",
             "uint": "I", "uint32": "I"}
    offset, vertices, faces = 0, [], []
    for e in elements:
        if e["name"] == "vertex":
            fmt = "<" + "".join(sizes[p[0]] for p in e["props"])
            names = [p[1] for p in e["props"]]
            step = struct.calcsize(fmt)
            for i in range(e["count"]):
                vertices.append(dict(zip(names, struct.unpack_from(fmt, body, offset))))
                offset += step
        elif e["name"] == "face":
            count_t, index_t = e["props"][0][1], e["props"][0][2]
            for i in range(e["count"]):
                (n,) = struct.unpack_from("<" + sizes[count_t], body, offset)
                offset += struct.calcsize(sizes[count_t])
                idx = struct.unpack_from("<%d%s" % (n, sizes[index_t]), body, offset)
                offset += n * struct.calcsize(sizes[index_t])
                faces.append(idx)
    if offset != len(body):
        fail("%d bytes after the last element" % (len(body) - offset))
    return vertices, faces


def main():
    peer, out = sys.argv[1], sys.argv[2]
    run = subprocess.run([peer, "sphere", "--level", "4", "--to", "7", "--output", out], capture_output=True, text=True)
    print(run.stdout, end="")
    if run.returncode != 0:
        fail("membrane-peer exited %d: %s" % (run.returncode, run.stderr))
    vertices, faces = read_ply(out)
    n = 2 ** 7
    if len(vertices) != 2 * n * n + 2 or len(faces) != 4 * n * n:
        fail("%d vertices and %d faces, expected %d and %d" % (len(vertices), len(faces), 2 * n * n + 2, 4 * n * n))
    directed = set()
    volume = 0.0
    for f in faces:
        if len(f) != 3 or len(set(f)) != 3:
            fail("face %r is not a triangle" % (f,))
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            if (a, b) in directed:
                fail("edge %d->%d used twice: orientation is inconsistent" % (a, b))
            directed.add((a, b))
        p = [(vertices[i]["x"], vertices[i]["y"], vertices[i]["z"]) for i in f]
        volume += (p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1]) - p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0])
                   + p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0])) / 6.0
    boundary = sum(1 for a, b in directed if (b, a) not in directed)
    if boundary:
        fail("%d boundary edges: the surface is not closed" % boundary)
    edges = len(directed) // 2
    if len(vertices) - edges + len(faces) != 2:
        fail("Euler characteristic %d" % (len(vertices) - edges + len(faces)))
    if not 0.9 * 4 / 3 * math.pi < volume < 4 / 3 * math.pi * 1.01:
        fail("enclosed volume %.4f is not that of a unit ball facing outward" % volume)
    for v in vertices:
        r = math.sqrt(v["x"] ** 2 + v["y"] ** 2 + v["z"] ** 2)
        nl = math.sqrt(v["nx"] ** 2 + v["ny"] ** 2 + v["nz"] ** 2)
        if not (0.95 < r < 1.05 and abs(nl - 1) < 1e-5):
            fail("vertex %r is off the sphere or has no unit normal" % v)
        if (v["x"] * v["nx"] + v["y"] * v["ny"] + v["z"] * v["nz"]) / r < 0.9:
            fail("normal of %r does not point outward" % v)
    print("ok: %d vertices, %d faces, closed, oriented outward, volume %.5f (ball %.5f)"
          % (len(vertices), len(faces), volume, 4 / 3 * math.pi))


if __name__ == "__main__":
    main()
