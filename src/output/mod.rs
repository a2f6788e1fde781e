//! Result file formats: the sampled series (CSV) and LAMMPS text dumps; export of states
//! (export.rs). Files are written atomically (crate::files).

pub mod export;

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

/// What every frame of a dump shares: the box and the spheres' ids and molecule ids.
pub struct DumpLayout<'a> {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub ids: &'a [u64],
    /// 0 for a free grain, b + 1 for a member of body b
    pub mols: &'a [u64],
}

/// The per-atom columns of a dump, named as OVITO maps them to its own properties.
pub const DUMP_COLUMNS: &str = "id type mol x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz radius mass";

/// Appends one LAMMPS text-dump frame (OVITO and ParaView read it). `props` are (radius, mass,
/// material) per sphere; types are written 1-based.
pub fn dump_frame(
    out: &mut String,
    step: u64,
    t_s: f64,
    layout: &DumpLayout,
    st: &[GrainState],
    props: &[(f64, f64, usize)],
) {
    use std::fmt::Write as _;
    let DumpLayout { lo, hi, ids, mols } = *layout;
    let _ = writeln!(out, "ITEM: TIMESTEP\n{step}\nITEM: TIME\n{t_s}\nITEM: NUMBER OF ATOMS\n{}", st.len());
    let _ = writeln!(out, "ITEM: BOX BOUNDS ff ff ff");
    for a in 0..3 {
        let _ = writeln!(out, "{} {}", lo[a], hi[a]);
    }
    let _ = writeln!(out, "ITEM: ATOMS {DUMP_COLUMNS}");
    for (k, g) in st.iter().enumerate() {
        let (r, m, ty) = props[k];
        let v = |a: [f64; 3]| format!("{} {} {}", a[0], a[1], a[2]);
        let _ = writeln!(
            out,
            "{} {} {} {} {} {} {} {} {} {}",
            ids[k],
            ty + 1,
            mols[k],
            v(g.x_m),
            v(g.v_m_s),
            v(g.w_rad_s),
            v(g.f_n),
            v(g.tau_n_m),
            r,
            m
        );
    }
}
