// The mesh, lit from one direction, textured by the checker where its UVs are valid; with a highlight,
// highlighted faces are tinted orange and the rest dimmed.

struct Uniforms {
    mvp: mat4x4<f32>,
    // x: textured, y: highlight on, z: the target is sRGB (write linear colours so they look as on a
    // non-sRGB target), w: unused
    flags: vec4<f32>,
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
