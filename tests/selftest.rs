//! The selftest's checks (src/selftest/checks.rs), one test each: what `vibrodem selftest`
//! checks on a user's adapter is what the suite asserts here, defined once. The long variants
//! (Mode::Full) run where they fit the suite; the vane's 1e6 steps do not (quick: 2e4).

mod common;
use common::gpu;

use vibrodem::selftest::{self, Mode};

fn check(name: &str, mode: Mode) {
    selftest::run_check(gpu(), name, mode).unwrap_or_else(|e| panic!("{name}: {e:#}")).assert_pass();
}

#[test]
fn numerics_of_this_adapter_sqrt_sin_cos_and_nan_tests() {
    check("numerics", Mode::Full);
}

#[test]
fn a_grazing_pair_gives_no_nan_and_no_force_at_zero_overlap() {
    check("grazing", Mode::Full);
}

#[test]
fn a_nan_velocity_stops_the_run_as_non_finite() {
    check("non-finite", Mode::Full);
}

#[test]
fn elastic_hertz_impacts_match_the_closed_form() {
    check("hertz", Mode::Full);
}

#[test]
fn damped_restitution_matches_the_f64_twin_and_falls_with_speed() {
    check("restitution", Mode::Full);
}

#[test]
fn a_sliding_grain_rolls_at_five_sevenths_of_its_speed() {
    check("rolling", Mode::Full);
}

#[test]
fn a_grain_hitting_the_lid_and_the_vane_bounces_as_two_bodies() {
    check("two-bodies", Mode::Full);
}

#[test]
fn the_vane_spins_up_as_torque_over_inertia_with_its_members_where_the_angle_puts_them() {
    check("vane", Mode::Quick);
}

#[test]
fn the_floor_counter_counts_bounces() {
    check("floor-counter", Mode::Full);
}

#[test]
fn a_rattling_cluster_follows_the_f64_twin() {
    check("cluster", Mode::Full);
}

#[test]
fn a_driven_clusters_energy_channels_match_the_f64_twin() {
    check("energy", Mode::Full);
}

#[test]
fn hard_cases_stay_stable() {
    check("hard-cases", Mode::Full);
}

#[test]
fn the_same_scene_gives_the_same_bits_alone_twice_and_in_a_batch() {
    check("determinism", Mode::Full);
}

#[test]
fn every_check_has_a_test_here() {
    let src = include_str!("selftest.rs");
    for c in selftest::all() {
        assert!(src.contains(&format!("check(\"{}\"", c.name)), "selftest check {} has no test", c.name);
    }
}

#[test]
fn the_command_prints_its_rows_writes_selftest_json_and_exits_by_the_verdict() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("vibrodem-selftest-cli-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_vibrodem"))
        .args(["selftest", "--quick", "--only", "numerics", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        text.contains("pass  trigonometry")
            && text.lines().any(|l| l.ends_with(" s)") && l.contains(" passed, 0 failed")),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("selftest.json")).unwrap()).unwrap();
    assert_eq!(json["passed"], true);
    assert!(json["provenance"]["adapter"].as_str().unwrap().contains(&gpu().info.name));
    assert!(json["rows"]
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["check"] == "trigonometry" || r["check"] == "grazing" || r["check"] == "non-finite"));
    std::fs::remove_dir_all(&dir).ok();
    // a check that does not exist: a usage error that lists the checks
    let bad = Command::new(env!("CARGO_BIN_EXE_vibrodem")).args(["selftest", "--only", "nosuch"]).output().unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert!(err.contains("nosuch") && err.contains("hard-cases"), "{err}");
}

#[test]
fn adapters_says_which_are_usable_and_which_a_run_picks() {
    use std::process::Command;
    let out = Command::new(env!("CARGO_BIN_EXE_vibrodem")).arg("adapters").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let name = &gpu().info.name;
    assert!(text.lines().any(|l| l.starts_with("usable") && l.contains(name.as_str())), "{text}");
    assert!(text.lines().all(|l| l.starts_with("usable") || l.starts_with("unusable")), "{text}");
    let chosen = Command::new(env!("CARGO_BIN_EXE_vibrodem")).args(["adapters", "--chosen"]).output().unwrap();
    let line = String::from_utf8_lossy(&chosen.stdout);
    assert_eq!(line.trim(), gpu().describe(), "adapters --chosen names the adapter a run gets");
}
