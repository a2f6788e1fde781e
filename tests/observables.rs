//! Observables on cases with known answers (PHYSICS.md §4), the oscillator fit on synthetic data,
//! and sweeps: batched = sequential, and resuming.

mod common;
use common::*;

use vibrodem::observe::{analysis, field};
use vibrodem::scenario::insert::Rng;
use vibrodem::sim::Simulation;

#[test]
fn kinetic_energies_of_prescribed_velocities() {
    let mut t = run_header(1e-6, 1, [0.0; 3], [-0.05; 3], [0.05; 3]);
    t += &material("grain", K_N, 1.3e8, 0.0, 0.0, 0.5);
    let vs = [[0.1, -0.2, 0.3], [0.0, 0.5, 0.0], [-0.7, 0.0, 0.05]];
    let ws = [[10.0, 0.0, -5.0], [0.0, 30.0, 0.0], [1.0, 2.0, 3.0]];
    for (k, (v, w)) in vs.iter().zip(&ws).enumerate() {
        t += &particle([0.01 * k as f64, 0.0, 0.0], *v, *w);
    }
    let s = scene(&t);
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let smp = sim.sample_now().unwrap().remove(0);
    let inertia = 0.4 * GRAIN_MASS * GRAIN_R * GRAIN_R;
    let k: f64 = vs.iter().map(|v| 0.5 * GRAIN_MASS * v.iter().map(|x| x * x).sum::<f64>()).sum();
    let kr: f64 = ws.iter().map(|w| 0.5 * inertia * w.iter().map(|x| x * x).sum::<f64>()).sum();
    eprintln!(
        "K = {:.9e} J (exact {k:.9e}), K_rot = {:.9e} J (exact {kr:.9e})",
        smp.get(field::K),
        smp.get(field::K_ROT)
    );
    assert!((smp.get(field::K) / k - 1.0).abs() < 1e-6);
    assert!((smp.get(field::K_ROT) / kr - 1.0).abs() < 1e-6);
}

#[test]
fn msd_of_ballistic_tracers_and_of_a_random_walk() {
    // GPU tracers coasting at 3 mm/s at x ~ 0.04 m: MSD(t) = v^2 t^2 (1e-6 relative), although
    // each sample's displacement is far below an f32 ulp of the coordinate.
    let v = [0.003, -0.001];
    let mut t = run_header(2.7e-6, 1, [0.0; 3], [0.0; 3], [0.1; 3]);
    t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    t += &particle([0.04, 0.04, 0.05], [v[0], v[1], 0.0], [0.0; 3]);
    t += &particle([0.06, 0.05, 0.05], [v[1], v[0], 0.0], [0.0; 3]);
    let mut s = scene(&t);
    s.choose_tracers(2);
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let w = sim.advance(20_000, 10).unwrap().remove(0);
    let xy: Vec<Vec<[f64; 2]>> = (0..2)
        .map(|k| {
            let o = field::tracer(0, 0, k);
            w.iter().map(|s| [s.get(o) + s.get(o + 1), s.get(o + 2) + s.get(o + 3)]).collect()
        })
        .collect();
    let m = analysis::msd(&xy, 10.0 * 2.7e-6);
    let v2 = v[0] * v[0] + v[1] * v[1];
    let worst = m.iter().map(|(lag, msd)| (msd / (v2 * lag * lag) - 1.0).abs()).fold(0.0, f64::max);
    eprintln!(
        "ballistic MSD over {} lags: worst relative error {worst:.2e} (shortest lag: {:.3e} m^2)",
        m.len(),
        m[0].1
    );
    assert!(worst < 1e-6);
    assert!(analysis::cage(&m).is_none(), "a ballistic flight has no cage");
    // a 2D random walk with steps of variance s2 per axis: MSD = 2 s2 lag (5%)
    let mut rng = Rng::new(3);
    let s2: f64 = 1e-10;
    let walks: Vec<Vec<[f64; 2]>> = (0..100)
        .map(|_| {
            let mut p = [0.0, 0.0];
            (0..5000)
                .map(|_| {
                    for c in &mut p {
                        *c += (s2 * 12.0).sqrt() * (rng.uniform() - 0.5);
                    }
                    p
                })
                .collect()
        })
        .collect();
    let m = analysis::msd(&walks, 1.0);
    let worst = m
        .iter()
        .take_while(|(lag, _)| *lag <= 100.0)
        .map(|(lag, msd)| (msd / (2.0 * s2 * lag) - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!("random walk (100 walkers x 5000 steps) MSD up to lag 100: worst relative error {worst:.3}");
    assert!(worst < 0.05);
}

#[test]
fn cage_rule_on_a_caged_signal() {
    // MSD = S^2 (1 - exp(-(t/tau)^2)): ballistic (slope 2) then a plateau; the rule (slope = 1)
    // is reached at t = 1.12 tau (solved numerically below), where MSD = 0.715 S^2.
    let (s_c, tau) = (1e-5, 1e-3);
    let m: Vec<(f64, f64)> = analysis::log_lags(100_000)
        .iter()
        .map(|&k| {
            let t = k as f64 * 1e-6;
            (t, s_c * s_c * (1.0 - (-(t / tau).powi(2)).exp()))
        })
        .collect();
    let (tc, sc) = analysis::cage(&m).unwrap();
    // slope of ln(1 - e^-u) in ln t is 2u e^-u/(1 - e^-u), u = (t/tau)^2; it equals 1 at u = 1.2564
    let u: f64 = 1.256431;
    eprintln!(
        "tau_c = {tc:.4e} s (exact {:.4e}), S_c = {sc:.4e} m (exact {:.4e})",
        tau * u.sqrt(),
        s_c * (1.0 - (-u).exp()).sqrt()
    );
    assert!((tc / (tau * u.sqrt()) - 1.0).abs() < 0.02);
    assert!((sc / (s_c * (1.0 - (-u).exp()).sqrt()) - 1.0).abs() < 0.02);
}

#[test]
fn spectrum_of_a_pure_sinusoid() {
    let (f, a, dt, n) = (123.0, 2.5e-5, 1e-4, 10_000);
    let x: Vec<f64> = (0..n).map(|k| 0.04 + a * (2.0 * std::f64::consts::PI * f * k as f64 * dt + 0.3).sin()).collect();
    let spec = analysis::amplitude_spectrum(&x, dt);
    let p = analysis::peaks(&spec, 1)[0];
    eprintln!("peak at {} Hz, amplitude {:.6e} m (true {f} Hz, {a:e} m)", p.0, p.1);
    assert!((p.0 - f).abs() < 1e-9);
    assert!((p.1 / a - 1.0).abs() < 1e-6);
}

#[test]
fn block_average_error_of_a_correlated_series() {
    // AR(1): x_k = phi x_(k-1) + e_k; the error of the mean is sigma_x / sqrt(N) sqrt((1+phi)/(1-phi)).
    let (phi, n) = (0.9, 1 << 17);
    let mut rng = Rng::new(11);
    let mut x = 0.0;
    let xs: Vec<f64> = (0..n)
        .map(|_| {
            let e = (12.0f64).sqrt() * (rng.uniform() - 0.5);
            x = phi * x + e;
            x
        })
        .collect();
    let m = analysis::block_mean(&xs);
    let sx = (1.0 / (1.0 - phi * phi)).sqrt();
    let exact = sx / (n as f64).sqrt() * ((1.0 + phi) / (1.0 - phi)).sqrt();
    let naive = sx / (n as f64).sqrt();
    eprintln!("block SE {:.4e}, exact {exact:.4e}, naive {naive:.4e}", m.se);
    assert!((m.se / exact - 1.0).abs() < 0.15);
    // 2^17 samples of a 19-sample correlation time reach the plateau; 2^9 of them do not
    assert!(analysis::block_plateau(&xs), "the long series should reach the plateau");
    let slow: Vec<f64> = {
        let mut y = 0.0;
        xs.iter()
            .take(1 << 9)
            .map(|e| {
                y = 0.999 * y + e;
                y
            })
            .collect()
    };
    assert!(!analysis::block_plateau(&slow), "a series shorter than its correlation time cannot reach it");
}

const SWEEP_SCENE: &str = include_str!("data/sweep_bed.toml");

#[test]
fn sweep_batched_equals_sequential_and_resumes() {
    use vibrodem::sweep::{self, SweepInput};
    let axes = vec![sweep::parse_over("f=100..400:log:3").unwrap()];
    assert_eq!(axes[0].values.len(), 3);
    let root = std::env::temp_dir().join(format!("vibrodem-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let input = |out: &std::path::Path, batch: usize, shard: Option<(usize, usize)>| {
        let r = sweep::run(
            gpu(),
            &SweepInput {
                text: SWEEP_SCENE,
                origin: "<sweep>",
                base_dir: std::path::Path::new("."),
                set: &[],
                axes: &axes,
                state: None,
                state_path: None,
                out_dir: out,
                batch: Some(batch),
                checkpoint_every: None,
                shard,
                adapter: "test",
                progress: false,
                snapshots: None,
            },
        );
        r.unwrap()
    };
    let run = |dir: &str, batch: usize| {
        let out = root.join(dir);
        let r = input(&out, batch, None);
        (out, r)
    };
    let (_, batched) = run("batched", 3);
    let (seq_dir, seq) = run("sequential", 1);
    for (a, b) in batched.iter().zip(&seq) {
        eprintln!(
            "f = {} Hz: K = {:.6e} +- {:.1e} J (batched) / {:.6e} (one at a time); collisions {:.1} /s",
            a.frequency_hz, a.k_j.mean, a.k_j.se, b.k_j.mean, a.floor_collisions_per_s.mean
        );
        assert_eq!(a.k_j, b.k_j);
        assert_eq!(a.floor_collisions_per_s, b.floor_collisions_per_s);
        assert_eq!(a.s_c_m, b.s_c_m);
    }
    // two shards of the same sweep (one folder each, as two cluster jobs), merged: the unsharded
    // sweep's points, bitwise
    let (s1, s2) = (root.join("shard1"), root.join("shard2"));
    assert_eq!(input(&s1, 3, Some((0, 2))).len(), 1);
    assert_eq!(input(&s2, 3, Some((1, 2))).len(), 2);
    assert!(!s1.join("points.csv").exists(), "a shard alone has no aggregate");
    let merged = sweep::merge(&[s1.clone(), s2.clone()], &root.join("merged")).unwrap();
    assert_eq!(merged.iter().map(|r| r.k_j).collect::<Vec<_>>(), seq.iter().map(|r| r.k_j).collect::<Vec<_>>());
    assert_eq!(
        std::fs::read(root.join("merged/points.csv")).unwrap(),
        std::fs::read(seq_dir.join("points.csv")).unwrap(),
        "merged shards differ from the unsharded sweep"
    );
    // a folder of another sweep is refused, by merge and by a rerun
    let other = vec![sweep::parse_over("f=100..400:log:4").unwrap()];
    let e = sweep::run(
        gpu(),
        &SweepInput {
            text: SWEEP_SCENE,
            origin: "<sweep>",
            base_dir: std::path::Path::new("."),
            set: &["run.seed=4".to_string()],
            axes: &other,
            state: None,
            state_path: None,
            out_dir: &s1,
            batch: Some(3),
            checkpoint_every: None,
            shard: None,
            adapter: "test",
            snapshots: None,
            progress: false,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("another sweep"), "{e}");
    // interrupt after the first point: points 1 and 2 gone; the rerun keeps point 0 as it was
    let p0 = seq_dir.join("points/p0000.json");
    let before = std::fs::read(&p0).unwrap();
    let mtime = std::fs::metadata(&p0).unwrap().modified().unwrap();
    for i in [1, 2] {
        std::fs::remove_file(seq_dir.join(format!("points/p000{i}.json"))).unwrap();
    }
    std::fs::remove_file(seq_dir.join("points.csv")).unwrap();
    let (_, again) = run("sequential", 1);
    assert_eq!(std::fs::metadata(&p0).unwrap().modified().unwrap(), mtime, "point 0 was recomputed");
    assert_eq!(std::fs::read(&p0).unwrap(), before);
    assert_eq!(again[2].k_j, seq[2].k_j, "a recomputed point differs");
    let csv = std::fs::read_to_string(seq_dir.join("points.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    assert!(csv.starts_with("index,f,frequency_hz,amplitude_m,S,Gamma,K_J,K_J_se"));
}

#[test]
fn plots_of_a_sweep_are_drawn() {
    use vibrodem::observe::analysis::Mean;
    use vibrodem::sweep::PointResult;
    let dir = std::env::temp_dir().join(format!("vibrodem-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = |v: f64| Mean { mean: v, se: 0.05 * v };
    let pts: Vec<PointResult> = (0..6)
        .map(|k| {
            let f = 20.0 * 2f64.powi(k);
            PointResult {
                index: k as usize,
                params: [("f".to_string(), f)].into_iter().collect(),
                frequency_hz: f,
                amplitude_m: 2.6e-5,
                s: 1e-3 * f / 20.0,
                gamma: 1.0,
                k_j: m(1e-4 * f / (1.0 + (f / 200.0).powi(2))),
                k_plateau: true,
                k_rot_j: m(1e-5),
                vane_omega_rad_s: Some(m(1.0)),
                vane_k_v_j: Some(1e-7),
                vane_k_v_se: Some(1e-8),
                floor_collisions_per_s: m(10.0 * f),
                power_in_w: m(1e-3),
                power_dissipated_w: m(1e-3),
                power_sliding_w: m(1e-4),
                lid_z_m: Some(m(0.03)),
                lid_peaks: vec![(f, 1e-6)],
                tau_c_s: Some(1e-3),
                s_c_m: Some(1e-5),
                v_xy_m_s: Some(1e-2),
                samples: 100,
                window_s: 0.1,
                msd: (1..20).map(|j| (j as f64 * 1e-4, 1e-12 * j as f64)).collect(),
            }
        })
        .collect();
    std::fs::write(dir.join("points.json"), serde_json::to_vec(&pts).unwrap()).unwrap();
    // a lid series for the spectra figure: z = 0.03 + 1e-6 sin(2 pi f t)
    std::fs::create_dir_all(dir.join("series")).unwrap();
    for p in &pts {
        let mut csv = String::from("replica,step,t_s,lid_z_m\n");
        for k in 0..256 {
            let t = k as f64 * 1e-4;
            csv += &format!("0,{k},{t},{}\n", 0.03 + 1e-6 * (2.0 * std::f64::consts::PI * p.frequency_hz * t).sin());
        }
        std::fs::write(dir.join("series").join(format!("p{:04}.csv", p.index)), csv).unwrap();
    }
    let files = vibrodem::plot::plot_dir(&dir).unwrap();
    assert!(files.len() >= 12, "{files:?}");
    assert!(files.iter().any(|f| f.ends_with("lid_spectra.png")));
    for f in &files {
        let img = image::open(f).unwrap().to_rgb8();
        let dark = img.pixels().filter(|p| p.0.iter().all(|c| *c < 100)).count();
        assert_eq!(img.dimensions(), (900, 640));
        assert!(dark > 2000, "{} looks empty ({dark} dark pixels)", f.display());
    }
    eprintln!("{} figures drawn", files.len());
}

#[test]
fn samples_do_not_depend_on_how_the_run_is_cut() {
    // A sample reads what the passes of its level left (the pair observables are stored only on
    // the levels that are sampled, the last level of each submission and when priming): a poured
    // bed advanced 6000 steps in one call, sampled every 750 (mid-submission: submissions are
    // 512 steps), must give the samples of the same run advanced 750 steps at a time.
    let s = scene_with(
        vibrodem::scenario::DEFAULT_SCENARIO,
        &["particles.random.box_hi_m=[0.02, 0.02, 0.032]", "particles.random.speed_m_s=0.5"],
    );
    let whole = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap().advance(6000, 750).unwrap();
    let mut cut = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    let pieces: Vec<_> = (0..8).flat_map(|_| cut.advance(750, 750).unwrap().remove(0)).collect();
    assert_eq!(whole[0].len(), 8);
    let touching = whole[0].iter().filter(|a| a.get(field::CONTACTS) > 10.0).count();
    assert!(touching >= 4, "the bed must be in contact in most samples");
    assert_eq!(whole[0], pieces);
}
