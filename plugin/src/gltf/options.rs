//! How strictly the importer reads a file ([`LoadOptions`]), what it reports
//! when it bends ([`GltfWarning`]), and the limits that keep a hostile file's
//! cost bounded.
//!
//! The rules are on [`LoadOptions`]; the budget is [`Budget`].

use super::GltfError;
use std::fmt;

/// The fixed part of the geometry budget, in bytes.
pub const MAX_GEOMETRY_BASE: u64 = 64 << 20;
/// Geometry bytes allowed per byte of buffer data. The largest legitimate
/// expansion is a textured triangle strip with `u8` indices and no normals:
/// each index byte is counted as its decoded `u32` (4 bytes), one triangle of
/// the list (12) and three flat-shaded vertices with their indices
/// (3 × 36), 124 bytes.
pub const MAX_GEOMETRY_PER_BYTE: u64 = 128;
/// Drawables allowed regardless of the JSON's size.
pub const MAX_OBJECTS_BASE: u64 = 1 << 16;
/// All decoded texels of a scene together, in bytes (RGBA8).
pub const MAX_TEXEL_BYTES: u64 = 1 << 30;
/// The default [`LoadOptions::max_depth`].
pub const DEFAULT_MAX_DEPTH: usize = 256;

/// How [`load_with`](super::load_with) reads a file.
///
/// # Lenient and strict
/// Real exporters write values the glTF schema forbids but Lantern can render:
/// Blender writes a `KHR_lights_punctual` colour component above 1 (such as
/// `[1, 0.28, 1.1]`) when a user or a script sets one. A colour above 1 is
/// only more intensity, so by default such a value is accepted as it is and
/// reported as a [`GltfWarning`] naming the element; a game loading a level
/// does not fail on it. The other such cases: a `baseColorFactor` channel
/// above 1 (a brighter albedo) and NaN or infinite `NORMAL` values (some
/// exporters write them for degenerate triangles; they become zero and the
/// shader uses the face normal). With [`LoadOptions::strict`] (for asset pipelines)
/// every schema violation is an error instead, the same
/// [`GltfError`] a strict reader gives. Values that cannot be rendered (NaN,
/// ±Inf, a negative colour or intensity, a range ≤ 0, `inner > outer`) are
/// errors in both modes.
///
/// # Limits
/// Memory and time follow the size of the input, by construction:
/// - every count, offset and stride is checked against the bytes that exist
///   before anything is allocated (the `data` module);
/// - the geometry the importer builds (positions, normals, UVs and indices as
///   [`Mesh`](crate::Mesh) holds them) is at most
///   [`MAX_GEOMETRY_BASE`] + [`MAX_GEOMETRY_PER_BYTE`] × the bytes of buffer
///   data ([`GltfError::TooLarge`]): many accessors may alias the same bytes,
///   and without this a small file could ask for terabytes;
/// - drawables (node × primitive pairs) are at most
///   max([`MAX_OBJECTS_BASE`], the JSON's length in bytes), since a mesh of
///   many primitives instanced by many nodes multiplies;
/// - each image is decoded once, however many textures use it, and all
///   decoded texels together are at most [`MAX_TEXEL_BYTES`];
/// - the node hierarchy is at most [`LoadOptions::max_depth`] deep
///   ([`GltfError::TooDeep`]): the importer and [`spawn_scene`](super::spawn_scene)
///   walk it without recursion, but `bevy_transform`'s propagation recurses
///   once per level, so a deeper chain would overflow the stack of the thread
///   that runs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// Reject every schema violation, even one Lantern can render (a light
    /// colour above 1): for asset pipelines. Default `false`: such values are
    /// accepted with a [`GltfWarning`].
    pub strict: bool,
    /// The deepest node hierarchy accepted (roots are depth 1). Default
    /// [`DEFAULT_MAX_DEPTH`] (256): real scenes and skeletons stay far below
    /// it, and `bevy_transform`'s recursive propagation stays within a small
    /// fraction of a 2 MiB thread stack (the `hostile_gltf` test measures it).
    pub max_depth: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            strict: false,
            max_depth: DEFAULT_MAX_DEPTH,
        }
    }
}

impl LoadOptions {
    /// Strict: every schema violation is an error.
    pub fn strict() -> Self {
        Self {
            strict: true,
            ..Self::default()
        }
    }
}

/// Something the importer accepted but skipped, approximated or bent. Each
/// variant names the element; `Display` gives one line.
#[derive(Clone, Debug, PartialEq)]
pub enum GltfWarning {
    /// A `KHR_lights_punctual` colour component above 1 (the schema says
    /// [0, 1]): accepted as more intensity. An error in strict mode.
    LightColorAboveOne {
        /// Light index in the extension's `lights` array.
        light: usize,
        /// The colour as written.
        color: [f32; 3],
    },
    /// A `baseColorFactor` colour channel above 1 (the schema says [0, 1]):
    /// accepted as a brighter albedo. An error in strict mode.
    BaseColorAboveOne {
        /// Material index.
        material: usize,
        /// The factor as written.
        factor: [f32; 4],
    },
    /// A node matrix with shear, which a `Transform` cannot hold; approximated.
    Shear {
        /// Node index.
        node: usize,
        /// `"local"` or `"world"`.
        matrix: &'static str,
    },
    /// An orthographic camera, which Lantern does not draw; skipped.
    OrthographicCamera {
        /// Camera index.
        camera: usize,
    },
    /// A primitive that is not triangles (points, lines); skipped.
    NotTriangles {
        /// Mesh index.
        mesh: usize,
        /// Primitive index.
        primitive: usize,
        /// The mode's name (`Points`, `Lines`, `LineLoop`, `LineStrip`).
        mode: &'static str,
    },
    /// `NORMAL` values that are NaN or infinite (some exporters write them for
    /// degenerate triangles): they become zero, so the shader uses the face
    /// normal (`docs/LIGHTING.md`). An error in strict mode.
    NonFiniteNormals {
        /// Mesh index.
        mesh: usize,
        /// Primitive index.
        primitive: usize,
        /// How many normals were not finite.
        count: usize,
    },
    /// A textured material on a primitive without the texture's `TEXCOORD_n`; drawn untextured.
    MissingTexCoord {
        /// Mesh index.
        mesh: usize,
        /// Primitive index.
        primitive: usize,
        /// Material index.
        material: usize,
        /// The `TEXCOORD` set the texture asks for.
        set: u32,
    },
}

impl GltfWarning {
    /// Whether the file breaks the glTF schema here (strict mode rejects it),
    /// rather than using a feature Lantern skips or approximates.
    pub fn is_schema_violation(&self) -> bool {
        matches!(
            self,
            Self::LightColorAboveOne { .. } | Self::BaseColorAboveOne { .. } | Self::NonFiniteNormals { .. }
        )
    }

    /// The error strict mode reports instead, for a schema violation.
    pub fn strict_error(&self) -> Option<GltfError> {
        match *self {
            Self::LightColorAboveOne { light, color } => Some(GltfError::InvalidLight {
                light,
                field: "color",
                reason: format!("{color:?} is outside [0, 1]"),
            }),
            Self::BaseColorAboveOne { material, factor } => Some(GltfError::InvalidMaterial {
                material,
                reason: format!("baseColorFactor {factor:?} is outside [0, 1]"),
            }),
            Self::NonFiniteNormals { mesh, primitive, .. } => Some(GltfError::BadPrimitive {
                mesh,
                primitive,
                reason: "NORMAL has a non-finite value".into(),
            }),
            _ => None,
        }
    }
}

impl fmt::Display for GltfWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LightColorAboveOne { light, color } => write!(
                f,
                "KHR_lights_punctual light {light}: color {color:?} has a component above 1 (the schema's range is \
                 [0, 1]); accepted as more intensity"
            ),
            Self::BaseColorAboveOne { material, factor } => write!(
                f,
                "material {material}: baseColorFactor {factor:?} has a colour channel above 1 (the schema's range \
                 is [0, 1]); accepted as a brighter albedo"
            ),
            Self::Shear { node, matrix } => write!(
                f,
                "node {node}: the {matrix} matrix has shear, which a Transform cannot hold; approximated"
            ),
            Self::OrthographicCamera { camera } => write!(
                f,
                "camera {camera} is orthographic, which Lantern does not draw; skipped"
            ),
            Self::NotTriangles { mesh, primitive, mode } => write!(
                f,
                "mesh {mesh} primitive {primitive}: mode {mode} is not triangles; skipped"
            ),
            Self::NonFiniteNormals { mesh, primitive, count } => write!(
                f,
                "mesh {mesh} primitive {primitive}: {count} NORMAL values are not finite; they are zero, so the \
                 face normal is used"
            ),
            Self::MissingTexCoord {
                mesh,
                primitive,
                material,
                set,
            } => write!(
                f,
                "mesh {mesh} primitive {primitive}: material {material} is textured but TEXCOORD_{set} is missing; \
                 drawn untextured"
            ),
        }
    }
}

/// Counts what the importer builds against the limits of the module docs.
#[derive(Debug)]
pub(super) struct Budget {
    geometry_left: u64,
    geometry_limit: u64,
    objects_left: u64,
    objects_limit: u64,
    texels_left: u64,
}

impl Budget {
    /// The budget for a file whose JSON has `json_bytes` bytes and whose buffers hold `buffer_bytes`.
    pub(super) fn new(json_bytes: usize, buffer_bytes: u64) -> Self {
        let geometry = MAX_GEOMETRY_BASE.saturating_add(buffer_bytes.saturating_mul(MAX_GEOMETRY_PER_BYTE));
        let objects = MAX_OBJECTS_BASE.max(json_bytes as u64);
        Self {
            geometry_left: geometry,
            geometry_limit: geometry,
            objects_left: objects,
            objects_limit: objects,
            texels_left: MAX_TEXEL_BYTES,
        }
    }

    /// Takes `bytes` of geometry for `what`, or fails without taking any.
    pub(super) fn geometry(&mut self, bytes: u64, what: impl FnOnce() -> String) -> Result<(), GltfError> {
        take(&mut self.geometry_left, bytes, self.geometry_limit, what)
    }

    /// Takes `n` drawables.
    pub(super) fn objects(&mut self, n: u64, what: impl FnOnce() -> String) -> Result<(), GltfError> {
        take(&mut self.objects_left, n, self.objects_limit, what)
    }

    /// Decoded texel bytes still allowed.
    pub(super) fn texels_left(&self) -> u64 {
        self.texels_left
    }

    /// Takes `bytes` of decoded texels.
    pub(super) fn texels(&mut self, bytes: u64, what: impl FnOnce() -> String) -> Result<(), GltfError> {
        take(&mut self.texels_left, bytes, MAX_TEXEL_BYTES, what)
    }
}

fn take(left: &mut u64, n: u64, limit: u64, what: impl FnOnce() -> String) -> Result<(), GltfError> {
    match left.checked_sub(n) {
        Some(rest) => {
            *left = rest;
            Ok(())
        }
        None => Err(GltfError::TooLarge { what: what(), limit }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_refuses_past_its_limit_and_keeps_what_is_left() {
        let mut b = Budget::new(10, 1);
        let limit = MAX_GEOMETRY_BASE + MAX_GEOMETRY_PER_BYTE;
        assert!(b.geometry(limit - 5, || "a".into()).is_ok());
        let err = b.geometry(6, || "mesh 3".into()).unwrap_err();
        assert_eq!(
            err,
            GltfError::TooLarge {
                what: "mesh 3".into(),
                limit
            }
        );
        assert!(b.geometry(5, || "b".into()).is_ok(), "a refused request takes nothing");
        assert!(b.objects(MAX_OBJECTS_BASE, || "o".into()).is_ok());
        assert!(b.objects(1, || "o".into()).is_err());
    }

    #[test]
    fn only_schema_violations_have_a_strict_error() {
        let w = GltfWarning::LightColorAboveOne {
            light: 2,
            color: [1.0, 0.28, 1.1],
        };
        assert!(w.is_schema_violation());
        assert!(matches!(
            w.strict_error(),
            Some(GltfError::InvalidLight {
                light: 2,
                field: "color",
                ..
            })
        ));
        assert!(w.to_string().contains("light 2"), "{w}");
        let skip = GltfWarning::OrthographicCamera { camera: 0 };
        assert!(!skip.is_schema_violation() && skip.strict_error().is_none());
    }
}
