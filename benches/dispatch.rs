//! What a dispatch costs on the adapter before any work: the floor under every pass of the
//! step. `cargo bench --bench dispatch` (VIBRODEM_ADAPTER picks the adapter). One compute pass
//! of 400 dispatches of 41 workgroups of 64 (the 2600-grain beds), each invocation adding 1 to
//! one float; the table gives the wall time per dispatch. Rows:
//!   same        one pipeline and bind group, set once
//!   alternate   two such pipelines in turn, each dispatch setting its pipeline, bind group
//!               and immediates (as the step does)
//!   wide        the same with 12 read-only storage textures and 4 buffers bound to each
//!               (as many as the contact pass binds), the work the same
//!   indirect0   indirect dispatches of zero workgroups, alternating (the list build on the
//!               steps that do not build)
//!   empty       dispatches of zero workgroups direct, alternating
use std::time::Instant;
use wgpu::util::DeviceExt;

const N: u32 = 2600;
const TEX: u32 = 12;
const BUFS: u32 = 4;

fn main() {
    let gpu = vibrodem::gpu::Gpu::new(None).unwrap();
    println!("{}", gpu.describe());
    let dev = &gpu.device;
    let out = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: N as u64 * 4,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let zero_args = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&[0u32, 1, 1]),
        usage: wgpu::BufferUsages::INDIRECT,
    });
    let extra: Vec<wgpu::Buffer> = (0..BUFS)
        .map(|_| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: None,
                contents: bytemuck::cast_slice(&vec![0.0f32; N as usize]),
                usage: wgpu::BufferUsages::STORAGE,
            })
        })
        .collect();
    let usage = wgpu::TextureUsages::STORAGE_BINDING;
    let views: Vec<wgpu::TextureView> = (0..TEX)
        .map(|_| {
            gpu.texture_2d("dispatch", [64, N.div_ceil(64)], wgpu::TextureFormat::Rgba32Float, usage)
                .create_view(&Default::default())
        })
        .collect();
    // the wide kernels read every extra binding in a branch no invocation takes (so that the
    // layout holds them), which on a SIMD CPU adapter still runs under an empty mask
    let mut wide_decl = String::new();
    let mut wide_use = String::new();
    for t in 0..TEX {
        wide_decl += &format!("@group(0) @binding({}) var t{t}: texture_storage_2d<rgba32float, read>;\n", t + 1);
        wide_use += &format!("s += textureLoad(t{t}, vec2<u32>(0u)).x; ");
    }
    for b in 0..BUFS {
        wide_decl += &format!("@group(0) @binding({}) var<storage, read> b{b}: array<f32>;\n", TEX + 1 + b);
        wide_use += &format!("s += b{b}[0]; ");
    }
    let src = format!(
        r#"
@group(0) @binding(0) var<storage, read_write> outb: array<f32>;
{wide_decl}
@compute @workgroup_size(64) fn tiny_a(@builtin(global_invocation_id) gid: vec3<u32>) {{
  if (gid.x < {N}u) {{ outb[gid.x] += 1.0; }}
}}
@compute @workgroup_size(64) fn tiny_b(@builtin(global_invocation_id) gid: vec3<u32>) {{
  if (gid.x < {N}u) {{ outb[gid.x] += 2.0; }}
}}
@compute @workgroup_size(256) fn big_a(@builtin(global_invocation_id) gid: vec3<u32>) {{
  if (gid.x < {N}u) {{ outb[gid.x] += 1.0; }}
}}
@compute @workgroup_size(256) fn big_b(@builtin(global_invocation_id) gid: vec3<u32>) {{
  if (gid.x < {N}u) {{ outb[gid.x] += 2.0; }}
}}
@compute @workgroup_size(64) fn wide_a(@builtin(global_invocation_id) gid: vec3<u32>) {{
  var s = 1.0;
  if (gid.x == 0xffffffffu) {{ {wide_use} }}
  if (gid.x < {N}u) {{ outb[gid.x] += s; }}
}}
@compute @workgroup_size(64) fn wide_b(@builtin(global_invocation_id) gid: vec3<u32>) {{
  var s = 2.0;
  if (gid.x == 0xffffffffu) {{ {wide_use} }}
  if (gid.x < {N}u) {{ outb[gid.x] += s; }}
}}
"#
    );
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let kernel = |entry: &str, wide: bool| {
        let p = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: None,
            layout: None,
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: out.as_entire_binding() }];
        if wide {
            for (t, v) in views.iter().enumerate() {
                entries.push(wgpu::BindGroupEntry {
                    binding: t as u32 + 1,
                    resource: wgpu::BindingResource::TextureView(v),
                });
            }
            for (b, buf) in extra.iter().enumerate() {
                entries.push(wgpu::BindGroupEntry { binding: TEX + 1 + b as u32, resource: buf.as_entire_binding() });
            }
        }
        let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &p.get_bind_group_layout(0),
            entries: &entries,
        });
        (p, bg)
    };
    let tiny = [kernel("tiny_a", false), kernel("tiny_b", false)];
    let wide = [kernel("wide_a", true), kernel("wide_b", true)];
    let big = [kernel("big_a", false), kernel("big_b", false)];
    let args41 = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&[N.div_ceil(64), 1, 1]),
        usage: wgpu::BufferUsages::INDIRECT,
    });
    let groups = N.div_ceil(64);
    #[derive(Clone, Copy)]
    enum How {
        Same,
        Alternate,
        Indirect0,
        Indirect,
        Empty,
        One,
        Big,
    }
    let run = |ks: &[(wgpu::ComputePipeline, wgpu::BindGroup); 2], how: How, n: u32| {
        let mut enc = dev.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&ks[0].0);
            pass.set_bind_group(0, &ks[0].1, &[]);
            for i in 0..n {
                let k = &ks[(i % 2) as usize];
                if !matches!(how, How::Same) {
                    pass.set_pipeline(&k.0);
                    pass.set_bind_group(0, &k.1, &[]);
                }
                match how {
                    How::Same | How::Alternate => pass.dispatch_workgroups(groups, 1, 1),
                    How::Indirect0 => pass.dispatch_workgroups_indirect(&zero_args, 0),
                    How::Indirect => pass.dispatch_workgroups_indirect(&args41, 0),
                    How::Empty => pass.dispatch_workgroups(0, 1, 1),
                    How::One => pass.dispatch_workgroups(1, 1, 1),
                    How::Big => pass.dispatch_workgroups(N.div_ceil(256), 1, 1),
                }
            }
        }
        gpu.queue.submit(Some(enc.finish()));
        dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    };
    let reps = 400;
    println!("{:12} {:>14}", "dispatches", "us/dispatch");
    for round in 0..3 {
        for (name, ks, how) in [
            ("same", &tiny, How::Same),
            ("alternate", &tiny, How::Alternate),
            ("wide", &wide, How::Alternate),
            ("indirect0", &wide, How::Indirect0),
            ("empty", &wide, How::Empty),
            ("indirect", &tiny, How::Indirect),
            ("one", &tiny, How::One),
            ("wg256", &big, How::Big),
        ] {
            run(ks, how, 4);
            let t = Instant::now();
            run(ks, how, reps);
            let dt = t.elapsed().as_secs_f64() / reps as f64;
            if round == 2 {
                println!("{:12} {:>14.1}", name, dt * 1e6);
            }
        }
    }
}
