//! The reference of every scenario key: its type, unit, default and valid range, in one table.
//! The loader validates with it (`check`: the range a key is checked against and the message a
//! bad value gets come from here), the defaults the loader applies are the constants below, and
//! `vibrodem scenario-doc` prints the table as docs/scenarios.md (a test compares the two), so
//! that the manual cannot drift from the loader.

use std::fmt::Write as _;

use anyhow::Result;

use super::key_error;

pub const DEFAULT_SAMPLE_EVERY: u64 = 100;
pub const DEFAULT_SEED: u64 = 1;
pub const DEFAULT_GRAVITY_M_S2: [f64; 3] = [0.0, 0.0, -9.81];
pub const DEFAULT_MAX_OVERLAP_RATIO: f64 = 0.05;
/// run.skin_m, when absent: this fraction of the largest radius (0.1 of the largest diameter).
pub const DEFAULT_SKIN_OF_RADIUS: f64 = 0.2;
/// run.max_neighbors at most: the list build sorts a list in private memory of this many entries
pub const MAX_NEIGHBORS: u64 = crate::gpu::abi::LIST_CAP as u64;
pub const DEFAULT_AXIS: [f64; 3] = [0.0, 0.0, 1.0];
pub const DEFAULT_VANE_ROWS: u32 = 4;
pub const DEFAULT_VANE_COLUMNS: u32 = 10;
pub const MAX_BODY_SPHERES: u32 = 100_000;
pub const MAX_RANDOM_COUNT: u64 = 50_000_000;
pub const DEFAULT_PREPARE_MAX_STEPS: u64 = 2_000_000;
pub const DEFAULT_PREPARE_CHECK_EVERY: u64 = 2000;
/// prepare.settled_ke_j, when absent: this much per grain (J).
pub const DEFAULT_SETTLED_KE_PER_GRAIN_J: f64 = 1e-9;
pub const DEFAULT_SWEEP_TRANSIENT_S: f64 = 0.1;
pub const DEFAULT_SWEEP_WINDOW_S: f64 = 0.5;
pub const DEFAULT_SWEEP_BATCH: usize = 16;

/// The values a key may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// a finite number > 0
    Positive,
    /// a finite number >= 0
    NonNegative,
    /// a finite number
    Finite,
    /// strictly between 0 and 1
    OpenUnit,
    /// (0, 90]
    HalfAngle,
    /// an integer in lo..=hi
    Within(u64, u64),
    /// three finite numbers
    Vector,
    /// three finite numbers, not all zero (normalised on load)
    Direction,
    /// one of these words
    Choice(&'static [&'static str]),
    /// the name of one of the scenario's materials
    Material,
    /// true or false
    Bool,
    /// any value of its type
    Any,
    /// a rule that involves other keys, checked by the loader as written
    Rule(&'static str),
}

impl Range {
    /// Whether the number `v` is in range (the numeric ranges only; the others hold).
    pub fn holds(&self, v: f64) -> bool {
        match *self {
            Range::Positive => v.is_finite() && v > 0.0,
            Range::NonNegative => v.is_finite() && v >= 0.0,
            Range::Finite => v.is_finite(),
            Range::OpenUnit => v > 0.0 && v < 1.0,
            Range::HalfAngle => v > 0.0 && v <= 90.0,
            Range::Within(lo, hi) => v >= lo as f64 && v <= hi as f64 && v.fract() == 0.0,
            _ => true,
        }
    }

    /// The range in words, as the error message and the reference give it.
    pub fn describe(&self, unit: &str) -> String {
        let u = if unit.is_empty() || unit == "-" { String::new() } else { format!(" ({unit})") };
        match *self {
            Range::Positive => format!("must be > 0{u}"),
            Range::NonNegative => format!("must be >= 0{u}"),
            Range::Finite => format!("must be finite{u}"),
            Range::OpenUnit => "must be in (0, 1)".into(),
            Range::HalfAngle => format!("must be in (0, 90]{u}"),
            Range::Within(lo, u64::MAX) => format!("must be >= {lo}{u}"),
            Range::Within(lo, hi) => format!("must be in {lo}..={hi}{u}"),
            Range::Vector => "must be three finite numbers".into(),
            Range::Direction => "must be a non-zero vector (normalised on load)".into(),
            Range::Choice(c) => {
                format!("one of {}", c.iter().map(|w| format!("\"{w}\"")).collect::<Vec<_>>().join(", "))
            }
            Range::Material => "the name of one of the scenario's materials".into(),
            Range::Bool => "true or false".into(),
            Range::Any => "any".into(),
            Range::Rule(r) => r.into(),
        }
    }
}

/// One key of a scenario file.
#[derive(Debug, Clone)]
pub struct Key {
    /// As written in the file: `walls[].radius_m` is the key of every entry of `[[walls]]`,
    /// NAME a material's name.
    pub path: &'static str,
    pub ty: &'static str,
    /// SI unit, or "-" for none
    pub unit: &'static str,
    /// "required", a value, or how the loader computes it
    pub default: String,
    pub range: Range,
    pub doc: &'static str,
}

fn fmt_v(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

/// Every key, grouped by table, in the order the reference lists them.
pub fn keys() -> Vec<Key> {
    use Range::*;
    let req = || "required".to_string();
    let d = |s: &str| s.to_string();
    let k = |path, ty, unit, default: String, range, doc| Key { path, ty, unit, default, range, doc };
    vec![
        k("name", "string", "-", d("\"unnamed\""), Any, "shown in outputs (summary.json, reports)"),
        k("description", "string", "-", d("none"), Any, "free text"),
        // [run]
        k(
            "run.dt_s",
            "float",
            "s",
            req(),
            Positive,
            "time step; also at most the stability check's dt_max (`vibrodem check` prints it) unless \
             run.allow_large_dt",
        ),
        k("run.steps", "integer", "steps", req(), Within(1, u32::MAX as u64), "steps of `vibrodem run` (--steps overrides)"),
        k("run.sample_every", "integer", "steps", DEFAULT_SAMPLE_EVERY.to_string(), Within(1, u64::MAX), "steps between samples of the series"),
        k("run.seed", "integer", "-", DEFAULT_SEED.to_string(), Any, "seed of random insertion and tracer choice"),
        k(
            "run.skin_m",
            "float",
            "m",
            format!("{DEFAULT_SKIN_OF_RADIUS} x the largest radius"),
            Positive,
            "Verlet skin of the neighbour lists",
        ),
        k("run.gravity_m_s2", "[float; 3]", "m/s^2", fmt_v(DEFAULT_GRAVITY_M_S2), Vector, "gravity"),
        k(
            "run.max_overlap_ratio",
            "float",
            "-",
            DEFAULT_MAX_OVERLAP_RATIO.to_string(),
            OpenUnit,
            "largest overlap, as a fraction of the smaller radius, before the run stops as unstable",
        ),
        k(
            "run.positions",
            "string",
            "-",
            d("\"compensated\""),
            Choice(&["compensated", "plain"]),
            "compensated: integer units + f32 remainder (src/sim/fixed.rs); plain: one f32",
        ),
        k(
            "run.max_neighbors",
            "integer",
            "-",
            d("estimated from random close packing in reach (16 to 128)"),
            Within(1, MAX_NEIGHBORS),
            "capacity of each sphere's neighbour list (at most 128: the list build sorts it in private memory)",
        ),
        k(
            "run.impact_speed_m_s",
            "float",
            "m/s",
            d("estimated from the grains' initial speeds, the walls' drive and a fall across the domain"),
            Positive,
            "fastest impact the stability check assumes",
        ),
        k("run.allow_large_dt", "bool", "-", d("false"), Bool, "warn instead of refusing a dt the stability check finds too large"),
        k(
            "run.rebuild_every_step",
            "bool",
            "-",
            d("false"),
            Bool,
            "rebuild the neighbour lists at every build level: a check of history carrying; slow",
        ),
        k(
            "run.grain_order",
            "string",
            "-",
            d("\"auto\""),
            Choice(&["auto", "cells", "input"]),
            "order of the grains in GPU memory (src/sim/order.rs; auto: cell order from its CELL_ORDER_FROM grains); outputs are in input order either way",
        ),
        // [domain]
        k("domain.lo_m", "[float; 3]", "m", req(), Vector, "lower corner of the domain; a grain outside it stops the run"),
        k("domain.hi_m", "[float; 3]", "m", req(), Rule("must exceed domain.lo_m on every axis"), "upper corner"),
        // [effects]
        k("effects.rotation", "bool", "-", d("on when tangential_history is on"), Bool, "integrate the grains' spins"),
        k(
            "effects.tangential_history",
            "bool",
            "-",
            d("on when any pair has mu > 0 and k_t > 0"),
            Bool,
            "the tangential spring with history (Mindlin)",
        ),
        k("effects.energy_budget", "bool", "-", d("true"), Bool, "energy accounts (E_in, E_damp_n, E_tangential, E_sliding); off: compiled out, columns zero"),
        k("effects.floor_collisions", "bool", "-", d("true"), Bool, "the grain-floor (wall 0) collision counter"),
        // [materials.NAME], [pairs."A:B"]
        k("materials.NAME.k_n", "float", "Pa", req(), Positive, "Hertz normal stiffness (PHYSICS.md §1); `[pairs.\"A:B\"]` takes the same five keys for an unlike pair"),
        k("materials.NAME.k_t", "float", "Pa", d("0"), NonNegative, "tangential stiffness; > 0 when mu > 0"),
        k("materials.NAME.gamma_n", "float", "1/(m s)", d("0"), NonNegative, "normal damping"),
        k("materials.NAME.gamma_t", "float", "1/(m s)", d("0"), NonNegative, "tangential damping"),
        k("materials.NAME.mu", "float", "-", d("0"), NonNegative, "Coulomb friction coefficient"),
        // [[walls]]
        k(
            "walls",
            "array of tables",
            "-",
            d("none"),
            Within(0, super::MAX_WALLS as u64),
            "the walls, at most this many (a grain keeps one bit per wall); wall 0 is the floor the collision counter watches",
        ),
        k("walls[].kind", "string", "-", req(), Choice(&["plane", "cylinder", "cone"]), "the shape; each takes only its own keys"),
        k("walls[].point_m", "[float; 3]", "m", req(), Vector, "plane: a point on it; cylinder: a point on the axis; cone: the apex"),
        k("walls[].normal", "[float; 3]", "-", req(), Direction, "plane only: the normal, pointing into the grains' side"),
        k("walls[].axis", "[float; 3]", "-", fmt_v(DEFAULT_AXIS), Direction, "cylinder and cone: the axis (cone: pointing up)"),
        k("walls[].radius_m", "float", "m", req(), Positive, "cylinder only: inner radius"),
        k("walls[].half_angle_deg", "float", "deg", req(), HalfAngle, "cone only: angle between axis and surface; 90 is a flat floor"),
        k("walls[].apex_up", "bool", "-", d("true"), Bool, "cone only: true for a floor highest at the apex, false for a funnel"),
        k("walls[].material", "string", "-", req(), Material, "the wall's material"),
        k(
            "walls[].motion.amplitude_m",
            "float",
            "m",
            req(),
            NonNegative,
            "prescribed motion x(t) = x0 + axis A sin(2 pi f t + phase); no motion table: at rest",
        ),
        k("walls[].motion.frequency_hz", "float", "Hz", req(), NonNegative, "f"),
        k("walls[].motion.phase_rad", "float", "rad", d("0"), Finite, "phase at t = 0"),
        k("walls[].motion.axis", "[float; 3]", "-", fmt_v(DEFAULT_AXIS), Direction, "direction of the motion"),
        // [[bodies]]
        k("bodies[].kind", "string", "-", req(), Choice(&["disc", "vane"]), "a rigid clump of spheres: a disc (lid) or a flat blade (vane)"),
        k("bodies[].name", "string", "-", req(), Any, "names the body's columns in the series"),
        k("bodies[].center_m", "[float; 3]", "m", req(), Rule("three finite numbers; every member sphere inside the domain"), "the body's centre"),
        k("bodies[].sphere_radius_m", "float", "m", req(), Positive, "radius of each member sphere"),
        k("bodies[].disc_radius_m", "float", "m", req(), Rule("must exceed sphere_radius_m (m)"), "disc only: radius reached by the outermost spheres"),
        k(
            "bodies[].rows",
            "integer",
            "-",
            DEFAULT_VANE_ROWS.to_string(),
            Within(1, MAX_BODY_SPHERES as u64),
            "vane only: spheres along the vertical; rows x columns at most the same bound",
        ),
        k("bodies[].columns", "integer", "-", DEFAULT_VANE_COLUMNS.to_string(), Within(1, MAX_BODY_SPHERES as u64), "vane only: spheres along the blade"),
        k("bodies[].mass_kg", "float", "kg", req(), Positive, "the body's mass (also the m_eff its members' contacts see)"),
        k("bodies[].dof", "string", "-", req(), Choice(&["z", "rot_z"]), "z: translation along z only (a lid); rot_z: rotation about the vertical axis only (a vane)"),
        k("bodies[].inertia_kg_m2", "float", "kg m^2", d("none; required for rot_z"), Positive, "moment of inertia about the axis"),
        k("bodies[].torque_n_m", "float", "N m", d("0"), Rule("finite, and 0 unless dof = \"rot_z\""), "constant driving torque about +z"),
        k("bodies[].material", "string", "-", req(), Material, "the members' material"),
        // [particles]
        k(
            "particles.file",
            "string",
            "-",
            d("none"),
            Rule("exactly one of particles.file, particles.list, particles.random"),
            "CSV with header id,type,x,y,z,vx,vy,vz,wx,wy,wz,radius,mass (SI), relative to the scenario (`vibrodem export --format csv` writes one)",
        ),
        k("particles.list[].id", "integer", "-", d("its place in the list, from 1"), Rule("unique"), "the grain's id in outputs"),
        k("particles.list[].material", "string", "-", req(), Material, "the grain's material"),
        k("particles.list[].x_m", "[float; 3]", "m", req(), Rule("inside [domain.lo_m, domain.hi_m]"), "position"),
        k("particles.list[].v_m_s", "[float; 3]", "m/s", fmt_v([0.0; 3]), Vector, "velocity"),
        k("particles.list[].w_rad_s", "[float; 3]", "rad/s", fmt_v([0.0; 3]), Vector, "angular velocity"),
        k("particles.list[].radius_m", "float", "m", req(), Positive, "radius (every grain's, from any source)"),
        k("particles.list[].mass_kg", "float", "kg", req(), Positive, "mass (every grain's, from any source)"),
        k("particles.random.count", "integer", "-", req(), Within(1, MAX_RANDOM_COUNT), "grains poured (seeded, non-overlapping, around the bodies)"),
        k("particles.random.material", "string", "-", req(), Material, "their material"),
        k("particles.random.radius_m", "float", "m", req(), Positive, "radius (smallest, with radius_max_m)"),
        k("particles.random.radius_max_m", "float", "m", d("radius_m"), Rule("must be >= radius_m (m)"), "radii uniform in [radius_m, radius_max_m]"),
        k("particles.random.mass_kg", "float", "kg", d("none"), Rule("exactly one of mass_kg, density_kg_m3, > 0"), "each grain's mass"),
        k("particles.random.density_kg_m3", "float", "kg/m^3", d("none"), Rule("exactly one of mass_kg, density_kg_m3, > 0"), "mass from the radius"),
        k("particles.random.box_lo_m", "[float; 3]", "m", req(), Vector, "the box they are poured into"),
        k("particles.random.box_hi_m", "[float; 3]", "m", req(), Rule("the box must be wider than one diameter on every axis"), "its upper corner"),
        k("particles.random.speed_m_s", "float", "m/s", d("0"), NonNegative, "initial speed, random directions"),
        k("particles.random.min_gap_m", "float", "m", d("0"), NonNegative, "smallest gap between inserted surfaces"),
        // [prepare]
        k("prepare.dt_s", "float", "s", d("run.dt_s"), Positive, "time step while `vibrodem prepare` settles the bed; checked for stability like run.dt_s"),
        k("prepare.max_steps", "integer", "steps", DEFAULT_PREPARE_MAX_STEPS.to_string(), Within(1, u64::MAX), "settling gives up after this many steps"),
        k("prepare.check_every", "integer", "steps", DEFAULT_PREPARE_CHECK_EVERY.to_string(), Within(1, u64::MAX), "steps between checks of the kinetic energy"),
        k(
            "prepare.settled_ke_j",
            "float",
            "J",
            format!("{DEFAULT_SETTLED_KE_PER_GRAIN_J:e} J per grain"),
            Positive,
            "settled once grains and bodies hold less kinetic energy than this",
        ),
        // [sweep]
        k("sweep.transient_s", "float", "s", DEFAULT_SWEEP_TRANSIENT_S.to_string(), NonNegative, "discarded before averaging"),
        k("sweep.window_s", "float", "s", DEFAULT_SWEEP_WINDOW_S.to_string(), Positive, "averaging window"),
        k("sweep.tracers", "integer", "-", crate::sweep::DEFAULT_TRACERS.to_string(), Any, "grains followed for the MSD (at most all of them)"),
        k("sweep.batch", "integer", "-", DEFAULT_SWEEP_BATCH.to_string(), Within(1, u64::MAX), "points run side by side as replicas of one simulation (--batch overrides)"),
    ]
}

/// The key at `path` (as the table writes it).
pub fn key(path: &str) -> Option<Key> {
    keys().into_iter().find(|k| k.path == path)
}

/// Checks the number `v` of key `shown` (as the message names it, e.g. `walls[2].radius_m`)
/// against the range of `spec` (its entry in the table, e.g. `walls[].radius_m`).
pub fn check(file: &str, shown: &str, spec: &str, v: f64) -> Result<()> {
    let k = key(spec).unwrap_or_else(|| panic!("the scenario reference has no key `{spec}` (src/scenario/keys.rs)"));
    if k.range.holds(v) {
        return Ok(());
    }
    Err(key_error(file, shown, v, &k.range.describe(k.unit)))
}

/// docs/scenarios.md: the table as markdown.
pub fn markdown() -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Scenario keys\n\n\
         Generated by `vibrodem scenario-doc --out docs/scenarios.md` from src/scenario/keys.rs, the table the \
         loader validates with: do not edit by hand (a test compares this file with the command's output).\n\n\
         A scenario is a TOML file; every table refuses unknown keys, and units are in the key names (SI). \
         `--set KEY=VALUE` overrides any key from the command line (`walls.0.material=steel` for an entry of an \
         array). A bad value is refused with exit code 2 and a message naming the file, the key and its valid \
         range. `vibrodem check FILE` validates a scenario and prints its stability report without running it. \
         Examples: scenarios/default.toml (the bundled default scene), scenarios/paper/ (the paper's apparatus), \
         scenarios/quick/.\n\n\
         In the paths below, NAME is a material's name, and `walls[]`, `bodies[]` and `particles.list[]` are the \
         keys of each entry of `[[walls]]`, `[[bodies]]` and `[[particles.list]]`."
    );
    let section = |p: &str| -> &'static str {
        match p.split(['.', '[']).next().unwrap_or("") {
            "run" => "[run]",
            "domain" => "[domain]",
            "effects" => "[effects]",
            "materials" => "[materials.NAME] and [pairs.\"A:B\"]",
            "walls" => "[[walls]]",
            "bodies" => "[[bodies]]",
            "particles" => "[particles]",
            "prepare" => "[prepare] (vibrodem prepare)",
            "sweep" => "[sweep] (vibrodem sweep)",
            _ => "Top level",
        }
    };
    let mut current = "";
    for k in keys() {
        let sec = section(k.path);
        if sec != current {
            let _ = writeln!(
                s,
                "\n## {sec}\n\n| key | type | unit | default | valid | meaning |\n|---|---|---|---|---|---|"
            );
            current = sec;
        }
        let valid = match k.range {
            Range::Any | Range::Bool => "any".to_string(),
            r => r.describe(k.unit),
        };
        let _ = writeln!(s, "| `{}` | {} | {} | {} | {} | {} |", k.path, k.ty, k.unit, k.default, valid, k.doc);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key of every scenario the project ships is in the reference (the loader refuses
    /// unknown keys, so a key missing here is one the reference forgot).
    #[test]
    fn every_key_of_the_bundled_scenarios_is_in_the_reference() {
        let paths: Vec<&str> = keys().iter().map(|k| k.path).collect();
        let mut files = Vec::new();
        for dir in ["scenarios", "scenarios/paper", "scenarios/quick", "tests/data"] {
            let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
            for e in std::fs::read_dir(&root).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "toml") {
                    files.push(p);
                }
            }
        }
        assert!(files.len() >= 5, "{files:?}");
        fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
            match v {
                toml::Value::Table(t) => {
                    for (k, x) in t {
                        let seg = if prefix == "materials" || prefix == "pairs" { "NAME" } else { k };
                        let p = if prefix.is_empty() { seg.to_string() } else { format!("{prefix}.{seg}") };
                        walk(&p, x, out);
                    }
                }
                toml::Value::Array(a) if a.iter().all(|x| x.is_table()) && !a.is_empty() => {
                    out.push(prefix.to_string());
                    for x in a {
                        walk(&format!("{prefix}[]"), x, out);
                    }
                }
                _ => out.push(prefix.replace("pairs.NAME", "materials.NAME")),
            }
        }
        for f in files {
            let t: toml::Value = toml::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
            let mut found = Vec::new();
            walk("", &t, &mut found);
            for p in found {
                let known = paths.contains(&p.as_str()) || p == "particles.list" || p == "bodies";
                assert!(known, "{}: key `{p}` is not in src/scenario/keys.rs", f.display());
            }
        }
    }

    #[test]
    fn ranges_hold_what_they_say() {
        assert!(Range::Positive.holds(1e-9) && !Range::Positive.holds(0.0) && !Range::Positive.holds(f64::NAN));
        assert!(Range::NonNegative.holds(0.0) && !Range::NonNegative.holds(-1e-300));
        assert!(Range::OpenUnit.holds(0.5) && !Range::OpenUnit.holds(1.0) && !Range::OpenUnit.holds(0.0));
        assert!(Range::HalfAngle.holds(90.0) && !Range::HalfAngle.holds(0.0) && !Range::HalfAngle.holds(90.5));
        assert!(Range::Within(1, 1024).holds(1024.0) && !Range::Within(1, 1024).holds(1025.0));
        assert!(!Range::Within(1, 10).holds(0.0) && !Range::Within(1, 10).holds(2.5));
        assert_eq!(Range::Positive.describe("Pa"), "must be > 0 (Pa)");
        assert_eq!(Range::Within(1, u64::MAX).describe("steps"), "must be >= 1 (steps)");
        // one entry per path
        let ks = keys();
        for (i, k) in ks.iter().enumerate() {
            assert!(ks[..i].iter().all(|j| j.path != k.path), "`{}` is listed twice", k.path);
        }
    }
}
