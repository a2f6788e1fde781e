//! `vibrodem selftest`: the physics checks that hold on any adapter, run on the one chosen, each
//! against a closed form, the f64 reference, or a bound that a broken build would cross (never
//! against stored bits, which differ between adapters). Each check is defined here once; the
//! tests (tests/selftest.rs) run the same functions and assert that every row passes, so the
//! suite and a user's selftest cannot drift apart.
//!
//! A check writes rows: what was measured, the value, the bound, pass or fail (or information
//! only, e.g. how far this adapter's own sin is off). `--quick` runs the cheaper variant of the
//! checks that have one, within about two minutes on lavapipe.

pub mod checks;
pub mod probe;
pub mod scenes;

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use serde_json::json;

use crate::gpu::Gpu;

/// Full or quick (shorter runs where a check has a longer variant).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Quick,
    Full,
}

/// One measured row.
#[derive(Clone, Debug)]
pub struct Row {
    pub check: &'static str,
    pub what: String,
    pub measured: String,
    pub bound: String,
    /// None: information only
    pub pass: Option<bool>,
}

/// The rows of one or more checks, in the order measured.
#[derive(Default, Debug)]
pub struct Rows {
    pub rows: Vec<Row>,
}

impl Rows {
    fn push(&mut self, check: &'static str, what: &str, measured: String, bound: String, pass: Option<bool>) {
        self.rows.push(Row { check, what: what.to_string(), measured, bound, pass });
    }

    /// |value| below `bound` (NaN fails).
    pub fn below(&mut self, check: &'static str, what: &str, value: f64, bound: f64) {
        self.push(check, what, format!("{value:.3e}"), format!("< {bound:.3e}"), Some(value.abs() < bound));
    }

    /// value within `rel` of `target`, relatively (NaN fails).
    pub fn within(&mut self, check: &'static str, what: &str, value: f64, target: f64, rel: f64) {
        let d = value / target - 1.0;
        self.push(
            check,
            what,
            format!("{value:.6e} ({:+.3}%)", 100.0 * d),
            format!("{target:.6e} +- {:.3}%", 100.0 * rel),
            Some(d.abs() <= rel),
        );
    }

    /// A count at most `max`.
    pub fn count(&mut self, check: &'static str, what: &str, n: usize, max: usize) {
        self.push(check, what, n.to_string(), format!("<= {max}"), Some(n <= max));
    }

    /// A condition, with what was measured and what it had to be.
    pub fn holds(&mut self, check: &'static str, what: &str, ok: bool, measured: String, bound: &str) {
        self.push(check, what, measured, bound.to_string(), Some(ok));
    }

    /// Information only: passes always, says what this adapter does.
    pub fn info(&mut self, check: &'static str, what: &str, measured: String) {
        self.push(check, what, measured, "(information)".to_string(), None);
    }

    pub fn failed(&self) -> Vec<&Row> {
        self.rows.iter().filter(|r| r.pass == Some(false)).collect()
    }

    /// For the tests: panics naming every failed row.
    pub fn assert_pass(&self) {
        for r in &self.rows {
            eprintln!("{}", r.line());
        }
        let bad = self.failed();
        assert!(bad.is_empty(), "failed:\n{}", bad.iter().map(|r| r.line()).collect::<Vec<_>>().join("\n"));
        assert!(self.rows.iter().any(|r| r.pass.is_some()), "a check that judged nothing");
    }
}

impl Row {
    pub fn line(&self) -> String {
        let verdict = match self.pass {
            Some(true) => "pass",
            Some(false) => "FAIL",
            None => "info",
        };
        format!("{:<5} {:<14} {}: {} (bound {})", verdict, self.check, self.what, self.measured, self.bound)
    }
}

/// One check: its name (what tests and `selftest --only` call it), what it shows, its function.
pub struct Check {
    pub name: &'static str,
    pub about: &'static str,
    pub run: fn(&Gpu, Mode, &mut Rows) -> Result<()>,
}

/// Every check, cheapest first.
pub fn all() -> &'static [Check] {
    checks::CHECKS
}

/// Runs the check called `name` (tests).
pub fn run_check(gpu: &Gpu, name: &str, mode: Mode) -> Result<Rows> {
    let c = all().iter().find(|c| c.name == name).ok_or_else(|| anyhow::anyhow!("no selftest check {name:?}"))?;
    let mut rows = Rows::default();
    (c.run)(gpu, mode, &mut rows)?;
    Ok(rows)
}

/// The outcome of a whole selftest.
pub struct Report {
    pub rows: Rows,
    /// checks that could not run (error), with the message
    pub errors: Vec<(&'static str, String)>,
}

impl Report {
    pub fn passed(&self) -> bool {
        self.errors.is_empty() && self.rows.failed().is_empty()
    }
}

/// Runs every check (or those named in `only`), printing each row as it is measured, and
/// writes `out/selftest.json` with the provenance when `out` is given.
pub fn run(gpu: &Gpu, mode: Mode, only: &[String], out: Option<&Path>) -> Result<Report> {
    let t0 = Instant::now();
    println!("vibrodem selftest ({}) on {}", if mode == Mode::Quick { "quick" } else { "full" }, gpu.describe());
    let mut rows = Rows::default();
    let mut errors = Vec::new();
    let mut times = Vec::new();
    for c in all().iter().filter(|c| only.is_empty() || only.iter().any(|o| o == c.name)) {
        let t = Instant::now();
        let before = rows.rows.len();
        if let Err(e) = (c.run)(gpu, mode, &mut rows) {
            println!("ERROR {:<14} {e:#}", c.name);
            errors.push((c.name, format!("{e:#}")));
        }
        for r in &rows.rows[before..] {
            println!("{}", r.line());
        }
        times.push((c.name, t.elapsed().as_secs_f64()));
    }
    let report = Report { rows, errors };
    let n_fail = report.rows.failed().len();
    let n_judged = report.rows.rows.iter().filter(|r| r.pass.is_some()).count();
    println!(
        "{} passed, {} failed{} ({:.0} s)",
        n_judged - n_fail,
        n_fail,
        if report.errors.is_empty() {
            String::new()
        } else {
            format!(", {} checks could not run", report.errors.len())
        },
        t0.elapsed().as_secs_f64()
    );
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)?;
        let rows_json: Vec<_> = report
            .rows
            .rows
            .iter()
            .map(
                |r| json!({"check": r.check, "what": r.what, "measured": r.measured, "bound": r.bound, "pass": r.pass}),
            )
            .collect();
        let doc = json!({
            "provenance": {
                "vibrodem_version": crate::provenance::VERSION,
                "git_commit": crate::provenance::GIT_COMMIT,
                "adapter": gpu.describe(),
                "adapter_type": format!("{:?}", gpu.info.device_type),
                "backend": format!("{:?}", gpu.info.backend),
                "driver": format!("{} {}", gpu.info.driver, gpu.info.driver_info),
            },
            "mode": if mode == Mode::Quick { "quick" } else { "full" },
            "passed": report.passed(),
            "rows": rows_json,
            "errors": report.errors.iter().map(|(c, e)| json!({"check": c, "error": e})).collect::<Vec<_>>(),
            "seconds": times.iter().map(|(c, s)| json!({"check": c, "s": s})).collect::<Vec<_>>(),
        });
        crate::files::write_atomic(&dir.join("selftest.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
        println!("wrote {}", dir.join("selftest.json").display());
    }
    Ok(report)
}
