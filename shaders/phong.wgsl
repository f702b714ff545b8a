// Lantern: clustered Phong direct lighting. Implements docs/LIGHTING.md;
// plugin/src/reference.rs is the f64 twin of every function here.
//
// Pipeline specialization: the override constants below are set per pipeline
// from what the frame actually contains, so a scene without spot lights never
// runs cone code and a material with k_s == 0 never runs the specular term.
//
// Textures: every draw binds a base-colour texture and sampler at group 1
// (a 1x1 white texture with a nearest sampler when the material has none).
// With HAS_TEXTURE the sampled colour modulates k_d and k_a (k_s is left
// alone). Per-pixel shading multiplies before lighting; per-vertex shading
// interpolates the ambient + diffuse sum and the specular sum separately and
// samples in the fragment stage: colour = texel * (ambient + diffuse) + specular,
// which is the per-vertex equation with k_a and k_d modulated per pixel.
// Without HAS_TEXTURE the code paths are exactly the untextured ones.

override HAS_DIRECTIONAL: bool = true;
override HAS_POINT: bool = true;
override HAS_SPOT: bool = true;
override HAS_SPECULAR: bool = true;
override HAS_TEXTURE: bool = false;
// Per-pixel shading reads the depth-aware tile lists (built by cs_tile_lists
// from a depth pre-pass) instead of the cluster lists.
override DEPTH_LISTS: bool = false;

const LIGHT_DIRECTIONAL: u32 = 0u;
const LIGHT_POINT: u32 = 1u;
const LIGHT_SPOT: u32 = 2u;
const DEGENERATE_SQ: f32 = 1e-12;
const MIN_DIST_SQ: f32 = 1e-4;
const MIN_LIGHT_DIST: f32 = 1e-12;

struct GpuFrame {
    view_proj: mat4x4<f32>,
    camera_forward: vec3<f32>,
    directional_count: u32,
    ambient: vec3<f32>,
    light_count: u32,
    grid: vec3<u32>,
    first_slice_depth: f32,
    viewport: vec2<f32>,
    slice_scale: f32,
    cluster_count: u32,
    // 1: orthographic camera (linear slices, V = -camera_forward everywhere).
    orthographic: u32,
    // The kept point and spot lights that reach outside the view, bucketed in
    // the outside grid: its (offset, count) cell table in light_indices, and
    // how many lights it holds.
    outside_offset: u32,
    outside_count: u32,
    // Depth-aware tile lists: tiles across the viewport (TILE_SIZE pixels each).
    tile_columns: u32,
    // view_proj's inverse: positions from the pre-pass depth.
    inv_view_proj: mat4x4<f32>,
    // The outside grid (camera-relative world axes): its lowest corner, cells
    // per unit and cells per axis; its cell table is at outside_offset.
    outside_min: vec3<f32>,
    _pad0: u32,
    outside_inv_cell: vec3<f32>,
    _pad1: u32,
    outside_dims: vec3<u32>,
    _pad2: u32,
}

struct GpuLight {
    position: vec3<f32>,
    kind: u32,
    direction: vec3<f32>,
    inv_range: f32,
    diffuse: vec3<f32>,
    cos_outer: f32,
    specular: vec3<f32>,
    inv_cone_span: f32,
}

struct GpuCluster {
    offset: u32,
    count: u32,
}

struct GpuObject {
    model: mat4x4<f32>,
    normal_matrix: mat3x3<f32>,
    k_a: vec3<f32>,
    shininess: f32,
    k_d: vec3<f32>,
    object_id: u32,
    k_s: vec3<f32>,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> frame: GpuFrame;
@group(0) @binding(1) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(2) var<storage, read> clusters: array<GpuCluster>;
@group(0) @binding(3) var<storage, read> light_indices: array<u32>;
@group(0) @binding(4) var<storage, read> objects: array<GpuObject>;
// The depth-aware tile lists (DEPTH_LISTS): one (offset, count) per tile,
// count TILE_FALLBACK where the tile uses its pixels' cluster lists instead.
@group(0) @binding(5) var<storage, read> tile_ranges: array<GpuCluster>;
@group(0) @binding(6) var<storage, read> tile_indices: array<u32>;
@group(1) @binding(0) var base_color_texture: texture_2d<f32>;
@group(1) @binding(1) var base_color_sampler: sampler;

struct VertexIn {
    @builtin(instance_index) instance: u32,
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

// The linear base colour (the texture is sRGB; sampling decodes it).
fn base_color(uv: vec2<f32>) -> vec3<f32> {
    return textureSample(base_color_texture, base_color_sampler, uv).rgb;
}

// One light's terms at P: `diffuse` and `specular` before `factor` (att * cone).
struct LightTerms {
    factor: f32,
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

// The Phong terms of a light from direction L (unit) with colours `diffuse`
// and `specular`, before `factor` (att * cone).
fn phong_terms(l: vec3<f32>, factor: f32, diffuse: vec3<f32>, specular: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> LightTerms {
    let ndl_raw = dot(n, l);
    let ndl = max(ndl_raw, 0.0);
    let c = obj.k_d * diffuse * ndl;
    var s = vec3<f32>(0.0);
    if (HAS_SPECULAR && ndl_raw > 0.0) {
        // R = reflect(-L, N) = 2 (N.L) N - L. Never the lecture's min(0, R.E).
        let r = 2.0 * ndl_raw * n - l;
        let rv = min(dot(r, v), 1.0);
        if (rv > 0.0) {
            s = obj.k_s * specular * pow(rv, obj.shininess);
        }
    }
    return LightTerms(factor, c, s);
}

// The terms of point or spot light `i` at P (unit N, unit V). Camera-relative
// space. Reads only the fields it uses, field by field: on a CPU rasterizer
// every field read is a gather across the SIMD lanes.
fn local_terms(i: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> LightTerms {
    let to_light = lights[i].position - p;
    let d2 = dot(to_light, to_light);
    let d = sqrt(d2);
    let l = select(n, to_light / d, d >= MIN_LIGHT_DIST);
    let x = d * lights[i].inv_range;
    let x2 = x * x;
    let window = clamp(1.0 - x2 * x2, 0.0, 1.0);
    // Past its range a light adds exactly 0: skip the cone and the Phong
    // terms (the same bits; faster on every path, benches/README).
    if (window == 0.0) {
        return LightTerms(0.0, vec3<f32>(0.0), vec3<f32>(0.0));
    }
    var factor = window / max(d2, MIN_DIST_SQ);
    if (HAS_SPOT && lights[i].kind == LIGHT_SPOT) {
        let cd = dot(lights[i].direction, -l);
        let t = clamp((cd - lights[i].cos_outer) * lights[i].inv_cone_span, 0.0, 1.0);
        // Outside its cone a spot light adds exactly 0 too.
        if (t == 0.0) {
            return LightTerms(0.0, vec3<f32>(0.0), vec3<f32>(0.0));
        }
        factor = factor * t * t;
    }
    return phong_terms(l, factor, lights[i].diffuse, lights[i].specular, n, v, obj);
}

// The terms of light `i`, any kind.
fn light_terms(i: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> LightTerms {
    if (lights[i].kind == LIGHT_DIRECTIONAL) {
        return phong_terms(-lights[i].direction, 1.0, lights[i].diffuse, lights[i].specular, n, v, obj);
    }
    return local_terms(i, p, n, v, obj);
}

fn light_contribution(i: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let t = light_terms(i, p, n, v, obj);
    return t.factor * (t.diffuse + t.specular);
}

// A point or spot light's contribution (the cluster and tile lists hold no directional lights).
fn local_contribution(i: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let t = local_terms(i, p, n, v, obj);
    return t.factor * (t.diffuse + t.specular);
}

// V: towards the camera. Orthographic: the constant -forward at every point.
// Perspective: from P to the camera, which sits at the origin (N at the camera itself).
fn view_vector(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    if (frame.orthographic != 0u) {
        return -frame.camera_forward;
    }
    let d2 = dot(p, p);
    return select(-p * inverseSqrt(d2), n, d2 < DEGENERATE_SQ);
}

fn directional_lights(p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    var c = vec3<f32>(0.0);
    if (HAS_DIRECTIONAL) {
        for (var i = 0u; i < frame.directional_count; i = i + 1u) {
            c = c + light_contribution(i, p, n, v, obj);
        }
    }
    return c;
}

// The cluster column of a pixel centre.
fn cluster_column(frag_xy: vec2<f32>) -> vec2<u32> {
    let g = frame.grid;
    return min(vec2<u32>(frag_xy / frame.viewport * vec2<f32>(g.xy)), g.xy - vec2<u32>(1u));
}

// The depth slice of a view depth (monotone in depth).
fn cluster_slice(depth: f32) -> u32 {
    let g = frame.grid;
    var slice = 0u;
    if (frame.orthographic != 0u) {
        // Linear slices from the near plane (first_slice_depth holds near).
        let k = floor((depth - frame.first_slice_depth) * frame.slice_scale);
        slice = min(u32(max(k, 0.0)), g.z - 1u);
    } else if (depth >= frame.first_slice_depth && g.z > 1u) {
        let k = 1.0 + floor(log(depth / frame.first_slice_depth) * frame.slice_scale);
        slice = min(u32(max(k, 0.0)), g.z - 1u);
    }
    return slice;
}

fn cluster_index(frag_xy: vec2<f32>, p: vec3<f32>) -> u32 {
    let g = frame.grid;
    let tile = cluster_column(frag_xy);
    let slice = cluster_slice(dot(p, frame.camera_forward));
    return (slice * g.y + tile.y) * g.x + tile.x;
}

const TILE_SIZE: u32 = 4u;
const TILE_FALLBACK: u32 = 0xffffffffu;

// Per-pixel: directional lights, then the cluster's list only.
fn shade_clustered(frag_xy: vec2<f32>, p: vec3<f32>, n: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let v = view_vector(p, n);
    var c = obj.k_a * frame.ambient + directional_lights(p, n, v, obj);
    if (HAS_POINT || HAS_SPOT) {
        // One loop over either list (two copies of the light loop cost
        // lavapipe about 5 ms a 720p frame even where one never runs).
        var list = GpuCluster(0u, TILE_FALLBACK);
        if (DEPTH_LISTS) {
            let t = vec2<u32>(frag_xy) / TILE_SIZE;
            list = tile_ranges[t.y * frame.tile_columns + t.x];
        }
        let from_tile = list.count != TILE_FALLBACK;
        if (!from_tile) {
            list = clusters[cluster_index(frag_xy, p)];
        }
        for (var j = 0u; j < list.count; j = j + 1u) {
            var index = 0u;
            if (from_tile) {
                index = tile_indices[list.offset + j];
            } else {
                index = light_indices[list.offset + j];
            }
            c = c + local_contribution(index, p, n, v, obj);
        }
    }
    return c;
}

// The outside lights of the outside-grid cell holding P (camera-relative
// world): the kept lights whose padded bound's box overlaps the cell. None
// outside the grid, which holds every outside light's box. The same f32
// arithmetic as OutsideGrid::cell_of on the CPU.
fn outside_list(p: vec3<f32>) -> GpuCluster {
    let d = frame.outside_dims;
    let g = (p - frame.outside_min) * frame.outside_inv_cell;
    if (!(all(g >= vec3<f32>(0.0)) && all(g < vec3<f32>(d)))) {
        return GpuCluster(0u, 0u);
    }
    let c = min(vec3<u32>(g), d - vec3<u32>(1u));
    let at = frame.outside_offset + 2u * ((c.z * d.y + c.y) * d.x + c.x);
    return GpuCluster(light_indices[at], light_indices[at + 1u]);
}

// For vertices outside the view, where no cluster applies: the outside lights
// (every kept light whose bound reaches outside the view; the others add
// nothing there) of the vertex's outside-grid cell. A vertex far from the view
// evaluates none; the flat list of every outside light took 11 of a 47 ms
// per-vertex frame at 1,000 lights on lavapipe.
fn shade_outside(p: vec3<f32>, n: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let v = view_vector(p, n);
    var c = obj.k_a * frame.ambient + directional_lights(p, n, v, obj);
    if (HAS_POINT || HAS_SPOT) {
        let list = outside_list(p);
        for (var j = 0u; j < list.count; j = j + 1u) {
            c = c + local_contribution(light_indices[list.offset + j], p, n, v, obj);
        }
    }
    return c;
}

// Per-vertex with a texture: (ambient + diffuse, specular), summed separately.
struct SplitColor {
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

fn add_split(acc: SplitColor, i: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> SplitColor {
    let t = light_terms(i, p, n, v, obj);
    return SplitColor(acc.diffuse + t.factor * t.diffuse, acc.specular + t.factor * t.specular);
}

// As shade_clustered (inside the view) or shade_outside (outside), with the two parts apart.
fn shade_split(frag_xy: vec2<f32>, inside: bool, p: vec3<f32>, n: vec3<f32>, obj: GpuObject) -> SplitColor {
    let v = view_vector(p, n);
    var acc = SplitColor(obj.k_a * frame.ambient, vec3<f32>(0.0));
    if (HAS_DIRECTIONAL) {
        for (var i = 0u; i < frame.directional_count; i = i + 1u) {
            acc = add_split(acc, i, p, n, v, obj);
        }
    }
    if (HAS_POINT || HAS_SPOT) {
        if (inside) {
            let cluster = clusters[cluster_index(frag_xy, p)];
            for (var j = 0u; j < cluster.count; j = j + 1u) {
                acc = add_split(acc, light_indices[cluster.offset + j], p, n, v, obj);
            }
        } else {
            let list = outside_list(p);
            for (var j = 0u; j < list.count; j = j + 1u) {
                acc = add_split(acc, light_indices[list.offset + j], p, n, v, obj);
            }
        }
    }
    return acc;
}

struct PixelVarying {
    // Invariant: the depth pre-pass and the shading pass compute the same depth.
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) instance: u32,
    @location(3) uv: vec2<f32>,
}

@vertex
fn vs_pixel(in: VertexIn) -> PixelVarying {
    let obj = objects[in.instance];
    let world = (obj.model * vec4<f32>(in.position, 1.0)).xyz;
    var out: PixelVarying;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = obj.normal_matrix * in.normal;
    out.instance = in.instance;
    out.uv = in.uv;
    return out;
}

struct ShadedPixel {
    color: vec3<f32>,
    p: vec3<f32>,
    n: vec3<f32>,
    albedo: vec3<f32>,
}

fn shade_pixel(in: PixelVarying) -> ShadedPixel {
    // Derivatives (and implicit-derivative sampling) in uniform control flow, before any branch.
    let face = cross(dpdx(in.world), dpdy(in.world));
    let albedo = base_color(in.uv);
    var n = in.normal;
    if (dot(n, n) < DEGENERATE_SQ) {
        // Face normal, turned towards the camera.
        n = face * sign(dot(face, view_vector(in.world, face)));
    }
    n = normalize(n);
    var obj = objects[in.instance];
    if (HAS_TEXTURE) {
        obj.k_d = obj.k_d * albedo;
        obj.k_a = obj.k_a * albedo;
    }
    return ShadedPixel(shade_clustered(in.clip.xy, in.world, n, obj), in.world, n, albedo);
}

@fragment
fn fs_pixel(in: PixelVarying) -> @location(0) vec4<f32> {
    return vec4<f32>(shade_pixel(in).color, 1.0);
}

struct AovOut {
    @location(0) color: vec4<f32>,
    @location(1) position: vec4<f32>,
    @location(2) normal: vec4<f32>,
    // The sampled base colour that modulated k_a and k_d (1 for untextured draws).
    @location(3) albedo: vec4<f32>,
}

@fragment
fn fs_pixel_aov(in: PixelVarying) -> AovOut {
    let s = shade_pixel(in);
    let id = f32(objects[in.instance].object_id + 1u);
    return AovOut(vec4<f32>(s.color, 1.0), vec4<f32>(s.p, id), vec4<f32>(s.n, 1.0), vec4<f32>(s.albedo, 1.0));
}

struct VertexVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
    @location(1) world: vec3<f32>,
    @location(2) normal: vec3<f32>,
    @location(3) @interpolate(flat) instance: u32,
    @location(4) specular: vec3<f32>,
    @location(5) uv: vec2<f32>,
}

// Per-vertex shading with the AOVs (fs_vertex_aov reads every field).
@vertex
fn vs_vertex(in: VertexIn) -> VertexVarying {
    return vertex_shaded(in);
}

fn vertex_shaded(in: VertexIn) -> VertexVarying {
    let obj = objects[in.instance];
    let world = (obj.model * vec4<f32>(in.position, 1.0)).xyz;
    var n = obj.normal_matrix * in.normal;
    // No face normal at a vertex: a degenerate normal faces the camera.
    n = select(normalize(n), view_vector(world, vec3<f32>(0.0, 0.0, 1.0)), dot(n, n) < DEGENERATE_SQ);
    var out: VertexVarying;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    // A vertex inside the view uses its cluster's list, exactly as a fragment
    // there would; one outside the view (still needed for interpolation) gets
    // the outside list: the kept lights that reach outside the view.
    let ndc = out.clip.xyz / out.clip.w;
    let inside = out.clip.w > 0.0 && all(abs(ndc.xy) <= vec2<f32>(1.0)) && ndc.z >= 0.0 && ndc.z <= 1.0;
    let frag_xy = vec2<f32>(ndc.x + 1.0, 1.0 - ndc.y) * 0.5 * frame.viewport;
    if (HAS_TEXTURE) {
        let split = shade_split(frag_xy, inside, world, n, obj);
        out.color = split.diffuse;
        out.specular = split.specular;
    } else {
        out.specular = vec3<f32>(0.0);
        if (inside) {
            out.color = shade_clustered(frag_xy, world, n, obj);
        } else {
            out.color = shade_outside(world, n, obj);
        }
    }
    out.world = world;
    out.normal = n;
    out.instance = in.instance;
    out.uv = in.uv;
    return out;
}

// The per-vertex colour, with the texture applied to the ambient + diffuse part.
fn vertex_color(color: vec3<f32>, specular: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    if (HAS_TEXTURE) {
        return color * albedo + specular;
    }
    return color;
}

// Without AOVs the fragment stage needs only the colour (textured: the
// specular sum and the uv too). Fewer varyings are fewer plane equations to
// set up per triangle and fewer values to interpolate per pixel: on lavapipe
// this took a 1280x720 per-vertex frame of 68k vertices and no point lights
// from 29 to 23 ms.
struct VertexColor {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
}

struct VertexColorTextured {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
    @location(1) specular: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

@vertex
fn vs_vertex_color(in: VertexIn) -> VertexColor {
    let v = vertex_shaded(in);
    return VertexColor(v.clip, v.color);
}

@fragment
fn fs_vertex_color(in: VertexColor) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, 1.0);
}

@vertex
fn vs_vertex_textured(in: VertexIn) -> VertexColorTextured {
    let v = vertex_shaded(in);
    return VertexColorTextured(v.clip, v.color, v.specular, v.uv);
}

@fragment
fn fs_vertex_textured(in: VertexColorTextured) -> @location(0) vec4<f32> {
    return vec4<f32>(vertex_color(in.color, in.specular, base_color(in.uv)), 1.0);
}

@fragment
fn fs_vertex_aov(in: VertexVarying) -> AovOut {
    let albedo = base_color(in.uv);
    let id = f32(objects[in.instance].object_id + 1u);
    return AovOut(
        vec4<f32>(vertex_color(in.color, in.specular, albedo), 1.0),
        vec4<f32>(in.world, id),
        vec4<f32>(normalize(in.normal), 1.0),
        vec4<f32>(albedo, 1.0),
    );
}

// ---------------------------------------------------------------------------
// Depth-aware tile lists (LightLists::DepthAware, per-pixel shading only).
//
// 1. A depth-only pre-pass through vs_pixel (no fragment stage).
// 2. cs_tile_lists: for each TILE_SIZE x TILE_SIZE tile, rebuilds the
//    camera-relative position of each covered pixel centre from the depth
//    (inv_view_proj) and reduces them to a box (world axes), takes the
//    clusters the tile's pixels can fall in (its columns x the slices between
//    its nearest and farthest depth), merges their lists (each ascending) and
//    keeps each light whose bounding sphere touches the box (and, for a spot
//    light, whose cone touches the box's bounding sphere). One invocation
//    does this for a block of TILE_BLOCK x TILE_BLOCK tiles at once: the
//    block's list first, then each tile's from it (cs_tile_lists). The result
//    is ascending in light index, as the cluster lists are, so a pixel sums
//    the same non-zero terms in the same order as with its cluster list.
// 3. The shading pass tests depth GreaterEqual without writing it, so only
//    the visible fragment of each pixel is shaded, with its tile's list.
//
// Conservative: a light whose bound contains a visible point is in the list
// of that point's cluster, whose slice lies between the tile's extremes, and
// the point lies in the (padded) box, so the light is kept. A tile that
// spans more than TILE_MERGE clusters, whose merge would take more than
// TILE_WORK loop iterations or more than its lane group has left of
// TILE_BUDGET, or whose list does not fit the output buffer, is marked
// TILE_FALLBACK and its pixels use their cluster lists.
// No barriers: on a CPU rasterizer such as lavapipe, workgroup barriers cost
// more than the whole list building.

@group(0) @binding(7) var<storage, read> light_bounds: array<vec4<f32>>;
@group(2) @binding(0) var prepass_depth: texture_depth_2d;
@group(2) @binding(1) var<storage, read_write> tile_ranges_out: array<GpuCluster>;
@group(2) @binding(2) var<storage, read_write> tile_indices_out: array<u32>;
// [0]: entries allocated so far this frame; [1]: the capacity of tile_indices_out.
@group(2) @binding(3) var<storage, read_write> tile_alloc: array<atomic<u32>, 2>;
// Loop iterations reserved so far by each group of TILE_LANES invocations.
// llvmpipe runs a compute shader's invocations as SIMD batches of
// consecutive local indices (8 lanes at 256 bits, 4 at 128), and its loop
// limit counts a batch's iterations, so the invocations of a batch share one
// budget: each reserves its worst case here before it loops, and the sum of
// the reservations bounds what the batch can spend.
var<workgroup> tile_spent: array<atomic<u32>, TILE_THREADS / TILE_LANES>;

// Reserves `work` loop iterations of lane group `g`'s TILE_BUDGET; false
// (the reservation kept, so later ones stay conservative) past it.
fn reserve(g: u32, work: u32) -> bool {
    return atomicAdd(&tile_spent[g], work) + work <= TILE_BUDGET;
}

const TILE_THREADS: u32 = 64u;
const TILE_MERGE: u32 = 16u;
const TILE_WORK: u32 = 32768u;
const TILE_BUDGET: u32 = 61440u;
const TILE_LANES: u32 = 8u;
const TILE_BLOCK: u32 = 4u;
const TILE_BIG: f32 = 3.0e38;

// Cluster `q` of the box of clusters from column `c0`, slice `k0`, `span` wide (x fastest).
fn range_cluster(q: u32, c0: vec2<u32>, k0: u32, span: vec3<u32>) -> u32 {
    let x = c0.x + q % span.x;
    let y = c0.y + (q / span.x) % span.y;
    let z = k0 + q / (span.x * span.y);
    return (z * frame.grid.y + y) * frame.grid.x + x;
}

// Whether the bounding sphere `b` (centre xyz, radius w) touches the box [lo, hi].
fn sphere_touches_box(b: vec4<f32>, lo: vec3<f32>, hi: vec3<f32>) -> bool {
    let d = max(lo - b.xyz, vec3<f32>(0.0)) + max(b.xyz - hi, vec3<f32>(0.0));
    let r = b.w * (1.0 + 1e-5);
    return dot(d, d) <= r * r;
}

// Whether a cone (apex, unit axis, cos φ) can touch the sphere (c, r): the
// CPU's `cone_touches_sphere` without its reach test (the bounding sphere,
// tested first, covers the reach). `sin φ` comes from `cos φ` here, which
// loses precision for small angles: the slack of 1e-3 |c - apex| covers it,
// so the test stays conservative.
fn cone_touches_sphere(apex: vec3<f32>, axis: vec3<f32>, cos_o: f32, c: vec3<f32>, r: f32) -> bool {
    let v = c - apex;
    let len_sq = dot(v, v);
    let along = dot(v, axis);
    let across = sqrt(max(len_sq - along * along, 0.0));
    let sin_o = sqrt(max(1.0 - cos_o * cos_o, 0.0));
    let slack = r + 1e-3 * sqrt(len_sq);
    return cos_o * across - along * sin_o <= slack && along >= -slack;
}

// Whether light `l` stays in a tile list: its bounding sphere touches the
// tile's box [lo, hi] and, for a spot light, its cone touches the box's
// bounding sphere (c, r).
fn tile_keeps(l: u32, lo: vec3<f32>, hi: vec3<f32>, c: vec3<f32>, r: f32) -> bool {
    if (!sphere_touches_box(light_bounds[l], lo, hi)) {
        return false;
    }
    return !HAS_SPOT || lights[l].kind != LIGHT_SPOT
        || cone_touches_sphere(lights[l].position, lights[l].direction, lights[l].cos_outer, c, r);
}

// The camera-relative box of the covered pixel centres in [origin, end),
// with their view depths in w. lo.w > hi.w if nothing is drawn there.
struct TileBox {
    lo: vec4<f32>,
    hi: vec4<f32>,
}

fn tile_box(origin: vec2<u32>, end: vec2<u32>) -> TileBox {
    var lo = vec4<f32>(TILE_BIG);
    var hi = vec4<f32>(-TILE_BIG);
    // inv_view_proj * (ndc, z, 1), with the ndc terms stepped pixel by pixel.
    let inv = frame.inv_view_proj;
    let step_x = inv[0] * (2.0 / frame.viewport.x);
    let step_y = inv[1] * (-2.0 / frame.viewport.y);
    let ndc0 = vec2<f32>(
        (f32(origin.x) + 0.5) / frame.viewport.x * 2.0 - 1.0,
        1.0 - (f32(origin.y) + 0.5) / frame.viewport.y * 2.0,
    );
    var row = inv[0] * ndc0.x + inv[1] * ndc0.y + inv[3];
    for (var y = origin.y; y < end.y; y = y + 1u) {
        var h0 = row;
        for (var x = origin.x; x < end.x; x = x + 1u) {
            // Reversed Z: 0 is the cleared far plane, where nothing is drawn.
            let z = textureLoad(prepass_depth, vec2<u32>(x, y), 0);
            if (z > 0.0) {
                let h = h0 + inv[2] * z;
                let p = h.xyz / h.w;
                let v = vec4<f32>(p, dot(p, frame.camera_forward));
                lo = min(lo, v);
                hi = max(hi, v);
            }
            h0 = h0 + step_x;
        }
        row = row + step_y;
    }
    return TileBox(lo, hi);
}

// A tile box padded for the culling tests, with its bounding sphere (c, r).
struct PaddedBox {
    lo: vec3<f32>,
    hi: vec3<f32>,
    c: vec3<f32>,
    r: f32,
    // The view depths the box's clusters are taken between.
    near: f32,
    far: f32,
}

// Pad the box: the shading pass interpolates each position from the
// vertices while this pass rebuilds it from a 32-bit depth. Reversed Z keeps
// the depth's relative error near 2^-24 (perspective); an orthographic depth
// errs by about 2^-24 of the depth range instead.
fn padded_box(b: TileBox) -> PaddedBox {
    let m = 1e-4 * max(max(abs(b.lo.xyz), abs(b.hi.xyz)), vec3<f32>(1e-30));
    var pad = max(max(m.x, m.y), m.z);
    if (frame.orthographic != 0u) {
        pad = pad + 1e-6 * f32(frame.grid.z) / frame.slice_scale;
    }
    let lo3 = b.lo.xyz - vec3<f32>(pad);
    let hi3 = b.hi.xyz + vec3<f32>(pad);
    return PaddedBox(lo3, hi3, 0.5 * (lo3 + hi3), 0.5 * length(hi3 - lo3), b.lo.w - pad, b.hi.w + pad);
}

// The box of clusters the pixels of [origin, end) at the padded box's depths
// can fall in: the columns of the first and last pixel centres, the slices
// of the depth extremes.
struct ClusterSpan {
    c0: vec2<u32>,
    k0: u32,
    span: vec3<u32>,
}

fn cluster_span(origin: vec2<u32>, end: vec2<u32>, b: PaddedBox) -> ClusterSpan {
    let c0 = cluster_column(vec2<f32>(origin) + vec2<f32>(0.5));
    let c1 = cluster_column(vec2<f32>(end - vec2<u32>(1u)) + vec2<f32>(0.5));
    let k0 = cluster_slice(b.near);
    let k1 = cluster_slice(b.far);
    return ClusterSpan(c0, k0, vec3<u32>(c1.x - c0.x + 1u, c1.y - c0.y + 1u, k1 - k0 + 1u));
}

// A list built into tile_indices_out and where its mask slot starts (one
// entry per listed light; TILE_FALLBACK when none was reserved).
struct BuiltList {
    range: GpuCluster,
    masks: u32,
}

// The list of pixels with box `b` that can fall in the clusters `cs`
// (`cluster_span`): the lights of those clusters (their lists merged, each
// light once, ascending) that `tile_keeps` keeps. With `masks`, a mask slot
// is reserved after the list, and a list merged from more than one cluster
// writes there the bits of the merged lists that hold each kept light (bit
// q: cluster q of the span); a list from one cluster writes none (every
// light is in bit 0's list). Falls back if it would take more than TILE_WORK loop
// iterations or more than lane group `g` has left, or does not fit the
// output buffer.
fn build_list(cs: ClusterSpan, b: PaddedBox, g: u32, masks: bool) -> BuiltList {
    let fallback = BuiltList(GpuCluster(0u, TILE_FALLBACK), TILE_FALLBACK);
    let merged = cs.span.x * cs.span.y * cs.span.z;
    if (merged > TILE_MERGE) {
        return fallback;
    }
    // Reserve room for every listed light (the kept ones are fewer).
    var offsets: array<u32, 16>;
    var ends: array<u32, 16>;
    var room = 0u;
    for (var q = 0u; q < merged; q = q + 1u) {
        let r = clusters[range_cluster(q, cs.c0, cs.k0, cs.span)];
        offsets[q] = r.offset;
        ends[q] = r.offset + r.count;
        room = room + r.count;
    }
    if (room == 0u) {
        return BuiltList(GpuCluster(0u, 0u), TILE_FALLBACK);
    }
    // Loop iterations the list building takes at most. Past the budget the
    // list falls back: llvmpipe (lavapipe) stops any shader invocation's
    // loops after 65,535 iterations in all, which would cut a list short.
    var work = room;
    if (merged > 1u) {
        work = room * (1u + 2u * merged);
    }
    if (work > TILE_WORK || !reserve(g, work)) {
        return fallback;
    }
    let entries = select(room, 2u * room, masks);
    let out = atomicAdd(&tile_alloc[0], entries);
    if (out + entries > atomicLoad(&tile_alloc[1])) {
        return fallback;
    }
    var count = 0u;
    if (merged == 1u) {
        for (var i = offsets[0]; i < ends[0]; i = i + 1u) {
            let l = light_indices[i];
            if (tile_keeps(l, b.lo, b.hi, b.c, b.r)) {
                tile_indices_out[out + count] = l;
                count = count + 1u;
            }
        }
    } else {
        // Merge the ascending lists, each light once; `heads` holds each
        // list's next light (0xffffffff once it is used up).
        var heads: array<u32, 16>;
        for (var q = 0u; q < merged; q = q + 1u) {
            heads[q] = select(0xffffffffu, light_indices[offsets[q]], offsets[q] < ends[q]);
        }
        loop {
            var next = 0xffffffffu;
            for (var q = 0u; q < merged; q = q + 1u) {
                next = min(next, heads[q]);
            }
            if (next == 0xffffffffu) {
                break;
            }
            var holds = 0u;
            for (var q = 0u; q < merged; q = q + 1u) {
                if (heads[q] == next) {
                    holds = holds | (1u << q);
                    offsets[q] = offsets[q] + 1u;
                    heads[q] = select(0xffffffffu, light_indices[offsets[q]], offsets[q] < ends[q]);
                }
            }
            if (tile_keeps(next, b.lo, b.hi, b.c, b.r)) {
                tile_indices_out[out + count] = next;
                if (masks) {
                    tile_indices_out[out + room + count] = holds;
                }
                count = count + 1u;
            }
        }
    }
    return BuiltList(GpuCluster(out, count), select(TILE_FALLBACK, out + room, masks));
}

// The bits of the clusters of `inner` within the span `outer` (cluster q of
// `outer` is bit q).
fn span_bits(outer: ClusterSpan, inner: ClusterSpan) -> u32 {
    var bits = 0u;
    let merged = outer.span.x * outer.span.y * outer.span.z;
    let lo = vec3<u32>(inner.c0, inner.k0);
    let hi = lo + inner.span;
    for (var q = 0u; q < merged; q = q + 1u) {
        let c = vec3<u32>(outer.c0, outer.k0)
            + vec3<u32>(q % outer.span.x, (q / outer.span.x) % outer.span.y, q / (outer.span.x * outer.span.y));
        if (all(c >= lo) && all(c < hi)) {
            bits = bits | (1u << q);
        }
    }
    return bits;
}

// One invocation per block of TILE_BLOCK x TILE_BLOCK tiles. The block's
// list is built once from its clusters (with, for each light, the clusters
// that hold it); each tile then keeps the block's lights that its own
// clusters hold and that `tile_keeps` keeps for its own box. That is the
// list a tile would build alone, less lights that touch no point of the
// block's box, which reach none of its pixels. A block whose list falls back
// builds each tile's list alone. Every list reserves its loop iterations
// from its lane group's TILE_BUDGET first (`reserve`) and falls back past it.
@compute @workgroup_size(64, 1, 1)
fn cs_tile_lists(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let g = li / TILE_LANES;
    let size = textureDimensions(prepass_depth);
    let tiles = vec2<u32>(frame.tile_columns, (size.y + TILE_SIZE - 1u) / TILE_SIZE);
    let blocks = (tiles + vec2<u32>(TILE_BLOCK - 1u)) / TILE_BLOCK;
    if (gid.x >= blocks.x * blocks.y) {
        return;
    }
    let first = vec2<u32>(gid.x % blocks.x, gid.x / blocks.x) * TILE_BLOCK;
    let last = min(first + vec2<u32>(TILE_BLOCK), tiles);
    var boxes: array<TileBox, TILE_BLOCK * TILE_BLOCK>;
    var block = TileBox(vec4<f32>(TILE_BIG), vec4<f32>(-TILE_BIG));
    var covered = 0u;
    for (var s = 0u; s < TILE_BLOCK * TILE_BLOCK; s = s + 1u) {
        let t = first + vec2<u32>(s % TILE_BLOCK, s / TILE_BLOCK);
        if (all(t < last)) {
            let origin = t * TILE_SIZE;
            let b = tile_box(origin, min(origin + vec2<u32>(TILE_SIZE), size));
            boxes[s] = b;
            if (b.lo.w <= b.hi.w) {
                block = TileBox(min(block.lo, b.lo), max(block.hi, b.hi));
                covered = covered + 1u;
            }
        }
    }
    let block_origin = first * TILE_SIZE;
    let block_end = min(last * TILE_SIZE, size);
    var built = BuiltList(GpuCluster(0u, 0u), TILE_FALLBACK);
    var block_span: ClusterSpan;
    if (covered > 1u) {
        let block_box = padded_box(block);
        block_span = cluster_span(block_origin, block_end, block_box);
        built = build_list(block_span, block_box, g, true);
    }
    let list = built.range;
    let n = TILE_BLOCK * TILE_BLOCK;
    if (covered == 1u || list.count == TILE_FALLBACK) {
        // Each tile alone.
        for (var s = 0u; s < n; s = s + 1u) {
            let t = first + vec2<u32>(s % TILE_BLOCK, s / TILE_BLOCK);
            if (!all(t < last)) {
                continue;
            }
            let tile = t.y * tiles.x + t.x;
            let b = boxes[s];
            if (b.lo.w > b.hi.w) {
                // Nothing drawn in this tile.
                tile_ranges_out[tile] = GpuCluster(0u, 0u);
                continue;
            }
            let origin = t * TILE_SIZE;
            let pb = padded_box(b);
            let span = cluster_span(origin, min(origin + vec2<u32>(TILE_SIZE), size), pb);
            tile_ranges_out[tile] = build_list(span, pb, g, false).range;
        }
        return;
    }
    // From the block's list: each light tested against every tile of the
    // block at once (its bound and cone read once), its tiles noted in a
    // mask over its cluster bits; then one allocation for the block, and
    // each light written to the lists of its tiles, in list order.
    var pbs: array<PaddedBox, TILE_BLOCK * TILE_BLOCK>;
    var bits: array<u32, TILE_BLOCK * TILE_BLOCK>;
    var counts: array<u32, TILE_BLOCK * TILE_BLOCK>;
    for (var s = 0u; s < n; s = s + 1u) {
        bits[s] = 0u;
        counts[s] = 0u;
        let t = first + vec2<u32>(s % TILE_BLOCK, s / TILE_BLOCK);
        if (all(t < last) && boxes[s].lo.w <= boxes[s].hi.w && list.count != 0u) {
            let origin = t * TILE_SIZE;
            pbs[s] = padded_box(boxes[s]);
            bits[s] = span_bits(block_span, cluster_span(origin, min(origin + vec2<u32>(TILE_SIZE), size), pbs[s]));
        }
    }
    // A list from one cluster wrote no masks: every light is in bit 0's list.
    let one = block_span.span.x * block_span.span.y * block_span.span.z == 1u;
    // Loop iterations: each light's tile tests, then its writes.
    var fallback = !reserve(g, list.count * (n + 1u));
    var total = 0u;
    if (!fallback) {
        for (var i = 0u; i < list.count; i = i + 1u) {
            let l = tile_indices_out[list.offset + i];
            var held = 1u;
            if (!one) {
                held = tile_indices_out[built.masks + i];
            }
            let bound = light_bounds[l];
            let spot = HAS_SPOT && lights[l].kind == LIGHT_SPOT;
            var apex = vec3<f32>(0.0);
            var axis = vec3<f32>(0.0);
            var cos_o = 0.0;
            if (spot) {
                apex = lights[l].position;
                axis = lights[l].direction;
                cos_o = lights[l].cos_outer;
            }
            var keep = 0u;
            for (var s = 0u; s < n; s = s + 1u) {
                let pb = pbs[s];
                if ((held & bits[s]) != 0u && sphere_touches_box(bound, pb.lo, pb.hi)
                    && (!spot || cone_touches_sphere(apex, axis, cos_o, pb.c, pb.r))) {
                    keep = keep | (1u << s);
                    counts[s] = counts[s] + 1u;
                }
            }
            tile_indices_out[built.masks + i] = keep;
            total = total + countOneBits(keep);
        }
        fallback = !reserve(g, list.count + total);
    }
    var out = 0u;
    if (!fallback && total != 0u) {
        out = atomicAdd(&tile_alloc[0], total);
        fallback = out + total > atomicLoad(&tile_alloc[1]);
    }
    var cursor: array<u32, TILE_BLOCK * TILE_BLOCK>;
    var at = out;
    for (var s = 0u; s < n; s = s + 1u) {
        cursor[s] = at;
        at = at + counts[s];
    }
    if (!fallback) {
        for (var i = 0u; i < list.count; i = i + 1u) {
            var keep = tile_indices_out[built.masks + i];
            if (keep == 0u) {
                continue;
            }
            let l = tile_indices_out[list.offset + i];
            loop {
                let s = firstTrailingBit(keep);
                tile_indices_out[cursor[s]] = l;
                cursor[s] = cursor[s] + 1u;
                keep = keep & (keep - 1u);
                if (keep == 0u) {
                    break;
                }
            }
        }
    }
    for (var s = 0u; s < n; s = s + 1u) {
        let t = first + vec2<u32>(s % TILE_BLOCK, s / TILE_BLOCK);
        if (!all(t < last)) {
            continue;
        }
        var range = GpuCluster(0u, 0u);
        if (boxes[s].lo.w <= boxes[s].hi.w && list.count != 0u) {
            if (fallback) {
                range = GpuCluster(0u, TILE_FALLBACK);
            } else {
                range = GpuCluster(cursor[s] - counts[s], counts[s]);
            }
        }
        tile_ranges_out[t.y * tiles.x + t.x] = range;
    }
}
