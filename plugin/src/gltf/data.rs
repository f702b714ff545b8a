//! Bytes: the GLB container, buffers (GLB `BIN` chunk, `data:` URIs, files),
//! images, and bounds-checked accessor reads.
//!
//! Every length, offset, stride and count from the file is checked with
//! overflow-free arithmetic against the bytes that really exist **before**
//! anything is allocated, so memory use follows the file's real size, never a
//! declared count.

use super::GltfError;
use ::gltf::json;
use json::accessor::{ComponentType, Type};
use std::path::{Path, PathBuf};

/// The parts of a file: its JSON text and, for GLB, the `BIN` chunk.
pub(super) struct Container<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

fn read_u32(data: &[u8], at: usize) -> Option<u32> {
    let b = data.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB (binary glTF 2.0) or passes JSON text through. Our own parser:
/// the `gltf` crate's underflows on a header length below 12.
pub(super) fn split_container(bytes: &[u8]) -> Result<Container<'_>, GltfError> {
    if !bytes.starts_with(b"glTF") {
        return Ok(Container { json: bytes, bin: None });
    }
    let glb = |m: String| GltfError::Glb(m);
    let version = read_u32(bytes, 4).ok_or_else(|| glb("truncated header".into()))?;
    if version != 2 {
        return Err(glb(format!("version {version}, only 2 is supported")));
    }
    let length = read_u32(bytes, 8).ok_or_else(|| glb("truncated header".into()))? as usize;
    if length < 12 || length > bytes.len() {
        return Err(glb(format!(
            "header length {length} does not fit the {} bytes read",
            bytes.len()
        )));
    }
    let data = &bytes[..length];
    let mut at = 12;
    let mut chunks = Vec::new();
    while at < data.len() {
        let len = read_u32(data, at).ok_or_else(|| glb(format!("truncated chunk header at byte {at}")))? as usize;
        let ty = read_u32(data, at + 4).ok_or_else(|| glb(format!("truncated chunk header at byte {at}")))?;
        let start = at + 8;
        let end = start.checked_add(len).filter(|&e| e <= data.len()).ok_or_else(|| {
            glb(format!(
                "chunk at byte {at} declares {len} bytes, past the end of the file"
            ))
        })?;
        chunks.push((ty, &data[start..end]));
        at = end;
    }
    const JSON: u32 = 0x4E4F_534A;
    const BIN: u32 = 0x004E_4942;
    match chunks.first() {
        Some(&(JSON, json)) => {
            let bin = chunks.get(1).filter(|(ty, _)| *ty == BIN).map(|(_, d)| *d);
            Ok(Container { json, bin })
        }
        _ => Err(glb("the first chunk is not JSON".into())),
    }
}

/// Decodes standard base64 (padding optional). Output is at most ¾ of the input.
pub(super) fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in text.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return Err(format!("invalid base64 byte {c:#04x} at {i}")),
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = |c: u8| (c as char).to_digit(16);
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Where a URI's bytes come from.
pub(super) enum UriSource {
    /// Decoded `data:` URI content, and its media type.
    Data(Vec<u8>, String),
    /// A file relative to the glTF file.
    File(PathBuf),
}

/// Resolves a URI: a base64 `data:` URI, or a relative path (percent-decoded)
/// under `base`. Other schemes and absolute paths are refused.
pub(super) fn resolve_uri(uri: &str, base: Option<&Path>) -> Result<UriSource, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (meta, payload) = rest.split_once(',').ok_or("a data: URI without a comma")?;
        let Some(mime) = meta.strip_suffix(";base64") else {
            return Err("only base64 data: URIs are supported".into());
        };
        return Ok(UriSource::Data(base64_decode(payload)?, mime.to_string()));
    }
    if uri.contains("://") || uri.starts_with('/') || uri.starts_with('\\') {
        return Err(format!(
            "URI {uri:?} is not relative; only files beside the glTF are read"
        ));
    }
    let base = base.ok_or_else(|| format!("URI {uri:?} names a file, but the glTF was loaded from memory"))?;
    Ok(UriSource::File(base.join(percent_decode(uri))))
}

/// Reads a file of at most `limit` bytes (the limit checked before reading).
pub(super) fn read_file_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if meta.len() > limit {
        return Err(format!(
            "{} is {} bytes, more than the {limit} allowed",
            path.display(),
            meta.len()
        ));
    }
    std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Largest external file read for one buffer or image (a sanity cap; the real
/// bound is the file's own size).
pub(super) const MAX_EXTERNAL_FILE: u64 = 2 << 30;

/// Loads every buffer, checking that each holds at least its `byteLength`.
pub(super) fn load_buffers(
    root: &json::Root,
    bin: Option<&[u8]>,
    base: Option<&Path>,
) -> Result<Vec<Vec<u8>>, GltfError> {
    let mut out = Vec::with_capacity(root.buffers.len());
    for (i, b) in root.buffers.iter().enumerate() {
        let declared = b.byte_length.0;
        let data = match &b.uri {
            None if i == 0 && bin.is_some() => bin.unwrap_or_default().to_vec(),
            None => {
                return Err(GltfError::MissingBuffer {
                    buffer: i,
                    reason: "no uri and no GLB BIN chunk".into(),
                });
            }
            Some(uri) => match resolve_uri(uri, base) {
                Ok(UriSource::Data(d, _)) => d,
                Ok(UriSource::File(path)) => {
                    read_file_bounded(&path, MAX_EXTERNAL_FILE.max(declared.saturating_add(3)))
                        .map_err(|reason| GltfError::MissingBuffer { buffer: i, reason })?
                }
                Err(reason) => return Err(GltfError::MissingBuffer { buffer: i, reason }),
            },
        };
        if (data.len() as u64) < declared {
            return Err(GltfError::BufferTooShort {
                buffer: i,
                declared,
                actual: data.len() as u64,
            });
        }
        out.push(data);
    }
    Ok(out)
}

/// The bytes of buffer view `index`, bounds-checked against its buffer.
pub(super) fn view_bytes<'a>(root: &json::Root, buffers: &'a [Vec<u8>], index: usize) -> Result<&'a [u8], GltfError> {
    let view = root.buffer_views.get(index).ok_or_else(|| GltfError::IndexOutOfRange {
        path: format!("bufferViews[{index}]"),
    })?;
    let buffer = view.buffer.value();
    let data = buffers.get(buffer).ok_or_else(|| GltfError::IndexOutOfRange {
        path: format!("bufferViews[{index}].buffer"),
    })?;
    let declared = root.buffers[buffer].byte_length.0;
    let start = view.byte_offset.map_or(0, |o| o.0);
    let end = start.checked_add(view.byte_length.0);
    match end {
        Some(end) if end <= declared && end <= data.len() as u64 => Ok(&data[start as usize..end as usize]),
        _ => Err(GltfError::BufferViewOverrun {
            view: index,
            buffer,
            offset: start,
            length: view.byte_length.0,
            buffer_length: declared,
        }),
    }
}

fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

fn component_count(t: Type) -> usize {
    match t {
        Type::Scalar => 1,
        Type::Vec2 => 2,
        Type::Vec3 => 3,
        Type::Vec4 | Type::Mat2 => 4,
        Type::Mat3 => 9,
        Type::Mat4 => 16,
    }
}

/// A checked view of an accessor's elements.
pub(super) struct Elements<'a> {
    data: &'a [u8],
    stride: usize,
    count: usize,
    component: ComponentType,
    components: usize,
    normalized: bool,
}

/// Checks accessor `index` against its buffer view and returns its elements.
/// `what` names the use for error messages ("POSITION", "indices", ...);
/// `accept` says which (component type, element type) pairs the use allows.
pub(super) fn accessor<'a>(
    root: &json::Root,
    buffers: &'a [Vec<u8>],
    index: usize,
    what: &str,
    accept: &dyn Fn(ComponentType, Type, bool) -> bool,
) -> Result<Elements<'a>, GltfError> {
    let bad = |reason: String| GltfError::BadAccessor {
        accessor: index,
        reason: format!("{what}: {reason}"),
    };
    let acc = root.accessors.get(index).ok_or_else(|| GltfError::IndexOutOfRange {
        path: format!("accessors[{index}] ({what})"),
    })?;
    let (component, ty) = accepted_type(acc, accept).map_err(bad)?;
    let Some(view_index) = acc.buffer_view else {
        return Err(bad("no bufferView (all-zero accessors are not supported)".into()));
    };
    let view_index = view_index.value();
    let bytes = view_bytes(root, buffers, view_index)?;
    let elem = component_size(component) * component_count(ty);
    let stride = match root.buffer_views[view_index].byte_stride {
        Some(s) if s.0 < elem => return Err(bad(format!("byteStride {} is below the element size {elem}", s.0))),
        Some(s) => s.0,
        None => elem,
    };
    let count = acc.count.0;
    let buffer_len = buffers[root.buffer_views[view_index].buffer.value()].len() as u64;
    // More elements than the whole buffer could hold even tightly packed: a bogus count.
    if count.checked_mul(elem as u64).is_none_or(|n| n > buffer_len) {
        return Err(GltfError::HugeCount {
            accessor: index,
            count,
            buffer_bytes: buffer_len,
        });
    }
    let offset = acc.byte_offset.map_or(0, |o| o.0);
    Ok(Elements {
        data: element_bytes(index, bytes, count, stride, offset, elem)?,
        stride,
        count: count as usize,
        component,
        components: component_count(ty),
        normalized: acc.normalized,
    })
}

/// The accessor's component and element types, when valid, allowed by
/// `accept` and not sparse; else why not.
fn accepted_type(
    acc: &json::Accessor,
    accept: &dyn Fn(ComponentType, Type, bool) -> bool,
) -> Result<(ComponentType, Type), String> {
    let (json::validation::Checked::Valid(component), json::validation::Checked::Valid(ty)) =
        (acc.component_type.as_ref(), acc.type_.as_ref())
    else {
        return Err("invalid componentType or type".into());
    };
    let component = component.0;
    if !accept(component, *ty, acc.normalized) {
        return Err(format!(
            "{ty:?} of {component:?}{} is not allowed here",
            if acc.normalized { " (normalized)" } else { "" }
        ));
    }
    if acc.sparse.is_some() {
        return Err("sparse accessors are not supported".into());
    }
    Ok((component, *ty))
}

/// The bytes from `offset` to the end of the last of `count` elements of
/// `elem` bytes, `stride` apart, in a buffer view's `bytes` (none for no elements).
fn element_bytes(
    accessor: usize,
    bytes: &[u8],
    count: u64,
    stride: usize,
    offset: u64,
    elem: usize,
) -> Result<&[u8], GltfError> {
    if count == 0 {
        return Ok(&[]);
    }
    let needed = (count - 1)
        .checked_mul(stride as u64)
        .and_then(|n| n.checked_add(offset))
        .and_then(|n| n.checked_add(elem as u64));
    match needed {
        Some(n) if n <= bytes.len() as u64 => Ok(&bytes[offset as usize..n as usize]),
        _ => Err(GltfError::AccessorOverrun {
            accessor,
            needed: needed.unwrap_or(u64::MAX),
            available: bytes.len() as u64,
        }),
    }
}

impl Elements<'_> {
    fn component(&self, i: usize, c: usize) -> f32 {
        let size = component_size(self.component);
        let at = i * self.stride + c * size;
        let b = &self.data[at..at + size];
        let n = self.normalized;
        match self.component {
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            ComponentType::U8 if n => b[0] as f32 / 255.0,
            ComponentType::I8 if n => (b[0] as i8 as f32 / 127.0).max(-1.0),
            ComponentType::U16 if n => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
            ComponentType::I16 if n => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
            ComponentType::U8 => b[0] as f32,
            ComponentType::I8 => b[0] as i8 as f32,
            ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32,
            ComponentType::I16 => i16::from_le_bytes([b[0], b[1]]) as f32,
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
        }
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        self.count
    }

    /// The elements as `N` floats each (integer types converted, normalized ones scaled).
    pub fn floats<const N: usize>(&self) -> Vec<[f32; N]> {
        let n = N.min(self.components);
        (0..self.count)
            .map(|i| {
                let mut v = [0.0; N];
                for (c, x) in v.iter_mut().enumerate().take(n) {
                    *x = self.component(i, c);
                }
                v
            })
            .collect()
    }

    /// Scalar unsigned integers (index data).
    pub fn indices(&self) -> Vec<u32> {
        (0..self.count)
            .map(|i| {
                let b = &self.data[i * self.stride..];
                match self.component {
                    ComponentType::U8 => b[0] as u32,
                    ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                }
            })
            .collect()
    }
}

/// Largest decoded image, in bytes: generous for real content, and far below
/// what a forged header would ask for.
pub(super) const MAX_IMAGE_BYTES: u64 = 512 << 20;
/// Largest image side accepted.
pub(super) const MAX_IMAGE_SIDE: u32 = 16384;

/// Decodes a PNG or JPEG to RGBA8, with the decoder's allocation limited to
/// [`MAX_IMAGE_BYTES`] and to `budget` bytes.
pub(super) fn decode_image(bytes: &[u8], mime: Option<&str>, budget: u64) -> Result<(u32, u32, Vec<u8>), String> {
    let format = match mime {
        Some("image/png") => image::ImageFormat::Png,
        Some("image/jpeg") => image::ImageFormat::Jpeg,
        Some(other) => return Err(format!("unsupported image type {other:?}")),
        None => image::guess_format(bytes).map_err(|e| e.to_string())?,
    };
    if !matches!(format, image::ImageFormat::Png | image::ImageFormat::Jpeg) {
        return Err(format!("unsupported image format {format:?}"));
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_IMAGE_BYTES.min(budget));
    reader.limits(limits);
    let img = reader.decode().map_err(|e| e.to_string())?;
    let rgba = img.into_rgba8();
    Ok((rgba.width(), rgba.height(), rgba.into_raw()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_known_values() {
        assert_eq!(base64_decode("TWFu").unwrap(), b"Man");
        assert_eq!(base64_decode("TWE=").unwrap(), b"Ma");
        assert_eq!(base64_decode("TQ==").unwrap(), b"M");
        assert_eq!(base64_decode("AAECAw").unwrap(), [0, 1, 2, 3]);
        assert!(base64_decode("A*").is_err());
    }

    #[test]
    fn percent_decoding_and_uri_resolution() {
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("100%"), "100%");
        assert!(resolve_uri("http://x/y.bin", Some(Path::new("."))).is_err());
        assert!(resolve_uri("/etc/passwd", Some(Path::new("."))).is_err());
        assert!(resolve_uri("y.bin", None).is_err());
        assert!(
            matches!(resolve_uri("data:application/octet-stream;base64,AAEC", None), Ok(UriSource::Data(d, _)) if d == [0, 1, 2])
        );
    }

    #[test]
    fn glb_headers_are_checked() {
        assert!(matches!(split_container(b"glTF"), Err(GltfError::Glb(_))));
        let mut h = b"glTF".to_vec();
        h.extend_from_slice(&2u32.to_le_bytes());
        h.extend_from_slice(&4u32.to_le_bytes()); // length below the header size
        assert!(matches!(split_container(&h), Err(GltfError::Glb(_))));
        let mut h = b"glTF".to_vec();
        h.extend_from_slice(&2u32.to_le_bytes());
        h.extend_from_slice(&28u32.to_le_bytes());
        h.extend_from_slice(&u32::MAX.to_le_bytes()); // chunk length past the end
        h.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        h.extend_from_slice(b"{}{}{}{}");
        assert!(matches!(split_container(&h), Err(GltfError::Glb(_))));
    }
}
