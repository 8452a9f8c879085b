"""Writes the mesh fixtures of tests/formats.rs with writers other than raylit's.

trimesh's exporters write one mesh as OBJ, GLB, glTF (with its .bin), PLY (ASCII and
binary) and STL (ASCII and binary). What trimesh does not write is written by hand here
(json + struct): glTF node hierarchies with `matrix` and TRS, strips and fans, uint8 and
uint16 indices, normalized integer colours, sparse accessors, metallic-roughness
materials and KHR_lights_punctual lights, big-endian PLY with quads, bad files. The
values the Rust tests check are computed here in float64 with NumPy and written to
`expected.json`.

    python3 -m venv venv && venv/bin/pip install trimesh numpy
    venv/bin/python tests/formats/make_fixtures.py      # from the repository root
"""

import json
import os
import struct
import zlib

import numpy as np
import trimesh

OUT = os.path.dirname(os.path.abspath(__file__))
expected = {}


def path(name):
    return os.path.join(OUT, name)


# ---------------------------------------------------------------------------------------
# One mesh in every format, by trimesh. A 5x5-vertex height field whose coordinates are
# multiples of 1/16: exact in f32 and in short decimals, so every format holds the same
# numbers and renders must be identical.
n = 5
xs, zs = np.meshgrid(np.arange(n) / 2.0 - 1.0, np.arange(n) / 2.0 - 1.0)
heights = np.round(4.0 * np.sin(xs * 2.0) * np.cos(zs * 1.5)) / 16.0
vertices = np.stack([xs.ravel(), heights.ravel(), zs.ravel()], axis=1)
faces = []
for j in range(n - 1):
    for i in range(n - 1):
        a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i, (j + 1) * n + i + 1
        faces += [[a, c, b], [b, c, d]]
faces = np.array(faces)
grid = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
# trimesh's vertex normals (unit, f64); the OBJ gets them with 17 digits, so that its
# reader's rounding to f32 gives the numbers the binary formats store.
normals = grid.vertex_normals.copy()
grid_n = trimesh.Trimesh(vertices=vertices, faces=faces, vertex_normals=normals, process=False)

with open(path("grid.obj"), "w") as f:
    f.write(trimesh.exchange.obj.export_obj(grid_n, include_normals=True, include_texture=False, digits=17))
with open(path("grid.glb"), "wb") as f:
    f.write(trimesh.exchange.gltf.export_glb(grid_n, include_normals=True))
# glTF with separate .bin buffers, renamed from trimesh's model.gltf / gltf_buffer_N.bin.
files = trimesh.exchange.gltf.export_gltf(grid_n, include_normals=True)
for name, data in files.items():
    if name == "model.gltf":
        name, data = "grid.gltf", data.replace(b'"gltf_buffer_', b'"grid_buffer_')
    with open(path(name.replace("gltf_buffer_", "grid_buffer_")), "wb") as f:
        f.write(data)
with open(path("grid.ply"), "wb") as f:
    f.write(trimesh.exchange.ply.export_ply(grid_n, encoding="binary", vertex_normal=True))
with open(path("grid-ascii.ply"), "wb") as f:
    f.write(trimesh.exchange.ply.export_ply(grid_n, encoding="ascii", vertex_normal=True))
with open(path("grid.stl"), "wb") as f:
    f.write(trimesh.exchange.stl.export_stl(grid))
with open(path("grid-ascii.stl"), "w") as f:
    f.write(trimesh.exchange.stl.export_stl_ascii(grid))

# The same mesh with sRGB vertex colours (uchar), by trimesh's PLY exporter.
colors = np.zeros((len(vertices), 4), dtype=np.uint8)
colors[:, 0] = (np.arange(len(vertices)) * 10) % 256
colors[:, 1] = 255 - (np.arange(len(vertices)) * 7) % 256
colors[:, 2] = 128
colors[:, 3] = 255
colored = trimesh.Trimesh(vertices=vertices, faces=faces, vertex_colors=colors, process=False)
with open(path("grid-colors.ply"), "wb") as f:
    f.write(trimesh.exchange.ply.export_ply(colored, encoding="binary", vertex_normal=False))


def srgb_to_linear(v):
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


expected["grid-colors.ply"] = {
    "colors": srgb_to_linear(colors[:, :3] / 255.0).tolist(),
}

# ---------------------------------------------------------------------------------------
# Hand-written glTF.


def pad4(b, fill=b"\0"):
    return b + fill * ((4 - len(b) % 4) % 4)


class Buffer:
    """A binary buffer with its views and accessors, for a hand-written glTF."""

    def __init__(self):
        self.data = b""
        self.views = []
        self.accessors = []

    def view(self, raw, stride=None):
        self.data = pad4(self.data)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if stride:
            v["byteStride"] = stride
        self.data += raw
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, array, component, kind, normalized=False, sparse=None, view=True):
        array = np.asarray(array)
        fmt = {5121: "B", 5123: "H", 5125: "I", 5126: "f"}[component]
        a = {"componentType": component, "count": len(array), "type": kind}
        if view:
            raw = struct.pack("<%d%s" % (array.size, fmt), *array.ravel().tolist())
            a["bufferView"] = self.view(raw)
        if normalized:
            a["normalized"] = True
        if kind == "VEC3" and component == 5126:
            a["min"] = array.min(axis=0).tolist()
            a["max"] = array.max(axis=0).tolist()
        if sparse is not None:
            idx, values = sparse
            a["sparse"] = {
                "count": len(idx),
                "indices": {"bufferView": self.view(struct.pack("<%dH" % len(idx), *idx)),
                            "componentType": 5123},
                "values": {"bufferView": self.view(struct.pack(
                    "<%d%s" % (np.asarray(values).size, fmt),
                    *np.asarray(values).ravel().tolist()))},
            }
        self.accessors.append(a)
        return len(self.accessors) - 1


def glb(doc, data):
    body = pad4(json.dumps(doc, separators=(",", ":")).encode(), b" ")
    chunks = struct.pack("<I4s", len(body), b"JSON") + body
    if data:
        data = pad4(data)
        chunks += struct.pack("<I4s", len(data), b"BIN\0") + data
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def write_glb(name, doc, buf):
    doc["buffers"] = [{"byteLength": len(pad4(buf.data))}]
    doc["bufferViews"] = buf.views
    doc["accessors"] = buf.accessors
    doc.setdefault("asset", {"version": "2.0", "generator": "tests/formats/make_fixtures.py"})
    with open(path(name), "wb") as f:
        f.write(glb(doc, buf.data))


def quat_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def trs(t, r, s):
    m = np.eye(4)
    m[:3, :3] = quat_matrix(r) @ np.diag(s)
    m[:3, 3] = t
    return m


f32 = lambda a: np.asarray(a, dtype=np.float32).astype(np.float64)

# Node hierarchy: root (matrix) -> child (TRS) -> grandchild (TRS) with the mesh; a second
# instance of another mesh under the root; a point and a spot light on nodes.
tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)
buf = Buffer()
pos = buf.accessor(tri, 5126, "VEC3")
root_matrix = np.array([[2, 0, 0, 1], [0, 0, -1, 0.5], [0, 1, 0, -2], [0, 0, 0, 1]], dtype=np.float64)
q1 = np.array([0.0, np.sin(np.pi / 8), 0.0, np.cos(np.pi / 8)])
q2 = np.array([0.2, -0.1, 0.3, 0.9])
q2 = q2 / np.linalg.norm(q2)
nodes = [
    {"name": "root", "matrix": root_matrix.T.ravel().tolist(), "children": [1, 3, 4]},
    {"name": "child", "translation": [0.5, -1.0, 0.25], "rotation": q1.tolist(),
     "scale": [1.0, 2.0, 0.5], "children": [2]},
    {"name": "grandchild", "translation": [0.0, 0.0, 3.0], "rotation": q2.tolist(),
     "mesh": 0},
    {"name": "lamp", "translation": [1.0, 2.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
    {"name": "spot", "translation": [0.0, 4.0, 0.0], "rotation": [-np.sin(np.pi / 4), 0, 0, np.cos(np.pi / 4)],
     "extensions": {"KHR_lights_punctual": {"light": 1}}},
]
doc = {
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": nodes,
    "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": pos}}]}],
    "extensionsUsed": ["KHR_lights_punctual"],
    "extensions": {"KHR_lights_punctual": {"lights": [
        {"type": "point", "color": [1.0, 0.5, 0.25], "intensity": 20.0},
        {"type": "spot", "color": [0.5, 1.0, 1.0], "intensity": 8.0,
         "spot": {"innerConeAngle": 0.0, "outerConeAngle": 0.5}},
    ]}},
}
write_glb("nodes.glb", doc, buf)
m_root = f32(root_matrix)
m_child = trs(f32(nodes[1]["translation"]), f32(q1), f32(nodes[1]["scale"]))
m_grand = trs(f32(nodes[2]["translation"]), f32(q2), [1, 1, 1])
# The quaternion is normalised after f32 rounding, as a reader must (glam needs unit ones).
qq = f32(q2)
m_grand = trs(f32(nodes[2]["translation"]), qq / np.linalg.norm(qq), [1, 1, 1])
qq1 = f32(q1)
m_child = trs(f32(nodes[1]["translation"]), qq1 / np.linalg.norm(qq1), f32(nodes[1]["scale"]))
world = m_root @ m_child @ m_grand
corners = (world @ np.c_[f32(tri), np.ones(3)].T).T[:, :3]
m_lamp = m_root @ trs(f32([1, 2, 3]), [0, 0, 0, 1], [1, 1, 1])
qs = f32(nodes[4]["rotation"])
m_spot = m_root @ trs(f32([0, 4, 0]), qs / np.linalg.norm(qs), [1, 1, 1])
spot_dir = m_spot[:3, :3] @ np.array([0, 0, -1.0])
expected["nodes.glb"] = {
    "corners": corners.tolist(),
    "lights": [
        {"type": "point", "position": m_lamp[:3, 3].tolist(),
         "diffuse": (f32([1.0, 0.5, 0.25]) * 20.0).tolist(), "cutoff": 180.0},
        {"type": "spot", "position": m_spot[:3, 3].tolist(),
         "direction": (spot_dir / np.linalg.norm(spot_dir)).tolist(),
         "diffuse": (f32([0.5, 1.0, 1.0]) * 8.0).tolist(), "cutoff": float(np.degrees(f32(0.5)))},
    ],
}

# Strips, fans, uint8 and uint16 indices, normalized u8 / u16 colours, a sparse accessor,
# a non-indexed list, and points (left out). Materials: metallic-roughness terms.
buf = Buffer()
strip_pos = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0], [2, 1, 0]], np.float32)
fan_pos = np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1], [-1, 1, 1]], np.float32)
list_pos = np.array([[0, 0, 2], [1, 0, 2], [0, 1, 2], [1, 1, 2], [2, 1, 2], [1, 2, 2]], np.float32)
sparse_base = np.array([[0, 0, 3], [1, 0, 3], [0, 1, 3]], np.float32)
sparse_idx = [2]
sparse_val = np.array([[0, 2, 3]], np.float32)
col_u8 = np.array([[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255], [255, 255, 0, 255],
                   [0, 255, 255, 255], [255, 0, 255, 255]], np.uint8)
col_u16 = np.array([[65535, 32768, 0], [16384, 65535, 8192], [0, 0, 65535], [65535, 65535, 65535],
                    [1000, 2000, 3000]], np.uint16)
strip_idx = buf.accessor(np.arange(6, dtype=np.uint8), 5121, "SCALAR")
fan_idx = buf.accessor(np.arange(5, dtype=np.uint16), 5123, "SCALAR")
prims = [
    {"mode": 5, "indices": strip_idx, "material": 0,
     "attributes": {"POSITION": buf.accessor(strip_pos, 5126, "VEC3"),
                    "COLOR_0": buf.accessor(col_u8, 5121, "VEC4", normalized=True)}},
    {"mode": 6, "indices": fan_idx, "material": 1,
     "attributes": {"POSITION": buf.accessor(fan_pos, 5126, "VEC3"),
                    "COLOR_0": buf.accessor(col_u16, 5123, "VEC3", normalized=True)}},
    {"mode": 4, "material": 2, "attributes": {"POSITION": buf.accessor(list_pos, 5126, "VEC3")}},
    {"mode": 4, "attributes": {"POSITION": buf.accessor(sparse_base, 5126, "VEC3",
                                                        sparse=(sparse_idx, sparse_val))}},
    {"mode": 0, "attributes": {"POSITION": buf.accessor(list_pos, 5126, "VEC3")}},
]
materials = [
    {"name": "rough dielectric", "pbrMetallicRoughness": {
        "baseColorFactor": [0.8, 0.6, 0.4, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}},
    {"name": "half metal", "pbrMetallicRoughness": {
        "baseColorFactor": [0.5, 0.25, 1.0, 0.5], "metallicFactor": 0.5, "roughnessFactor": 0.5},
     "alphaMode": "BLEND", "emissiveFactor": [0.1, 0.2, 0.3],
     "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}},
    {"name": "mirror", "pbrMetallicRoughness": {
        "baseColorFactor": [0.9, 0.9, 0.9, 0.25], "metallicFactor": 1.0, "roughnessFactor": 0.0}},
]
doc = {
    "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
    "meshes": [{"name": "kinds", "primitives": prims}], "materials": materials,
    "extensionsUsed": ["KHR_materials_emissive_strength"],
}
write_glb("primitives.glb", doc, buf)


def strip(idx):
    return [[idx[i], idx[i + 1 + i % 2], idx[i + 2 - i % 2]] for i in range(len(idx) - 2)]


def fan(idx):
    return [[idx[i + 1], idx[i + 2], idx[0]] for i in range(len(idx) - 2)]


def phong(base, metallic, rough):
    base = np.asarray(base, np.float64)
    d = base * (1 - metallic)
    s = 0.04 * (1 - metallic) + base * metallic
    n = min(2.0 / max(rough ** 4, 1e-4) - 2.0, 10000.0)
    return d, s, n


sparse_pos = sparse_base.copy()
sparse_pos[sparse_idx] = sparse_val
tris = []
tri_colors = []
for k, (p, faces_, c, mat) in enumerate([
    (strip_pos, strip(list(range(6))), col_u8[:, :3] / 255.0, 0),
    (fan_pos, fan(list(range(5))), col_u16 / 65535.0, 1),
    (list_pos, [[0, 1, 2], [3, 4, 5]], None, 2),
    (sparse_pos, [[0, 1, 2]], None, None),
]):
    for t in faces_:
        tris.append(f32(p)[t].tolist())
        if c is not None:
            m = materials[mat]["pbrMetallicRoughness"]
            d = np.asarray(m["baseColorFactor"][:3], np.float64) * (1 - m["metallicFactor"])
            tri_colors.append((c[t] * f32(d)).tolist())
        else:
            tri_colors.append(None)
mats = []
for m in materials:
    pbr = m["pbrMetallicRoughness"]
    d, s, n = phong(f32(pbr["baseColorFactor"][:3]), float(np.float32(pbr["metallicFactor"])),
                    float(np.float32(pbr["roughnessFactor"])))
    strength = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    alpha = 1.0 if m.get("alphaMode", "OPAQUE") == "OPAQUE" else float(np.float32(pbr["baseColorFactor"][3]))
    mats.append({"name": m["name"], "ambient": d.tolist(), "diffuse": d.tolist() + [alpha],
                 "specular": s.tolist(), "shininess": n,
                 "emission": (f32(m.get("emissiveFactor", [0, 0, 0])) * strength).tolist()})
expected["primitives.glb"] = {"triangles": tris, "colors": tri_colors, "materials": mats}

# A textured quad: an embedded 2x2 PNG as baseColorTexture with KHR_texture_transform.
def png(width, height, rows):
    raw = b"".join(b"\0" + bytes(c for px in row for c in px) for row in rows)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


texels = [[(255, 0, 0), (0, 255, 0)], [(0, 0, 255), (128, 128, 128)]]  # row 0 is the top
buf = Buffer()
quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
quad_uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)  # glTF: v = 0 at the top
prim = {"attributes": {"POSITION": buf.accessor(quad, 5126, "VEC3"),
                       "TEXCOORD_0": buf.accessor(quad_uvs, 5126, "VEC2")},
        "indices": buf.accessor(np.array([0, 1, 2, 0, 2, 3], np.uint16), 5123, "SCALAR"),
        "material": 0}
image_view = buf.view(png(2, 2, texels))
doc = {"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}], "meshes": [{"primitives": [prim]}],
       "images": [{"bufferView": image_view, "mimeType": "image/png"}],
       "textures": [{"source": 0}],
       "materials": [{"name": "checker", "pbrMetallicRoughness": {
           "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
               "offset": [0.25, 0.125], "scale": [2.0, 0.5]}}}, "metallicFactor": 0.0}}],
       "extensionsUsed": ["KHR_texture_transform"]}
write_glb("textured.glb", doc, buf)
expected["textured.glb"] = {
    # Per corner of the two triangles, in raylit's convention (v = 0 at the bottom).
    "uvs": [[u, 1.0 - v] for t in [[0, 1, 2], [0, 2, 3]] for u, v in f32(quad_uvs)[t].tolist()],
    # uv' = uv * scale + offset in that convention: v' = 1 - (o + s (1 - v)).
    "uv_transform": [[2.0, 0.5], [0.25, 1.0 - 0.125 - 0.5]],
    # The texel centres, (u, v) in raylit's convention, and their linear colours.
    "texels": [[[0.25, 0.75], srgb_to_linear(np.array(texels[0][0]) / 255.0).tolist()],
               [[0.75, 0.75], srgb_to_linear(np.array(texels[0][1]) / 255.0).tolist()],
               [[0.25, 0.25], srgb_to_linear(np.array(texels[1][0]) / 255.0).tolist()],
               [[0.75, 0.25], srgb_to_linear(np.array(texels[1][1]) / 255.0).tolist()]],
}

# ---------------------------------------------------------------------------------------
# Hand-written PLY: big endian, quads and a pentagon, uchar list counts with int indices,
# float colours, texture coordinates; the same faces as ASCII.
quad_pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [3, 0.5, 0], [2.5, 1.5, 0]],
                    np.float32)
quad_col = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [0.5, 0.5, 0.5], [0.25, 0.75, 0], [0, 0, 0]],
                    np.float32)
quad_uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0], [1, 0.5], [0.75, 1]], np.float32)
polys = [[0, 1, 2, 3], [1, 4, 6, 2], [4, 5, 6]]
header = ("ply\nformat {enc} 1.0\ncomment written by tests/formats/make_fixtures.py\n"
          "element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
          "property float red\nproperty float green\nproperty float blue\n"
          "property float s\nproperty float t\n"
          "element face {f}\nproperty uchar intensity\nproperty list uchar int vertex_indices\n"
          "end_header\n")
body = b""
for p, c, uv in zip(quad_pos, quad_col, quad_uv):
    body += struct.pack(">8f", *p, *c, *uv)
for k, poly in enumerate(polys):
    body += struct.pack(">BB%di" % len(poly), 7, len(poly), *poly)
with open(path("quads-be.ply"), "wb") as f:
    f.write(header.format(enc="binary_big_endian", n=len(quad_pos), f=len(polys)).encode() + body)
lines = ["%g %g %g %g %g %g %g %g" % (*p, *c, *uv) for p, c, uv in zip(quad_pos, quad_col, quad_uv)]
lines += ["7 %d %s" % (len(poly), " ".join(map(str, poly))) for poly in polys]
with open(path("quads-ascii.ply"), "w") as f:
    f.write(header.format(enc="ascii", n=len(quad_pos), f=len(polys)) + "\n".join(lines) + "\n")
fans = [t for poly in polys for t in [[poly[0], poly[k], poly[k + 1]] for k in range(1, len(poly) - 1)]]
expected["quads-be.ply"] = {
    "triangles": [f32(quad_pos)[t].tolist() for t in fans],
    "colors": [srgb_to_linear(f32(quad_col)[t]).tolist() for t in fans],
    "uvs": [f32(quad_uv)[t].tolist() for t in fans],
}

# ---------------------------------------------------------------------------------------
# Bad files: each must be refused with the file and the problem named.
bad = os.path.join(OUT, "bad")
os.makedirs(bad, exist_ok=True)
good = open(path("grid.glb"), "rb").read()
open(os.path.join(bad, "truncated.glb"), "wb").write(good[: len(good) // 2])
# A buffer view past its buffer's end.
buf = Buffer()
pos = buf.accessor(tri, 5126, "VEC3")
buf.views[0]["byteLength"] += 64
doc = {"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
       "meshes": [{"primitives": [{"attributes": {"POSITION": pos}}]}]}
write_glb("bad/short-buffer.glb", doc, buf)
# An index past the vertex count.
buf = Buffer()
pos = buf.accessor(tri, 5126, "VEC3")
idx = buf.accessor(np.array([0, 1, 3], np.uint16), 5123, "SCALAR")
doc = {"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
       "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}]}
write_glb("bad/index-past-end.glb", doc, buf)
for ext, name in [("KHR_draco_mesh_compression", "draco"), ("EXT_meshopt_compression", "meshopt")]:
    buf = Buffer()
    pos = buf.accessor(tri, 5126, "VEC3")
    doc = {"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": pos}}]}],
           "extensionsUsed": [ext], "extensionsRequired": [ext]}
    write_glb("bad/%s.glb" % name, doc, buf)
ply_good = open(path("quads-ascii.ply")).read()
open(os.path.join(bad, "header-ends-early.ply"), "w").write(ply_good[: ply_good.index("element face")])
open(os.path.join(bad, "unknown-type.ply"), "w").write(ply_good.replace("property float z", "property quad z"))
stl = open(path("grid.stl"), "rb").read()
open(os.path.join(bad, "facet-count.stl"), "wb").write(stl[:80] + struct.pack("<I", 999) + stl[84:])
open(os.path.join(bad, "ply-named.obj"), "w").write(ply_good)

with open(path("expected.json"), "w") as f:
    json.dump(expected, f, indent=1)
    f.write("\n")
print("written to", OUT)
