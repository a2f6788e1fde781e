//! Interrupted runs with bodies and tracers (issue 28 item 5): a sweep of two replicas of a bed
//! with a lid and a vane, killed with SIGKILL while it runs and rerun from its checkpoint; and a
//! checkpoint put back into a simulation, which then advances as the uninterrupted run does.

mod common;
use common::*;

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::Command;

use vibrodem::sim::Simulation;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrodem-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The lid and vane bed (common::lid_vane_bed) at 200 Hz (a sweep over f changes it), dt 5 us.
fn bed() -> String {
    lid_vane_bed(5e-6, 1, 20, 200.0)
}

fn wait_for(path: &Path) {
    let t = std::time::Instant::now();
    while !path.exists() {
        assert!(t.elapsed().as_secs() < 60, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

#[test]
fn a_sweep_of_a_lid_and_vane_bed_killed_mid_run_resumes_to_the_uninterrupted_series() {
    // Two points (f = 150, 300 Hz) in one batch of two replicas, 5 tracers each, 0.01 s
    // transient + 0.02 s window (6000 steps), a checkpoint every 500 steps. The cut run is
    // killed (SIGKILL) 0.1 s after its first checkpoint appears, when about a tenth of it has run:
    // the test asserts that the signal ended it (not its own exit), that it left no results and
    // that its checkpoint is short of the end; the rerun says it continues from the checkpoint.
    // Then points.csv and both points' series (the bodies' columns z, v_z, omega_z, force and
    // torque, and the tracers' among them) are bitwise the uninterrupted run's.
    let d = tmpdir("sweep");
    let scen = d.join("bed.toml");
    std::fs::write(&scen, bed() + "[sweep]\ntransient_s = 0.01\nwindow_s = 0.02\ntracers = 5\nbatch = 2\n").unwrap();
    let args = |out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_vibrodem"));
        c.arg("sweep").arg(&scen).args(["--over", "f=150,300", "--checkpoint-every", "500", "--out"]).arg(out);
        c
    };
    let (full, cut) = (d.join("full"), d.join("cut"));
    let t0 = std::time::Instant::now();
    let o = args(&full).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full_s = t0.elapsed().as_secs_f64();
    let mut child = args(&cut).stderr(std::process::Stdio::null()).spawn().unwrap();
    let ckpt = cut.join("checkpoints/batch-0-1.bin");
    wait_for(&ckpt);
    std::thread::sleep(std::time::Duration::from_millis(100));
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(9), "the sweep was not killed by the signal: {status:?}");
    assert!(!cut.join("points.csv").exists(), "the killed sweep left results: it had finished");
    let ck = std::fs::read(&ckpt).unwrap();
    let header = String::from_utf8_lossy(&ck[..ck.iter().position(|&c| c == b'}').unwrap() + 1]).into_owned();
    let o = args(&cut).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let line =
        err.lines().find(|l| l.contains("continuing points")).unwrap_or_else(|| panic!("no checkpoint used: {err}"));
    let from: u64 = line.split("at step ").nth(1).unwrap().trim().parse().unwrap();
    eprintln!(
        "uninterrupted sweep {full_s:.1} s; killed by signal 9 with its checkpoint at step {from} of 6000 ({}); rerun: {line}",
        header.lines().last().unwrap_or("").chars().take(80).collect::<String>()
    );
    assert!(from > 0 && from < 6000 && from.is_multiple_of(500), "the checkpoint is not mid-run: step {from}");
    assert_eq!(std::fs::read(full.join("points.csv")).unwrap(), std::fs::read(cut.join("points.csv")).unwrap());
    for p in ["series/p0000.csv", "series/p0001.csv"] {
        let (a, b) = (std::fs::read_to_string(full.join(p)).unwrap(), std::fs::read_to_string(cut.join(p)).unwrap());
        let head: Vec<&str> = a.lines().next().unwrap().split(',').collect();
        for col in ["vane_omega_z_rad_s", "vane_tz_N_m", "lid_z_m", "lid_fz_N", "tracer4_x_hi_m"] {
            let k = head.iter().position(|h| *h == col).unwrap_or_else(|| panic!("{p}: no column {col} in {head:?}"));
            let vals: Vec<&str> = a.lines().skip(1).map(|l| l.split(',').nth(k).unwrap()).collect();
            assert!(vals.iter().any(|v| *v != vals[0]), "{p}: {col} never changes: the test would see nothing");
        }
        assert!(a == b, "{p}: the resumed series differs from the uninterrupted one");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_checkpoint_put_back_advances_as_the_uninterrupted_run() {
    // Two replicas of the bed (f = 150, 300 Hz) with two tracers each: run A advances 1000 steps,
    // is saved (Simulation::gpu_state), advances 1000 more, is put back to the save and advances
    // the same 1000 again; run B advances 2000 steps straight. The states (grains and both
    // bodies' members) and the series of the 1000 steps after the save are bitwise equal in all
    // three; and the steps after the save move the state (so an empty restore would show).
    let gpu = gpu();
    let scenes: Vec<_> = [150.0, 300.0]
        .iter()
        .map(|f| {
            let mut s = scene(&bed().replace("frequency_hz = 200.0", &format!("frequency_hz = {f:?}")));
            s.tracers = vec![0, 9];
            s
        })
        .collect();
    assert!(scenes[0].walls[0] != scenes[1].walls[0], "the two replicas have different drives");
    let mut a = Simulation::new(gpu, &scenes).unwrap();
    a.advance(1000, 20).unwrap();
    let (step, saved) = (a.step, a.gpu_state().unwrap());
    let at_save = a.read_state().unwrap();
    let first = a.advance(1000, 20).unwrap();
    let first_st = a.read_state().unwrap();
    a.set_gpu_state(step, &saved).unwrap();
    assert_eq!(a.read_state().unwrap(), at_save, "the state put back is the one saved");
    let again = a.advance(1000, 20).unwrap();
    let again_st = a.read_state().unwrap();
    let mut b = Simulation::new(gpu, &scenes).unwrap();
    let straight = b.advance(2000, 20).unwrap();
    let straight_st = b.read_state().unwrap();
    assert!(first_st != at_save, "1000 steps must move the state");
    assert_eq!(again_st, first_st, "after the restore the run does not advance as it did");
    assert_eq!(again_st, straight_st, "after the restore the run departs from the uninterrupted one");
    for r in 0..2 {
        assert!(again[r] == first[r], "replica {r}: the series after the restore differs");
        assert!(again[r][..] == straight[r][50..], "replica {r}: the series differs from the uninterrupted run's");
    }
    eprintln!(
        "restored at step {step}: 1000 more steps give bitwise the states and series of the first pass and of the uninterrupted run"
    );
}
