// Two pipelines share these globals: lit flat triangles, and wide lines expanded in screen space
// (wgpu has no line width).

struct Globals {
    view_proj: mat4x4<f32>,
    // Target size in pixels (xy); zw unused.
    viewport: vec4<f32>,
    // Direction towards the light (xyz, unit).
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct Out {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_mesh(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
) -> Out {
    var o: Out;
    o.pos = g.view_proj * vec4<f32>(position, 1.0);
    // Two-sided: the absolute cosine, so a face's winding never darkens it.
    let k = 0.6 + 0.4 * abs(dot(normal, g.light.xyz));
    o.color = vec4<f32>(color.rgb * k, color.a);
    return o;
}

@vertex
fn vs_line(
    @location(0) a: vec3<f32>,
    @location(1) b: vec3<f32>,
    @location(2) color: vec4<f32>,
    // width (px), side (−1 or 1), end (0 at a, 1 at b)
    @location(3) params: vec3<f32>,
) -> Out {
    var ca = g.view_proj * vec4<f32>(a, 1.0);
    var cb = g.view_proj * vec4<f32>(b, 1.0);
    // Clip the segment to the near plane (clip z ≥ 0) before projecting, so that a line running
    // behind the camera does not flip across the screen.
    if (ca.z < 0.0 && cb.z < 0.0) {
        var o: Out;
        o.pos = vec4<f32>(0.0, 0.0, -1.0, 1.0);
        o.color = color;
        return o;
    }
    if (ca.z < 0.0) {
        ca = mix(ca, cb, ca.z / (ca.z - cb.z));
    } else if (cb.z < 0.0) {
        cb = mix(cb, ca, cb.z / (cb.z - ca.z));
    }
    let half_vp = 0.5 * g.viewport.xy;
    let sa = ca.xy / ca.w * half_vp;
    let sb = cb.xy / cb.w * half_vp;
    var dir = sb - sa;
    let len = length(dir);
    if (len > 1e-6) {
        dir = dir / len;
    } else {
        dir = vec2<f32>(1.0, 0.0);
    }
    let normal = vec2<f32>(-dir.y, dir.x);
    let half_w = 0.5 * params.x;
    // Square caps: half a width past each end, so consecutive segments join without notches.
    let off_px = normal * params.y * half_w + dir * (params.z * 2.0 - 1.0) * half_w;
    let c = mix(ca, cb, params.z);
    var o: Out;
    o.pos = vec4<f32>(c.xy + off_px / half_vp * c.w, c.z, c.w);
    o.color = color;
    return o;
}

@fragment
fn fs_main(i: Out) -> @location(0) vec4<f32> {
    return i.color;
}
