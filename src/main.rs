//! Command line: parse, call the library, print. No physics here.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use vibrodem::{gpu::Gpu, run, scenario};

/// `--version`: the crate version and the git commit it was built from (build.rs always sets
/// it), so that a binary carried to another machine says what it is.
const LONG_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("VIBRODEM_GIT_COMMIT"), ")");

#[derive(Parser)]
#[command(name = "vibrodem", version = LONG_VERSION, about = "GPU discrete-element engine for dense vibrated granular matter")]
struct Cli {
    /// Adapter to use: first whose name contains this text (default: VIBRODEM_ADAPTER, WGPU_ADAPTER_NAME, else the best GPU)
    #[arg(long, global = true)]
    adapter: Option<String>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario (default: the bundled small vibrated bed) and write series.csv, summary.json, final.state
    Run {
        /// Scenario TOML file; omitted: the embedded default scene
        scenario: Option<PathBuf>,
        /// Continue the run in this folder from its last checkpoint (its scenario, options and
        /// state are the ones it recorded; other options are ignored)
        #[arg(long, conflicts_with = "scenario")]
        resume: Option<PathBuf>,
        /// Write a checkpoint (OUT/checkpoint.bin) every N steps, for --resume
        #[arg(long)]
        checkpoint_every: Option<u64>,
        /// Name of the dump file in OUT (default dump.lammpstrj; ending in .gz: compressed)
        #[arg(long, default_value = "dump.lammpstrj")]
        dump: String,
        /// Output folder
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override any scenario key, e.g. --set materials.grain.k_n=1.2e8 (repeatable)
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Number of steps (overrides run.steps)
        #[arg(long)]
        steps: Option<u64>,
        /// Write a LAMMPS-style dump every N steps to OUT/dump.lammpstrj
        #[arg(long)]
        dump_every: Option<u64>,
        /// Warn instead of refusing a time step the stability check finds too large
        #[arg(long)]
        allow_large_dt: bool,
        /// Start from a state: one `vibrodem prepare` saved, or a run's DIR/final.state (replaces
        /// the scenario's grains; continues at the state's time level, --steps more steps)
        #[arg(long)]
        state: Option<PathBuf>,
        #[command(flatten)]
        frames: vibrodem::render::FrameArgs,
    },
    /// Pour and settle the scenario's bed (container at rest, torques off) and save its state
    Prepare {
        scenario: PathBuf,
        /// State file to write
        #[arg(long)]
        out: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run a grid of points (as replicas side by side), reduce each to the paper's observables
    Sweep {
        scenario: PathBuf,
        /// KEY=a..b:log:n, KEY=a..b:lin:n or KEY=v1,v2,... (repeatable); KEY is f, A, gamma_n,
        /// k_n or any scenario key path
        #[arg(long = "over", value_name = "KEY=VALUES", required = true)]
        over: Vec<String>,
        #[arg(long)]
        out: PathBuf,
        /// Start every point from this state (vibrodem prepare)
        #[arg(long)]
        state: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Points per batch of replicas (overrides sweep.batch)
        #[arg(long)]
        batch: Option<usize>,
        /// Checkpoint each batch every N steps: a rerun continues mid-point
        #[arg(long)]
        checkpoint_every: Option<u64>,
        /// Run only slice I of N of the grid (1-based; default from SLURM_ARRAY_TASK_ID and
        /// SLURM_ARRAY_TASK_COUNT when set); `vibrodem merge` combines the shards
        #[arg(long)]
        shard: Option<String>,
        #[command(flatten)]
        frames: vibrodem::render::FrameArgs,
    },
    /// Write a state's grains as a particle CSV (particles.file reads it back), a LAMMPS dump
    /// frame, or a VTU file for ParaView
    Export {
        state: PathBuf,
        #[arg(long, value_enum)]
        format: vibrodem::output::export::Format,
        #[arg(long)]
        out: PathBuf,
        /// The state's scenario, which lammps-data needs (its domain is the box; its bodies'
        /// members follow the grains, one atom type per body)
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// Combine the shards of one sweep into one folder (points.csv, points.json, points/, series/)
    Merge {
        /// The shards' folders
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Render a state file, a run folder (its dump's last frame, or its final.state when it has
    /// no dump) or a LAMMPS dump to a PNG
    Snapshot {
        /// State file (vibrodem prepare, a run's final.state), run folder or dump file
        input: PathBuf,
        /// PNG file to write
        #[arg(long)]
        out: PathBuf,
        /// The scenario of the input: for a run folder, or a state file in one, it defaults to
        /// the folder's scenario.resolved.toml (else the one its summary.json names); required
        /// for any other state file; a dump without it is drawn without the container
        #[arg(long)]
        scenario: Option<PathBuf>,
        #[command(flatten)]
        args: vibrodem::render::SnapshotArgs,
    },
    /// Fit the driven-damped oscillator to K(f) of a sweep's points.csv, one fit per group of the
    /// other swept keys
    Fit {
        points: PathBuf,
        /// Keep alpha at this value instead of fitting it
        #[arg(long)]
        fix_alpha: Option<f64>,
        /// Keep f_k (Hz) at this value (the paper: 11905 / 2 pi = 1894.7 Hz); needed when the
        /// damping term dominates and only a / f_k^2 is determined
        #[arg(long)]
        fix_fk_hz: Option<f64>,
    },
    /// Run the paper's sweeps and write the profile's report (claims table, points, figures):
    /// docs/reproduction-quick.md, docs/reproduction.md (standard) or docs/reproduction-full.md
    Report {
        /// The reduced profile for a CPU adapter (about 30 minutes): the same as --profile quick
        #[arg(long, conflicts_with = "profile")]
        quick: bool,
        /// quick (half-size bed, about 35 minutes on a 2-core lavapipe), standard (the paper's bed,
        /// lid and vane, windows long enough for the block-error plateau: about 3.5 hours there) or
        /// full (the paper's lengths, for a GPU; the default)
        #[arg(long, default_value = "full")]
        profile: String,
        /// Folder for states, sweeps and figures (resumable)
        #[arg(long, default_value = "out/report")]
        work: PathBuf,
        /// The report's file (default: the profile's own, docs/reproduction-quick.md,
        /// docs/reproduction.md or docs/reproduction-full.md). A report written by a longer
        /// profile is never overwritten without --force
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite a report written by a longer profile
        #[arg(long)]
        force: bool,
        /// Run (or continue) only this sweep of the profile and write no report: gamma_n, k_n, A,
        /// vane, lammps (K(f) of the bed without lid in both codes), vane_lammps (the vane's
        /// <Omega> in both codes, ensembles) or lammps_claims (the gamma_n, k_n and A sweeps
        /// rerun by LAMMPS, for its verdicts; needs `lmp` as the two before it) or windows (the
        /// points without a plateau rerun with a longer window, and claim 6's cage study). Killed, it
        /// continues from its checkpoints: the full profile runs in chunks
        #[arg(long)]
        only: Option<String>,
        /// Run nothing: write the report from the sweeps finished so far (a claim whose sweep has
        /// not finished is marked not judged)
        #[arg(long, conflicts_with = "only")]
        no_run: bool,
    },
    /// What accuracy costs in time: sweep dt, positions, skin, rebuilds; write docs/accuracy.md
    /// with its Pareto figure, the recommended settings and the cost of each effect
    Accuracy {
        /// Minutes on a CPU adapter (short windows, fewer settings): what CI runs
        #[arg(long)]
        quick: bool,
        #[arg(long, default_value = "docs/accuracy.md")]
        out: PathBuf,
        /// Folder for the settled bed
        #[arg(long, default_value = "out/accuracy")]
        work: PathBuf,
    },
    /// Draw a sweep's figures (PNG) into its folder
    Plot { dir: PathBuf },
    /// Validate a scenario and print its stability report, without running it
    Check {
        scenario: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List every adapter wgpu can see: usable, or the feature, format or limit it lacks
    Adapters {
        /// Print only the adapter a run would pick (name, backend, type, driver)
        #[arg(long)]
        chosen: bool,
    },
    /// Check the physics on this adapter (closed forms, the f64 twin, bounds): run it first on
    /// a new GPU. Exit 0 when every check passes, 4 when one fails
    Selftest {
        /// The shorter variant of the long checks (about 2 minutes on a CPU adapter)
        #[arg(long)]
        quick: bool,
        /// Write selftest.json (rows and provenance) into this folder
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only these checks (repeatable): numerics, grazing, non-finite, hertz, ...
        #[arg(long)]
        only: Vec<String>,
    },
    /// Print the reference of every scenario key (unit, default, valid range) as markdown:
    /// docs/scenarios.md is its output
    ScenarioDoc {
        /// Write it to this file instead of printing it
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Time the step on this adapter: the default scene and variants, side by side, as ratios
    Bench {
        /// Timed steps per configuration (after a quarter as many for warm-up)
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Profile this scenario pass by pass instead (timestamp queries), with its GPU memory buffer by buffer
        #[arg(long)]
        profile: Option<PathBuf>,
        /// State the profiled scenario starts from
        #[arg(long)]
        state: Option<PathBuf>,
        /// Override scenario keys of the profiled scenario (with --sizes: of the dense beds and the paper bed)
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Instead: time a lattice bed of this many grains (a size test: past 65,535 workgroups)
        #[arg(long)]
        large: Option<usize>,
        /// Instead: the GPU table: dense beds of these sizes (comma-separated), and the paper bed
        /// with lid (prepared into --work if absent) batched at --replicas
        #[arg(long, value_delimiter = ',')]
        sizes: Vec<usize>,
        #[arg(long, value_delimiter = ',', default_value = "1,16,64")]
        replicas: Vec<usize>,
        /// Folder for the paper bed's prepared state
        #[arg(long, default_value = "out/bench")]
        work: PathBuf,
        /// Instead: the cost of each effect in the step of the paper bed with lid and vane
        /// (prepared into --work if absent), or of --profile's scenario with --state
        #[arg(long)]
        effects: bool,
    },
}

fn print_run(r: &run::RunResult, gpu: &Gpu, out: &std::path::Path) {
    let s = &r.summary;
    println!(
        "{} grains + {} body spheres x {} steps in {:.2} s: {:.3e} particle-steps/s on {}",
        s["grains"],
        s["body_members"],
        s["steps"],
        s["wall_time_s"].as_f64().unwrap_or(0.0),
        s["particle_steps_per_s"].as_f64().unwrap_or(0.0),
        gpu.info.name
    );
    if let Some(f) = s.get("final") {
        println!(
            "final: K = {:.4e} J, K_rot = {:.4e} J, contacts = {}",
            f["K_J"].as_f64().unwrap_or(0.0),
            f["K_rot_J"].as_f64().unwrap_or(0.0),
            f["contacts"]
        );
    }
    println!("wrote {0}/series.csv, {0}/summary.json, {0}/final.state", out.display());
}

fn load(path: Option<&PathBuf>, set: &[String]) -> Result<scenario::Scene> {
    match path {
        Some(p) => scenario::load_file(p, set),
        None => scenario::load_str(
            scenario::DEFAULT_SCENARIO,
            "<embedded default scenario>",
            std::path::Path::new("."),
            set,
        ),
    }
}

fn real_main() -> Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Run { resume: Some(dir), .. } => {
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let r = run::resume(&gpu, &dir, true)?;
            print_run(&r, &gpu, &dir);
        }
        Cmd::Run {
            scenario,
            out,
            mut set,
            steps,
            dump_every,
            allow_large_dt,
            state,
            checkpoint_every,
            dump,
            frames,
            ..
        } => {
            let snapshots = frames.spec()?;
            if allow_large_dt {
                set.push("run.allow_large_dt=true".into());
            }
            let mut scene = load(scenario.as_ref(), &set)?;
            let start = match &state {
                Some(p) => {
                    let st = vibrodem::state::State::load(p)?;
                    st.apply(&mut scene, &p.display().to_string())?;
                    eprintln!("state: {} ({})", p.display(), st.info);
                    Some(st)
                }
                None => None,
            };
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            eprintln!(
                "scene: {} ({} grains, dt = {:e} s, {} steps)",
                scene.name,
                scene.particles.len(),
                scene.dt_s,
                steps.unwrap_or(scene.steps)
            );
            let opt = run::RunOptions {
                out_dir: out.clone(),
                steps,
                dump_every,
                dump_name: dump,
                checkpoint_every,
                state: state.clone(),
                progress: true,
                snapshots,
            };
            let r = run::run_scene(&gpu, &scene, start.as_ref(), &opt)?;
            print_run(&r, &gpu, &out);
        }
        Cmd::Prepare { scenario, out, set } => {
            let scene = scenario::load_file(&scenario, &set)?;
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let r = vibrodem::prepare::prepare(&gpu, &scene, &out, true)?;
            println!(
                "settled {} grains{} in {} steps ({:.1} s); kinetic energy {:.3e} J; bodies at z = {:?} m; wrote {}",
                r.grains,
                if scene.bodies.is_empty() { String::new() } else { format!(" and {} bodies", scene.bodies.len()) },
                r.steps,
                r.wall_time_s,
                r.kinetic_j,
                r.body_z_m,
                out.display()
            );
        }
        Cmd::Export { state, format, out, scenario } => {
            let st = vibrodem::state::State::load(&state)?;
            if format == vibrodem::output::export::Format::LammpsData {
                let sc = scenario.as_ref().ok_or_else(|| {
                    vibrodem::error::bad_input(anyhow::anyhow!(
                        "export --format lammps-data needs --scenario (the domain is the box; bodies' members are placed)"
                    ))
                })?;
                let scene = vibrodem::scenario::load_file(sc, &[]).map_err(vibrodem::error::bad_input)?;
                let atoms = vibrodem::lammps::scene_atoms(&scene, &st, &sc.display().to_string())?;
                let text = vibrodem::lammps::data_file(&atoms, scene.domain_lo_m, scene.domain_hi_m)?;
                vibrodem::files::write_atomic(&out, text.as_bytes())?;
            } else {
                vibrodem::output::export::export(&st, format, &out)?;
            }
            println!("wrote {} ({} grains)", out.display(), st.grains.len());
        }
        Cmd::Merge { dirs, out } => {
            let rs = vibrodem::sweep::merge(&dirs, &out)?;
            println!(
                "merged {} points from {} folders into {}/points.csv, points.json",
                rs.len(),
                dirs.len(),
                out.display()
            );
        }
        Cmd::Sweep { scenario, over, out, state, set, batch, checkpoint_every, shard, frames } => {
            let shard = vibrodem::sweep::parse_shard(shard.as_deref())?;
            let snapshots = frames.spec()?;
            let axes = over
                .iter()
                .map(|o| vibrodem::sweep::parse_over(o))
                .collect::<Result<Vec<_>>>()
                .map_err(vibrodem::error::bad_input)?;
            let text = std::fs::read_to_string(&scenario)
                .map_err(|e| anyhow::anyhow!("cannot read scenario file {}: {e}", scenario.display()))?;
            let st = state.as_ref().map(|p| vibrodem::state::State::load(p)).transpose()?;
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let origin = scenario.display().to_string();
            let base = scenario.parent().map(|p| p.to_path_buf()).unwrap_or_else(|| PathBuf::from("."));
            let t0 = std::time::Instant::now();
            let rs = vibrodem::sweep::run(
                &gpu,
                &vibrodem::sweep::SweepInput {
                    text: &text,
                    origin: &origin,
                    base_dir: &base,
                    set: &set,
                    axes: &axes,
                    state: st.as_ref(),
                    state_path: state.as_deref(),
                    checkpoint_every,
                    shard,
                    adapter: &gpu.describe(),
                    out_dir: &out,
                    batch,
                    progress: true,
                    snapshots: snapshots.as_ref(),
                },
            )?;
            println!(
                "{} points in {:.1} s; wrote {}/points.csv, points.json, points/, series/",
                rs.len(),
                t0.elapsed().as_secs_f64(),
                out.display()
            );
            for r in &rs {
                println!(
                    "  {:?}: S = {:.3e}, K = {:.4e} +- {:.1e} J, collisions {:.3e} /s",
                    r.params, r.s, r.k_j.mean, r.k_j.se, r.floor_collisions_per_s.mean
                );
            }
        }
        Cmd::Snapshot { input, out, scenario, args } => {
            let frame = vibrodem::render::scene::load_input(&input, scenario.as_deref())?;
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            let t = vibrodem::render::snapshot_command(&gpu, &frame, &args.options(), &out)?;
            println!(
                "wrote {} ({} spheres, {}x{}) in {:.3} s + {:.3} s PNG encoding on {}",
                out.display(),
                frame.balls.len(),
                args.size.width,
                args.size.height,
                t.render_s,
                t.encode_s,
                gpu.info.name
            );
        }
        Cmd::Fit { points, fix_alpha, fix_fk_hz } => {
            let groups = vibrodem::model::read_k_of_f(&points).map_err(vibrodem::error::bad_input)?;
            let report = vibrodem::model::fit_groups(&points, groups, fix_alpha, fix_fk_hz)?;
            print!("{report}");
        }
        Cmd::Report { quick, profile, work, out, force, only, no_run } => {
            let p = vibrodem::report::profile(if quick { "quick" } else { &profile })?;
            if let Some(part) = only.as_deref().filter(|x| !vibrodem::report::PARTS.contains(x)) {
                return Err(vibrodem::error::bad_input(anyhow::anyhow!(
                    "report --only: `{part}` is not a sweep of the report (valid: {})",
                    vibrodem::report::PARTS.join(", ")
                )));
            }
            let out = out.unwrap_or_else(|| PathBuf::from(vibrodem::report::default_out(p.name)));
            if only.is_none() {
                // before hours of sweeps, not after them
                vibrodem::report::check_destination(p.name, &out, force)?;
            }
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let work = work.join(p.name);
            if only.as_deref() == Some("vane_lammps") {
                let all = vibrodem::report::run_vane_lammps(&gpu, &p, &work)?;
                if all.is_empty() {
                    println!("vane_lammps: the {} profile has no vane comparison", p.name);
                }
                for v in all {
                    println!(
                        "vane_lammps {:.0} Hz: {} runs per code, <Omega> differs by {:+.2} combined standard errors ({})",
                        v.frequency_hz,
                        v.torques_n_m.len(),
                        v.z(),
                        work.join("vane_lammps").display()
                    );
                }
                return Ok(());
            }
            if only.as_deref() == Some("lammps_claims") {
                match vibrodem::report::lammps_claims::run(&gpu, &p, &work)? {
                    Some(l) => println!(
                        "lammps_claims: {} + {} + {} + {} points in {} ({:.0} s of LAMMPS loop time)",
                        l.gamma_sweep.len(),
                        l.kn_sweep.len(),
                        l.amp_sweep.len(),
                        l.vane_sweep.len(),
                        work.join("lammps_claims").display(),
                        l.loop_s
                    ),
                    None => println!("lammps_claims: the {} profile has no LAMMPS twin of its bed", p.name),
                }
                return Ok(());
            }
            if only.as_deref() == Some("windows") {
                match vibrodem::report::windows::run(&gpu, &p, &work)? {
                    Some(w) => println!(
                        "windows: {} points rerun ({} still to run), {} cage runs, in {}",
                        w.reruns.len(),
                        w.missing,
                        w.cage.len(),
                        work.display()
                    ),
                    None => println!("windows: the {} profile has no window study", p.name),
                }
                return Ok(());
            }
            if only.as_deref() == Some("lammps") {
                let pts = vibrodem::report::run_lammps(&gpu, &p, &work)?;
                println!("lammps: {} frequencies compared in {}", pts.len(), work.join("lammps").display());
                return Ok(());
            }
            if let Some(part) = only {
                let pts = vibrodem::report::run_part(&gpu, &p, &work, &part)?;
                println!("{part}: {} points finished in {}", pts.len(), work.join(&part).display());
                return Ok(());
            }
            let r =
                if no_run { vibrodem::report::finished(&p, &work)? } else { vibrodem::report::run(&gpu, &p, &work)? };
            let d = vibrodem::report::write_markdown(&p, &r, &work, &out, &gpu.describe())?;
            match r.seconds {
                Some(t) => println!("wrote {} in {t:.0} s", d.display()),
                None => println!("wrote {} from the finished sweeps", d.display()),
            }
        }
        Cmd::Accuracy { quick, out, work } => {
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let p = vibrodem::accuracy::write(&gpu, &vibrodem::accuracy::Options { quick, out, work })?;
            println!("wrote {}", p.display());
        }
        Cmd::Plot { dir } => {
            for p in vibrodem::plot::plot_dir(&dir)? {
                println!("wrote {}", p.display());
            }
        }
        Cmd::Check { scenario, set } => {
            let scene = scenario::load_file(&scenario, &set)?;
            let rep = scenario::stability::check(&scene, None);
            println!(
                "{}: {} grains, {} materials, {} walls; effects {:?}",
                scene.source,
                scene.particles.len(),
                scene.n_types(),
                scene.walls.len(),
                scene.effects
            );
            println!("stability: {} (dt_max = {:.3e} s)", rep.message, rep.dt_max_s);
        }
        Cmd::Bench { steps, sizes, replicas, work, set, profile: None, large: None, .. } if !sizes.is_empty() => {
            // (the table's first line names the adapter)
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            let paper = std::path::Path::new("scenarios/paper/lid.toml");
            let mut scene = scenario::load_file(paper, &set)?;
            std::fs::create_dir_all(&work)?;
            let state_path = work.join("lid.state");
            if !state_path.exists() {
                eprintln!("preparing the paper bed into {}", state_path.display());
                vibrodem::prepare::prepare(&gpu, &scene, &state_path, true)?;
            }
            let st = vibrodem::state::State::load(&state_path)?;
            st.apply(&mut scene, &state_path.display().to_string())?;
            // prints its rows as it measures them
            vibrodem::bench::suite(&gpu, &sizes, Some((&scene, &st)), &replicas, steps, &set)?;
        }
        Cmd::Bench { steps, large: Some(n), .. } => {
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let (setup, step, bytes) = vibrodem::bench::large_bed(&gpu, n, steps)?;
            println!(
                "lattice bed of {n} grains: set up in {setup:.1} s, {steps} steps at {:.3} s per step ({:.3e} particle-steps/s), {bytes:.0} B of GPU memory per grain",
                step,
                n as f64 / step
            );
        }
        Cmd::Bench { steps, effects: true, profile, state, set, work, .. } => {
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let path = profile.unwrap_or_else(|| PathBuf::from("scenarios/paper/lid_vane.toml"));
            let mut scene = scenario::load_file(&path, &set)?;
            let state_path = match state {
                Some(p) => p,
                None => {
                    std::fs::create_dir_all(&work)?;
                    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
                    let p = work.join(format!("{stem}.state"));
                    if !p.exists() {
                        eprintln!("preparing {} into {}", path.display(), p.display());
                        vibrodem::prepare::prepare(&gpu, &scene, &p, true)?;
                    }
                    p
                }
            };
            let st = vibrodem::state::State::load(&state_path)?;
            st.apply(&mut scene, &state_path.display().to_string())?;
            // as a sweep runs it: tracers followed, sampled at the scenario's interval
            scene.choose_tracers(vibrodem::sweep::DEFAULT_TRACERS);
            let rows = vibrodem::bench::effects(&gpu, &scene, &st, steps)?;
            print!("{}", vibrodem::bench::effects_table(&gpu, &rows));
        }
        Cmd::Bench { steps, profile: Some(path), state, set, .. } => {
            let mut scene = scenario::load_file(&path, &set)?;
            let st = state.as_ref().map(|p| vibrodem::state::State::load(p)).transpose()?;
            if let Some(s) = &st {
                s.apply(&mut scene, "--state")?;
            }
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            eprintln!("adapter: {}", gpu.describe());
            let p = vibrodem::bench::profile_scene(&gpu, &scene, st.as_ref(), steps)?;
            print!("{}", vibrodem::bench::profile_table(&scene.name, &p));
        }
        Cmd::Bench { steps, .. } => {
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            let rows = vibrodem::bench::run(&gpu, steps)?;
            print!("{}", vibrodem::bench::table(&gpu, &rows));
        }
        Cmd::ScenarioDoc { out } => {
            let text = scenario::keys::markdown();
            match out {
                Some(p) => {
                    vibrodem::files::write_atomic(&p, text.as_bytes())?;
                    println!("wrote {}", p.display());
                }
                None => print!("{text}"),
            }
        }
        Cmd::Adapters { chosen: true } => {
            println!("{}", Gpu::new(cli.adapter.as_deref())?.describe());
        }
        Cmd::Adapters { chosen: false } => {
            let list = vibrodem::gpu::survey();
            if list.is_empty() {
                anyhow::bail!("{}", vibrodem::gpu::INSTALL_HINT);
            }
            for (i, why) in &list {
                let kind = if vibrodem::gpu::is_gpu(i.device_type) { "GPU" } else { "CPU" };
                match why {
                    None => println!("usable    {kind}  {}", vibrodem::gpu::describe_info(i)),
                    Some(w) => println!("unusable  {kind}  {}: {w}", vibrodem::gpu::describe_info(i)),
                }
            }
            if list.iter().all(|(_, w)| w.is_some()) {
                anyhow::bail!("no adapter can run the kernels. {}", vibrodem::gpu::INSTALL_HINT);
            }
        }
        Cmd::Selftest { quick, out, only } => {
            let gpu = Gpu::new(cli.adapter.as_deref())?;
            let mode = if quick { vibrodem::selftest::Mode::Quick } else { vibrodem::selftest::Mode::Full };
            for o in &only {
                if !vibrodem::selftest::all().iter().any(|c| c.name == o) {
                    let names: Vec<&str> = vibrodem::selftest::all().iter().map(|c| c.name).collect();
                    return Err(vibrodem::error::bad_input(anyhow::anyhow!(
                        "--only {o}: no such check; the checks are {}",
                        names.join(", ")
                    )));
                }
            }
            let report = vibrodem::selftest::run(&gpu, mode, &only, out.as_deref())?;
            if !report.passed() {
                return Err(anyhow::Error::new(vibrodem::error::SelftestFailed(format!(
                    "{} selftest rows failed and {} checks could not run on {}",
                    report.rows.failed().len(),
                    report.errors.len(),
                    gpu.describe()
                ))));
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(vibrodem::error::exit_code(&e))
        }
    }
}
