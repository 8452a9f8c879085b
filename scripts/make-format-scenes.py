#!/usr/bin/env python3
"""Writes the two small models of scenes/gltf.toml and scenes/ply-colours.toml.

    python3 scripts/make-format-scenes.py        # from the repository root; stdlib only

- scenes/models/still-life.glb: glTF 2.0 binary, written here with json and struct: a
  ground slab, a gold sphere, a textured box (an embedded 8x8 PNG checker, with
  KHR_texture_transform) and a ring of small emissive tiles under a parent node whose
  transform is a matrix (children by translation / rotation / scale), lit by a
  KHR_lights_punctual spot and point light.
- scenes/models/colour-sphere.ply: binary little-endian PLY, a UV sphere whose uchar
  vertex colours (sRGB) run round the hue circle with longitude and to white at the poles.

Both are made from nothing but the numbers below (public domain, like floor.obj); the
output is the same bytes on every run.
"""

import json
import math
import os
import struct
import zlib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes", "models")


def pad4(b, fill=b"\0"):
    return b + fill * ((4 - len(b) % 4) % 4)


class Glb:
    """A glTF document with one binary buffer."""

    def __init__(self):
        self.data = b""
        self.doc = {"asset": {"version": "2.0", "generator": "scripts/make-format-scenes.py"},
                    "bufferViews": [], "accessors": [], "meshes": [], "materials": [],
                    "nodes": [], "images": [], "textures": [], "samplers": []}

    def view(self, raw, target=None):
        self.data = pad4(self.data)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target:
            v["target"] = target
        self.data += raw
        self.doc["bufferViews"].append(v)
        return len(self.doc["bufferViews"]) - 1

    def floats(self, rows, kind):
        flat = [x for r in rows for x in r]
        a = {"bufferView": self.view(struct.pack("<%df" % len(flat), *flat), 34962),
             "componentType": 5126, "count": len(rows), "type": kind}
        if kind == "VEC3":
            a["min"] = [min(r[k] for r in rows) for k in range(3)]
            a["max"] = [max(r[k] for r in rows) for k in range(3)]
        self.doc["accessors"].append(a)
        return len(self.doc["accessors"]) - 1

    def indices(self, tris):
        flat = [i for t in tris for i in t]
        self.doc["accessors"].append({
            "bufferView": self.view(struct.pack("<%dH" % len(flat), *flat), 34963),
            "componentType": 5123, "count": len(flat), "type": "SCALAR"})
        return len(self.doc["accessors"]) - 1

    def mesh(self, name, positions, normals, tris, material, uvs=None):
        attributes = {"POSITION": self.floats(positions, "VEC3"),
                      "NORMAL": self.floats(normals, "VEC3")}
        if uvs:
            attributes["TEXCOORD_0"] = self.floats(uvs, "VEC2")
        self.doc["meshes"].append({"name": name, "primitives": [
            {"attributes": attributes, "indices": self.indices(tris), "material": material}]})
        return len(self.doc["meshes"]) - 1

    def material(self, m):
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def node(self, n):
        self.doc["nodes"].append(n)
        return len(self.doc["nodes"]) - 1

    def bytes(self):
        self.doc["buffers"] = [{"byteLength": len(pad4(self.data))}]
        body = pad4(json.dumps(self.doc, separators=(",", ":")).encode(), b" ")
        chunks = struct.pack("<I4s", len(body), b"JSON") + body
        data = pad4(self.data)
        chunks += struct.pack("<I4s", len(data), b"BIN\0") + data
        return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def sphere(radius, rings, segments):
    """A UV sphere: positions, unit normals, (u, v) and counter-clockwise triangles."""
    pos, nor, uv, tris = [], [], [], []
    for j in range(rings + 1):
        theta = math.pi * j / rings
        for i in range(segments + 1):
            phi = 2 * math.pi * i / segments
            n = (math.sin(theta) * math.cos(phi), math.cos(theta), -math.sin(theta) * math.sin(phi))
            pos.append(tuple(radius * c for c in n))
            nor.append(n)
            uv.append((i / segments, j / rings))
    for j in range(rings):
        for i in range(segments):
            a, b = j * (segments + 1) + i, (j + 1) * (segments + 1) + i
            if j > 0:
                tris.append((a, b, a + 1))
            if j < rings - 1:
                tris.append((a + 1, b, b + 1))
    return pos, nor, uv, tris


def box(hx, hy, hz):
    """A box of half-extents h: 24 vertices (flat faces), unit normals, uvs per face."""
    pos, nor, uv, tris = [], [], [], []
    for axis in range(3):
        for sign in (1, -1):
            n = [0, 0, 0]
            n[axis] = sign
            u_axis, v_axis = [(1, 2), (2, 0), (0, 1)][axis]
            base = len(pos)
            for (su, sv) in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
                p = [0, 0, 0]
                p[axis] = sign
                p[u_axis] = su * sign
                p[v_axis] = sv
                pos.append((p[0] * hx, p[1] * hy, p[2] * hz))
                nor.append(tuple(n))
                uv.append(((su + 1) / 2, (1 - sv) / 2))
            tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return pos, nor, uv, tris


def png(width, height, rgb):
    """An 8-bit RGB PNG of rows of (r, g, b) tuples."""
    raw = b"".join(b"\0" + bytes(c for px in row for c in px) for row in rgb)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def still_life():
    g = Glb()
    stone = g.material({"name": "stone", "pbrMetallicRoughness": {
        "baseColorFactor": [0.55, 0.5, 0.45, 1], "metallicFactor": 0, "roughnessFactor": 0.9}})
    gold = g.material({"name": "gold", "pbrMetallicRoughness": {
        "baseColorFactor": [1.0, 0.71, 0.29, 1], "metallicFactor": 0.6, "roughnessFactor": 0.35}})
    checker = [[(200, 40, 30) if (x + y) % 2 else (240, 230, 200) for x in range(8)] for y in range(8)]
    g.doc["images"].append({"bufferView": g.view(png(8, 8, checker)), "mimeType": "image/png"})
    g.doc["samplers"].append({"magFilter": 9729, "minFilter": 9729})
    g.doc["textures"].append({"source": 0, "sampler": 0})
    painted = g.material({"name": "painted", "pbrMetallicRoughness": {
        "baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 0.5,
        "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {"scale": [2, 2]}}}}})
    glow = g.material({"name": "glow", "pbrMetallicRoughness": {
        "baseColorFactor": [0.1, 0.3, 0.9, 1], "metallicFactor": 0, "roughnessFactor": 0.6},
        "emissiveFactor": [0.1, 0.25, 0.6],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 1.5}}})
    sp, sn, _, st = box(2.0, 0.05, 2.0)
    slab = g.mesh("slab", sp, sn, st, stone)
    ball_p, ball_n, _, ball_t = sphere(0.45, 24, 48)
    ball = g.mesh("ball", ball_p, ball_n, ball_t, gold)
    bp, bn, buv, bt = box(0.35, 0.35, 0.35)
    crate = g.mesh("crate", bp, bn, bt, painted, uvs=buv)
    tp, tn, _, tt = box(0.08, 0.08, 0.08)
    tile = g.mesh("tile", tp, tn, tt, glow)
    g.doc["extensionsUsed"] = ["KHR_lights_punctual", "KHR_texture_transform",
                               "KHR_materials_emissive_strength"]
    g.doc["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"name": "key", "type": "spot", "color": [1.0, 0.92, 0.8], "intensity": 7,
         "spot": {"innerConeAngle": 0, "outerConeAngle": 0.6}},
        {"name": "fill", "type": "point", "color": [0.6, 0.7, 1.0], "intensity": 3},
    ]}}
    tiles = []
    for k in range(8):
        a = 2 * math.pi * k / 8
        half = a / 2
        tiles.append(g.node({"name": "tile %d" % k, "mesh": tile,
                             "translation": [0.9 * math.cos(a), 0.0, 0.9 * math.sin(a)],
                             "rotation": [0, math.sin(half), 0, math.cos(half)],
                             "scale": [1.0, 0.5 + 0.1 * k, 1.0]}))
    # The ring's parent: a matrix (column-major) lifting it and tilting it about x.
    c, s = math.cos(0.3), math.sin(0.3)
    ring = g.node({"name": "ring", "children": tiles,
                   "matrix": [1, 0, 0, 0, 0, c, s, 0, 0, -s, c, 0, 0, 0.6, 0, 1]})
    # The spot looks down (-z rotated to -y) from above the ball.
    q = [-math.sin(math.pi / 4), 0, 0, math.cos(math.pi / 4)]
    roots = [
        g.node({"name": "slab", "mesh": slab, "translation": [0, -0.05, 0]}),
        g.node({"name": "ball", "mesh": ball, "translation": [-0.5, 0.45, 0.1]}),
        g.node({"name": "crate", "mesh": crate, "translation": [0.6, 0.35, -0.2],
                "rotation": [0, math.sin(0.35), 0, math.cos(0.35)]}),
        ring,
        g.node({"name": "key light", "translation": [0.2, 2.5, 0.6], "rotation": q,
                "extensions": {"KHR_lights_punctual": {"light": 0}}}),
        g.node({"name": "fill light", "translation": [-1.5, 1.2, 1.8],
                "extensions": {"KHR_lights_punctual": {"light": 1}}}),
    ]
    g.doc["scene"] = 0
    g.doc["scenes"] = [{"name": "still life", "nodes": roots}]
    with open(os.path.join(ROOT, "still-life.glb"), "wb") as f:
        f.write(g.bytes())


def colour_sphere():
    rings, segments = 24, 48
    pos, nor, _, tris = sphere(1.0, rings, segments)
    colours = []
    for j in range(rings + 1):
        white = abs(math.cos(math.pi * j / rings)) ** 4
        for i in range(segments + 1):
            h = 6.0 * i / segments
            rgb = [max(0.0, min(1.0, abs((h + o) % 6 - 3) - 1)) for o in (0, 4, 2)]
            colours.append(tuple(round(255 * (c + (1 - c) * white)) for c in rgb))
    header = ("ply\nformat binary_little_endian 1.0\ncomment written by scripts/make-format-scenes.py\n"
              "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              "element face %d\nproperty list uchar uint vertex_indices\nend_header\n"
              % (len(pos), len(tris)))
    body = b"".join(struct.pack("<6f3B", *p, *n, *c) for p, n, c in zip(pos, nor, colours))
    body += b"".join(struct.pack("<B3I", 3, *t) for t in tris)
    with open(os.path.join(ROOT, "colour-sphere.ply"), "wb") as f:
        f.write(header.encode() + body)


still_life()
colour_sphere()
