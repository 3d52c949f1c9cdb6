#!/usr/bin/env python3
"""Writes animated.gltf, the hand-designed glTF test asset (CC0), with embedded buffers.

Every number is chosen so tests can check results by hand; see src/scene/loader_tests.rs.
Run from this folder: python3 make_test_gltf.py
"""
import base64, json, struct, zlib

blob = bytearray()
views, accessors = [], []

def add(fmt, values, component, kind, count, target=None, minmax=False):
    while len(blob) % 4:
        blob.append(0)
    offset = len(blob)
    blob.extend(struct.pack("<" + fmt * len(values), *values))
    view = {"buffer": 0, "byteOffset": offset, "byteLength": len(blob) - offset}
    if target:
        view["target"] = target
    views.append(view)
    accessor = {"bufferView": len(views) - 1, "componentType": component, "count": count, "type": kind}
    if minmax:
        width = len(values) // count
        accessor["min"] = [min(values[i::width]) for i in range(width)]
        accessor["max"] = [max(values[i::width]) for i in range(width)]
    accessors.append(accessor)
    return len(accessors) - 1

FLOAT, USHORT = 5126, 5123
flat = lambda rows: [x for row in rows for x in row]
triangle = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
p_rigid = add("f", flat(triangle), FLOAT, "VEC3", 3, 34962, True)
n_rigid = add("f", flat([[0, 0, 1]] * 3), FLOAT, "VEC3", 3, 34962)
p_morph = add("f", flat(triangle), FLOAT, "VEC3", 3, 34962, True)
t0 = add("f", flat([[0, 0, 1]] * 3), FLOAT, "VEC3", 3, 34962, True)
t1 = add("f", flat([[1, 0, 0], [0, 0, 0], [0, 0, 0]]), FLOAT, "VEC3", 3, 34962, True)
skin_positions = [[0, 1, -5], [1, 1, -5], [0, 2, -5]]
p_skin = add("f", flat(skin_positions), FLOAT, "VEC3", 3, 34962, True)
joints = add("H", flat([[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]]), USHORT, "VEC4", 3, 34962)
weights = add("f", flat([[1, 0, 0, 0], [0.5, 0.5, 0, 0], [1, 0, 0, 0]]), FLOAT, "VEC4", 3, 34962)
uv = add("f", flat([[0, 0], [1, 0], [0, 1]]), FLOAT, "VEC2", 3, 34962)
indices = add("H", [0, 1, 2], USHORT, "SCALAR", 3, 34963)
# Column-major inverse bind matrices: T(0,0,5) and T(0,-1,5).
ibm = add("f", [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1] + [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,-1,5,1], FLOAT, "MAT4", 2)
times2 = add("f", [0, 2], FLOAT, "SCALAR", 2, minmax=True)
times1 = add("f", [0, 1], FLOAT, "SCALAR", 2, minmax=True)
translations = add("f", [0, 0, 0, 2, 4, 6], FLOAT, "VEC3", 2)
s = 0.70710678
rotations_step = add("f", [0, 0, 0, 1, 0, 0, s, s], FLOAT, "VEC4", 2)
scales_cubic = add("f", flat([[0, 0, 0], [1, 1, 1], [0, 0, 0], [0, 0, 0], [3, 3, 3], [0, 0, 0]]), FLOAT, "VEC3", 6)
weights_linear = add("f", [0, 0, 1, 0.5], FLOAT, "SCALAR", 4)
rotations_linear = add("f", [0, 0, 0, 1, 0, 0, s, s], FLOAT, "VEC4", 2)
other_translations = add("f", [0, 0, 0, 9, 9, 9], FLOAT, "VEC3", 2)

def png_data_uri():
    rows = [[255, 0, 0, 255, 0, 255, 0, 255], [0, 0, 255, 255, 255, 255, 255, 255]]
    raw = b"".join(b"\x00" + bytes(r) for r in rows)
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 6, 0, 0, 0)) \
        + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    return "data:image/png;base64," + base64.b64encode(data).decode()

gltf = {
    "asset": {"version": "2.0", "generator": "gridrt make_test_gltf.py (CC0)"},
    "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior",
                       "KHR_materials_emissive_strength"],
    "extensions": {"KHR_lights_punctual": {"lights": [
        {"name": "lamp", "type": "spot", "color": [1, 0.9, 0.8], "intensity": 50, "range": 20,
         "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}}]}},
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [
        {"name": "root", "translation": [0, 0, -5], "children": [1, 2, 3, 5, 6, 7]},
        {"name": "mover", "mesh": 0},
        {"name": "morpher", "mesh": 1},
        {"name": "skinned", "mesh": 2, "skin": 0, "translation": [100, 0, 0]},
        {"name": "joint_b", "translation": [0, 1, 0]},
        {"name": "joint_a", "children": [4]},
        {"name": "camera", "camera": 0, "translation": [0, 0, 10]},
        {"name": "lamp", "translation": [0, 3, 0], "rotation": [-s, 0, 0, s],
         "extensions": {"KHR_lights_punctual": {"light": 0}}},
    ],
    "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 2.0, "znear": 0.1}}],
    "skins": [{"joints": [5, 4], "inverseBindMatrices": ibm}],
    "meshes": [
        {"primitives": [{"attributes": {"POSITION": p_rigid, "NORMAL": n_rigid}, "indices": indices, "material": 0}]},
        {"primitives": [{"attributes": {"POSITION": p_morph}, "targets": [{"POSITION": t0}, {"POSITION": t1}],
                         "material": 1}], "weights": [0, 0]},
        {"primitives": [{"attributes": {"POSITION": p_skin, "JOINTS_0": joints, "WEIGHTS_0": weights,
                                        "TEXCOORD_0": uv}, "material": 2}]},
    ],
    "materials": [
        {"name": "chrome", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 0.7, 1], "metallicFactor": 1,
                                                    "roughnessFactor": 0}},
        {"name": "glass", "doubleSided": True, "pbrMetallicRoughness": {"metallicFactor": 0},
         "extensions": {"KHR_materials_transmission": {"transmissionFactor": 0.9},
                        "KHR_materials_ior": {"ior": 1.45}}},
        {"name": "lamp", "emissiveFactor": [1, 0.5, 0.25],
         "pbrMetallicRoughness": {"metallicFactor": 0, "baseColorTexture": {"index": 0}},
         "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}}},
    ],
    "textures": [{"source": 0}],
    "images": [{"uri": png_data_uri()}],
    "animations": [
        {"name": "clip", "samplers": [
            {"input": times2, "output": translations, "interpolation": "LINEAR"},
            {"input": times1, "output": rotations_step, "interpolation": "STEP"},
            {"input": times2, "output": scales_cubic, "interpolation": "CUBICSPLINE"},
            {"input": times2, "output": weights_linear, "interpolation": "LINEAR"},
            {"input": times2, "output": rotations_linear, "interpolation": "LINEAR"}],
         "channels": [
            {"sampler": 0, "target": {"node": 1, "path": "translation"}},
            {"sampler": 1, "target": {"node": 1, "path": "rotation"}},
            {"sampler": 2, "target": {"node": 1, "path": "scale"}},
            {"sampler": 3, "target": {"node": 2, "path": "weights"}},
            {"sampler": 4, "target": {"node": 4, "path": "rotation"}}]},
        {"name": "other", "samplers": [{"input": times2, "output": other_translations}],
         "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]},
    ],
    "buffers": [{"byteLength": len(blob),
                 "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    "bufferViews": views,
    "accessors": accessors,
}
with open("animated.gltf", "w") as f:
    json.dump(gltf, f, indent=1)
    f.write("\n")

# sparse.gltf: two triangles whose positions come from a sparse accessor over a zero base.
# Sparse values set vertex 1 = (1,0,0), vertex 2 = (0,1,0) and vertex 3 = (NaN,0,0), so
# triangle 0 is valid and triangle 1 must be kept as an invalid slot with a warning.
sparse_blob = bytearray(struct.pack("<12f", *([0.0] * 12)))
sparse_blob += struct.pack("<3H", 1, 2, 3) + b"\x00\x00"
sparse_blob += struct.pack("<9f", 1, 0, 0, 0, 1, 0, float("nan"), 0, 0)
sparse_blob += struct.pack("<6H", 0, 1, 2, 0, 1, 3)
sparse = {
    "asset": {"version": "2.0", "generator": "gridrt make_test_gltf.py (CC0)"},
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "sparse", "mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "accessors": [
        {"bufferView": 0, "componentType": FLOAT, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0],
         "sparse": {"count": 3, "indices": {"bufferView": 1, "componentType": USHORT},
                    "values": {"bufferView": 2}}},
        {"bufferView": 3, "componentType": USHORT, "count": 6, "type": "SCALAR"},
    ],
    "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 6},
        {"buffer": 0, "byteOffset": 56, "byteLength": 36},
        {"buffer": 0, "byteOffset": 92, "byteLength": 12},
    ],
    "buffers": [{"byteLength": len(sparse_blob),
                 "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(sparse_blob)).decode()}],
}
with open("sparse.gltf", "w") as f:
    json.dump(sparse, f, indent=1)
    f.write("\n")
