//! What a partner load costs on the adapter: a storage-buffer load against a texel fetch, each
//! a vec4 per lane at a scattered index (as the contact pass reads its partners), plus the
//! index load and the stores. The reason the contact pass reads partners from textures
//! (src/sim/mirror.rs). `cargo bench --bench loads` (VIBRODEM_ADAPTER picks the adapter).
//! Each kernel does K = 8 loads per invocation over N invocations; the table gives the wall
//! time per load and lane, nothing subtracted (the `*_only` rows are the floor). Kernels:
//!   idx_only    partner index from a buffer, nothing else     hash_only   index computed
//!   ssbo        index and partner vec4 from buffers           hash_ssbo   computed index, buffer
//!   texl        index from a buffer, partner from a texture   hash_tex    computed index, texture
//!                                                             hash_rtex   the same from a
//!                                                             read-only storage texture (no
//!                                                             mip level: how the kernels read)
//!   ntex_tex    index and partner from textures               own_ssbo    contiguous vec4, buffer
//!   store_ssbo  vec4 stores to a buffer                       store_tex   to a storage texture
//!   priv_arr    computed index; the even ones kept in an indexed private array at the running
//!               count, then summed from it (the contact pass's old list of touching partners;
//!               a store and a load per kept value, about half of K)
//!   cold_none   one own load and a store          cold_if     the same plus K loads in an `if`
//!   cold_loop   the same K loads in a loop        that no invocation takes / zero-trip loop
//!               (what code that no lane runs still costs: a SIMD CPU adapter runs it under an
//!               empty mask; the reason the list build is a kernel of its own)
//!   own_tex     contiguous vec4, sampled texture  own_rw      the same from a read-write
//!                                                             storage texture (how a kernel
//!                                                             reads back what it writes)
//!   rmw_rw      load and store of one texel of a read-write storage texture
//!   rmw_h3      load and store of a 3-word record in a buffer (a tangential history)
use std::time::Instant;
use wgpu::util::DeviceExt;

const N: u32 = 41600;
const K: u32 = 8;

/// A 2-D texture of `size` texels, filled with `data` (whole rows) when given; its view.
fn texture(
    gpu: &vibrodem::gpu::Gpu,
    size: [u32; 2],
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    data: Option<&[u8]>,
) -> wgpu::TextureView {
    let extent = wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 };
    let tex = gpu.texture_2d("loads", size, format, usage);
    if let Some(d) = data {
        let row = d.len() as u32 / size[1];
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            d,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(size[1]) },
            extent,
        );
    }
    tex.create_view(&Default::default())
}

fn main() {
    let gpu = vibrodem::gpu::Gpu::new(None).unwrap();
    println!("{}", gpu.describe());
    let dev = &gpu.device;
    let mut nbr = vec![0u32; (N * K) as usize];
    let mut h = 12345u64;
    for g in 0..N {
        for k in 0..K {
            h = h.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let off = ((h >> 33) % 129) as i64 - 64;
            nbr[(g * K + k) as usize] = ((g as i64 + off).rem_euclid(N as i64)) as u32;
        }
    }
    let pos: Vec<[f32; 4]> = (0..N).map(|i| [i as f32, 1.0, 2.0, 3.0]).collect();
    let nbr_b = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&nbr),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let pos_b = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&pos),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_b = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: N as u64 * 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let w = 4096u32;
    let hgt = N.div_ceil(w);
    let sampled = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
    let mut padded = pos.clone();
    padded.resize((w * hgt) as usize, [0.0; 4]);
    let view = texture(&gpu, [w, hgt], wgpu::TextureFormat::Rgba32Float, sampled, Some(bytemuck::cast_slice(&padded)));
    // the same data behind a storage binding, read with the storage-image path (no level)
    let storage_read = wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_DST;
    let rview =
        texture(&gpu, [w, hgt], wgpu::TextureFormat::Rgba32Float, storage_read, Some(bytemuck::cast_slice(&padded)));
    let sview = texture(&gpu, [w, hgt], wgpu::TextureFormat::Rgba32Float, wgpu::TextureUsages::STORAGE_BINDING, None);
    let rwview = texture(
        &gpu,
        [w, (N * K).div_ceil(w)],
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureUsages::STORAGE_BINDING,
        None,
    );
    let h3_b = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: (N * K) as u64 * 12,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let nh = (N * K).div_ceil(w);
    let mut np = nbr.clone();
    np.resize((w * nh) as usize, 0);
    let nview = texture(&gpu, [w, nh], wgpu::TextureFormat::R32Uint, sampled, Some(bytemuck::cast_slice(&np)));
    let src = format!(
        r#"
@group(0) @binding(0) var<storage, read> nbr: array<u32>;
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var tex: texture_2d<f32>;
@group(0) @binding(3) var<storage, read_write> outb: array<vec4<f32>>;
@group(0) @binding(4) var stex: texture_storage_2d<rgba32float, write>;
@group(0) @binding(5) var ntex: texture_2d<u32>;
@group(0) @binding(6) var rwtex: texture_storage_2d<rgba32float, read_write>;
@group(0) @binding(7) var<storage, read_write> h3: array<array<u32, 3>>;
@group(0) @binding(8) var rtex: texture_storage_2d<rgba32float, read>;
const N: u32 = {N}u;
const K: u32 = {K}u;
fn hidx(g: u32, k: u32) -> u32 {{ return (g + ((g * 2654435761u + k * 40503u) >> 26u)) % N; }}
@compute @workgroup_size(64) fn idx_only(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = nbr[g * K + k]; s += vec4<f32>(f32(j)); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn ssbo(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = nbr[g * K + k]; s += pos[j]; }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn texl(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = nbr[g * K + k]; s += textureLoad(tex, vec2<u32>(j & 4095u, j >> 12u), 0); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn hash_only(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = hidx(g, k); s += vec4<f32>(f32(j)); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn hash_ssbo(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = hidx(g, k); s += pos[j]; }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn hash_tex(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = hidx(g, k); s += textureLoad(tex, vec2<u32>(j & 4095u, j >> 12u), 0); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn hash_rtex(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = hidx(g, k); s += textureLoad(rtex, vec2<u32>(j & 4095u, j >> 12u)); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn own_ssbo(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ s += pos[(g + k * 64u) % N]; }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn ntex_tex(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let q = g * K + k; let j = textureLoad(ntex, vec2<u32>(q & 4095u, q >> 12u), 0).x; s += textureLoad(tex, vec2<u32>(j & 4095u, j >> 12u), 0); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn priv_arr(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var a: array<vec4<f32>, 32>;
  var n = 0u;
  for (var k = 0u; k < K; k++) {{ let j = hidx(g, k); if ((j & 1u) == 0u) {{ a[n] = vec4<f32>(f32(j)); n += 1u; }} }}
  var s = vec4<f32>(0.0);
  for (var t = 0u; t < n; t++) {{ s += a[t]; }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn cold_none(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  outb[g] = vec4<f32>(pos[g].y);
}}
@compute @workgroup_size(64) fn cold_if(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(pos[g].y);
  if (s.x < 0.0) {{
    s += pos[hidx(g, 0u)]; s += pos[hidx(g, 1u)]; s += pos[hidx(g, 2u)]; s += pos[hidx(g, 3u)];
    s += pos[hidx(g, 4u)]; s += pos[hidx(g, 5u)]; s += pos[hidx(g, 6u)]; s += pos[hidx(g, 7u)];
  }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn cold_loop(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(pos[g].y);
  let n0 = u32(s.x) - 1u;
  for (var k = 0u; k < n0; k++) {{
    s += pos[hidx(g, 0u)]; s += pos[hidx(g, 1u)]; s += pos[hidx(g, 2u)]; s += pos[hidx(g, 3u)];
    s += pos[hidx(g, 4u)]; s += pos[hidx(g, 5u)]; s += pos[hidx(g, 6u)]; s += pos[hidx(g, 7u)];
  }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn store_ssbo(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  for (var k = 0u; k < K; k++) {{ outb[(g + k * 64u) % N] = vec4<f32>(f32(k)); }}
}}
@compute @workgroup_size(64) fn store_tex(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  for (var k = 0u; k < K; k++) {{ let j = (g + k * 64u) % N; textureStore(stex, vec2<u32>(j & 4095u, j >> 12u), vec4<f32>(f32(k))); }}
}}
@compute @workgroup_size(64) fn own_tex(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = (g + k * 64u) % N; s += textureLoad(tex, vec2<u32>(j & 4095u, j >> 12u), 0); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn own_rw(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  var s = vec4<f32>(0.0);
  for (var k = 0u; k < K; k++) {{ let j = (g + k * 64u) % N; s += textureLoad(rwtex, vec2<u32>(j & 4095u, j >> 12u)); }}
  outb[g] = s;
}}
@compute @workgroup_size(64) fn rmw_rw(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  for (var k = 0u; k < K; k++) {{ let j = g * K + k; let c = vec2<u32>(j & 4095u, j >> 12u); textureStore(rwtex, c, textureLoad(rwtex, c) + vec4<f32>(1.0)); }}
}}
@compute @workgroup_size(64) fn rmw_h3(@builtin(global_invocation_id) gid: vec3<u32>) {{
  let g = gid.x; if (g >= N) {{ return; }}
  for (var k = 0u; k < K; k++) {{ let j = g * K + k; let h = h3[j]; h3[j] = array<u32, 3>(h[0] + 1u, h[1], h[2]); }}
}}
"#
    );
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    println!("{:12} {:>14} {:>22}", "kernel", "us/dispatch", "ns per load and lane");
    let reps = 200;
    for round in 0..2 {
        for entry in [
            "idx_only",
            "ssbo",
            "texl",
            "hash_only",
            "hash_ssbo",
            "hash_tex",
            "hash_rtex",
            "own_ssbo",
            "ntex_tex",
            "store_ssbo",
            "store_tex",
            "priv_arr",
            "cold_none",
            "cold_if",
            "cold_loop",
            "own_tex",
            "own_rw",
            "rmw_rw",
            "rmw_h3",
        ] {
            let p = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: None,
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
            let bgl = p.get_bind_group_layout(0);
            let mut entries = vec![];
            // auto layouts only include used bindings
            let uses: &[u32] = match entry {
                "idx_only" => &[0, 3],
                "ssbo" => &[0, 1, 3],
                "texl" => &[0, 2, 3],
                "hash_only" | "priv_arr" => &[3],
                "hash_ssbo" | "own_ssbo" | "cold_none" | "cold_if" | "cold_loop" => &[1, 3],
                "hash_tex" => &[2, 3],
                "hash_rtex" => &[3, 8],
                "ntex_tex" => &[2, 3, 5],
                "store_ssbo" => &[3],
                "store_tex" => &[4],
                "own_tex" => &[2, 3],
                "own_rw" => &[3, 6],
                "rmw_rw" => &[6],
                "rmw_h3" => &[7],
                _ => unreachable!(),
            };
            for &b in uses {
                let res = match b {
                    0 => nbr_b.as_entire_binding(),
                    1 => pos_b.as_entire_binding(),
                    2 => wgpu::BindingResource::TextureView(&view),
                    4 => wgpu::BindingResource::TextureView(&sview),
                    5 => wgpu::BindingResource::TextureView(&nview),
                    6 => wgpu::BindingResource::TextureView(&rwview),
                    7 => h3_b.as_entire_binding(),
                    8 => wgpu::BindingResource::TextureView(&rview),
                    _ => out_b.as_entire_binding(),
                };
                entries.push(wgpu::BindGroupEntry { binding: b, resource: res });
            }
            let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &bgl, entries: &entries });
            let run = |n: u32| {
                let mut enc = dev.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_pipeline(&p);
                    pass.set_bind_group(0, &bg, &[]);
                    for _ in 0..n {
                        pass.dispatch_workgroups(N.div_ceil(64), 1, 1);
                    }
                }
                gpu.queue.submit(Some(enc.finish()));
                dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            };
            run(2);
            let t = Instant::now();
            run(reps);
            let dt = t.elapsed().as_secs_f64() / reps as f64;
            if round == 1 {
                println!("{:12} {:>14.1} {:>22.2}", entry, dt * 1e6, dt * 1e9 / (N * K) as f64);
            }
        }
    }
}
