//! Runs the header-free numerics of shaders/numerics.wgsl alone on the adapter, over inputs the
//! host chooses, and compares them with f64 (or exact) answers: what a GPU's arithmetic does to
//! them (sqrt, sin/cos, comparisons) is measured on the adapter itself, not assumed.

use anyhow::{anyhow, Result};
use wgpu::util::DeviceExt;

use super::Rows;
use crate::gpu::Gpu;
use crate::sim::wgsl;

/// Runs `body` (WGSL statements that read `inp[IN * i ..]` and write `outp[OUT * i ..]` for
/// invocation i) over `n` invocations with numerics.wgsl in scope; returns `outp`.
fn run(gpu: &Gpu, body: &str, inp: &[u32], n: usize, per_out: usize) -> Result<Vec<u32>> {
    let src = format!(
        "{}\n@group(0) @binding(0) var<storage, read> inp: array<u32>;\n\
         @group(0) @binding(1) var<storage, read_write> outp: array<u32>;\n\
         @compute @workgroup_size(64) fn probe(@builtin(global_invocation_id) gid: vec3<u32>) {{\n\
         let i = gid.x;\n if (i >= {n}u) {{ return; }}\n{body}\n}}\n",
        wgsl::NUMERICS
    );
    let dev = &gpu.device;
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("probe"),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let pipe = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("probe"),
        layout: None,
        module: &module,
        entry_point: Some("probe"),
        compilation_options: Default::default(),
        cache: None,
    });
    let inb = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("probe in"),
        contents: bytemuck::cast_slice(inp),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_bytes = (n * per_out * 4).max(4) as u64;
    let outb = gpu.storage_zeroed("probe out", out_bytes);
    let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &pipe.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: inb.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: outb.as_entire_binding() },
        ],
    });
    let mut enc = dev.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipe);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups((n as u32).div_ceil(64), 1, 1);
    }
    gpu.queue.submit(Some(enc.finish()));
    gpu.check("the numerics probe")?;
    let out = gpu.read(&[(&outb, 0, (n * per_out * 4) as u64)])?;
    let words: Vec<u32> = bytemuck::pod_collect_to_vec(&out[0]);
    if words.len() != n * per_out {
        return Err(anyhow!("probe returned {} words, expected {}", words.len(), n * per_out));
    }
    Ok(words)
}

/// Angles (units of 2^-32 turn) that a sine must get right: the quarter turns and the
/// reduction's boundaries at 1/8 turn, each with its neighbours, then a deterministic spread.
fn angles() -> Vec<u32> {
    let mut v = Vec::new();
    for q in 0..8u32 {
        let a = q.wrapping_mul(1 << 29);
        for d in [-2i64, -1, 0, 1, 2] {
            v.push((a as i64 + d).rem_euclid(1 << 32) as u32);
        }
    }
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    while v.len() < 4096 {
        h = h.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        v.push((h >> 32) as u32);
    }
    v
}

/// sincos_turns (numerics.wgsl) against f64, and the driver's sin and cos of the same angle
/// written as the kernels wrote it before (2 pi times the f32 turn in [0, 1)), for comparison.
pub fn trigonometry(gpu: &Gpu, rows: &mut Rows) -> Result<()> {
    let a = angles();
    let fracs = [0.0f32, 1.1e-10, -1.1e-10];
    let mut inp = Vec::new();
    for (k, &u) in a.iter().enumerate() {
        inp.push(u);
        inp.push(fracs[k % 3].to_bits());
    }
    let body = "let sc = sincos_turns(inp[2u * i], bitcast<f32>(inp[2u * i + 1u]));\n\
                let ph = 6.283185307179586 * (f32(inp[2u * i]) * 2.3283064365386963e-10 + bitcast<f32>(inp[2u * i + 1u]));\n\
                outp[4u * i] = bitcast<u32>(sc.x); outp[4u * i + 1u] = bitcast<u32>(sc.y);\n\
                outp[4u * i + 2u] = bitcast<u32>(sin(ph)); outp[4u * i + 3u] = bitcast<u32>(cos(ph));";
    let out = run(gpu, body, &inp, a.len(), 4)?;
    let (mut ours, mut driver) = (0.0f64, 0.0f64);
    for (k, &u) in a.iter().enumerate() {
        let t = u as f64 / 4_294_967_296.0 + fracs[k % 3] as f64;
        let x = std::f64::consts::TAU * t;
        let (s, c) = (x.sin(), x.cos());
        let f = |w: u32| f32::from_bits(out[4 * k + w as usize]) as f64;
        ours = ours.max((f(0) - s).abs()).max((f(1) - c).abs());
        driver = driver.max((f(2) - s).abs()).max((f(3) - c).abs());
    }
    // two ulps of 1 (2.4e-7): the polynomial's truncation (< 3e-9), the remainder's rounding to
    // f32 (< 5e-8 rad) and the result's own rounding (< 6e-8)
    rows.below("trigonometry", "sincos_turns vs f64, largest error over 4096 angles", ours, 2.4e-7);
    rows.info(
        "trigonometry",
        "the driver's sin/cos of 2 pi x (f32 turn) on the same angles (what the kernels no longer use)",
        format!("{driver:.2e}"),
    );
    Ok(())
}

/// pair_overlap: a grazing pair's overlap is never below 0 and its Hertz factor is finite,
/// whatever sqrt returns; and how often this adapter's sqrt rounds a distance past the contact
/// distance for squared distances just inside it.
pub fn grazing(gpu: &Gpu, rows: &mut Rows) -> Result<()> {
    // radii sums near the paper's (4 mm) and a spread of others; for each, dist one and two ulps
    // above rsum (what an inexact sqrt may return for dd < rsum^2), and dd one to four ulps
    // below rsum^2 in f32, whose sqrt the adapter computes itself
    let mut inp = Vec::new();
    let mut h = 0x2545_f491_4f6c_dd1du64;
    let n = 2048;
    for _ in 0..n {
        h = h.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let rsum = 1e-4f32 * (1.0 + 99.0 * ((h >> 40) as f32 / (1u64 << 24) as f32));
        let up = ((h >> 8) & 1) as u32 + 1;
        inp.push(rsum.to_bits());
        inp.push(rsum.to_bits() + up);
        let rs2 = rsum * rsum;
        inp.push(rs2.to_bits() - 1 - ((h >> 12) & 3) as u32);
    }
    let body = "let rsum = bitcast<f32>(inp[3u * i]);\n\
                let above = pair_overlap(rsum, bitcast<f32>(inp[3u * i + 1u]));\n\
                let dist = sqrt(bitcast<f32>(inp[3u * i + 2u]));\n\
                let own = pair_overlap(rsum, dist);\n\
                let p = sqrt(0.5 * rsum * above) + sqrt(0.5 * rsum * own);\n\
                outp[4u * i] = bitcast<u32>(above); outp[4u * i + 1u] = bitcast<u32>(own);\n\
                outp[4u * i + 2u] = bitcast<u32>(p); outp[4u * i + 3u] = select(0u, 1u, dist > rsum);";
    let out = run(gpu, body, &inp, n, 4)?;
    let f = |k: usize, w: usize| f32::from_bits(out[4 * k + w]);
    let bad = (0..n).filter(|&k| !(f(k, 0) == 0.0 && f(k, 1) >= 0.0 && f(k, 2).is_finite())).count();
    let past = (0..n).filter(|&k| out[4 * k + 3] == 1).count();
    rows.count(
        "grazing",
        "grazing pairs (dist 1-2 ulps past rsum, or sqrt of dd just under rsum^2) with a negative overlap or a non-finite Hertz factor",
        bad,
        0,
    );
    rows.info("grazing", "this adapter's sqrt put dist past rsum for dd < rsum^2 (of 2048)", past.to_string());
    Ok(())
}

/// finite3 (numerics.wgsl) tells finite from non-finite by the bits, for the values that fast
/// math gets wrong: NaNs of either sign and payload, infinities, the largest finite, subnormals.
pub fn non_finite(gpu: &Gpu, rows: &mut Rows) -> Result<()> {
    let vals: [u32; 12] = [
        0,
        0x8000_0000,
        1.0f32.to_bits(),
        f32::MAX.to_bits(),
        (-f32::MAX).to_bits(),
        1, // smallest subnormal
        f32::INFINITY.to_bits(),
        f32::NEG_INFINITY.to_bits(),
        0x7fc0_0000, // quiet NaN
        0xffc0_0000,
        0x7f80_0001, // signalling NaN pattern
        0x7fff_ffff,
    ];
    let body = "let x = bitcast<f32>(inp[i]);\n\
                outp[3u * i] = select(0u, 1u, finite3(vec3<f32>(x, 0.0, 0.0)));\n\
                outp[3u * i + 1u] = select(0u, 1u, finite3(vec3<f32>(1.0, x, 2.0)));\n\
                outp[3u * i + 2u] = select(0u, 1u, finite3(vec3<f32>(-3.0, 0.5, x)));";
    let out = run(gpu, body, &vals, vals.len(), 3)?;
    let wrong = vals
        .iter()
        .enumerate()
        .filter(|(k, &v)| (0..3).any(|c| (out[3 * k + c] == 1) != f32::from_bits(v).is_finite()))
        .count();
    rows.count("non-finite", "values finite3 classified wrongly (NaNs, infinities, extremes; 3 lanes each)", wrong, 0);
    Ok(())
}
