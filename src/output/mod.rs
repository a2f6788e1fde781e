//! Result files: written to a temporary name and renamed into place, so an aborted run
//! never leaves a half-written file.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::observe::Sample;
use crate::sim::GrainState;

/// Writes `bytes` to `path` atomically (temp file in the same folder, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_path(path);
    {
        let mut f = std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_all().ok();
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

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

/// Appends one LAMMPS text-dump frame (OVITO/ParaView read it). `types` are 1-based material
/// indices.
pub fn dump_frame(out: &mut String, step: u64, lo: [f64; 3], hi: [f64; 3], ids: &[u64], types: &[usize], radii: &[f64], st: &[GrainState]) {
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
            ids[k], types[k] + 1, g.x_m[0], g.x_m[1], g.x_m[2], g.v_m_s[0], g.v_m_s[1], g.v_m_s[2],
            g.w_rad_s[0], g.w_rad_s[1], g.w_rad_s[2], g.f_n[0], g.f_n[1], g.f_n[2], radii[k]
        );
    }
}
