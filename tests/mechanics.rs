//! Friction, statics, conservation laws, GPU vs f64 reference trajectories, rebuild invariance.

mod common;
use common::*;

use vibrodem::observe::field;
use vibrodem::sim::Simulation;

const G: f64 = 9.81;

/// A poured bed of grains in a box with frictionless side walls.
fn bed_scene(n: usize, steps: u64) -> String {
    let lo = [-0.01, -0.01, 0.0];
    let hi = [0.01, 0.01, 0.06];
    let mut t = run_header(5e-6, steps, [0.0, 0.0, -G], [-0.011, -0.011, -0.001], [0.011, 0.011, 0.061]);
    t += "sample_every = 500\nseed = 3\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &material("side", 6e7, 0.0, 2.9e7, 0.0, 0.0);
    t += &material("floor", 6e7, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += "[pairs.\"grain:side\"]\nk_n = 6e7\ngamma_n = 2.9e7\n";
    t += "[pairs.\"grain:floor\"]\nk_n = 6e7\nk_t = 1.3e8\ngamma_n = 2.9e7\ngamma_t = 2.3e5\nmu = 0.5\n";
    t += &box_walls(lo, hi, "floor", "side");
    t += &format!("[particles.random]\ncount = {n}\nmaterial = \"grain\"\nradius_m = 2e-3\nmass_kg = 2.7e-4\nbox_lo_m = [-0.01, -0.01, 0.0]\nbox_hi_m = [0.01, 0.01, 0.03]\nmin_gap_m = 1e-4\n");
    t
}

#[test]
fn settled_bed_floor_carries_its_weight() {
    // 100 grains poured on a static floor between frictionless side walls: once settled,
    // the floor carries the whole weight (side walls cannot hold any): within 0.5%.
    let n = 100;
    let s = scene(&bed_scene(n, 1));
    let gpu = gpu();
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    sim.advance(50_000, 500).unwrap(); // 0.25 s: poured and settled
    let window = sim.advance(10_000, 100).unwrap();
    let w = &window[0];
    let fz = w.iter().map(|s| -s.get(field::wall_force(0) + 2)).sum::<f64>() / w.len() as f64;
    let side: f64 = (1..5).map(|k| w.iter().map(|s| s.get(field::wall_force(k) + 2).abs()).sum::<f64>()).sum::<f64>()
        / w.len() as f64;
    let weight = n as f64 * GRAIN_MASS * G;
    let k = w.last().unwrap().get(field::K);
    eprintln!(
        "floor force {fz:.6} N, weight {weight:.6} N ({:+.4}%), side walls |Fz| {side:.2e} N, K = {k:.3e} J",
        100.0 * (fz / weight - 1.0)
    );
    assert!((fz / weight - 1.0).abs() < 0.005);
    // frictionless walls with horizontal normals carry no vertical force at all
    assert!(side < 1e-9 * weight, "the frictionless side walls carry {side:e} N of the weight");
}

/// Elastic or dissipative gas of `n` grains in a closed box, no gravity.
fn gas_scene(n: usize, dissipative: bool, walls: bool) -> String {
    let lo = [-0.01, -0.01, -0.01];
    let hi = [0.01, 0.01, 0.01];
    let mut t = run_header(2e-6, 1, [0.0; 3], [-0.05; 3], [0.05; 3]);
    t += "seed = 11\nimpact_speed_m_s = 1.0\n";
    if dissipative {
        t += &material("grain", K_N, 1.3e8, 2.9e6, 2.3e4, 0.5);
    } else {
        t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    }
    if walls {
        t += &box_walls(lo, hi, "grain", "grain");
        t += &wall([0.0, 0.0, hi[2]], [0.0, 0.0, -1.0], "grain");
    }
    t += &format!("[particles.random]\ncount = {n}\nmaterial = \"grain\"\nradius_m = 2e-3\nmass_kg = 2.7e-4\nbox_lo_m = {lo:?}\nbox_hi_m = {hi:?}\nspeed_m_s = 0.3\n");
    t
}

#[test]
fn elastic_gas_conserves_energy_and_momentum() {
    let gpu = gpu();
    // energy: closed box, 1e5 steps (0.2 s, ~100 grain-grain and wall collisions per grain... fewer)
    let s = scene(&gas_scene(64, false, true));
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let e0 = sim.sample_now().unwrap()[0].energy();
    let series = sim.advance(100_000, 1000).unwrap();
    let drift = series[0].iter().map(|x| (x.energy() - e0).abs()).fold(0.0, f64::max) / e0;
    let hits = sim.counters.rebuilds;
    eprintln!("elastic gas in a box: E0 = {e0:.6e} J, largest |E - E0|/E0 over 1e5 steps = {drift:.3e} ({hits} list rebuilds)");
    assert!(drift < 2e-3, "energy not conserved: {drift:e}");
    // momentum: the same gas without walls (no external force): conserved to f32 rounding
    let s = scene(&gas_scene(64, false, false));
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let p_scale: f64 =
        s.particles.iter().map(|p| p.mass_kg * (p.v_m_s.iter().map(|v| v * v).sum::<f64>()).sqrt()).sum();
    let p0 = sim.sample_now().unwrap()[0].clone();
    let series = sim.advance(20_000, 1000).unwrap();
    let last = series[0].last().unwrap();
    let contacts_seen = series[0].iter().map(|x| x.get(field::CONTACTS)).fold(0.0, f64::max);
    let dp = (0..3).map(|a| (last.get(field::PX + a) - p0.get(field::PX + a)).abs()).fold(0.0, f64::max) / p_scale;
    eprintln!("free gas: |dP| / sum m|v| = {dp:.3e} after 2e4 steps (max {contacts_seen} contacts at a sample)");
    assert!(dp < 1e-5, "momentum not conserved: {dp:e}");
    assert!(contacts_seen >= 1.0, "the free gas never collided: the momentum check proves nothing");
}

#[test]
fn dissipative_gas_only_loses_energy() {
    let gpu = gpu();
    let s = scene(&gas_scene(64, true, true));
    let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    let e0 = sim.sample_now().unwrap()[0].energy();
    let series = sim.advance(50_000, 500).unwrap();
    let mut prev = e0;
    let mut worst_rise: f64 = 0.0;
    for x in &series[0] {
        worst_rise = worst_rise.max(x.energy() - prev);
        prev = x.energy();
    }
    eprintln!(
        "dissipative gas: E {e0:.4e} -> {prev:.4e} J, largest rise between samples {:.2e} of E0",
        worst_rise / e0
    );
    // rises smaller than the Verlet energy error of a contact in flight (1e-3 E0) are allowed
    assert!(worst_rise < 1e-3 * e0);
    assert!(prev < 0.9 * e0, "too little dissipation");
}

#[test]
fn position_precision_of_a_free_flight() {
    // A grain coasting at 3.7 mm/s at x = 0.05 m: each step (1e-8 m) is 2.7 f32 ulps of x.
    // Exact: x0 + n v dt. Compensated positions keep it to 1e-10 m; plain f32 rounds every step.
    let gpu = gpu();
    let steps = 10_000u64;
    let (x0, v, dt) = (0.05, 0.0037, 2.7e-6);
    let mut errs = Vec::new();
    for mode in ["compensated", "plain"] {
        let mut t = run_header(dt, 1, [0.0; 3], [0.0; 3], [0.1; 3]);
        t += &format!("positions = \"{mode}\"\n");
        t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
        t += &particle([x0, x0, x0], [v, 0.0, 0.0], [0.0; 3]);
        let s = scene(&t);
        let mut sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
        sim.advance(steps, steps).unwrap();
        let x = sim.read_state().unwrap()[0][0].x_m[0];
        let exact = x0 + steps as f64 * (v as f32 as f64) * (dt as f32 as f64);
        let err = (x - exact).abs();
        eprintln!("{mode}: x after {steps} steps {x:.12} m, exact {exact:.12} m, error {err:.3e} m ({:.3e} of the distance flown)", err / (v * dt * steps as f64));
        errs.push(err);
    }
    assert!(errs[0] < 1e-10, "compensated error {:e}", errs[0]);
    assert!(errs[1] > 100.0 * errs[0], "plain f32 should be far worse here");
}

#[test]
fn forced_rebuilds_change_no_force() {
    // A bed pouring and settling under gravity keeps long-lived contacts with tangential
    // history. Run A has a skin wider than the box and is never rebuilt: every list holds all 39
    // partners for the whole run. Run B has the default skin (0.4 mm) and is rebuilt at every build level (every BUILD_PERIOD = 4 steps):
    // its lists hold only close partners and change as the grains move, so each contact's
    // history lands in another slot of the new list and must be carried by partner id. Both
    // must give bitwise the same states.
    let gpu = gpu();
    let base = bed_scene(40, 1);
    let never = scene_with(&base, &["run.skin_m=0.08", "run.max_neighbors=64"]);
    let every = scene_with(&base, &["run.rebuild_every_step=true"]);
    let mut a = Simulation::new(gpu, std::slice::from_ref(&never)).unwrap();
    let mut b = Simulation::new(gpu, std::slice::from_ref(&every)).unwrap();
    let (mut sa, mut sb) = (Vec::new(), Vec::new());
    let mut lists_b = Vec::new();
    for _ in 0..20 {
        sa.extend(a.advance(1000, 1000).unwrap().remove(0));
        sb.extend(b.advance(1000, 1000).unwrap().remove(0));
        lists_b.push(b.neighbor_counts().unwrap());
    }
    let contacts = sa.last().unwrap().get(field::CONTACTS);
    let (ca, cb) = (a.neighbor_counts().unwrap(), lists_b.last().unwrap().clone());
    let changed = lists_b.windows(2).filter(|w| w[0] != w[1]).count();
    eprintln!(
        "rebuilds: wide skin {} (1 = the initial build), default skin {}; list lengths {} vs {} in all; \
         B's lists changed between {changed} of 19 pairs of samples; {contacts} contacts at the end",
        a.counters.rebuilds,
        b.counters.rebuilds,
        ca.iter().sum::<u32>(),
        cb.iter().sum::<u32>()
    );
    assert_eq!(a.counters.rebuilds, 1, "the wide-skin run rebuilt its list");
    // "every step" is as often as the build levels allow: a binning before each of them
    assert!(b.counters.rebuilds >= 20_000 / vibrodem::gpu::abi::BUILD_PERIOD);
    assert!(ca.iter().all(|&c| c == 39), "the wide-skin lists hold every partner");
    assert!(cb.iter().sum::<u32>() * 3 < ca.iter().sum::<u32>(), "the default-skin lists must be much shorter");
    assert!(changed >= 10, "the default-skin lists must change during the run");
    assert!(contacts > 10.0, "the test needs persistent contacts");
    assert_eq!(sa, sb, "sampled observables differ");
    let (xa, xb) = (a.read_state().unwrap(), b.read_state().unwrap());
    assert_eq!(xa, xb, "states (positions, velocities, forces, torques) differ");
}

#[test]
fn a_crowded_grid_stops_the_run_with_a_diagnostic() {
    // 9000 grains in a 9.5 cm lattice inside a 100 m domain: the grid (at most 2 cells per
    // sphere) has cells of 3.8 m, so every build meets all 9000 in one cell, past the bound that
    // keeps a build's loop below lavapipe's silent cap. The run must stop and say why, not
    // miss partners.
    let mut s = vibrodem::bench::lattice_bed(9000).unwrap();
    s.domain_hi_m = [100.0, 100.0, 100.0];
    let err = Simulation::new(gpu(), std::slice::from_ref(&s)).and_then(|mut sim| sim.advance(2, 1)).err();
    let msg = format!("{:#}", err.expect("a crowded grid must stop the run"));
    assert!(msg.contains("27 grid cells") && msg.contains("domain.hi_m"), "{msg}");
}

/// A sphere of 10 mm radius with `n` grains of 1 mm pressed onto it (Fibonacci points on the
/// sphere, 3.9 mm or more apart for n <= 100: the grains do not touch each other), all spinning,
/// so that every contact's tangential history is non-zero after a step. Lists rebuilt every step.
fn hedgehog(n: usize) -> String {
    let (big_r, small_r, xi) = (0.01, 0.001, 1e-5);
    let mut t = run_header(1e-6, 1, [0.0; 3], [-0.02; 3], [0.02; 3]);
    t += "max_neighbors = 128\nrebuild_every_step = true\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    let sphere = |x: [f64; 3], r: f64, m: f64, w: [f64; 3]| {
        format!("[[particles.list]]\nmaterial = \"grain\"\nx_m = {x:?}\nv_m_s = [0.0, 0.0, 0.0]\nw_rad_s = {w:?}\nradius_m = {r:e}\nmass_kg = {m:e}\n")
    };
    t += &sphere([0.0; 3], big_r, 3.3e-2, [30.0, 40.0, 50.0]);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for k in 0..n {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let (rho, phi) = ((1.0 - z * z).sqrt(), golden * k as f64);
        let d = big_r + small_r - xi;
        t += &sphere([d * rho * phi.cos(), d * rho * phi.sin(), d * z], small_r, 3.3e-5, [50.0, -20.0, 10.0]);
    }
    t
}

#[test]
fn more_touching_contacts_than_a_rebuild_carries_stop_the_run_with_a_diagnostic() {
    // A rebuild carries the histories of at most CARRY_CAP = 64 touching contacts per sphere
    // (they wait in a private array while the list is rebuilt in place). 60 contacts run; 80
    // must stop the run and say why, not drop histories.
    let gpu = gpu();
    let mut ok = Simulation::new(gpu, std::slice::from_ref(&scene(&hedgehog(60)))).unwrap();
    let smp = ok.advance(20, 20).unwrap();
    assert_eq!(smp[0].last().unwrap().get(field::CONTACTS), 60.0, "60 contacts must run and stay");
    assert!(ok.counters.rebuilds >= 5, "the test needs rebuilds: {}", ok.counters.rebuilds);
    let err =
        Simulation::new(gpu, std::slice::from_ref(&scene(&hedgehog(80)))).and_then(|mut sim| sim.advance(20, 20)).err();
    let msg = format!("{:#}", err.expect("80 touching contacts at a rebuild must stop the run"));
    assert!(msg.contains("more than 64 touching contacts"), "{msg}");
}

#[test]
fn the_list_pass_has_work_only_after_a_binning() {
    // neighbor.build_lists is dispatched before the contact pass of every BUILD_PERIOD-th level
    // with the workgroups the last contact pass wrote (build_args): all of them (1 for 40 grains)
    // when it binned the spheres for a rebuild, none otherwise, so a step without a rebuild runs
    // no list code; and a contact pass bins only just before a build level.
    let gpu = gpu();
    let args = |sim: &Simulation| -> u32 {
        let st = sim.gpu_state().unwrap();
        let (_, bytes) = st.iter().find(|(s, _)| *s == vibrodem::gpu::abi::slot::BUILD_ARGS).unwrap();
        u32::from_le_bytes(bytes[0..4].try_into().unwrap())
    };
    let never = scene_with(&bed_scene(40, 1), &["run.skin_m=0.08", "run.max_neighbors=64"]);
    let mut a = Simulation::new(gpu, std::slice::from_ref(&never)).unwrap();
    let mut seen = Vec::new();
    for _ in 0..20 {
        a.advance(5, 5).unwrap();
        seen.push(args(&a));
    }
    assert_eq!(a.counters.rebuilds, 1, "the wide-skin run rebuilt its lists");
    assert!(seen.iter().all(|&x| x == 0), "no rebuild due, yet the list pass had workgroups: {seen:?}");
    let every = scene_with(&bed_scene(40, 1), &["run.rebuild_every_step=true"]);
    let mut b = Simulation::new(gpu, std::slice::from_ref(&every)).unwrap();
    let period = vibrodem::gpu::abi::BUILD_PERIOD as u64;
    let mut seen = Vec::new();
    for _ in 0..20 {
        b.advance(1, 1).unwrap();
        seen.push((b.step, args(&b)));
    }
    // rebuilt whenever it can be: the contact pass before each build level bins, no other
    assert!(seen.iter().all(|&(level, x)| x == u32::from((level + 1) % period == 0)), "{seen:?}");
    assert_eq!(b.counters.rebuilds as u64, 1 + 20 / period, "the initial build and one per build level");
}

#[test]
fn a_fast_grain_asks_for_its_rebuild_ahead_of_the_build_level() {
    // Lists are rebuilt only at every BUILD_PERIOD-th level, so a grain past the trigger keeps
    // its old lists up to BUILD_PERIOD - 1 steps longer; the trigger looks that far ahead at the
    // grain's speed. A grain at 7 m/s with dt = 1 us and a 0.1 mm skin (trigger 37.5 um, stale
    // at 50 um) moves 7 um a step: triggered at 42 um and binned up to three steps later it
    // would be 56 um out and stop the run; asked ahead of time it runs, rebuilt every few steps.
    let mut t = run_header(1e-6, 1, [0.0; 3], [-0.1; 3], [0.1; 3]);
    t += "skin_m = 1e-4\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &particle([0.0; 3], [7.0, 0.0, 0.0], [0.0; 3]);
    t += &particle([0.0, 0.05, 0.0], [0.0; 3], [0.0; 3]);
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&scene(&t))).unwrap();
    sim.advance(400, 100).expect("a grain at 7 m/s within the skin's reach must run");
    assert!(sim.counters.rebuilds >= 40, "the fast grain must be rebuilt often: {}", sim.counters.rebuilds);
}

#[test]
fn a_grain_outrunning_its_skin_stops_the_run_with_a_diagnostic() {
    // A grain at 5 m/s with dt = 2 us moves 10 um a step, more than half a 10 um skin in the
    // first step: its lists may miss contacts before the rebuild the step triggers, so the run
    // must stop and say why.
    let mut t = run_header(2e-6, 1, [0.0; 3], [-0.1; 3], [0.1; 3]);
    t += "skin_m = 1e-5\n";
    t += &material("grain", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += &particle([0.0; 3], [5.0, 0.0, 0.0], [0.0; 3]);
    t += &particle([0.0, 0.05, 0.0], [0.0; 3], [0.0; 3]);
    let err = Simulation::new(gpu(), std::slice::from_ref(&scene(&t))).and_then(|mut sim| sim.advance(3, 1)).err();
    let msg = format!("{:#}", err.expect("a grain outrunning its skin must stop the run"));
    assert!(msg.contains("half of run.skin_m") && msg.contains("grain id 1 "), "{msg}");
}
