//! Result file formats: the sampled series (CSV) and LAMMPS text dumps. Files are written
//! atomically (crate::files).

use crate::observe::Sample;
use crate::sim::GrainState;

/// series.csv: one row per sample and replica. Numbers are written with Rust's shortest
/// round-trip format, so the file is bitwise reproducible for identical runs.
pub fn series_csv(fields: &[String], series: &[Vec<Sample>]) -> String {
    let mut s = String::from("replica,step,t_s");
    for f in fields {
        s.push(',');
        s.push_str(f);
    }
    s.push('\n');
    for (r, samples) in series.iter().enumerate() {
        for smp in samples {
            s.push_str(&format!("{r},{},{}", smp.step, smp.t_s));
            for v in &smp.values {
                s.push_str(&format!(",{v}"));
            }
            s.push('\n');
        }
    }
    s
}

/// What every frame of a dump shares: the box and the spheres' fixed attributes.
pub struct DumpLayout<'a> {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub ids: &'a [u64],
    /// material indices (0-based; written 1-based)
    pub types: &'a [usize],
    pub radii: &'a [f64],
}

/// Appends one LAMMPS text-dump frame (OVITO/ParaView read it).
pub fn dump_frame(out: &mut String, step: u64, layout: &DumpLayout, st: &[GrainState]) {
    let DumpLayout { lo, hi, ids, types, radii } = *layout;
    use std::fmt::Write as _;
    let _ = writeln!(out, "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{}", st.len());
    let _ = writeln!(out, "ITEM: BOX BOUNDS ff ff ff");
    for a in 0..3 {
        let _ = writeln!(out, "{} {}", lo[a], hi[a]);
    }
    let _ = writeln!(out, "ITEM: ATOMS id type x y z vx vy vz wx wy wz fx fy fz radius");
    for (k, g) in st.iter().enumerate() {
        let _ = writeln!(
            out,
            "{} {} {} {} {} {} {} {} {} {} {} {} {} {} {}",
            ids[k],
            types[k] + 1,
            g.x_m[0],
            g.x_m[1],
            g.x_m[2],
            g.v_m_s[0],
            g.v_m_s[1],
            g.v_m_s[2],
            g.w_rad_s[0],
            g.w_rad_s[1],
            g.w_rad_s[2],
            g.f_n[0],
            g.f_n[1],
            g.f_n[2],
            radii[k]
        );
    }
}
