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
        assert!(dump.contains("ITEM: ATOMS id type x y z vx vy vz wx wy wz fx fy fz"));
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["steps"], 20000);
        assert!(summary["particle_steps_per_s"].as_f64().unwrap() > 0.0);
        let (rebuilds, contacts) =
            (summary["neighbor_rebuilds"].as_u64().unwrap(), summary["final"]["contacts"].as_f64().unwrap());
        eprintln!("run {k}: {rebuilds} list rebuilds, {contacts} contacts at the end");
        assert!(rebuilds >= 100 && contacts >= 300.0, "the determinism check needs a dense bed and many rebuilds");
        assert!(files_in(&out).iter().all(|f| !f.ends_with(".tmp")), "temporary files left: {:?}", files_in(&out));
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
    let err = expect_error("unstable", &text, &["--allow-large-dt"], 3);
    assert!(err.contains("run stopped") && err.contains("grain id"), "diagnostic must say what and where");
}
