//! The manual stays true to the program: the reports each profile writes, the generated
//! scenario reference, and the commands README.md gives.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrodem"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrodem-docs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{what}: exit {:?}: {err}", o.status.code());
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn first_line(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap().lines().next().unwrap_or("").to_string()
}

/// `vibrodem report ARGS` run in `d` (the sweeps' work folder d/w).
fn report(d: &Path, args: &[&str], out: Option<&Path>) -> Output {
    let mut c = bin();
    c.current_dir(d).arg("report").args(args).args(["--no-run", "--work", "w"]);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    c.output().unwrap()
}

/// Each profile writes its own file, and a shorter profile never overwrites the report of a
/// longer one without --force (the sweeps are not run: --no-run on an empty work folder).
#[test]
fn each_report_profile_writes_its_own_file_and_spares_a_longer_ones() {
    let d = tmpdir("report");
    // the default files, relative to where it runs
    ok(report(&d, &["--quick"], None), "quick");
    assert_eq!(first_line(&d.join("docs/reproduction-quick.md")), "# Reproduction report (quick profile)");
    assert!(!d.join("docs/reproduction.md").exists(), "the quick report went to the standard one's file");
    ok(report(&d, &["--profile", "standard"], None), "standard");
    assert_eq!(first_line(&d.join("docs/reproduction.md")), "# Reproduction report (standard profile)");
    ok(report(&d, &["--profile", "full"], None), "full");
    assert_eq!(first_line(&d.join("docs/reproduction-full.md")), "# Reproduction report (full profile)");
    assert_eq!(first_line(&d.join("docs/reproduction-quick.md")), "# Reproduction report (quick profile)");

    // --out onto a longer profile's report: refused before anything runs, the file untouched
    let (quick, standard, full) =
        (d.join("docs/reproduction-quick.md"), d.join("docs/reproduction.md"), d.join("docs/reproduction-full.md"));
    let before = std::fs::read(&standard).unwrap();
    let o = report(&d, &["--quick"], Some(&standard));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("standard profile") && err.contains("--force") && err.contains("--out"), "{err}");
    assert!(!err.contains("adapter:"), "the refusal must come before the work: {err}");
    assert_eq!(std::fs::read(&standard).unwrap(), before);
    // the full report is spared by the standard profile too
    assert_eq!(report(&d, &["--profile", "standard"], Some(&full)).status.code(), Some(2));
    // a longer profile over a shorter one's, and --force, are allowed
    ok(report(&d, &["--profile", "standard"], Some(&quick)), "standard over quick");
    assert_eq!(first_line(&quick), "# Reproduction report (standard profile)");
    ok(report(&d, &["--quick", "--force"], Some(&standard)), "--force");
    assert_eq!(first_line(&standard), "# Reproduction report (quick profile)");
}
