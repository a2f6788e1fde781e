//! The LAMMPS twin of a bed: a data file written from a prepared `State`, `lmp` run on one of
//! the inputs in benches/lammps/ (the same contact law, container and drive), and its thermo
//! series of K read back, so that the report can put both codes' K(f) side by side.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{anyhow, bail, Context, Result};

use crate::render::scene::{Frame, Owner};
use crate::scenario::Scene;
use crate::state::State;

/// The LAMMPS binary: `$LMP` where set, else `lmp`; None where it does not run.
pub fn binary() -> Option<String> {
    let b = std::env::var("LMP").unwrap_or_else(|_| "lmp".into());
    let ok = Command::new(&b).arg("-h").output().map(|o| o.status.success()).unwrap_or(false);
    ok.then_some(b)
}

/// One LAMMPS atom (SI): its type (from 1), position, velocity, spin, radius and mass.
pub struct Atom {
    pub ty: usize,
    pub x_m: [f64; 3],
    pub v_m_s: [f64; 3],
    pub w_rad_s: [f64; 3],
    pub radius_m: f64,
    pub mass_kg: f64,
}

/// The grains of a state, typed by material (material index + 1).
pub fn grain_atoms(st: &State) -> Vec<Atom> {
    st.grains
        .iter()
        .map(|g| Atom {
            ty: g.material + 1,
            x_m: g.x_m,
            v_m_s: g.v_m_s,
            w_rad_s: g.w_rad_s,
            radius_m: g.radius_m,
            mass_kg: g.mass_kg,
        })
        .collect()
}

/// The grains, then each body's members placed as the engine places them (type: one past the
/// grains' largest, plus the body's index; mass: the body's shared by its members, which
/// `fix rigid` replaces by the body's own mass and inertia from its infile).
pub fn scene_atoms(scene: &Scene, st: &State, origin: &str) -> Result<Vec<Atom>> {
    let mut atoms = grain_atoms(st);
    let first = atoms.iter().map(|a| a.ty).max().unwrap_or(0) + 1;
    let frame = Frame::from_state(scene, st, origin)?;
    for b in frame.balls.iter() {
        if let Owner::Body(bi) = b.owner {
            let body = &scene.bodies[bi];
            atoms.push(Atom {
                ty: first + bi,
                x_m: b.x_m,
                v_m_s: b.v_m_s,
                w_rad_s: b.w_rad_s,
                radius_m: b.radius_m,
                mass_kg: body.mass_kg / body.members.len() as f64,
            });
        }
    }
    Ok(atoms)
}

/// A LAMMPS data file (`atom_style sphere`: id type diameter density x y z, then velocities
/// and spins) holding `atoms` in the box lo..hi (m), ids from 1 in order. Density is
/// m / (4/3 pi r^3), so LAMMPS's per-atom mass is the atom's. Tangential histories are not
/// carried (a data file has none): LAMMPS starts every contact at zero history.
pub fn data_file(atoms: &[Atom], lo: [f64; 3], hi: [f64; 3]) -> Result<String> {
    let types = atoms.iter().map(|a| a.ty).max().unwrap_or(1);
    let mut s = format!(
        "LAMMPS data file (atom_style sphere) from a vibrodem state, SI units\n\n{} atoms\n{types} atom types\n\n\
         {:?} {:?} xlo xhi\n{:?} {:?} ylo yhi\n{:?} {:?} zlo zhi\n\nAtoms # sphere\n\n",
        atoms.len(),
        lo[0],
        hi[0],
        lo[1],
        hi[1],
        lo[2],
        hi[2]
    );
    for (k, a) in atoms.iter().enumerate() {
        if (0..3).any(|d| !(a.x_m[d] >= lo[d] && a.x_m[d] < hi[d])) {
            bail!("atom {} at {:?} m lies outside the LAMMPS box {lo:?}..{hi:?} m", k + 1, a.x_m);
        }
        let dens = a.mass_kg / (4.0 / 3.0 * std::f64::consts::PI * a.radius_m.powi(3));
        let x = a.x_m;
        let _ = writeln!(s, "{} {} {:?} {dens:?} {:?} {:?} {:?}", k + 1, a.ty, 2.0 * a.radius_m, x[0], x[1], x[2]);
    }
    s.push_str("\nVelocities\n\n");
    for (k, a) in atoms.iter().enumerate() {
        let (v, w) = (a.v_m_s, a.w_rad_s);
        let _ = writeln!(s, "{} {:?} {:?} {:?} {:?} {:?} {:?}", k + 1, v[0], v[1], v[2], w[0], w[1], w[2]);
    }
    Ok(s)
}

/// The `fix rigid` infile (benches/lammps/vane2600.in, lid2600.in) of the body whose members are the atoms
/// of type `ty`: body `bi`'s mass and I_zz from the scenario, the inertia tensor's shape from its
/// members (point masses about their centre, scaled so that I_zz is the scenario's), at rest;
/// and the members' sum of x^2 + y^2 (m^2), which spreads a torque over them as tangential forces.
pub fn rigid_infile(scene: &Scene, atoms: &[Atom], ty: usize, bi: usize) -> Result<(String, f64)> {
    let (line, sr2) = rigid_body_line(scene, atoms, ty, bi, 1)?;
    Ok((format!("1\n{line}"), sr2))
}

/// One body's line of a `fix rigid` infile (body id `id`, from 1), as `rigid_infile` describes,
/// and its members' sum of x^2 + y^2 (m^2). A file of several bodies is their count, then their
/// lines (benches/lammps/lid_vane2600.in).
pub fn rigid_body_line(scene: &Scene, atoms: &[Atom], ty: usize, bi: usize, id: usize) -> Result<(String, f64)> {
    let b = scene.bodies.get(bi).ok_or_else(|| anyhow!("no body {bi} in the scenario"))?;
    let mem: Vec<[f64; 3]> = atoms.iter().filter(|a| a.ty == ty).map(|a| a.x_m).collect();
    if mem.is_empty() {
        bail!("no atoms of type {ty}: body {bi} has no members in the data");
    }
    let n = mem.len() as f64;
    let c: [f64; 3] = [0, 1, 2].map(|a| mem.iter().map(|p| p[a]).sum::<f64>() / n);
    let mut t = [[0.0; 3]; 3];
    for p in &mem {
        let d = [0, 1, 2].map(|a| p[a] - c[a]);
        let r2 = d.iter().map(|x| x * x).sum::<f64>();
        for a in 0..3 {
            for k in 0..3 {
                t[a][k] += (if a == k { r2 } else { 0.0 }) - d[a] * d[k];
            }
        }
    }
    // a body that does not turn (the lid: dof z, no inertia in the scenario) gets its members'
    // own tensor as point masses; `fix rigid` needs one, though no torque acts on it
    let s = if b.inertia_kg_m2 > 0.0 { b.inertia_kg_m2 / t[2][2] } else { b.mass_kg / n };
    let t = t.map(|row| row.map(|v| v * s));
    let text = format!(
        "{id} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} 0 0 0 0 0 0 0 0 0\n",
        b.mass_kg, c[0], c[1], c[2], t[0][0], t[1][1], t[2][2], t[0][1], t[0][2], t[1][2]
    );
    Ok((text, mem.iter().map(|p| p[0] * p[0] + p[1] * p[1]).sum()))
}

/// One thermo row of the inputs in benches/lammps/: K and K_rot of the grains (J), and the
/// vane's angular velocity where the input reports it (`v_omega`, rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thermo {
    pub step: u64,
    pub k_j: f64,
    pub k_rot_j: f64,
    pub omega_rad_s: Option<f64>,
    /// the lid's height (`v_zlid`, m), where the input reports it
    pub z_lid_m: Option<f64>,
    /// new grain-floor contacts since the row before (`v_nfloor`), where the input counts them
    pub new_floor: Option<f64>,
}

/// One LAMMPS run: its thermo rows and the loop's wall time.
pub struct Run {
    pub rows: Vec<Thermo>,
    pub loop_s: f64,
    pub atoms: usize,
    pub steps: u64,
    pub log: PathBuf,
}

/// Runs `lmp -in input -var k v ... -log log` on one rank and reads its thermo block, whose
/// header is `Step Time c_K c_Krot ...` (benches/lammps/*.in).
pub fn run(lmp: &str, input: &Path, vars: &[(&str, String)], log: &Path) -> Result<Run> {
    let mut cmd = Command::new(lmp);
    cmd.arg("-in").arg(input).arg("-log").arg(log).arg("-screen").arg("none").env("OMP_NUM_THREADS", "1");
    for (k, v) in vars {
        cmd.arg("-var").arg(k).arg(v);
    }
    let out = cmd.output().with_context(|| format!("cannot start LAMMPS `{lmp}`"))?;
    let text = std::fs::read_to_string(log).unwrap_or_default();
    if !out.status.success() {
        let last = text.lines().rev().find(|l| l.contains("ERROR")).unwrap_or("(no ERROR line)");
        bail!("LAMMPS failed on {} ({}): {last}; log {}", input.display(), out.status, log.display());
    }
    parse_log(&text)
        .map(|(rows, loop_s, atoms, steps)| Run { rows, loop_s, atoms, steps, log: log.into() })
        .with_context(|| format!("reading the LAMMPS log {}", log.display()))
}

/// The run a finished log of `steps` steps holds, so that a resumed comparison does not rerun
/// it; None where the log is missing, unfinished or of another length.
pub fn finished_log(log: &Path, steps: u64) -> Option<Run> {
    let text = std::fs::read_to_string(log).ok()?;
    let (rows, loop_s, atoms, n) = parse_log(&text).ok()?;
    (n == steps).then(|| Run { rows, loop_s, atoms, steps: n, log: log.into() })
}

/// Runs `job(i)` for i in 0..n, `workers` at a time (LAMMPS runs one rank each), and returns the
/// first error once all have stopped: a failed run does not stop the others, whose results stay.
pub fn run_parallel(n: usize, workers: usize, job: impl Fn(usize) -> Result<()> + Sync) -> Result<()> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let errors = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers.min(n) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n {
                    break;
                }
                if let Err(e) = job(i) {
                    errors.lock().unwrap().push(e);
                }
            });
        }
    });
    match errors.into_inner().unwrap().into_iter().next() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

type Parsed = (Vec<Thermo>, f64, usize, u64);

/// The last thermo block of a log and its "Loop time of T on P procs for N steps with A atoms".
pub fn parse_log(text: &str) -> Result<Parsed> {
    let mut cols: Option<Vec<&str>> = None;
    let mut rows = Vec::new();
    let mut done = None;
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.len() >= 2 && w[0] == "Step" && w[1] == "Time" {
            cols = Some(w);
            rows.clear();
        } else if line.starts_with("Loop time of") {
            let num = |i: usize| w.get(i).ok_or_else(|| anyhow!("short Loop time line: {line}"));
            done = Some((num(3)?.parse::<f64>()?, num(8)?.parse::<u64>()?, num(11)?.parse::<usize>()?));
            cols = None;
        } else if let Some(c) = &cols {
            if w.len() == c.len() {
                let at = |name: &str| c.iter().position(|x| *x == name).and_then(|i| w[i].parse::<f64>().ok());
                if let (Some(st), Some(k), Some(kr)) = (at("Step"), at("c_K"), at("c_Krot")) {
                    rows.push(Thermo {
                        step: st as u64,
                        k_j: k,
                        k_rot_j: kr,
                        omega_rad_s: at("v_omega"),
                        z_lid_m: at("v_zlid"),
                        new_floor: at("v_nfloor"),
                    });
                }
            }
        }
    }
    let (loop_s, steps, atoms) = done.ok_or_else(|| anyhow!("no `Loop time` line: the run did not finish"))?;
    if rows.is_empty() {
        bail!("no thermo rows with columns Step, c_K and c_Krot");
    }
    if rows.iter().any(|r| !(r.k_j.is_finite() && r.k_rot_j.is_finite() && r.omega_rad_s.is_none_or(f64::is_finite))) {
        bail!("LAMMPS reports a non-finite K: the run went unstable");
    }
    Ok((rows, loop_s, atoms, steps))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thermo_block_and_its_loop_line_are_read() {
        let log = "units si\nStep Time c_K c_Krot Atoms \n0 0 1e-5 2e-6 3\n370 0.000999 2.5e-5 3e-6 3\n\
                   Loop time of 1.5 on 1 procs for 370 steps with 3 atoms\n";
        let (rows, s, atoms, steps) = parse_log(log).unwrap();
        let t = |step, k_j, k_rot_j| Thermo { step, k_j, k_rot_j, omega_rad_s: None, z_lid_m: None, new_floor: None };
        assert_eq!(rows, vec![t(0, 1e-5, 2e-6), t(370, 2.5e-5, 3e-6)]);
        let vane = "Step Time c_K c_Krot v_omega\n0 0 1 1 0\n370 1e-3 1 1 2.5\n\
                    Loop time of 1 on 1 procs for 370 steps with 3 atoms\n";
        assert_eq!(parse_log(vane).unwrap().0[1].omega_rad_s, Some(2.5));
        let lid = "Step Time c_K c_Krot v_zlid v_nfloor\n0 0 1 1 0.033 0\n370 1e-3 1 1 0.034 12\n\
                   Loop time of 1 on 1 procs for 370 steps with 3 atoms\n";
        let r = parse_log(lid).unwrap().0;
        assert_eq!((r[1].z_lid_m, r[1].new_floor, r[1].omega_rad_s), (Some(0.034), Some(12.0), None));
        assert_eq!((s, atoms, steps), (1.5, 3, 370));
        assert!(parse_log("Step Time c_K c_Krot Atoms\n0 0 1 1 3\n").is_err(), "an unfinished run is an error");
        assert!(parse_log(
            "Step Time c_K c_Krot Atoms\n0 0 nan 1 3\nLoop time of 1 on 1 procs for 1 steps with 3 atoms\n"
        )
        .is_err());
    }
}
