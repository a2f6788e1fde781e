//! A run folder is complete: every successful run ends with DIR/final.state, which `snapshot`
//! draws, `export` reads, and `run --state` continues as one longer run would.

use std::path::{Path, PathBuf};
use std::process::Command;

use vibrodem::state::State;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrodem"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrodem-runfolder-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SMALL: &str = include_str!("data/small_bed.toml");

/// `vibrodem run` on `scen` (None: the bundled default scene).
fn run(args: &[&str], scen: Option<&Path>, out: &Path) {
    let o = bin().arg("run").args(scen).arg("--out").arg(out).args(args).output().unwrap();
    assert!(o.status.success(), "run {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn series(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

/// N steps, then N more from DIR/final.state, give bitwise the grains, bodies and tangential
/// histories of one run of 2N steps on the same adapter: the state carries the time level (the
/// floor's drive phase, the sample times and the list-build period carry on), the forces of that
/// level (which the first half-kick uses) and the grains' order in GPU memory (the force sums
/// run over lists sorted by it). What differs is the first sample of the continued run (see
/// below) and the run's own counters in summary.json. `extra` are options of all three runs.
fn continued_equals_one_longer_run(name: &str, n: u64, extra: &[&str]) -> (State, State) {
    let d = tmpdir(name);
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    let steps = |k: u64| {
        [&["--steps".to_string(), k.to_string()][..], &extra.iter().map(|x| x.to_string()).collect::<Vec<_>>()].concat()
    };
    let run_s = |args: Vec<String>, out: &Path| run(&args.iter().map(String::as_str).collect::<Vec<_>>(), None, out);
    run_s(steps(n), &a);
    let fa = a.join("final.state");
    let sa = State::load(&fa).unwrap();
    assert_eq!(sa.step, n, "final.state records the time level it was written at");
    eprintln!("{name}: at step {n}: {} pair and {} wall histories", sa.pairs.len(), sa.walls.len());
    assert!(sa.pairs.len() >= 20 && sa.walls.len() >= 20, "the test needs contacts with histories");
    run_s([steps(n), vec!["--state".into(), fa.display().to_string()]].concat(), &b);
    run_s(steps(2 * n), &c);
    let (sb, sc) = (State::load(&b.join("final.state")).unwrap(), State::load(&c.join("final.state")).unwrap());
    assert_eq!((sb.step, sc.step), (2 * n, 2 * n));
    assert_eq!(sb.grains.len(), sc.grains.len());
    for (g, h) in sb.grains.iter().zip(&sc.grains) {
        assert_eq!(g, h, "{name}: grain {} differs between {n} + {n} steps and {} steps", g.id, 2 * n);
    }
    assert_eq!(sb.bodies, sc.bodies);
    assert_eq!(sb.pairs, sc.pairs, "{name}: pair histories differ");
    assert_eq!(sb.walls, sc.walls, "{name}: wall histories differ");
    assert_eq!(sb.order, sc.order, "{name}: the layout differs");
    // the state continued exactly moves differently from one restarted at level 0
    assert_ne!(sa.grains, sc.grains);

    // the series: the continued run samples at level n, then at the levels the long run does
    // after n, with the same values, but for what a sample measures since the previous one:
    // - its first sample (level n) measured nothing yet: the accounts since the previous sample
    //   are zero, and the walls' forces are recomputed from the state (the longer run's came
    //   from the contact pass of the step that reached level n, which also advanced the histories);
    // - where level n is not a sample level of the longer run, its next sample's accounts cover
    //   the steps from level n, the longer run's those from its previous sample.
    let (rb, rc) = (series(&b), series(&c));
    let head = &rb[0];
    assert_eq!(head, &rc[0]);
    let t = head.iter().position(|h| h == "step").expect("a step column");
    let accounts: Vec<usize> =
        (0..head.len()).filter(|&k| head[k].starts_with("E_") || head[k] == "floor_collisions").collect();
    assert_eq!(accounts.len(), 5, "series columns: {head:?}");
    let walls: Vec<usize> = (0..head.len()).filter(|&k| head[k].starts_with("wall")).collect();
    assert!(walls.len() >= 3, "series columns: {head:?}");
    assert_eq!(rb[1][t], n.to_string(), "the continued run's first sample is at level n");
    let n_sampled = rc[1..].iter().any(|r| r[t] == n.to_string());
    let after: Vec<&Vec<String>> = rc[1..].iter().filter(|r| r[t].parse::<u64>().unwrap() > n).collect();
    assert_eq!(rb.len() - 2, after.len(), "{name}: the continued run samples the long run's levels after n");
    for (row, (x, y)) in rb[2..].iter().zip(after).enumerate() {
        for k in (0..head.len()).filter(|k| row > 0 || n_sampled || !accounts.contains(k)) {
            assert_eq!(x[k], y[k], "{name}: column {} at step {}", head[k], x[t]);
        }
    }
    for k in &accounts {
        assert_eq!(rb[1][*k].parse::<f64>().unwrap(), 0.0, "{name}: {} of the first sample", head[*k]);
    }
    if let Some(y) = rc[1..].iter().find(|r| r[t] == n.to_string()) {
        for k in (0..head.len()).filter(|k| !accounts.contains(k) && !walls.contains(k)) {
            assert_eq!(rb[1][k], y[k], "{name}: column {} at step {n}", head[k]);
        }
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(b.join("summary.json")).unwrap()).unwrap();
    assert_eq!((summary["first_step"].as_u64(), summary["last_step"].as_u64()), (Some(n), Some(2 * n)));
    assert_eq!(summary["steps"].as_u64(), Some(n));
    (sa, sb)
}

#[test]
fn a_run_continued_from_its_final_state_gives_the_grains_of_one_longer_run() {
    // the bundled default scene: 400 frictional grains poured into a box whose floor vibrates at
    // 100 Hz; after 10250 steps (5.125 periods: the floor mid-cycle; a level that is not a
    // multiple of the list-build period, 4, nor of the sample interval, 200) they are landing,
    // with dozens of contacts with tangential histories
    let n = 10_250u64;
    let (sa, _) = continued_equals_one_longer_run("continue", n, &[]);
    assert!(sa.order.is_empty(), "400 grains are laid out as listed");
    // the same, laid out in cell order (as beds from 10000 grains are): the continued run keeps
    // the order the first one sorted its grains in, not a fresh sort of where they are now
    let (sa, sb) = continued_equals_one_longer_run("continue_cells", n, &["--set", "run.grain_order=cells"]);
    assert!(!sa.order.is_empty() && sa.order == sb.order, "the continued run keeps the layout");

    let d = tmpdir("continue_misc");
    let a = d.join("a");
    run(&["--steps", "100"], None, &a);
    let fa = a.join("final.state");
    let st = fa.to_str().unwrap();
    // a finished run is not resumed, and the message says how to go on
    let o = bin().arg("run").arg("--resume").arg(&a).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("final.state") && err.contains("--state"), "{err}");
    // continuing into the folder of the state would replace it: refused, nothing touched
    let before = std::fs::read(&fa).unwrap();
    let o = bin().arg("run").args(["--steps", "10", "--state", st, "--out"]).arg(&a).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another --out"), "{err}");
    assert_eq!(std::fs::read(&fa).unwrap(), before);
}

/// `snapshot DIR` draws final.state when the run wrote no dump (the scenario from the folder),
/// a final.state in a run folder needs no --scenario, and `export` reads it.
#[test]
fn a_run_folder_without_a_dump_is_drawn_and_exported_from_its_final_state() {
    let d = tmpdir("draw");
    let scen = d.join("scene.toml");
    std::fs::write(&scen, SMALL).unwrap();
    let out = d.join("out");
    run(&["--steps", "100"], Some(&scen), &out);
    assert!(!out.join("dump.lammpstrj").exists());
    for (input, png) in [(out.clone(), d.join("folder.png")), (out.join("final.state"), d.join("state.png"))] {
        let o = bin().arg("snapshot").arg(&input).arg("--out").arg(&png).args(["--size", "160x120"]).output().unwrap();
        assert!(o.status.success(), "snapshot {}: {}", input.display(), String::from_utf8_lossy(&o.stderr));
        let img = std::fs::read(&png).unwrap();
        assert!(img.starts_with(b"\x89PNG"), "{} is not a PNG", png.display());
    }
    let csv = d.join("grains.csv");
    let o = bin().arg("export").arg(out.join("final.state")).args(["--format", "csv", "--out"]).arg(&csv).output();
    let o = o.unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let st = State::load(&out.join("final.state")).unwrap();
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 1 + st.grains.len());
    // an empty folder is still refused, naming what it lacks
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = bin().arg("snapshot").arg(&empty).arg("--out").arg(d.join("x.png")).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}
