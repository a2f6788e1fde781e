// Line segments (the container's outline) as screen-space quads of a fixed width in pixels,
// depth-tested against the spheres. Orthographic camera; lengths in m. The camera block is the
// one of render_spheres.wgsl (same bind group layout).

struct Camera {
    right: vec4<f32>,
    up: vec4<f32>,
    fwd: vec4<f32>,
    map: vec4<f32>,
    size: vec4<f32>,
    style: vec4<f32>,
}

@group(0) @binding(0) var<uniform> cam: Camera;

fn to_clip(p: vec3<f32>) -> vec4<f32> {
    let sx = dot(p, cam.right.xyz) - cam.map.y;
    let sy = dot(p, cam.up.xyz) - cam.map.z;
    let px = 0.5 * cam.map.w + sx * cam.map.x;
    let py = 0.5 * cam.size.y - sy * cam.map.x;
    let d = (dot(p, cam.fwd.xyz) - cam.size.z) / (cam.size.w - cam.size.z);
    return vec4<f32>(2.0 * px / cam.size.x - 1.0, 1.0 - 2.0 * py / cam.size.y, d, 1.0);
}

struct VOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec3<f32>,
}

@vertex
fn vs_line(@builtin(vertex_index) v: u32, @location(0) a: vec4<f32>, @location(1) b: vec4<f32>, @location(2) color: vec4<f32>) -> VOut {
    let ca = to_clip(a.xyz);
    let cb = to_clip(b.xyz);
    // the segment's direction and normal in pixels
    let px = 0.5 * cam.size.xy;
    var dir = (cb.xy - ca.xy) * px;
    if dot(dir, dir) < 1e-12 {
        dir = vec2<f32>(1.0, 0.0);
    }
    dir = normalize(dir);
    let n = vec2<f32>(-dir.y, dir.x);
    // strip: a-, a+, b-, b+, extended by half a width past each end (joined corners)
    let end = select(ca, cb, (v >> 1u) == 1u);
    let side = f32(v & 1u) * 2.0 - 1.0;
    let along = f32(v >> 1u) * 2.0 - 1.0;
    let off = (side * n + along * dir) * cam.style.x / px;
    var o: VOut;
    o.pos = vec4<f32>(end.xy + off, end.z, 1.0);
    o.color = color.rgb;
    return o;
}

@fragment
fn fs_line(i: VOut) -> @location(0) vec4<f32> {
    return vec4<f32>(i.color, 1.0);
}
