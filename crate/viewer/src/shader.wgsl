// The mesh, lit from one direction, textured by the checker where its UVs are valid; with a highlight,
// highlighted faces are tinted orange and the rest dimmed. The layout's seams on top: screen-space quads
// along the edges (vs_seam / fs_seam), a little closer to the camera than the faces.

struct Uniforms {
    mvp: mat4x4<f32>,
    // x: textured, y: highlight on, z: the target is sRGB (write linear colours so they look as on a
    // non-sRGB target), w: unused
    flags: vec4<f32>,
    // xyz: the camera's position; w: how far seams move towards it, as a fraction of their distance
    eye: vec4<f32>,
    // xy: the viewport in pixels; z: half a seam line's width in pixels; w: unused
    view: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var checker: texture_2d<f32>;
@group(0) @binding(2) var checker_sampler: sampler;

struct VertexIn {
    @location(0) pos: vec3<f32>,
    @location(1) nrm: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // x: highlighted, y: the uv is valid
    @location(3) extra: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) nrm: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) extra: vec2<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = u.mvp * vec4<f32>(v.pos, 1.0);
    o.nrm = v.nrm;
    o.uv = v.uv;
    o.extra = v.extra;
    return o;
}

@fragment
fn fs_main(i: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = i.nrm;
    let len = length(n);
    n = select(vec3<f32>(0.0, 1.0, 0.0), n / len, len > 1e-12);
    if (!front) {
        n = -n;
    }
    let light = 0.35 + 0.65 * max(dot(n, normalize(vec3<f32>(0.4, 0.8, 0.6))), 0.0);
    // sampled unconditionally: texture sampling must stay in uniform control flow
    let texel = textureSample(checker, checker_sampler, i.uv).rgb;
    var base = vec3<f32>(0.75);
    if (u.flags.x > 0.5 && i.extra.y > 0.5) {
        base = texel;
    }
    if (u.flags.y > 0.5) {
        if (i.extra.x > 0.5) {
            base = mix(base, vec3<f32>(1.0, 0.55, 0.1), 0.45);
        } else {
            base = base * 0.3 + 0.45;
        }
    }
    var c = base * light;
    if (u.flags.z > 0.5) {
        c = pow(c, vec3<f32>(2.2));
    }
    return vec4<f32>(c, 1.0);
}

// The seams' colour: a magenta that reads on the checker's greys, the highlight's orange and the dimmed rest.
const SEAM_COLOUR = vec3<f32>(0.93, 0.05, 0.62);

// One seam segment per instance, drawn as a quad of two triangles (six vertices).
struct SeamIn {
    @builtin(vertex_index) corner: u32,
    @location(0) a: vec3<f32>,
    @location(1) b: vec3<f32>,
};

@vertex
fn vs_seam(s: SeamIn) -> @builtin(position) vec4<f32> {
    // the quad's corners in order: (end, side) = (a, -) (b, -) (b, +) (a, -) (b, +) (a, +)
    let end = f32((0x16u >> s.corner) & 1u);
    let side = f32((0x34u >> s.corner) & 1u) * 2.0 - 1.0;
    // moved along the ray to the eye: the same pixels, nearer, so the faces through the edge do not hide it
    let a = mix(s.a, u.eye.xyz, u.eye.w);
    let b = mix(s.b, u.eye.xyz, u.eye.w);
    let ca = u.mvp * vec4<f32>(a, 1.0);
    let cb = u.mvp * vec4<f32>(b, 1.0);
    if (ca.w <= 1e-6 || cb.w <= 1e-6) {
        // an end behind the camera: nothing (outside the depth range, clipped)
        return vec4<f32>(0.0, 0.0, -2.0, 1.0);
    }
    let half_view = u.view.xy * 0.5;
    let d = cb.xy / cb.w * half_view - ca.xy / ca.w * half_view;
    let len = length(d);
    let along = select(vec2<f32>(1.0, 0.0), d / len, len > 1e-6);
    let across = vec2<f32>(-along.y, along.x);
    // widened across the segment and stretched past its ends by half the width, so joints close
    let offset = (across * side + along * (end * 2.0 - 1.0)) * u.view.z;
    var c = mix(ca, cb, end);
    c = vec4<f32>(c.xy + offset / half_view * c.w, c.zw);
    return c;
}

@fragment
fn fs_seam() -> @location(0) vec4<f32> {
    var c = SEAM_COLOUR;
    if (u.flags.z > 0.5) {
        c = pow(c, vec3<f32>(2.2));
    }
    return vec4<f32>(c, 1.0);
}
