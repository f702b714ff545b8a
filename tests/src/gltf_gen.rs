//! Generators of glTF files for tests, built in memory so that nothing
//! large is committed: a one-triangle scene to bend, GLB containers, deep
//! chains, aliasing accessors, instanced primitives, many lights, and PNGs
//! (good ones, and ones whose header lies).

use serde_json::{Value, json};

/// Standard base64 with padding.
pub fn b64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len() / 3 * 4 + 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A base64 `data:` URI holding `data`.
pub fn data_uri(data: &[u8]) -> String {
    format!("data:application/octet-stream;base64,{}", b64(data))
}

/// A GLB container around `json` and an optional `BIN` chunk.
pub fn glb(json: &Value, bin: Option<&[u8]>) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut chunks = Vec::new();
    chunks.extend_from_slice(&(j.len() as u32).to_le_bytes());
    chunks.extend_from_slice(b"JSON");
    chunks.extend_from_slice(&j);
    if let Some(b) = bin {
        let padded = b.len().div_ceil(4) * 4;
        chunks.extend_from_slice(&(padded as u32).to_le_bytes());
        chunks.extend_from_slice(b"BIN\0");
        chunks.extend_from_slice(b);
        chunks.resize(chunks.len() + padded - b.len(), 0);
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(12 + chunks.len() as u32).to_le_bytes());
    out.extend_from_slice(&chunks);
    out
}

/// The bytes of one triangle: three positions, then three +Z normals.
pub fn triangle_bytes() -> Vec<u8> {
    let floats = [
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0f32,
    ];
    floats.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// A file with one triangle mesh (accessor 0 positions, 1 normals) drawn by node 0.
pub fn triangle_doc() -> Value {
    let bin = triangle_bytes();
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 0, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC3"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
        "buffers": [{"byteLength": bin.len(), "uri": data_uri(&bin)}]
    })
}

/// The JSON text of a document.
pub fn bytes(v: &Value) -> Vec<u8> {
    serde_json::to_vec(v).unwrap()
}

/// 1 MiB of positions, read in full by `meshes` meshes (each its own accessor):
/// without the geometry budget each mesh decodes and flat-shades the megabyte again.
pub fn aliased_accessors(meshes: usize) -> Vec<u8> {
    let verts = (1 << 20) / 12 / 3 * 3;
    let bin: Vec<u8> = (0..verts * 3).flat_map(|i| ((i % 7) as f32).to_le_bytes()).collect();
    let accessors: Vec<Value> = (0..meshes)
        .map(|_| json!({"bufferView": 0, "componentType": 5126, "count": verts, "type": "VEC3", "min": [0,0,0], "max": [6,6,6]}))
        .collect();
    let mesh_list: Vec<Value> = (0..meshes)
        .map(|i| json!({"primitives": [{"attributes": {"POSITION": i}}]}))
        .collect();
    let nodes: Vec<Value> = (0..meshes).map(|i| json!({"mesh": i})).collect();
    let d = json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": (0..meshes).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": mesh_list,
        "accessors": accessors,
        "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
        "buffers": [{"byteLength": bin.len()}]
    });
    glb(&d, Some(&bin))
}

/// One mesh of `prims` primitives (sharing one triangle), instanced by `nodes` nodes.
pub fn instanced_primitives(prims: usize, nodes: usize) -> Vec<u8> {
    let mut d = triangle_doc();
    let prim = d["meshes"][0]["primitives"][0].clone();
    d["meshes"][0]["primitives"] = Value::Array(vec![prim; prims]);
    d["nodes"] = Value::Array(vec![json!({"mesh": 0}); nodes]);
    d["scenes"][0]["nodes"] = json!((0..nodes).collect::<Vec<_>>());
    bytes(&d)
}

/// A chain `depth` nodes deep, the mesh on the last node.
pub fn chain(depth: usize) -> Vec<u8> {
    let mut d = triangle_doc();
    let nodes: Vec<Value> = (0..depth)
        .map(|i| {
            if i + 1 < depth {
                json!({"children": [i + 1], "translation": [0.001, 0, 0]})
            } else {
                json!({"mesh": 0})
            }
        })
        .collect();
    d["nodes"] = Value::Array(nodes);
    bytes(&d)
}

/// The float fields of the glTF schema that the importer reads.
pub const FLOAT_FIELDS: &[&str] = &[
    "translation",
    "rotation",
    "scale",
    "matrix",
    "color",
    "intensity",
    "range",
    "innerConeAngle",
    "outerConeAngle",
    "yfov",
    "znear",
    "zfar",
    "aspectRatio",
    "baseColorFactor",
    "metallicFactor",
    "roughnessFactor",
    "specularFactor",
    "specularColorFactor",
    "min",
    "max",
];

/// JSON pointers to every number under `v` that lies in a float field.
pub fn collect_numbers(v: &Value, path: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                collect_numbers(x, format!("{path}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                collect_numbers(x, format!("{path}/{i}"), out);
            }
        }
        Value::Number(_) if path.split('/').any(|seg| FLOAT_FIELDS.contains(&seg)) => out.push(path),
        _ => {}
    }
}

/// Appends a PNG chunk (length, type, data, CRC).
pub fn png_chunk(out: &mut Vec<u8>, ty: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    out.extend_from_slice(ty);
    out.extend_from_slice(data);
    out.extend_from_slice(&crc32(ty, data).to_be_bytes());
}

/// The PNG chunk CRC of type and data.
pub fn crc32(ty: &[u8], data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in ty.iter().chain(data) {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A PNG whose header claims `w × h` RGBA8 but whose data is a few bytes.
pub fn lying_png(w: u32, h: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    png_chunk(&mut out, b"IHDR", &ihdr);
    png_chunk(&mut out, b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    png_chunk(&mut out, b"IEND", &[]);
    out
}

/// The triangle with `TEXCOORD_0`, an image at `image_uri`, and `textures`
/// textures of it, each used by its own material (the triangle uses material 0).
pub fn textured_doc(image_uri: String, textures: usize) -> Value {
    let mut d = triangle_doc();
    let bin = [
        triangle_bytes(),
        [0.0f32; 6].iter().flat_map(|f| f.to_le_bytes()).collect(),
    ]
    .concat();
    d["buffers"][0] = json!({"byteLength": bin.len(), "uri": data_uri(&bin)});
    d["bufferViews"] = json!([{"buffer": 0, "byteLength": 72}, {"buffer": 0, "byteOffset": 72, "byteLength": 24}]);
    d["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}));
    d["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(2);
    d["images"] = json!([{"uri": image_uri}]);
    d["textures"] = Value::Array(vec![json!({"source": 0}); textures]);
    let materials: Vec<Value> = (0..textures)
        .map(|i| json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": i}}}))
        .collect();
    d["materials"] = Value::Array(materials);
    d["meshes"][0]["primitives"][0]["material"] = json!(0);
    d
}

/// zlib with stored (uncompressed) blocks.
pub fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0x78, 0x01];
    let chunks: Vec<&[u8]> = data.chunks(65535).collect();
    for (i, c) in chunks.iter().enumerate() {
        out.push((i + 1 == chunks.len()) as u8);
        out.extend_from_slice(&(c.len() as u16).to_le_bytes());
        out.extend_from_slice(&(!(c.len() as u16)).to_le_bytes());
        out.extend_from_slice(c);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &x in data {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    out.extend_from_slice(&(b << 16 | a).to_be_bytes());
    out
}

/// A `w × h` RGBA8 PNG of one colour (stored deflate blocks).
pub fn png_rgba(w: u32, h: u32, rgba: [u8; 4]) -> Vec<u8> {
    let row: Vec<u8> = std::iter::once(0u8).chain((0..w).flat_map(|_| rgba)).collect();
    let raw: Vec<u8> = (0..h).flat_map(|_| row.iter().copied()).collect();
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    png_chunk(&mut png, b"IHDR", &ihdr);
    png_chunk(&mut png, b"IDAT", &zlib_stored(&raw));
    png_chunk(&mut png, b"IEND", &[]);
    png
}

/// A `data:image/png` URI.
pub fn png_uri(png: &[u8]) -> String {
    format!("data:image/png;base64,{}", b64(png))
}

/// The triangle and `n` point lights, each on its own node, on a 256-wide grid 1 m up.
pub fn many_lights(n: usize) -> Vec<u8> {
    let mut d = triangle_doc();
    d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    let lights: Vec<Value> = (0..n)
        .map(|i| json!({"type": "point", "color": [1, (i % 7) as f32 / 7.0, 0.5], "intensity": 1 + i % 5, "range": 3}))
        .collect();
    d["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
    let mut nodes = vec![json!({"mesh": 0})];
    nodes.extend((0..n).map(|i| {
        json!({"translation": [(i % 256) as f32 * 0.1, 1, (i / 256) as f32 * 0.1],
               "extensions": {"KHR_lights_punctual": {"light": i}}})
    }));
    d["nodes"] = Value::Array(nodes);
    d["scenes"][0]["nodes"] = json!((0..=n).collect::<Vec<_>>());
    bytes(&d)
}
