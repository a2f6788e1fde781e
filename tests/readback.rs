//! The dump and every export format read back, column by column, for every sphere and at
//! several frames, against `Simulation::read_state` (issue 28 item 7). Every value is written
//! with Rust's shortest round-trip formatting, so what is read back must equal read_state's f64
//! exactly: a swapped, shifted or rounded column fails.

mod common;
use common::*;

use std::collections::HashMap;
use std::path::PathBuf;

use vibrodem::output::export;
use vibrodem::render::scene::Frame;
use vibrodem::run::{run_scene, RunOptions};
use vibrodem::sim::{GrainState, Simulation};

const DT: f64 = 2.7e-6;
const STEPS: u64 = 600;
const EVERY: u64 = 200;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrodem-readback-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Six grains with distinct velocities and spins, pressed 1 um into the floor or into each
/// other (so forces and torques are non-zero at every frame), two materials, and a lid of
/// seven 1 mm spheres resting on a grain (mol 1, its own type).
fn scene_text() -> String {
    let mut t = run_header(DT, STEPS, [0.0, 0.0, -9.81], [-0.01, -0.01, 0.0], [0.01, 0.01, 0.02]);
    t += &material("grain", K_N, 1.3e8, 2.9e6, 2.3e3, 0.5);
    t += &material("lid", 1.2e8, 1.3e8, 2.9e6, 2.3e3, 0.3);
    t += "[pairs.\"grain:lid\"]\nk_n = 8e7\nk_t = 1.3e8\ngamma_n = 2.9e6\ngamma_t = 2.3e3\nmu = 0.4\n";
    t += &box_walls([-0.01, -0.01, 0.0], [0.01, 0.01, 0.02], "grain", "grain");
    let z = GRAIN_R - 1e-6;
    for (k, x) in
        [[-0.006, -0.004], [-0.002, -0.004], [0.002, -0.004], [0.006, -0.004], [-0.003, 0.004]].iter().enumerate()
    {
        let k = k as f64;
        t += &particle([x[0], x[1], z], [0.01 * (k + 1.0), -0.003 * k, 0.0], [3.0 * k, -2.0, 5.0 - k]);
    }
    // the sixth grain sits on the floor under the lid's centre member
    t += &particle([0.004, 0.004, z], [0.0, 0.002, 0.0], [0.0, 0.0, 7.0]);
    t += "[[bodies]]\nname = \"lid\"\nkind = \"disc\"\ncenter_m = [0.004, 0.004, 0.004999]\nsphere_radius_m = 0.001\n\
          disc_radius_m = 0.0031\nmass_kg = 0.001\ndof = \"z\"\nmaterial = \"lid\"\n";
    t
}

/// Columns of a LAMMPS-style table by name: the rows of every frame.
fn dump_frames(text: &str) -> Vec<(u64, Vec<HashMap<String, f64>>)> {
    let mut out = Vec::new();
    for frame in text.split("ITEM: TIMESTEP\n").skip(1) {
        let step: u64 = frame.lines().next().unwrap().trim().parse().unwrap();
        let (head, body) = frame.split_once("ITEM: ATOMS ").unwrap();
        let n: usize = head.split("ITEM: NUMBER OF ATOMS\n").nth(1).unwrap().lines().next().unwrap().parse().unwrap();
        let mut lines = body.lines();
        let cols: Vec<String> = lines.next().unwrap().split_whitespace().map(str::to_string).collect();
        let rows: Vec<HashMap<String, f64>> = lines
            .take(n)
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                assert_eq!(v.len(), cols.len(), "row {l:?}");
                cols.iter().cloned().zip(v).collect()
            })
            .collect();
        assert_eq!(rows.len(), n, "frame at step {step}: {} rows of {n}", rows.len());
        out.push((step, rows));
    }
    out
}

fn vec_of(row: &HashMap<String, f64>, names: [&str; 3]) -> [f64; 3] {
    names.map(|n| *row.get(n).unwrap_or_else(|| panic!("no column {n}")))
}

#[test]
fn the_dump_reads_back_as_read_state_column_by_column_at_every_frame() {
    // The run's own dump (run::run_scene, --dump-every 200: frames at 0, 200, 400, 600) of a
    // scene with grains and a lid, against a Simulation of the same scene read at those steps
    // (the engine is deterministic: the same scene gives bitwise the same state). Every column
    // of DUMP_COLUMNS, for all 13 spheres: id, type (material + 1), mol (0, or 1 for the
    // lid's), x, v, omega, f, torque, radius, mass. The last frame is also read by the
    // project's own dump reader (render's Frame::from_dump).
    let s = scene(&scene_text());
    let gpu = gpu();
    let dir = tmpdir("dump");
    let opt = RunOptions {
        out_dir: dir.clone(),
        steps: Some(STEPS),
        dump_every: Some(EVERY),
        dump_name: "dump.lammpstrj".into(),
        checkpoint_every: None,
        state: None,
        progress: false,
        snapshots: None,
    };
    run_scene(gpu, &s, None, &opt).unwrap();
    let text = std::fs::read_to_string(dir.join("dump.lammpstrj")).unwrap();
    let frames = dump_frames(&text);
    assert_eq!(frames.iter().map(|f| f.0).collect::<Vec<_>>(), vec![0, 200, 400, 600]);
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let props = sim.sphere_props().unwrap().remove(0);
    let mols = sim.molecule_ids().remove(0);
    let ids: Vec<u64> = s.particles.iter().map(|p| p.id).collect();
    assert_eq!(s.n_members(), 7, "the lid: a centre sphere and a ring of six");
    let (mut checked, mut moving_f, mut moving_t) = (0, 0, 0);
    for (k, (step, rows)) in frames.iter().enumerate() {
        if k > 0 {
            sim.advance(EVERY, EVERY).unwrap();
        }
        assert_eq!(sim.step, *step);
        let st: Vec<GrainState> = sim.read_state().unwrap().remove(0);
        assert_eq!(rows.len(), st.len(), "step {step}: spheres");
        for (i, (row, g)) in rows.iter().zip(&st).enumerate() {
            let what = format!("step {step}, sphere {i}");
            if i < ids.len() {
                assert_eq!(row["id"], ids[i] as f64, "{what}: id");
            }
            assert_eq!(row["type"], (props[i].2 + 1) as f64, "{what}: type");
            assert_eq!(row["mol"], mols[i] as f64, "{what}: mol");
            assert_eq!(row["mol"], if i < 6 { 0.0 } else { 1.0 }, "{what}: mol of a grain is 0, of the lid's 1");
            assert_eq!(vec_of(row, ["x", "y", "z"]), g.x_m, "{what}: x");
            assert_eq!(vec_of(row, ["vx", "vy", "vz"]), g.v_m_s, "{what}: v");
            assert_eq!(vec_of(row, ["omegax", "omegay", "omegaz"]), g.w_rad_s, "{what}: omega");
            assert_eq!(vec_of(row, ["fx", "fy", "fz"]), g.f_n, "{what}: force");
            assert_eq!(vec_of(row, ["tqx", "tqy", "tqz"]), g.tau_n_m, "{what}: torque");
            assert_eq!(row["radius"], props[i].0, "{what}: radius");
            assert_eq!(row["mass"], props[i].1, "{what}: mass");
            moving_f += (g.f_n[0] != 0.0 && g.f_n[2] != 0.0) as usize;
            moving_t += (g.tau_n_m[0] != 0.0 && g.tau_n_m[1] != 0.0) as usize;
            checked += 1;
        }
        // the grains' radii and masses (as the GPU holds them, in f32) are the scene's
        for (i, p) in s.particles.iter().enumerate() {
            assert!((props[i].0 / p.radius_m - 1.0).abs() < 1e-7 && (props[i].1 / p.mass_kg - 1.0).abs() < 1e-7);
        }
        if k == frames.len() - 1 {
            let f = Frame::from_dump(&text, "dump.lammpstrj", Some(&s)).unwrap();
            assert_eq!(f.balls.len(), st.len());
            for (b, g) in f.balls.iter().zip(&st) {
                assert_eq!((b.x_m, b.v_m_s, b.w_rad_s), (g.x_m, g.v_m_s, g.w_rad_s), "Frame::from_dump");
            }
        }
    }
    eprintln!(
        "dump: {checked} sphere rows in {} frames equal read_state in every column; {moving_f} rows with x and z forces, \
         {moving_t} with x and y torques",
        frames.len()
    );
    // the comparison sees real values: forces and torques on most rows, every column distinct
    assert!(moving_f >= checked / 3 && moving_t >= checked / 4, "too few non-zero forces or torques to test");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_export_format_reads_back_as_read_state() {
    // The state after 300 steps (Simulation::snapshot), written as csv, lammps (a dump frame),
    // vtu and lammps-data, each read back and compared, for every grain (the csv, lammps and vtu
    // exports carry the free grains; lammps-data the lid's members too), with read_state: id,
    // type, x, v, omega, radius and mass (lammps-data: diameter and density, which give the mass
    // back to 1e-14; the members' positions and velocities, placed in f64 from the body's
    // state, within 1e-6 of read_state's f32). The csv is read back by the project's own reader
    // (particles.file's).
    let s = scene(&scene_text());
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    sim.advance(300, 300).unwrap();
    let st = sim.read_state().unwrap().remove(0);
    let state = sim.snapshot(&s, 0, "readback test").unwrap();
    let n = s.particles.len();
    assert_eq!(state.grains.len(), n);
    let dir = tmpdir("export");
    // csv, through the project's reader
    let csv = dir.join("grains.csv");
    export::export(&state, export::Format::Csv, &csv).unwrap();
    let back = vibrodem::scenario::insert::read_csv(&csv, &state.materials).unwrap();
    assert_eq!(back.len(), n);
    for (i, (p, g)) in back.iter().zip(&st).enumerate() {
        let q = &s.particles[i];
        assert_eq!(
            (p.id, p.material, p.radius_m, p.mass_kg),
            (q.id, q.material, q.radius_m, q.mass_kg),
            "csv grain {i}"
        );
        assert_eq!((p.x_m, p.v_m_s, p.w_rad_s), (g.x_m, g.v_m_s, g.w_rad_s), "csv grain {i}");
    }
    // lammps dump frame
    let frames = dump_frames(&export::lammps(&state));
    assert_eq!(frames.len(), 1);
    for (i, (row, g)) in frames[0].1.iter().zip(&st).enumerate() {
        let q = &s.particles[i];
        assert_eq!(
            (row["id"], row["type"], row["mol"]),
            (q.id as f64, (q.material + 1) as f64, 0.0),
            "lammps grain {i}"
        );
        assert_eq!(vec_of(row, ["x", "y", "z"]), g.x_m, "lammps grain {i}: x");
        assert_eq!(vec_of(row, ["vx", "vy", "vz"]), g.v_m_s, "lammps grain {i}: v");
        assert_eq!(vec_of(row, ["omegax", "omegay", "omegaz"]), g.w_rad_s, "lammps grain {i}: omega");
        assert_eq!((row["radius"], row["mass"]), (q.radius_m, q.mass_kg), "lammps grain {i}");
    }
    assert_eq!(frames[0].1.len(), n);
    // vtu: each DataArray by name
    let vtu = export::vtu(&state);
    let array = |name: &str| -> Vec<f64> {
        let at = vtu.find(&format!("Name=\"{name}\"")).unwrap_or_else(|| panic!("vtu: no {name}"));
        let body = &vtu[at..];
        let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
        body.split_whitespace().map(|x| x.parse().unwrap()).collect()
    };
    let (xs, vs, ws) = (array("position_m"), array("velocity_m_s"), array("omega_rad_s"));
    let (rs, ms, idv, ty) = (array("radius_m"), array("mass_kg"), array("id"), array("type"));
    assert_eq!((xs.len(), rs.len(), ty.len()), (3 * n, n, n));
    for (i, g) in st.iter().take(n).enumerate() {
        let q = &s.particles[i];
        assert_eq!([xs[3 * i], xs[3 * i + 1], xs[3 * i + 2]], g.x_m, "vtu grain {i}: x");
        assert_eq!([vs[3 * i], vs[3 * i + 1], vs[3 * i + 2]], g.v_m_s, "vtu grain {i}: v");
        assert_eq!([ws[3 * i], ws[3 * i + 1], ws[3 * i + 2]], g.w_rad_s, "vtu grain {i}: omega");
        assert_eq!(
            (rs[i], ms[i], idv[i], ty[i]),
            (q.radius_m, q.mass_kg, q.id as f64, (q.material + 1) as f64),
            "vtu {i}"
        );
    }
    // lammps-data (atom_style sphere: id type diameter density x y z; Velocities: id v omega),
    // grains then the lid's members (type: one past the grains' types)
    let atoms = vibrodem::lammps::scene_atoms(&s, &state, "readback").unwrap();
    let data = vibrodem::lammps::data_file(&atoms, s.domain_lo_m, s.domain_hi_m).unwrap();
    let section = |name: &str| -> Vec<Vec<f64>> {
        let body = data.split(&format!("\n{name}\n\n")).nth(1).unwrap_or_else(|| panic!("no {name} section"));
        body.lines()
            .take_while(|l| !l.trim().is_empty())
            .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let (at, vel) = (section("Atoms # sphere"), section("Velocities"));
    assert_eq!((at.len(), vel.len()), (st.len(), st.len()), "lammps-data: grains and members");
    assert!(data.contains(&format!("{} atoms\n", st.len())));
    // the lid's type: one past the grains' largest
    let lid_type = (s.particles.iter().map(|p| p.material).max().unwrap() + 2) as f64;
    let mut worst_mass: f64 = 0.0;
    for (i, g) in st.iter().enumerate() {
        let (a, v) = (&at[i], &vel[i]);
        assert_eq!((a[0], v[0]), ((i + 1) as f64, (i + 1) as f64), "lammps-data ids");
        let (ty, mass) = if i < n {
            ((s.particles[i].material + 1) as f64, s.particles[i].mass_kg)
        } else {
            (lid_type, s.bodies[0].mass_kg / 7.0)
        };
        let r = if i < n { s.particles[i].radius_m } else { 1e-3 };
        assert_eq!((a[1], a[2]), (ty, 2.0 * r), "lammps-data atom {i}: type and diameter");
        let m = a[3] * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        worst_mass = worst_mass.max((m / mass - 1.0).abs());
        // grains exactly; the members are placed from the body's state in f64 (scene_atoms),
        // read_state has the GPU's f32: within 1e-6 of the value (and 1e-12 m, m/s)
        let close = |x: [f64; 3], y: [f64; 3], what: &str| {
            for d in 0..3 {
                let tol = if i < n { 0.0 } else { 1e-6 * y[d].abs() + 1e-12 };
                assert!((x[d] - y[d]).abs() <= tol, "lammps-data atom {i}: {what} {x:?} vs read_state {y:?}");
            }
        };
        close([a[4], a[5], a[6]], g.x_m, "x");
        close([v[1], v[2], v[3]], g.v_m_s, "v");
        close([v[4], v[5], v[6]], g.w_rad_s, "omega");
    }
    eprintln!(
        "exports: csv ({n} grains, via insert::read_csv), lammps, vtu and lammps-data ({} atoms) equal read_state; \
         the mass from the data file's density within {worst_mass:.1e}",
        st.len()
    );
    assert!(worst_mass < 1e-14, "lammps-data: density does not give the mass back");
    let _ = std::fs::remove_dir_all(&dir);
}
