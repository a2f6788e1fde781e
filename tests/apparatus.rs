//! The paper's apparatus at reduced size: a cone-floored cylinder with a lid (and a vane), poured,
//! vibrated; containment, energy budget, torque balance, and saved states.

mod common;
use common::*;

use vibrodem::observe::{field, Sample};
use vibrodem::scenario::Scene;
use vibrodem::sim::Simulation;
use vibrodem::state::State;

const G: f64 = 9.81;
/// 1/3 of the paper's container: radius 15 mm, the same 22.9 deg floor (6.33 mm rise).
const RC: f64 = 0.015;
const RISE: f64 = 0.019 / 3.0;
const LID_KG: f64 = 0.02;

/// `n` grains poured on the cone, a lid of 1 mm spheres above them, optional vane
/// (scenarios/selftest/small_apparatus.toml, tests/data/vane_body.toml); the container vibrates at
/// (amplitude, frequency).
fn small_apparatus(n: usize, amp: f64, freq: f64, vane_torque: Option<f64>) -> Scene {
    let mut text = include_str!("../scenarios/selftest/small_apparatus.toml").to_string();
    let mut set = vec![format!("particles.random.count={n}")];
    for w in 0..2 {
        set.push(format!("walls.{w}.motion.amplitude_m={amp:e}"));
        set.push(format!("walls.{w}.motion.frequency_hz={freq:e}"));
    }
    if let Some(tq) = vane_torque {
        text += include_str!("data/vane_body.toml");
        set.push(format!("bodies.1.torque_n_m={tq:e}"));
    }
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    scene_with(&text, &set)
}

/// A settled state of the small apparatus, prepared once per test binary.
fn prepared(vane: bool) -> State {
    use std::sync::OnceLock;
    static LID: OnceLock<State> = OnceLock::new();
    static VANE: OnceLock<State> = OnceLock::new();
    let cell = if vane { &VANE } else { &LID };
    cell.get_or_init(|| {
        let s = small_apparatus(120, 0.0, 0.0, vane.then_some(2e-5));
        let path = std::env::temp_dir().join(format!("vibrodem-test-{}-{vane}.state", std::process::id()));
        let t0 = std::time::Instant::now();
        let r = vibrodem::prepare::prepare(gpu(), &s, &path, false).unwrap_or_else(|e| panic!("{e:#}"));
        eprintln!(
            "prepared 120 grains + lid{}: {} steps in {:.1} s, K = {:.2e} J, bodies at z = {:?}",
            if vane { " + vane" } else { "" },
            r.steps,
            t0.elapsed().as_secs_f64(),
            r.kinetic_j,
            r.body_z_m
        );
        State::load(&path).unwrap()
    })
    .clone()
}

fn from_state(mut s: Scene, st: &State) -> Scene {
    st.apply(&mut s, "<prepared>").unwrap();
    s
}

/// A simulation of `scenes`, each continuing `st`.
fn continuing<'g>(scenes: &[Scene], st: &State) -> Simulation<'g> {
    Simulation::with_states(gpu(), scenes, &vec![st; scenes.len()]).unwrap()
}

#[test]
fn state_file_round_trips_and_rejects_damage() {
    let st = prepared(false);
    let bytes = st.to_bytes();
    assert_eq!(State::from_bytes(&bytes, "x").unwrap(), st, "save/load is not exact");
    let e = State::from_bytes(&bytes[..bytes.len() - 20], "bed.state").unwrap_err().to_string();
    assert!(e.contains("bed.state") && e.contains("truncated"), "{e}");
    let mut bad = bytes.clone();
    let k = bad.len() / 2;
    bad[k] ^= 0xff;
    assert!(State::from_bytes(&bad, "bed.state").unwrap_err().to_string().contains("checksum"));
    let v2 = String::from_utf8_lossy(&bytes).replacen("VIBRODEM-STATE 1", "VIBRODEM-STATE 9", 1);
    let e = State::from_bytes(v2.as_bytes(), "bed.state").unwrap_err().to_string();
    assert!(e.contains("version 9"), "{e}");
    // a scenario pouring another number of grains does not take this state
    let mut other = small_apparatus(119, 0.0, 0.0, None);
    let e = st.apply(&mut other, "bed.state").unwrap_err().to_string();
    assert!(e.contains("120 grains") && e.contains("119"), "{e}");
    eprintln!(
        "state: {} grains, {} pair and {} wall histories, {} bytes",
        st.grains.len(),
        st.pairs.len(),
        st.walls.len(),
        bytes.len()
    );
    assert!(st.pairs.len() > 100, "a settled bed carries its contact histories");
}

#[test]
fn statics_with_lid_on_the_cone() {
    // the settled bed on a static container: cone + cylinder vertical forces = grains + lid
    let st = prepared(false);
    let s = from_state(small_apparatus(120, 0.0, 0.0, None), &st);
    let mut sim = continuing(std::slice::from_ref(&s), &st);
    let w = sim.advance(20_000, 100).unwrap().remove(0);
    let mean = |f: usize| w.iter().map(|s| s.get(f)).sum::<f64>() / w.len() as f64;
    let fz = -mean(field::wall_force(0) + 2) - mean(field::wall_force(1) + 2);
    let weight = (120.0 * GRAIN_MASS + LID_KG) * G;
    eprintln!(
        "cone {:.5} N + cylinder {:.5} N = {fz:.5} N; weight {weight:.5} N ({:+.3}%)",
        -mean(field::wall_force(0) + 2),
        -mean(field::wall_force(1) + 2),
        100.0 * (fz / weight - 1.0)
    );
    assert!((fz / weight - 1.0).abs() < 0.005);
}

/// The smallest gap between a grain's surface and the cone or the cylinder (m; negative: an
/// overlap), the container displaced by `zp` (m): geometry written here, not the engine's.
fn wall_gap(x: [f64; 3], zp: f64) -> f64 {
    let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
    let b = (RISE / RC).atan();
    let dz = x[2] - (RISE + zp); // above the apex
                                 // cone, apex up: the distance to its surface line in the meridian plane, or to the apex
                                 // where the foot of the perpendicular falls beyond it
    let along = rho * b.cos() - dz * b.sin();
    let cone = if along < 0.0 { (rho * rho + dz * dz).sqrt() } else { rho * b.sin() + dz * b.cos() };
    (cone - GRAIN_R).min(RC - rho - GRAIN_R)
}

#[test]
fn containment_under_strong_drive() {
    // A = 0.053 mm at 1000 Hz (Gamma = 213) and at 200 Hz (Gamma = 8.5), as two replicas of one
    // run over 37,000 steps (0.1 s: 100 and 20 periods). At every sample (370 steps) every
    // grain's gap to the moving cone and cylinder is computed here from the geometry and must
    // exceed -5% of its radius, and every grain stays below the lid. The drive must act: the lid
    // moves, the grains' kinetic energy rises far above the settled bed's, and the container
    // puts energy in.
    let st = prepared(false);
    let (amp, freqs) = (5.3e-5, [1000.0, 200.0]);
    let scenes: Vec<_> = freqs.iter().map(|f| from_state(small_apparatus(120, amp, *f, None), &st)).collect();
    let mut sim = continuing(&scenes, &st);
    let k0 = sim.sample_now().unwrap().iter().map(|s| s.get(field::K)).collect::<Vec<_>>();
    let mut series: Vec<Vec<Sample>> = vec![Vec::new(); 2];
    let mut worst: [f64; 2] = [f64::INFINITY; 2];
    let mut above_lid: [f64; 2] = [f64::INFINITY; 2];
    for _ in 0..100 {
        let got = sim.advance(370, 370).unwrap();
        let state = sim.read_state().unwrap();
        for r in 0..2 {
            let smp = got[r].last().unwrap();
            let zp = amp * (2.0 * std::f64::consts::PI * freqs[r] * smp.t_s).sin();
            let lid_z = smp.get(field::body(2, 0, 0));
            for g in &state[r][..sim.n_grains] {
                worst[r] = worst[r].min(wall_gap(g.x_m, zp) / GRAIN_R);
                above_lid[r] = above_lid[r].min(lid_z - g.x_m[2]);
            }
            series[r].push(smp.clone());
        }
    }
    for r in 0..2 {
        let ser = &series[r];
        let lid: Vec<f64> = ser.iter().map(|s| s.get(field::body(2, 0, 0))).collect();
        let lid_range =
            lid.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - lid.iter().cloned().fold(f64::INFINITY, f64::min);
        let k_mean = ser.iter().map(|s| s.get(field::K)).sum::<f64>() / ser.len() as f64;
        let e_in: f64 = ser.iter().map(|s| s.get(field::E_IN)).sum();
        let e_out: f64 = ser.iter().map(|s| s.get(field::E_DAMP_N) + s.get(field::E_TANGENTIAL)).sum();
        let max_xi = ser.iter().map(|s| s.get(field::MAX_OVERLAP)).fold(0.0, f64::max);
        eprintln!(
            "{} Hz (Gamma {:.1}): worst wall gap {:+.4} R, lowest margin under the lid {:.2e} m, lid moved over {lid_range:.3e} m, \
             <K> {k_mean:.3e} J (settled {:.3e} J), E_in {e_in:.3e} J, dissipated {e_out:.3e} J, largest grain overlap {:.3} R",
            freqs[r],
            (2.0 * std::f64::consts::PI * freqs[r]).powi(2) * amp / G,
            worst[r],
            above_lid[r],
            k0[r],
            max_xi / 1e-3
        );
        assert!(worst[r] > -0.05, "a grain overlaps a wall by more than 5% of its radius");
        assert!(above_lid[r] > 0.0, "a grain is above the lid");
        assert!(lid_range > 10.0 * amp, "the lid does not move");
        assert!(k_mean > 100.0 * k0[r].max(1e-12), "the drive did not fluidise the bed");
        assert!(e_in > 0.0 && e_in > 0.5 * e_out, "the container puts no energy in");
    }
}

#[test]
fn energy_injected_by_the_container_is_dissipated_in_contacts() {
    // A = 0.026 mm, f = 100 Hz: after a transient, the work of the container over 20 periods
    // equals the energy lost in contacts plus the change of mechanical energy, within 2%.
    let st = prepared(false);
    let s = from_state(small_apparatus(120, 2.6e-5, 100.0, None), &st);
    let mut sim = continuing(std::slice::from_ref(&s), &st);
    sim.advance(37_000, 370).unwrap(); // 0.1 s transient
    let before = sim.sample_now().unwrap().remove(0);
    let w = sim.advance(74_000, 370).unwrap().remove(0); // 0.2 s = 20 periods
    let after = w.last().unwrap();
    let sum = |f: usize| w.iter().map(|s| s.get(f)).sum::<f64>();
    let e_in = sum(field::E_IN);
    let e_out = sum(field::E_DAMP_N) + sum(field::E_TANGENTIAL);
    let mech = |s: &Sample| {
        let (z, vz) = (s.get(field::body(2, 0, 0)), s.get(field::body(2, 0, 1)));
        s.energy() + 0.5 * LID_KG * vz * vz + LID_KG * G * z
    };
    let d_mech = mech(after) - mech(&before);
    eprintln!("in {e_in:.4e} J; out {e_out:.4e} J (normal damping {:.3e}, tangential {:.3e}, of which sliding {:.3e}); change of mechanical energy {d_mech:.3e} J; imbalance {:+.3}%",
        sum(field::E_DAMP_N), sum(field::E_TANGENTIAL), sum(field::E_SLIDING), 100.0 * (e_in - e_out - d_mech) / e_in);
    assert!(e_in > 0.0);
    assert!(((e_in - e_out - d_mech) / e_in).abs() < 0.02);
}

#[test]
fn vane_torque_balance_in_the_bed() {
    // The vane driven at T = 3e-3 N m through the vibrated bed (A = 0.026 mm, 200 Hz): the grains'
    // mean torque on it balances the drive (impulse: I dOmega = (T + <T_grains>) dt) within 10% of
    // T (sampled every 100 steps through stick-slip), and it turns, held far below free spin-up.
    let (tq, inertia) = (3e-3, 3.53e-7);
    let st = prepared(true);
    let s = from_state(small_apparatus(120, 2.6e-5, 200.0, Some(tq)), &st);
    let mut sim = continuing(std::slice::from_ref(&s), &st);
    let w0 = sim.sample_now().unwrap().remove(0);
    let w = sim.advance(60_000, 100).unwrap().remove(0);
    let om = |s: &Sample| s.get(field::body(2, 1, 2));
    let t_c = w.iter().map(|s| s.get(field::body(2, 1, 4))).sum::<f64>() / w.len() as f64;
    let span = w.last().unwrap().t_s - w0.t_s;
    let d_omega = om(w.last().unwrap()) - om(&w0);
    let residual = tq + t_c - inertia * d_omega / span;
    let half = &w[w.len() / 2..];
    let late = half.iter().map(om).sum::<f64>() / half.len() as f64;
    let free = tq * span / inertia;
    eprintln!("drive {tq:e} N m, grains {t_c:.4e} N m, I dOmega/dt {:.3e} N m: residual {:+.2}% of T; <Omega> over the last half {late:.3} rad/s (free spin-up {free:.0} rad/s)",
        inertia * d_omega / span, 100.0 * residual / tq);
    assert!(residual.abs() < 0.1 * tq, "torques do not balance");
    assert!(late > 0.0, "the vane does not turn");
    assert!(late < 0.05 * free, "the grains must hold the vane back");
}

#[test]
fn a_run_from_a_state_continues_the_packing() {
    // Static container: running 2000 steps from the state, or 1000 + save + 1000 from the new
    // state, lands within 1e-8 m (forces are recomputed at the restart from full-step
    // velocities, as in a LAMMPS restart, so it is close but not bitwise).
    let st = prepared(false);
    let s = from_state(small_apparatus(120, 0.0, 0.0, None), &st);
    let mut a = continuing(std::slice::from_ref(&s), &st);
    a.advance(1000, 1000).unwrap();
    let mid = a.snapshot(&s, 0, "mid").unwrap();
    a.advance(1000, 1000).unwrap();
    let s2 = from_state(small_apparatus(120, 0.0, 0.0, None), &mid);
    let mut b = continuing(std::slice::from_ref(&s2), &mid);
    b.advance(1000, 1000).unwrap();
    let (xa, xb) = (a.read_state().unwrap(), b.read_state().unwrap());
    let d = xa[0]
        .iter()
        .zip(&xb[0])
        .map(|(p, q)| (0..3).map(|k| (p.x_m[k] - q.x_m[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    eprintln!("restart: largest position difference after 1000 steps {d:.3e} m");
    assert!(d < 1e-8);
}

#[test]
fn grains_laid_out_in_cell_order_run_as_when_laid_out_as_listed() {
    // The same driven packing (lid, vane, histories, tracers) with its grains in GPU memory in
    // cell order and as listed: at the start the state read back is the same bit for bit (the
    // orders map back), and after 740 driven steps the grains, the contact histories and the
    // tracers agree to f32 rounding: only the order of the force sums differs.
    use vibrodem::scenario::schema::GrainOrderKey;
    let st = prepared(true);
    let mut base = from_state(small_apparatus(120, 2.6e-5, 200.0, Some(2e-5)), &st);
    base.choose_tracers(12);
    let mut cells = base.clone();
    cells.grain_order = GrainOrderKey::Cells;
    let mut listed = base.clone();
    listed.grain_order = GrainOrderKey::Input;
    let mut a = continuing(std::slice::from_ref(&cells), &st);
    let mut b = continuing(std::slice::from_ref(&listed), &st);
    assert!(!a.laid_out_as_listed(0) && b.laid_out_as_listed(0), "the poured packing is not in cell order");
    assert_eq!(a.ids(0), b.ids(0));
    let (sa, sb) = (a.snapshot(&cells, 0, "").unwrap(), b.snapshot(&listed, 0, "").unwrap());
    assert_eq!((&sa.grains, &sa.pairs, &sa.walls), (&sb.grains, &sb.pairs, &sb.walls), "start states differ");
    assert!(!sa.pairs.is_empty() && !sa.walls.is_empty());
    let (ra, rb) = (a.advance(740, 370).unwrap(), b.advance(740, 370).unwrap());
    let (xa, xb) = (a.read_state().unwrap().remove(0), b.read_state().unwrap().remove(0));
    let dx = xa.iter().zip(&xb).map(|(p, q)| (0..3).map(|k| (p.x_m[k] - q.x_m[k]).abs()).fold(0.0, f64::max));
    let dx = dx.fold(0.0, f64::max);
    let (sa, sb) = (a.snapshot(&cells, 0, "").unwrap(), b.snapshot(&listed, 0, "").unwrap());
    let ends = |s: &State| s.pairs.iter().map(|p| (p.a, p.b)).collect::<Vec<_>>();
    assert_eq!(ends(&sa), ends(&sb), "different contacts");
    let ds =
        sa.pairs.iter().zip(&sb.pairs).map(|(p, q)| (0..3).map(|k| (p.s_m[k] - q.s_m[k]).abs()).fold(0.0, f32::max));
    let ds = ds.fold(0.0, f32::max);
    let s_max = sb.pairs.iter().flat_map(|p| p.s_m).fold(0.0, |m: f32, x| m.max(x.abs()));
    let (ka, kb) = (ra[0].last().unwrap().get(field::K), rb[0].last().unwrap().get(field::K));
    // tracer t's recorded x is its grain's (input index cells.tracers[t])
    let last = ra[0].last().unwrap();
    let dt = (0..12)
        .map(|t| {
            let f = field::tracer(cells.walls.len(), cells.bodies.len(), t);
            (last.get(f) + last.get(f + 1) - xa[cells.tracers[t] as usize].x_m[0]).abs()
        })
        .fold(0.0, f64::max);
    eprintln!("cell order vs listed after 740 steps: positions {dx:.2e} m, histories {ds:.2e} of {s_max:.2e} m, K {ka:.6e} / {kb:.6e} J, tracers {dt:.2e} m");
    assert!(dx < 1e-9, "positions differ by {dx:e} m");
    assert!(ds < 1e-3 * s_max, "histories differ by {ds:e} m");
    assert!((ka - kb).abs() < 1e-5 * kb);
    assert!(dt < 1e-9, "a tracer is not its grain: {dt:e} m");
}
