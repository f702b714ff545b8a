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
    // The kept point and spot lights that reach outside the view (in light_indices).
    outside_offset: u32,
    outside_count: u32,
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

// The contribution of one light at P (unit N, unit V). Camera-relative space.
fn light_terms(light: GpuLight, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> LightTerms {
    var l = -light.direction;
    var factor = 1.0;
    if (light.kind != LIGHT_DIRECTIONAL) {
        let to_light = light.position - p;
        let d2 = dot(to_light, to_light);
        let d = sqrt(d2);
        l = select(n, to_light / d, d >= MIN_LIGHT_DIST);
        let x = d * light.inv_range;
        let x2 = x * x;
        let window = clamp(1.0 - x2 * x2, 0.0, 1.0);
        factor = window / max(d2, MIN_DIST_SQ);
        if (HAS_SPOT && light.kind == LIGHT_SPOT) {
            let cd = dot(light.direction, -l);
            let t = clamp((cd - light.cos_outer) * light.inv_cone_span, 0.0, 1.0);
            factor = factor * t * t;
        }
    }
    let ndl_raw = dot(n, l);
    let ndl = max(ndl_raw, 0.0);
    let c = obj.k_d * light.diffuse * ndl;
    var s = vec3<f32>(0.0);
    if (HAS_SPECULAR && ndl_raw > 0.0) {
        // R = reflect(-L, N) = 2 (N.L) N - L. Never the lecture's min(0, R.E).
        let r = 2.0 * ndl_raw * n - l;
        let rv = min(dot(r, v), 1.0);
        if (rv > 0.0) {
            s = obj.k_s * light.specular * pow(rv, obj.shininess);
        }
    }
    return LightTerms(factor, c, s);
}

fn light_contribution(light: GpuLight, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let t = light_terms(light, p, n, v, obj);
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
            c = c + light_contribution(lights[i], p, n, v, obj);
        }
    }
    return c;
}

fn cluster_index(frag_xy: vec2<f32>, p: vec3<f32>) -> u32 {
    let g = frame.grid;
    let tile = min(vec2<u32>(frag_xy / frame.viewport * vec2<f32>(g.xy)), g.xy - vec2<u32>(1u));
    let depth = dot(p, frame.camera_forward);
    var slice = 0u;
    if (frame.orthographic != 0u) {
        // Linear slices from the near plane (first_slice_depth holds near).
        let k = floor((depth - frame.first_slice_depth) * frame.slice_scale);
        slice = min(u32(max(k, 0.0)), g.z - 1u);
    } else if (depth >= frame.first_slice_depth && g.z > 1u) {
        let k = 1.0 + floor(log(depth / frame.first_slice_depth) * frame.slice_scale);
        slice = min(u32(max(k, 0.0)), g.z - 1u);
    }
    return (slice * g.y + tile.y) * g.x + tile.x;
}

// Per-pixel: directional lights, then the cluster's list only.
fn shade_clustered(frag_xy: vec2<f32>, p: vec3<f32>, n: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let v = view_vector(p, n);
    var c = obj.k_a * frame.ambient + directional_lights(p, n, v, obj);
    if (HAS_POINT || HAS_SPOT) {
        let cluster = clusters[cluster_index(frag_xy, p)];
        for (var j = 0u; j < cluster.count; j = j + 1u) {
            c = c + light_contribution(lights[light_indices[cluster.offset + j]], p, n, v, obj);
        }
    }
    return c;
}

// For vertices outside the view, where no cluster applies: the outside list,
// every kept light whose bound reaches outside the view (the others add
// nothing there).
fn shade_outside(p: vec3<f32>, n: vec3<f32>, obj: GpuObject) -> vec3<f32> {
    let v = view_vector(p, n);
    var c = obj.k_a * frame.ambient + directional_lights(p, n, v, obj);
    if (HAS_POINT || HAS_SPOT) {
        for (var j = 0u; j < frame.outside_count; j = j + 1u) {
            c = c + light_contribution(lights[light_indices[frame.outside_offset + j]], p, n, v, obj);
        }
    }
    return c;
}

// Per-vertex with a texture: (ambient + diffuse, specular), summed separately.
struct SplitColor {
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

fn add_split(acc: SplitColor, light: GpuLight, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, obj: GpuObject) -> SplitColor {
    let t = light_terms(light, p, n, v, obj);
    return SplitColor(acc.diffuse + t.factor * t.diffuse, acc.specular + t.factor * t.specular);
}

// As shade_clustered (inside the view) or shade_outside (outside), with the two parts apart.
fn shade_split(frag_xy: vec2<f32>, inside: bool, p: vec3<f32>, n: vec3<f32>, obj: GpuObject) -> SplitColor {
    let v = view_vector(p, n);
    var acc = SplitColor(obj.k_a * frame.ambient, vec3<f32>(0.0));
    if (HAS_DIRECTIONAL) {
        for (var i = 0u; i < frame.directional_count; i = i + 1u) {
            acc = add_split(acc, lights[i], p, n, v, obj);
        }
    }
    if (HAS_POINT || HAS_SPOT) {
        if (inside) {
            let cluster = clusters[cluster_index(frag_xy, p)];
            for (var j = 0u; j < cluster.count; j = j + 1u) {
                acc = add_split(acc, lights[light_indices[cluster.offset + j]], p, n, v, obj);
            }
        } else {
            for (var j = 0u; j < frame.outside_count; j = j + 1u) {
                acc = add_split(acc, lights[light_indices[frame.outside_offset + j]], p, n, v, obj);
            }
        }
    }
    return acc;
}

struct PixelVarying {
    @builtin(position) clip: vec4<f32>,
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

@vertex
fn vs_vertex(in: VertexIn) -> VertexVarying {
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
fn vertex_color(in: VertexVarying, albedo: vec3<f32>) -> vec3<f32> {
    if (HAS_TEXTURE) {
        return in.color * albedo + in.specular;
    }
    return in.color;
}

@fragment
fn fs_vertex(in: VertexVarying) -> @location(0) vec4<f32> {
    return vec4<f32>(vertex_color(in, base_color(in.uv)), 1.0);
}

@fragment
fn fs_vertex_aov(in: VertexVarying) -> AovOut {
    let albedo = base_color(in.uv);
    let id = f32(objects[in.instance].object_id + 1u);
    return AovOut(
        vec4<f32>(vertex_color(in, albedo), 1.0),
        vec4<f32>(in.world, id),
        vec4<f32>(normalize(in.normal), 1.0),
        vec4<f32>(albedo, 1.0),
    );
}
