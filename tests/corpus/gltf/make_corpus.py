#!/usr/bin/env python3
"""Writes the glTF importer's test corpus (run from this directory).

Files named `ok-*.gltf` must import; `ok-bent-*` bend the schema in a way
Lantern can render (a colour above 1, NaN normals): they import with a
schema warning and fail in strict mode. `bad-<Variant>-*.gl*` must fail with
`GltfError::<Variant>` in both modes and never panic. Every file is small and hand-made;
buffers and images are embedded as base64 data: URIs unless the test is
about external files. The corpus is committed; this script documents how
each file was made and regenerates them.
"""
import base64, json, struct, zlib, copy

def b64(data, mime="application/octet-stream"):
    return f"data:{mime};base64," + base64.b64encode(data).decode()

def png_rgba(w, h, pixels):
    raw = b"".join(b"\x00" + bytes(sum((list(p) for p in pixels[y * w:(y + 1) * w]), [])) for y in range(h))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))

# A unit quad in the XZ plane facing +Y: 4 positions, normals, uvs.
QUAD_POS = [(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)]
QUAD_NRM = [(0, 1, 0)] * 4
QUAD_UV = [(0, 1), (1, 1), (1, 0), (0, 0)]
QUAD_IDX = [0, 1, 2, 0, 2, 3]

def pad4(b):
    return b + b"\x00" * (-len(b) % 4)

def quad_doc(index_fmt="H", with_normals=True, with_uvs=False, extra=None):
    pos = b"".join(struct.pack("<3f", *p) for p in QUAD_POS)
    nrm = b"".join(struct.pack("<3f", *n) for n in QUAD_NRM)
    uv = b"".join(struct.pack("<2f", *t) for t in QUAD_UV)
    views, accessors, blob = [], [], b""
    def add(data, acc):
        nonlocal blob
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        blob += pad4(data)
        acc["bufferView"] = len(views) - 1
        accessors.append(acc)
        return len(accessors) - 1
    attrs = {"POSITION": add(pos, {"componentType": 5126, "count": 4, "type": "VEC3",
                                   "min": [-1, 0, -1], "max": [1, 0, 1]})}
    if with_normals:
        attrs["NORMAL"] = add(nrm, {"componentType": 5126, "count": 4, "type": "VEC3"})
    if with_uvs:
        attrs["TEXCOORD_0"] = add(uv, {"componentType": 5126, "count": 4, "type": "VEC2"})
    prim = {"attributes": attrs}
    if index_fmt:
        ct = {"B": 5121, "H": 5123, "I": 5125}[index_fmt]
        prim["indices"] = add(struct.pack("<%d%s" % (len(QUAD_IDX), index_fmt), *QUAD_IDX),
                              {"componentType": ct, "count": len(QUAD_IDX), "type": "SCALAR"})
    else:
        # Un-indexed: two triangles spelled out.
        p = b"".join(struct.pack("<3f", *QUAD_POS[i]) for i in QUAD_IDX)
        accessors[attrs["POSITION"]]["count"] = 6
        views[accessors[attrs["POSITION"]]["bufferView"]]["byteLength"] = len(p)
        # rebuild the blob with 6 positions
        blob = b""
        views.clear(); accessors.clear()
        attrs = {"POSITION": add(p, {"componentType": 5126, "count": 6, "type": "VEC3",
                                     "min": [-1, 0, -1], "max": [1, 0, 1]})}
        prim = {"attributes": attrs}
    doc = {
        "asset": {"version": "2.0", "generator": "lantern make_corpus.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "quad"}],
        "meshes": [{"primitives": [prim]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob), "uri": b64(blob)}],
    }
    if extra:
        extra(doc)
    return doc

def lights(doc, ls, nodes=None):
    doc["extensionsUsed"] = ["KHR_lights_punctual"]
    doc.setdefault("extensions", {})["KHR_lights_punctual"] = {"lights": ls}
    for i, _ in enumerate(ls):
        n = {"name": f"light{i}", "translation": [0, 2 + i, 0],
             "extensions": {"KHR_lights_punctual": {"light": i}}}
        if nodes and i in nodes:
            n.update(nodes[i])
        doc["nodes"].append(n)
        doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)

def write(name, doc):
    with open(name, "w") as f:
        json.dump(doc, f, indent=1)

# ---- files that must import ----
write("ok-flat-normals-unindexed.gltf", quad_doc(index_fmt=None, with_normals=False))
for fmt, n in [("B", "u8"), ("H", "u16"), ("I", "u32")]:
    write(f"ok-indices-{n}.gltf", quad_doc(index_fmt=fmt))
write("ok-spec-defaults.gltf", quad_doc(extra=lambda d: lights(d, [
    {"type": "spot", "spot": {}, "color": [1, 0.5, 0.25], "intensity": 10},   # angles default: 0, pi/4
    {"type": "point", "intensity": 3},                                       # no range, default colour 1
    {"type": "directional"},                                                  # intensity default 1
])))
write("ok-inner-equals-outer.gltf", quad_doc(extra=lambda d: lights(d, [
    {"type": "spot", "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.3}, "range": 5, "intensity": 2},
    {"type": "spot", "spot": {"innerConeAngle": 0.0, "outerConeAngle": 1.5707963267948966}},
])))

def hierarchy(d):
    # parent: translate (10,0,0), rotate 90 deg about Y, scale 2; child: translate (0,0,-1) with the mesh and a spot.
    s = 0.7071067811865476
    d["nodes"] = [
        {"name": "parent", "translation": [10, 0, 0], "rotation": [0, s, 0, s], "scale": [2, 2, 2], "children": [1, 2]},
        {"name": "child-mesh", "translation": [0, 0, -1], "mesh": 0},
        {"name": "child-spot", "translation": [0, 1, 0], "scale": [5, 5, 5],
         "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "cam", "camera": 0, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 3, 8, 1]},
    ]
    d["scenes"] = [{"nodes": [0, 3]}]
    d["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05, "aspectRatio": 1.5}}]
    d["extensionsUsed"] = ["KHR_lights_punctual"]
    d["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"type": "spot", "range": 4, "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.4}, "intensity": 7}]}}
write("ok-hierarchy.gltf", quad_doc(extra=hierarchy))

CHECKER = [(255, 0, 0, 255), (0, 255, 0, 255), (0, 0, 255, 255), (255, 255, 255, 255)]
def textured(d, sampler={"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33071}):
    d["images"] = [{"uri": b64(png_rgba(2, 2, CHECKER), "image/png")}]
    d["samplers"] = [sampler]
    d["textures"] = [{"source": 0, "sampler": 0}]
    d["materials"] = [{"name": "checker", "pbrMetallicRoughness": {
        "baseColorTexture": {"index": 0}, "baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 1}}]
    d["meshes"][0]["primitives"][0]["material"] = 0
write("ok-textured.gltf", quad_doc(with_uvs=True, extra=textured))

def specular(d):
    d["extensionsUsed"] = ["KHR_materials_specular"]
    d["materials"] = [{"name": "spec", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1],
                       "metallicFactor": 0, "roughnessFactor": 0.5},
                       "extensions": {"KHR_materials_specular": {"specularFactor": 0.5,
                                                                 "specularColorFactor": [1, 0.5, 0.25]}}}]
    d["meshes"][0]["primitives"][0]["material"] = 0
write("ok-specular-extension.gltf", quad_doc(extra=specular))

def points(d):
    d["meshes"][0]["primitives"].append({"attributes": {"POSITION": 0}, "mode": 0})
write("ok-points-skipped.gltf", quad_doc(extra=points))

def strip(d):
    p = d["meshes"][0]["primitives"][0]
    del p["indices"]
    p["mode"] = 5  # TRIANGLE_STRIP over the 4 vertices: 2 triangles
write("ok-triangle-strip.gltf", quad_doc(extra=strip))

def external(d):
    blob = base64.b64decode(d["buffers"][0]["uri"].split(",", 1)[1])
    with open("ok-external.bin", "wb") as f:
        f.write(blob)
    d["buffers"][0]["uri"] = "ok-external.bin"
write("ok-external.gltf", quad_doc(extra=external))

def glb(doc, bin_blob, header_len=None, json_len=None):
    j = json.dumps(doc).encode()
    j += b" " * (-len(j) % 4)
    body = struct.pack("<II", len(j) if json_len is None else json_len, 0x4E4F534A) + j
    if bin_blob is not None:
        b = pad4(bin_blob)
        body += struct.pack("<II", len(b), 0x004E4942) + b
    total = 12 + len(body)
    return b"glTF" + struct.pack("<II", 2, total if header_len is None else header_len) + body

def glb_doc():
    d = quad_doc()
    blob = base64.b64decode(d["buffers"][0]["uri"].split(",", 1)[1])
    del d["buffers"][0]["uri"]
    return d, blob
d, blob = glb_doc()
open("ok-binary.glb", "wb").write(glb(d, blob))

# ---- files that must fail, with the variant in the name ----
open("bad-Json-truncated.gltf", "w").write(json.dumps(quad_doc())[:200])
open("bad-Json-not-an-object.gltf", "w").write("[1, 2, 3]")
open("bad-Json-empty.gltf", "w").write("")

def set_(path_fn):
    def f(d):
        path_fn(d)
    return f

write("bad-MissingBuffer-no-file.gltf", quad_doc(extra=lambda d: d["buffers"][0].update(uri="does-not-exist.bin")))
write("bad-MissingBuffer-http.gltf", quad_doc(extra=lambda d: d["buffers"][0].update(uri="http://example.com/x.bin")))
write("bad-MissingBuffer-no-uri.gltf", quad_doc(extra=lambda d: d["buffers"][0].pop("uri")))
def missing_image(d):
    textured(d)
    d["images"][0]["uri"] = "missing.png"
write("bad-Image-missing-file.gltf", quad_doc(with_uvs=True, extra=missing_image))
def corrupt_image(d):
    textured(d)
    d["images"][0]["uri"] = b64(b"\x89PNG\r\n\x1a\nnot really a png", "image/png")
write("bad-Image-corrupt-png.gltf", quad_doc(with_uvs=True, extra=corrupt_image))
def huge_png(d):
    textured(d)
    # A valid PNG header claiming 100000 x 100000 pixels (40 GB decoded).
    fake = png_rgba(1, 1, [(0, 0, 0, 255)])
    ihdr = struct.pack(">IIBBBBB", 100000, 100000, 8, 6, 0, 0, 0)
    fake = fake[:8] + struct.pack(">I", 13) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr) & 0xFFFFFFFF) + fake[33:]
    d["images"][0]["uri"] = b64(fake, "image/png")
write("bad-Image-huge-dimensions.gltf", quad_doc(with_uvs=True, extra=huge_png))
write("bad-IndexOutOfRange-accessor.gltf", quad_doc(extra=lambda d: d["meshes"][0]["primitives"][0].update(indices=42)))
write("bad-IndexOutOfRange-node-mesh.gltf", quad_doc(extra=lambda d: d["nodes"][0].update(mesh=3)))
write("bad-IndexOutOfRange-light.gltf", quad_doc(extra=lambda d: (lights(d, [{"type": "point"}]),
      d["nodes"][1]["extensions"]["KHR_lights_punctual"].update(light=5))))
def vertex_index(d):
    # rewrite the u16 index data so one index is 9 (4 vertices)
    blob = bytearray(base64.b64decode(d["buffers"][0]["uri"].split(",", 1)[1]))
    off = d["bufferViews"][d["accessors"][2]["bufferView"]]["byteOffset"]
    struct.pack_into("<H", blob, off + 4, 9)
    d["buffers"][0]["uri"] = b64(bytes(blob))
write("bad-VertexIndexOutOfRange-index-9.gltf", quad_doc(extra=vertex_index))
write("bad-AccessorOverrun-offset.gltf", quad_doc(extra=lambda d: d["accessors"][0].update(byteOffset=40)))
write("bad-AccessorOverrun-count.gltf", quad_doc(extra=lambda d: d["accessors"][0].update(count=5)))
write("bad-HugeCount-count.gltf", quad_doc(extra=lambda d: d["accessors"][0].update(count=4294967295000)))
write("bad-HugeCount-indices.gltf", quad_doc(extra=lambda d: d["accessors"][2].update(count=1 << 40)))
write("bad-BufferViewOverrun-length.gltf", quad_doc(extra=lambda d: d["bufferViews"][0].update(byteLength=100000)))
write("bad-BufferViewOverrun-offset.gltf", quad_doc(extra=lambda d: d["bufferViews"][1].update(byteOffset=18446744073709551000)))
write("bad-BufferTooShort-declared.gltf", quad_doc(extra=lambda d: d["buffers"][0].update(byteLength=1 << 50)))
write("bad-BadAccessor-position-type.gltf", quad_doc(extra=lambda d: d["accessors"][0].update(type="VEC2")))
write("bad-BadAccessor-sparse.gltf", quad_doc(extra=lambda d: d["accessors"][0].update(
    sparse={"count": 1, "indices": {"bufferView": 2, "componentType": 5123}, "values": {"bufferView": 0}})))
write("bad-BadAccessor-stride.gltf", quad_doc(extra=lambda d: d["bufferViews"][0].update(byteStride=4)))
write("bad-Invalid-no-position.gltf", quad_doc(extra=lambda d: d["meshes"][0]["primitives"][0]["attributes"].pop("POSITION")))
write("bad-Invalid-position-without-min-max.gltf", quad_doc(extra=lambda d: (d["accessors"][0].pop("min"), d["accessors"][0].pop("max"))))
write("bad-IndexOutOfRange-position-accessor.gltf", quad_doc(extra=lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=99)))
write("bad-BadPrimitive-normal-count.gltf", quad_doc(extra=lambda d: d["accessors"][1].update(count=3)))
write("bad-BadPrimitive-index-count.gltf", quad_doc(extra=lambda d: d["accessors"][2].update(count=5)))
def light_file(name, light, idx=1):
    ls = [{"type": "point"}] * idx + [light]
    write(name, quad_doc(extra=lambda d: lights(d, ls)))
light_file("bad-InvalidLight-range-zero.gltf", {"type": "point", "range": 0})
light_file("bad-InvalidLight-range-negative.gltf", {"type": "spot", "range": -2, "spot": {}})
light_file("bad-InvalidLight-inner-gt-outer.gltf", {"type": "spot", "spot": {"innerConeAngle": 0.5, "outerConeAngle": 0.4}})
light_file("bad-InvalidLight-outer-gt-half-pi.gltf", {"type": "spot", "spot": {"outerConeAngle": 1.6}})
light_file("bad-InvalidLight-inner-negative.gltf", {"type": "spot", "spot": {"innerConeAngle": -0.1}})
light_file("bad-InvalidLight-intensity-negative.gltf", {"type": "directional", "intensity": -1})
# Blender writes a colour component above 1 when a user or a script sets one: accepted with a
# warning (an error in strict mode). A negative component cannot be rendered in either mode.
light_file("ok-bent-light-color-over-one.gltf", {"type": "point", "color": [1, 0.28, 1.1], "intensity": 5})
light_file("bad-InvalidLight-color-negative.gltf", {"type": "point", "color": [1, -0.1, 1]})
light_file("bad-InvalidLight-intensity-overflow.gltf", {"type": "point", "intensity": 1e300})
light_file("bad-Invalid-spot-without-spot-object.gltf", {"type": "spot"})
light_file("bad-Invalid-light-type.gltf", {"type": "area"})
def cam_mismatch(d):
    d["cameras"] = [{"type": "perspective", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}]
    d["nodes"].append({"camera": 0}); d["scenes"][0]["nodes"].append(1)
write("bad-InvalidCamera-type-mismatch.gltf", quad_doc(extra=cam_mismatch))
def cam_fov(d):
    d["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0, "znear": 0.1}}]
    d["nodes"].append({"camera": 0}); d["scenes"][0]["nodes"].append(1)
write("bad-InvalidCamera-zero-fov.gltf", quad_doc(extra=cam_fov))
def ortho_cam(cam):
    def f(d):
        d["cameras"] = [cam]
        d["nodes"].append({"camera": 0}); d["scenes"][0]["nodes"].append(1)
    return f
write("bad-InvalidCamera-ortho-zero-ymag.gltf", quad_doc(extra=ortho_cam(
    {"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 0, "znear": 0, "zfar": 10}})))
write("bad-InvalidCamera-ortho-negative-xmag.gltf", quad_doc(extra=ortho_cam(
    {"type": "orthographic", "orthographic": {"xmag": -1, "ymag": 1, "znear": 0, "zfar": 10}})))
write("bad-InvalidCamera-ortho-zfar-not-beyond-znear.gltf", quad_doc(extra=ortho_cam(
    {"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 2, "zfar": 2}})))
write("bad-InvalidCamera-ortho-without-object.gltf", quad_doc(extra=ortho_cam(
    {"type": "orthographic", "perspective": {"yfov": 0.8, "znear": 0.1}})))
def ortho_top_down(d):
    # An orthographic camera 5 above the quad looking straight down (rotated -90 deg about X, so
    # screen-up is -Z): 4 wide (xmag 2) and 2 tall (ymag 1), znear 0, zfar 10; and a ranged point light.
    s = 0.7071067811865476
    d["nodes"].append({"name": "ortho-cam", "camera": 0, "translation": [0, 5, 0], "rotation": [-s, 0, 0, s]})
    d["nodes"].append({"name": "lamp", "translation": [0.3, 1, 0.2], "extensions": {"KHR_lights_punctual": {"light": 0}}})
    d["scenes"][0]["nodes"] += [1, 2]
    d["cameras"] = [{"type": "orthographic", "orthographic": {"xmag": 2, "ymag": 1, "znear": 0, "zfar": 10}}]
    d["materials"] = [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.7, 0.6, 1], "metallicFactor": 0,
                                                "roughnessFactor": 0.4}}]
    d["meshes"][0]["primitives"][0]["material"] = 0
    d["extensionsUsed"] = ["KHR_lights_punctual"]
    d["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "range": 4, "intensity": 2}]}}
write("ok-orthographic-camera.gltf", quad_doc(extra=ortho_top_down))
def cycle(d):
    d["nodes"] = [{"mesh": 0, "children": [1]}, {"children": [0]}]
write("bad-InvalidNode-cycle.gltf", quad_doc(extra=cycle))
def two_parents(d):
    d["nodes"] = [{"children": [2]}, {"children": [2]}, {"mesh": 0}]
    d["scenes"][0]["nodes"] = [0, 1]
write("bad-InvalidNode-two-parents.gltf", quad_doc(extra=two_parents))
write("bad-InvalidNode-zero-quaternion.gltf", quad_doc(extra=lambda d: d["nodes"][0].update(rotation=[0, 0, 0, 0])))
def base_color(factor):
    return lambda d: (d.update(materials=[{"pbrMetallicRoughness": {"baseColorFactor": factor}}]),
                      d["meshes"][0]["primitives"][0].update(material=0))
write("ok-bent-base-color-over-one.gltf", quad_doc(extra=base_color([1, 1, 5, 1])))
write("bad-InvalidMaterial-base-color-negative.gltf", quad_doc(extra=base_color([1, -1, 1, 1])))
def nan_normals(d):
    # Normals 1 and 2 of the quad are NaN (some exporters write them for degenerate triangles).
    blob = bytearray(base64.b64decode(d["buffers"][0]["uri"].split(",", 1)[1]))
    view = d["bufferViews"][d["accessors"][1]["bufferView"]]
    nan = struct.pack("<3f", float("nan"), float("nan"), float("nan"))
    for k in (1, 2):
        at = view["byteOffset"] + 12 * k
        blob[at:at + 12] = nan
    d["buffers"][0]["uri"] = b64(bytes(blob))
write("ok-bent-nan-normals.gltf", quad_doc(extra=nan_normals))
write("bad-UnsupportedExtension-draco.gltf", quad_doc(extra=lambda d: d.update(
    extensionsUsed=["KHR_draco_mesh_compression"], extensionsRequired=["KHR_draco_mesh_compression"])))
def image_no_mime(d):
    textured(d)
    png = png_rgba(2, 2, CHECKER)
    blob = base64.b64decode(d["buffers"][0]["uri"].split(",", 1)[1])
    d["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(png)})
    blob += png
    d["buffers"][0] = {"byteLength": len(blob), "uri": b64(blob)}
    d["images"] = [{"bufferView": len(d["bufferViews"]) - 1}]
write("bad-Image-buffer-view-without-mime.gltf", quad_doc(with_uvs=True, extra=image_no_mime))
d, blob = glb_doc()
open("bad-Glb-header-length-4.glb", "wb").write(glb(d, blob, header_len=4))
open("bad-Glb-header-length-past-end.glb", "wb").write(glb(d, blob, header_len=1 << 31))
open("bad-Glb-chunk-length.glb", "wb").write(glb(d, blob, json_len=0xFFFFFFF0))
open("bad-Glb-truncated.glb", "wb").write(b"glTF\x02\x00")
open("bad-Glb-version-1.glb", "wb").write(b"glTF" + struct.pack("<II", 1, 20) + b"\x00" * 8)
d2, _ = glb_doc()
open("bad-MissingBuffer-glb-without-bin.glb", "wb").write(glb(d2, None))
