//! The command line on real files: determinism of results, clear errors for bad input, and
//! no result files left behind by a failed run.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrodem"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrodem-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files_in(d: &Path) -> Vec<String> {
    match std::fs::read_dir(d) {
        Ok(rd) => rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect(),
        Err(_) => Vec::new(),
    }
}

const SMALL: &str = include_str!("data/small_bed.toml");

/// Runs `vibrodem run` on `text`, expecting failure with exit code `code` (README: exit codes);
/// returns stderr and checks nothing was written.
fn expect_error(name: &str, text: &str, extra: &[&str], code: i32) -> String {
    let d = tmpdir(name);
    let scen = d.join("scene.toml");
    std::fs::write(&scen, text).unwrap();
    let out = d.join("out");
    let o = bin().arg("run").arg(&scen).arg("--out").arg(&out).args(extra).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    eprintln!("{name}: exit {:?}, stderr: {}", o.status.code(), err.trim());
    assert!(!o.status.success(), "{name}: bad input was accepted");
    assert_eq!(o.status.code(), Some(code), "{name}: exit code");
    assert!(!err.contains("panicked"), "{name}: panicked instead of a clear error");
    assert!(files_in(&out).is_empty(), "{name}: result files were written: {:?}", files_in(&out));
    err
}

#[test]
fn same_scenario_and_seed_give_identical_series() {
    // The bundled default scene (400 grains poured into a vibrated box, 2e4 steps): a dense bed
    // with hundreds of contacts and ~200 list rebuilds; two runs give the same bytes.
    let d = tmpdir("determinism");
    let mut csv = Vec::new();
    for k in 0..2 {
        let out = d.join(format!("out{k}"));
        let o = bin().arg("run").arg("--out").arg(&out).arg("--dump-every").arg("10000").output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        csv.push(std::fs::read(out.join("series.csv")).unwrap());
        let dump = std::fs::read_to_string(out.join("dump.lammpstrj")).unwrap();
        assert_eq!(dump.matches("ITEM: TIMESTEP").count(), 3, "dumps at steps 0, 10000, 20000");
        assert!(dump.contains("ITEM: ATOMS id type mol x y z vx vy vz omegax omegay omegaz fx fy fz"));
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["steps"], 20000);
        assert!(summary["particle_steps_per_s"].as_f64().unwrap() > 0.0);
        let (rebuilds, contacts) =
            (summary["neighbor_rebuilds"].as_u64().unwrap(), summary["final"]["contacts"].as_f64().unwrap());
        eprintln!("run {k}: {rebuilds} list rebuilds, {contacts} contacts at the end");
        assert!(rebuilds >= 100 && contacts >= 300.0, "the determinism check needs a dense bed and many rebuilds");
        assert!(files_in(&out).iter().all(|f| !f.contains(".tmp")), "temporary files left: {:?}", files_in(&out));
    }
    assert!(csv[0].len() > 10_000);
    assert_eq!(csv[0], csv[1], "two runs of the same scenario and seed differ");
}

#[test]
fn set_overrides_reach_the_scene() {
    let d = tmpdir("set");
    let scen = d.join("scene.toml");
    std::fs::write(&scen, SMALL).unwrap();
    let out = d.join("out");
    let o = bin()
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(&out)
        .args(["--set", "particles.random.count=12", "--set", "walls.0.motion.frequency_hz=50", "--steps", "100"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["grains"], 12);
    assert_eq!(summary["steps"], 100);
}

#[test]
fn unknown_key_is_a_clear_error() {
    let err = expect_error("unknown-key", &SMALL.replace("seed = 9", "seed = 9\nsead = 3"), &[], 2);
    assert!(err.contains("sead") && err.contains("scene.toml"), "message must name the key and file");
}

#[test]
fn negative_radius_is_a_clear_error() {
    let err = expect_error("negative-radius", &SMALL.replace("radius_m = 2e-3", "radius_m = -2e-3"), &[], 2);
    assert!(
        err.contains("particles.random.radius_m") && err.contains("> 0"),
        "message must name the key and the range"
    );
}

#[test]
fn unreadable_particle_file_is_a_clear_error() {
    let text =
        SMALL.split("[particles.random]").next().unwrap().to_string() + "[particles]\nfile = \"no-such-bed.csv\"\n";
    let err = expect_error("missing-file", &text, &[], 2);
    assert!(err.contains("no-such-bed.csv") && err.contains("particles.file"));
}

#[test]
fn too_large_dt_is_refused_unless_allowed() {
    let text = SMALL.replace("dt_s = 5e-6", "dt_s = 5e-4");
    let err = expect_error("large-dt", &text, &[], 2);
    assert!(err.contains("run.dt_s") && err.contains("contact"), "message must name the key and why");
    // --allow-large-dt turns the refusal into a warning (this scene then blows up or not; it must not panic)
    let d = tmpdir("large-dt-allowed");
    let scen = d.join("scene.toml");
    std::fs::write(&scen, &text).unwrap();
    let o = bin()
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(d.join("out"))
        .arg("--allow-large-dt")
        .arg("--steps")
        .arg("50")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning"));
}

#[test]
fn missing_adapter_fails_loudly_with_install_hint() {
    let d = tmpdir("no-adapter");
    let o = bin()
        .env("VIBRODEM_ADAPTER", "no-such-adapter-xyz")
        .arg("run")
        .arg("--out")
        .arg(d.join("out"))
        .arg("--steps")
        .arg("10")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "a missing adapter is a runtime error");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(files_in(&d.join("out")).is_empty());
}

#[test]
fn unstable_run_stops_with_a_diagnostic_and_no_results() {
    // far too soft and too fast: the first impact overlaps beyond the bound
    let text = SMALL.replace("k_n = 6.1e7", "k_n = 1e3").replace("speed_m_s = 0.1", "speed_m_s = 3.0");
    let d = tmpdir("unstable");
    let scen = d.join("scene.toml");
    std::fs::write(&scen, &text).unwrap();
    let out = d.join("out");
    let o = bin().arg("run").arg(&scen).arg("--out").arg(&out).arg("--allow-large-dt").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    eprintln!("unstable: exit {:?}, stderr: {}", o.status.code(), err.trim());
    assert_eq!(o.status.code(), Some(3), "an unstable run exits with code 3");
    assert!(
        err.contains("run stopped") && err.contains("grain id") && err.contains("at step"),
        "diagnostic must say what and where"
    );
    // no results, only the state it had at its last good check, which loads and exports
    assert_eq!(files_in(&out), vec!["last_good.state".to_string()], "only the last good state is left");
    assert!(err.contains("last_good.state"), "the message must say where the last good state is");
    let st = vibrodem::state::State::load(&out.join("last_good.state")).unwrap();
    assert!(st.info.contains("step"), "{}", st.info);
    let dump = d.join("last_good.lammpstrj");
    let o = bin()
        .arg("export")
        .arg(out.join("last_good.state"))
        .args(["--format", "lammps", "--out"])
        .arg(&dump)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Waits until `path` exists (a child's first checkpoint), at most 60 s.
fn wait_for(path: &Path) {
    let t = std::time::Instant::now();
    while !path.exists() {
        assert!(t.elapsed().as_secs() < 60, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A pseudo-random delay of 0..max_ms (from the clock): the kill lands at an arbitrary step.
fn random_delay(max_ms: u64) -> std::time::Duration {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos() as u64;
    std::time::Duration::from_millis(nanos % max_ms)
}

#[test]
fn a_run_killed_and_resumed_gives_the_uninterrupted_series() {
    // The default scene (2e4 steps) with a checkpoint every 1000 steps and a gzipped dump every
    // 5000, killed with SIGKILL at a random moment after its first checkpoint, then resumed:
    // series.csv and the dump are bitwise the uninterrupted run's.
    let d = tmpdir("resume");
    let (full, cut) = (d.join("full"), d.join("cut"));
    let common = ["--dump-every", "5000", "--dump", "frames.lammpstrj.gz"];
    let o = bin().arg("run").arg("--out").arg(&full).args(common).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut child =
        bin().arg("run").arg("--out").arg(&cut).args(common).args(["--checkpoint-every", "1000"]).spawn().unwrap();
    wait_for(&cut.join("checkpoint.bin"));
    std::thread::sleep(random_delay(2500));
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    if status.success() {
        eprintln!("the run finished before the kill: nothing to resume; the test proves less this time");
        return;
    }
    assert!(!cut.join("series.csv").exists(), "a killed run left results");
    let ck = std::fs::read(cut.join("checkpoint.bin")).unwrap();
    let step: String = String::from_utf8_lossy(&ck[..ck.iter().position(|&c| c == b'}').unwrap() + 1]).into_owned();
    eprintln!(
        "killed; last checkpoint header: {}",
        step.lines().nth(1).unwrap_or("").chars().take(120).collect::<String>()
    );
    let o = bin().arg("run").arg("--resume").arg(&cut).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(full.join("series.csv")).unwrap(),
        std::fs::read(cut.join("series.csv")).unwrap(),
        "resumed series differs"
    );
    assert_eq!(
        std::fs::read(full.join("frames.lammpstrj.gz")).unwrap(),
        std::fs::read(cut.join("frames.lammpstrj.gz")).unwrap(),
        "resumed dump differs"
    );
    assert!(!cut.join("checkpoint.bin").exists(), "a finished run keeps no checkpoint");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(cut.join("summary.json")).unwrap()).unwrap();
    let from = summary["resumed_from_step"].as_u64().unwrap();
    eprintln!("resumed from step {from}: series and dump bitwise equal");
    assert!(from >= 1000 && from.is_multiple_of(1000));
    for key in ["vibrodem_version", "git_commit", "adapter", "scenario_hash"] {
        assert!(summary["provenance"][key].is_string(), "provenance lacks {key}");
    }
}

#[test]
fn damaged_or_foreign_checkpoints_are_refused() {
    let d = tmpdir("ckpt-refusals");
    let out = d.join("run");
    let mut child = bin().arg("run").arg("--out").arg(&out).args(["--checkpoint-every", "500"]).spawn().unwrap();
    wait_for(&out.join("checkpoint.bin"));
    std::thread::sleep(std::time::Duration::from_millis(200));
    child.kill().unwrap();
    child.wait().unwrap();
    let good = std::fs::read(out.join("checkpoint.bin")).unwrap();
    // damaged
    let mut bad = good.clone();
    let k = bad.len() - 40;
    bad[k] ^= 0x10;
    std::fs::write(out.join("checkpoint.bin"), &bad).unwrap();
    let o = bin().arg("run").arg("--resume").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("checksum") && err.contains("checkpoint.bin"), "{err}");
    // made by another scenario
    std::fs::write(out.join("checkpoint.bin"), &good).unwrap();
    let resolved = std::fs::read_to_string(out.join("scenario.resolved.toml")).unwrap();
    std::fs::write(out.join("scenario.resolved.toml"), resolved.replace("seed = 7", "seed = 8")).unwrap();
    let o = bin().arg("run").arg("--resume").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another scenario"), "{err}");
}

#[test]
fn dumps_come_every_n_steps_with_time_and_ovito_columns() {
    // --dump-every 3000 on the 20000-step default scene: frames at 0, 3000, ..., 18000
    let d = tmpdir("dump-cadence");
    let out = d.join("run");
    let o = bin().arg("run").arg("--out").arg(&out).args(["--dump-every", "3000"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dump = std::fs::read_to_string(out.join("dump.lammpstrj")).unwrap();
    let steps: Vec<u64> =
        dump.split("ITEM: TIMESTEP\n").skip(1).map(|f| f.lines().next().unwrap().parse().unwrap()).collect();
    assert_eq!(steps, (0..=18000).step_by(3000).collect::<Vec<u64>>());
    assert_eq!(dump.matches("ITEM: TIME\n").count(), steps.len());
    assert!(
        dump.contains("ITEM: ATOMS id type mol x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz radius mass")
    );
    let t: f64 = dump.split("ITEM: TIME\n").nth(2).unwrap().lines().next().unwrap().parse().unwrap();
    assert!((t - 3000.0 * 5e-6).abs() < 1e-12, "time of frame 1: {t}");
}

#[test]
fn a_state_exported_as_csv_reads_back_as_the_same_grains() {
    let d = tmpdir("export");
    let scen = d.join("scene.toml");
    std::fs::write(&scen, SMALL).unwrap();
    let st = d.join("bed.state");
    let o = bin()
        .args(["prepare"])
        .arg(&scen)
        .arg("--out")
        .arg(&st)
        .args(["--set", "prepare.max_steps=4000", "--set", "prepare.settled_ke_j=1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (fmt, name) in [("csv", "grains.csv"), ("lammps", "grains.lammpstrj"), ("vtu", "grains.vtu")] {
        let o = bin().arg("export").arg(&st).args(["--format", fmt]).arg("--out").arg(d.join(name)).output().unwrap();
        assert!(o.status.success(), "{fmt}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // a LAMMPS data file needs the scenario (its domain is the box), and holds every grain as saved
    let o =
        bin().arg("export").arg(&st).args(["--format", "lammps-data", "--out"]).arg(d.join("x.data")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--scenario"), "{err}");
    let o = bin()
        .arg("export")
        .arg(&st)
        .args(["--format", "lammps-data", "--scenario"])
        .arg(&scen)
        .arg("--out")
        .arg(d.join("grains.data"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let data = std::fs::read_to_string(d.join("grains.data")).unwrap();
    let g0 = &vibrodem::state::State::load(&st).unwrap().grains[0];
    assert!(data.contains("\n30 atoms\n") && data.contains("Atoms # sphere") && data.contains("\nVelocities\n"));
    let first = format!("\n1 1 {:?} ", 2.0 * g0.radius_m);
    let line = data.lines().find(|l| format!("\n{l} ").starts_with(&first)).expect("atom 1");
    let x: Vec<f64> = line.split_whitespace().skip(4).map(|v| v.parse().unwrap()).collect();
    assert_eq!(x, g0.x_m.to_vec(), "atom 1's position is grain 0's, to the last bit");
    let vtu = std::fs::read_to_string(d.join("grains.vtu")).unwrap();
    assert!(vtu.contains("<Piece NumberOfPoints=\"30\" NumberOfCells=\"30\">") && vtu.contains("velocity_m_s"));
    assert!(std::fs::read_to_string(d.join("grains.lammpstrj")).unwrap().contains("ITEM: NUMBER OF ATOMS\n30\n"));
    // the CSV as the particle source of the same scene gives the state's grains
    let from_csv =
        SMALL.split("[particles.random]").next().unwrap().to_string() + "[particles]\nfile = \"grains.csv\"\n";
    let scen2 = d.join("from_csv.toml");
    std::fs::write(&scen2, from_csv).unwrap();
    let a = vibrodem::state::State::load(&st).unwrap();
    let s = vibrodem::scenario::load_file(&scen2, &[]).unwrap();
    assert_eq!(s.particles.len(), a.grains.len());
    for (p, q) in s.particles.iter().zip(&a.grains) {
        assert_eq!(
            (p.id, p.x_m, p.v_m_s, p.w_rad_s, p.radius_m, p.mass_kg),
            (q.id, q.x_m, q.v_m_s, q.w_rad_s, q.radius_m, q.mass_kg)
        );
    }
}

#[test]
fn a_sweep_killed_mid_point_continues_from_its_checkpoint() {
    let d = tmpdir("sweep-resume");
    let scen = d.join("sweep.toml");
    std::fs::write(&scen, include_str!("data/sweep_bed.toml")).unwrap();
    let args = |out: &Path| {
        let mut c = bin();
        c.arg("sweep")
            .arg(&scen)
            .args(["--over", "f=100,200", "--set", "sweep.window_s=0.05", "--checkpoint-every", "1000", "--out"])
            .arg(out);
        c
    };
    let (full, cut) = (d.join("full"), d.join("cut"));
    let o = args(&full).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut child = args(&cut).spawn().unwrap();
    wait_for(&cut.join("checkpoints/batch-0-1.bin"));
    std::thread::sleep(random_delay(300));
    child.kill().unwrap();
    let finished = child.wait().unwrap().success();
    let o = args(&cut).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let line = err.lines().find(|l| l.contains("continuing points")).unwrap_or("the first run had finished");
    eprintln!("rerun: {line}");
    assert!(finished || err.contains("continuing points"), "the rerun did not use the checkpoint: {err}");
    assert_eq!(std::fs::read(full.join("points.csv")).unwrap(), std::fs::read(cut.join("points.csv")).unwrap());
    assert_eq!(
        std::fs::read(full.join("series/p0001.csv")).unwrap(),
        std::fs::read(cut.join("series/p0001.csv")).unwrap()
    );
}

/// `vibrodem accuracy --quick`, the form CI runs: the report, its figure and the effects table are
/// written, and the numbers in its table say what the physics says they must: the damped
/// restitution error falls with dt (a first-order error in the damping force), the analytic cases
/// at the paper's dt are within their stated bounds, split positions keep the cluster far closer
/// to its f64 twin than plain f32, and the skin and rebuild knobs change no number.
#[test]
fn accuracy_quick_writes_its_report_and_its_numbers_hold() {
    let d = tmpdir("accuracy");
    let md = d.join("docs/accuracy.md");
    let o =
        bin().arg("accuracy").arg("--quick").arg("--out").arg(&md).arg("--work").arg(d.join("work")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&md).unwrap();
    let png = std::fs::read(d.join("docs/figures/accuracy_pareto.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "the Pareto figure is not a PNG");
    let row = |name: &str| -> Vec<String> {
        let line =
            text.lines().find(|l| l.starts_with(&format!("| {name} |"))).unwrap_or_else(|| panic!("no row {name}"));
        line.split('|').map(|c| c.trim().to_string()).filter(|c| !c.is_empty()).collect()
    };
    let num = |r: &[String], col: usize| -> f64 { r[col].parse().unwrap_or_else(|_| panic!("{:?} column {col}", r)) };
    let paper = row("dt 1x (paper)");
    eprintln!("paper row: {paper:?}");
    assert!(num(&paper, 2).abs() < 1e-3, "contact time error {}", paper[2]);
    assert!(num(&paper, 3).abs() < 3e-3, "restitution error {}", paper[3]);
    assert!(num(&paper, 4).abs() < 2e-3, "5/7 rolling error {}", paper[4]);
    assert!(num(&paper, 5) < 1e-7, "cluster distance {} m", paper[5]);
    let e: Vec<f64> = ["dt 0.25x", "dt 1x (paper)", "dt 2x"].iter().map(|n| num(&row(n), 3).abs()).collect();
    assert!(e[0] < e[1] && e[1] < e[2], "restitution error does not fall with dt: {e:?}");
    let plain = row("plain f32 positions");
    assert!(num(&plain, 5) > 10.0 * num(&paper, 5), "split positions gain nothing: {} vs {}", plain[5], paper[5]);
    for knob in ["skin 0.05 d", "skin 0.5 d", "rebuild every step"] {
        assert_eq!(row(knob)[2..9], paper[2..9], "{knob} changed a number");
    }
    for use_ in ["quick look", "production sweep", "validation"] {
        assert!(text.contains(&format!("- **{use_}**: dt ")), "no recommendation for {use_}");
    }
    assert!(text.contains("vs full") && text.contains("- body \"lid\""), "no effects table");
}

/// `report` refuses a profile or part it does not have, naming the valid ones, before it touches
/// an adapter or a file.
#[test]
fn report_names_its_profiles_and_parts() {
    let d = tmpdir("report_bad");
    let o = bin().args(["report", "--profile", "medium", "--work"]).arg(&d).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("medium") && err.contains("quick, standard, full"), "{err}");
    let o = bin().args(["report", "--quick", "--only", "vain", "--work"]).arg(&d).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("vain") && err.contains("gamma_n, k_n, A, vane, lammps, vane_lammps"), "{err}");
}
