//! `vibrodem export`: a state's grains as a particle CSV (what `particles.file` reads back), a
//! LAMMPS dump frame, or a VTU file for ParaView.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use crate::scenario::insert::CSV_HEADER;
use crate::state::State;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Csv,
    Lammps,
    Vtu,
    /// A LAMMPS data file (`read_data`, atom_style sphere); with --scenario, bodies' members too
    LammpsData,
}

pub fn csv(st: &State) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for g in &st.grains {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            g.id,
            st.materials[g.material],
            g.x_m[0],
            g.x_m[1],
            g.x_m[2],
            g.v_m_s[0],
            g.v_m_s[1],
            g.v_m_s[2],
            g.w_rad_s[0],
            g.w_rad_s[1],
            g.w_rad_s[2],
            g.radius_m,
            g.mass_kg
        );
    }
    s
}

pub fn lammps(st: &State) -> String {
    let (lo, hi) = bounds(st);
    let mut s = format!(
        "ITEM: TIMESTEP\n0\nITEM: TIME\n0\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n",
        st.grains.len()
    );
    for a in 0..3 {
        let _ = writeln!(s, "{} {}", lo[a], hi[a]);
    }
    let _ = writeln!(s, "ITEM: ATOMS id type mol x y z vx vy vz omegax omegay omegaz radius mass");
    for g in &st.grains {
        let _ = writeln!(
            s,
            "{} {} 0 {} {} {} {} {} {} {} {} {} {} {}",
            g.id,
            g.material + 1,
            g.x_m[0],
            g.x_m[1],
            g.x_m[2],
            g.v_m_s[0],
            g.v_m_s[1],
            g.v_m_s[2],
            g.w_rad_s[0],
            g.w_rad_s[1],
            g.w_rad_s[2],
            g.radius_m,
            g.mass_kg
        );
    }
    s
}

/// VTK XML unstructured grid of vertex cells, one per grain, with the grains' data.
pub fn vtu(st: &State) -> String {
    let n = st.grains.len();
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    let vec3 = |s: &mut String, name: &str, f: &dyn Fn(&crate::scenario::Particle) -> [f64; 3]| {
        let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">");
        for g in &st.grains {
            let v = f(g);
            let _ = writeln!(s, "{} {} {}", v[0], v[1], v[2]);
        }
        s.push_str("</DataArray>\n");
    };
    s.push_str("<Points>\n");
    vec3(&mut s, "position_m", &|g| g.x_m);
    s.push_str("</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(s, "{k} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(s, "{} ", k + 1);
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    s.push_str(&"1 ".repeat(n));
    s.push_str("\n</DataArray>\n</Cells>\n<PointData Scalars=\"radius_m\" Vectors=\"velocity_m_s\">\n");
    vec3(&mut s, "velocity_m_s", &|g| g.v_m_s);
    vec3(&mut s, "omega_rad_s", &|g| g.w_rad_s);
    let scalar = |s: &mut String, name: &str, ty: &str, f: &dyn Fn(&crate::scenario::Particle) -> String| {
        let _ = writeln!(s, "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">");
        for g in &st.grains {
            let _ = write!(s, "{} ", f(g));
        }
        s.push_str("\n</DataArray>\n");
    };
    scalar(&mut s, "radius_m", "Float64", &|g| g.radius_m.to_string());
    scalar(&mut s, "mass_kg", "Float64", &|g| g.mass_kg.to_string());
    scalar(&mut s, "id", "Int64", &|g| g.id.to_string());
    scalar(&mut s, "type", "Int32", &|g| (g.material + 1).to_string());
    s.push_str("</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

fn bounds(st: &State) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for g in &st.grains {
        for a in 0..3 {
            lo[a] = lo[a].min(g.x_m[a] - g.radius_m);
            hi[a] = hi[a].max(g.x_m[a] + g.radius_m);
        }
    }
    (lo, hi)
}

pub fn export(st: &State, format: Format, out: &Path) -> Result<()> {
    let text = match format {
        Format::Csv => csv(st),
        Format::Lammps => lammps(st),
        Format::Vtu => vtu(st),
        // written by `lammps::data_file`, which needs the scenario's domain and bodies
        Format::LammpsData => anyhow::bail!("export: a LAMMPS data file is written by lammps::data_file"),
    };
    crate::files::write_atomic(out, text.as_bytes())
}
