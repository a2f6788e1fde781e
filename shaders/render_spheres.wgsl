// Spheres as impostors: one camera-facing quad per sphere (instanced), the fragment shader
// finds the sphere's surface under the pixel, shades it (Lambert with the light at the camera,
// plus ambient) and writes that surface's depth, so that spheres that overlap or intersect hide
// each other where their surfaces do. Orthographic camera; lengths in m.

struct Camera {
    // screen axes and the viewing direction (into the scene), world frame; w unused
    right: vec4<f32>,
    up: vec4<f32>,
    fwd: vec4<f32>,
    // x: px per m, y, z: the view coordinates (m) at the drawing area's centre, w: its width (px)
    map: vec4<f32>,
    // x, y: image size (px); z, w: near and far depth along fwd (m)
    size: vec4<f32>,
    // x: line half-width (px), y: ambient fraction
    style: vec4<f32>,
}

@group(0) @binding(0) var<uniform> cam: Camera;

// world position -> clip position (z in [0, 1] between near and far)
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
    // the quad's coordinates in sphere radii
    @location(0) uv: vec2<f32>,
    @location(1) color: vec3<f32>,
    // x: depth of the centre, y: the radius in depth units
    @location(2) depth: vec2<f32>,
}

@vertex
fn vs_sphere(@builtin(vertex_index) v: u32, @location(0) center_r: vec4<f32>, @location(1) color: vec4<f32>) -> VOut {
    // triangle strip: (-1,-1), (1,-1), (-1,1), (1,1)
    let uv = vec2<f32>(f32(v & 1u) * 2.0 - 1.0, f32(v >> 1u) * 2.0 - 1.0);
    let r = center_r.w;
    let c = to_clip(center_r.xyz);
    var o: VOut;
    o.pos = to_clip(center_r.xyz + r * (uv.x * cam.right.xyz + uv.y * cam.up.xyz));
    o.uv = uv;
    o.color = color.rgb;
    o.depth = vec2<f32>(c.z, r / (cam.size.w - cam.size.z));
    return o;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_sphere(i: VOut) -> FOut {
    let d2 = dot(i.uv, i.uv);
    if d2 > 1.0 {
        discard;
    }
    // the surface's normal has this component towards the camera (= the light)
    let nz = sqrt(1.0 - d2);
    let ambient = cam.style.y;
    var o: FOut;
    o.color = vec4<f32>(i.color * (ambient + (1.0 - ambient) * nz), 1.0);
    o.depth = i.depth.x - i.depth.y * nz;
    return o;
}
