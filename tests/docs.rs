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

/// docs/scenarios.md is the output of `vibrodem scenario-doc`, byte for byte.
#[test]
fn docs_scenarios_md_is_the_generated_reference() {
    let text = ok(bin().arg("scenario-doc").output().unwrap(), "scenario-doc");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenarios.md");
    let file = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        text == file,
        "docs/scenarios.md is not the output of `vibrodem scenario-doc` (the scenario keys changed?): regenerate \
         it with `cargo run --release -- scenario-doc --out docs/scenarios.md`"
    );
    assert!(text.lines().filter(|l| l.starts_with("| `")).count() >= 60, "too few keys");
}

/// A value out of range is refused with the range docs/scenarios.md gives for its key.
#[test]
fn a_bad_value_is_refused_with_the_range_the_reference_gives() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenarios.md")).unwrap();
    let valid = |key: &str| -> String {
        let row = doc.lines().find(|l| l.starts_with(&format!("| `{key}` |"))).unwrap_or_else(|| panic!("no {key}"));
        row.split(" | ").nth(4).unwrap().to_string()
    };
    let scen = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small_bed.toml");
    for (set, shown, key) in [
        ("run.max_overlap_ratio=1.5", "run.max_overlap_ratio", "run.max_overlap_ratio"),
        ("materials.grain.k_n=0", "materials.grain.k_n", "materials.NAME.k_n"),
        ("walls.0.motion.frequency_hz=-1", "walls[0].motion.frequency_hz", "walls[].motion.frequency_hz"),
        ("particles.random.count=0", "particles.random.count", "particles.random.count"),
        ("run.max_neighbors=2000", "run.max_neighbors", "run.max_neighbors"),
        ("prepare.check_every=0", "prepare.check_every", "prepare.check_every"),
    ] {
        let o = bin().arg("check").arg(&scen).args(["--set", set]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        let want = valid(key);
        assert!(
            err.contains("small_bed.toml") && err.contains(&format!("`{shown}`")) && err.contains(&want),
            "{set}: the message must name the file, the key and the range `{want}`: {err}"
        );
    }
}

/// The commands of README.md's five-minute tour, in order, as written but at reduced size (few
/// steps, short windows), from a folder holding the repository's scenarios; the ones README
/// marks *long* or *on a GPU* are left out (the report, the selftest and the benchmark, which take
/// minutes to hours on a CPU adapter). Each must succeed and leave what it says.
#[test]
fn the_readme_tour_works_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    assert!(readme.lines().count() <= 300, "README.md has {} lines, the house rule is 300", readme.lines().count());
    let tour = readme.split("## A five-minute tour").nth(1).expect("a tour section");
    let tour = tour.split("\n## ").next().unwrap();
    let (mut commands, mut para, mut skipped) = (Vec::new(), String::new(), Vec::new());
    for line in tour.lines() {
        if let Some(cmd) = line.strip_prefix("    vibrodem ") {
            if para.contains("*long*") || para.contains("*on a GPU*") {
                skipped.push(cmd.split_whitespace().next().unwrap_or("").to_string());
            } else {
                commands.push(cmd.split_whitespace().map(str::to_string).collect::<Vec<_>>());
            }
        } else if line.trim().is_empty() {
            if !para.is_empty() && !para.ends_with('\n') {
                para.push('\n');
            }
        } else {
            if para.ends_with('\n') {
                para.clear();
            }
            para.push_str(line);
            para.push(' ');
        }
    }
    assert!(commands.len() >= 9, "{} commands: {commands:?}", commands.len());
    for long in ["report", "selftest", "bench"] {
        assert!(skipped.iter().any(|c| c == long), "README's tour must mark `vibrodem {long}` *long* or *on a GPU*");
    }
    let d = tmpdir("tour");
    std::os::unix::fs::symlink(root.join("scenarios"), d.join("scenarios")).unwrap();
    for mut args in commands {
        // reduced size: a looser settling, fewer steps, shorter sweep windows
        match args[0].as_str() {
            "prepare" => args.extend(["--set", "prepare.settled_ke_j=1e-4"].map(String::from)),
            "run" => {
                for (opt, v) in [("--steps", "2000"), ("--dump-every", "1000")] {
                    match args.iter().position(|a| a == opt) {
                        Some(k) => args[k + 1] = v.into(),
                        None if opt == "--steps" => args.extend([opt.to_string(), v.to_string()]),
                        None => {}
                    }
                }
            }
            "sweep" => {
                args.extend(["--set", "sweep.transient_s=0.005", "--set", "sweep.window_s=0.01"].map(String::from))
            }
            _ => {}
        }
        let o = bin().current_dir(&d).args(&args).output().unwrap();
        ok(o, &format!("vibrodem {}", args.join(" ")));
    }
    for f in [
        "out/tour/bed.state",
        "out/tour/run/final.state",
        "out/tour/run/dump.lammpstrj",
        "out/tour/run2/final.state",
        "out/tour/sweep/points.csv",
        "out/tour/sweep/K_vs_f.png",
        "out/tour/sweep/fit.json",
        "out/tour/run.png",
        "out/tour/top.png",
        "out/tour/bed.vtu",
    ] {
        assert!(d.join(f).exists(), "the tour did not leave {f}");
    }
}

/// docs/design.md's map of the code names every file of src/ and shaders/, and every file it
/// names there exists.
#[test]
fn the_map_of_the_code_is_true_to_the_tree() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let design = std::fs::read_to_string(root.join("docs/design.md")).unwrap();
    let named: Vec<String> = design
        .split_whitespace()
        .map(|w| w.trim_matches(|c: char| "`(),;:*".contains(c)).trim_end_matches('.').to_string())
        .filter(|w| {
            (w.starts_with("src/") || w.starts_with("shaders/")) && (w.ends_with(".rs") || w.ends_with(".wgsl"))
        })
        .collect();
    for n in &named {
        assert!(root.join(n).exists(), "docs/design.md names {n}, which is not in the tree");
    }
    fn files(dir: &Path, base: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                files(&p, base, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut all = Vec::new();
    files(&root.join("src"), root, &mut all);
    files(&root.join("shaders"), root, &mut all);
    assert!(all.len() > 50, "{all:?}");
    for f in all {
        assert!(named.contains(&f), "docs/design.md's map of the code does not name {f}");
    }
}
