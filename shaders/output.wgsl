// Lantern's output pass: writes the linear HDR frame into a display view.
//
// One fullscreen triangle; each fragment loads the HDR texel at the same pixel
// (no filtering, no scaling). Pixels Lantern did not cover (alpha 0, or outside
// the HDR target) are discarded, so the view keeps what its load op left there
// (the game's own content, or the clear colour). Covered pixels get the tone
// mapping of `params.tone` and, when the view's format is not an sRGB format
// but an 8/10-bit unorm one, the sRGB transfer function (`params.encode_srgb`).
// `ToneMapping::apply` in plugin/src/settings.rs is the CPU twin of `tone_map`.

struct OutputParams {
    // 0: none (clamp), 1: ACES fitted, 2: AgX.
    tone: u32,
    // 1: apply the sRGB transfer function here (linear unorm target).
    encode_srgb: u32,
    // 1: clamp to [0, 1] (unorm and sRGB targets); 0: float target, written as is after tone mapping.
    clamp_output: u32,
    _pad: u32,
}

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: OutputParams;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // (-1,-1), (3,-1), (-1,3): one triangle covering the viewport.
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

// Non-finite and negative channels count as 0.
fn sanitize(c: vec3<f32>) -> vec3<f32> {
    let finite = abs(c) <= vec3<f32>(3.4e38);
    return select(vec3<f32>(0.0), max(c, vec3<f32>(0.0)), finite);
}

fn aces_fitted(c: vec3<f32>) -> vec3<f32> {
    let v = vec3<f32>(
        dot(vec3<f32>(0.59719, 0.35458, 0.04823), c),
        dot(vec3<f32>(0.07600, 0.90834, 0.01566), c),
        dot(vec3<f32>(0.02840, 0.13383, 0.83777), c),
    );
    let a = v * (v + 0.0245786) - 0.000090537;
    let b = v * (0.983729 * v + 0.4329510) + 0.238081;
    let f = a / b;
    let o = vec3<f32>(
        dot(vec3<f32>(1.60475, -0.53108, -0.07367), f),
        dot(vec3<f32>(-0.10208, 1.10813, -0.00605), f),
        dot(vec3<f32>(-0.00327, -0.07276, 1.07602), f),
    );
    return clamp(o, vec3<f32>(0.0), vec3<f32>(1.0));
}

fn agx(c: vec3<f32>) -> vec3<f32> {
    let inset = mat3x3<f32>(
        0.842479062253094, 0.0423282422610123, 0.0423756549057051,
        0.0784335999999992, 0.878468636469772, 0.0784336,
        0.0792237451477643, 0.0791661274605434, 0.879142973793104,
    );
    let outset = mat3x3<f32>(
        1.19687900512017, -0.0528968517574562, -0.0529716355144438,
        -0.0980208811401368, 1.15190312990417, -0.0980434501171241,
        -0.0990297440797205, -0.0989611768448433, 1.15107367264116,
    );
    let min_ev = -12.47393;
    let max_ev = 4.026069;
    let v = clamp(log2(max(inset * c, vec3<f32>(1e-10))), vec3<f32>(min_ev), vec3<f32>(max_ev));
    let x = (v - min_ev) / (max_ev - min_ev);
    let x2 = x * x;
    let x4 = x2 * x2;
    let curve = 15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232;
    let display = max(outset * curve, vec3<f32>(0.0));
    return min(pow(display, vec3<f32>(2.2)), vec3<f32>(1.0));
}

fn tone_map(c: vec3<f32>) -> vec3<f32> {
    switch params.tone {
        case 1u: {
            return aces_fitted(c);
        }
        case 2u: {
            return agx(c);
        }
        default: {
            if params.clamp_output == 1u {
                return min(c, vec3<f32>(1.0));
            }
            return c;
        }
    }
}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let lo = 12.92 * c;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_output(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dims = textureDimensions(hdr);
    let p = vec2<u32>(frag.xy);
    if p.x >= dims.x || p.y >= dims.y {
        discard;
    }
    let texel = textureLoad(hdr, p, 0);
    if !(texel.a > 0.0) {
        discard;
    }
    var rgb = tone_map(sanitize(texel.rgb));
    if params.clamp_output == 1u {
        rgb = clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    if params.encode_srgb == 1u {
        rgb = srgb_encode(rgb);
    }
    return vec4<f32>(rgb, 1.0);
}
