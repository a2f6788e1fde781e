//! Scenarios: TOML files (schema.rs), `--set` overrides, validation with file/key/range errors,
//! and the resolved [`Scene`] the engine runs.

pub mod insert;
pub mod keys;
pub mod schema;
pub mod stability;

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};

pub use schema::ScenarioFile;

/// The small scene `vibrodem run` runs when given no scenario.
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoeffs {
    pub k_n: f64,
    pub k_t: f64,
    pub gamma_n: f64,
    pub gamma_t: f64,
    pub mu: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub phase_rad: f64,
    pub axis: [f64; 3],
}

#[derive(Debug, Clone, PartialEq)]
pub enum WallKind {
    Plane,
    /// The inside of a cylinder of this radius (m).
    Cylinder {
        radius_m: f64,
    },
    /// The upper side of a cone with its apex at `point_m`; `slope_rad` from the plane normal
    /// to the axis (90 deg minus the half-angle); apex up: the floor is highest at the axis.
    Cone {
        slope_rad: f64,
        apex_up: bool,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub kind: WallKind,
    pub point_m: [f64; 3],
    /// Plane: unit normal into the grains' side; cylinder, cone: unit axis (up).
    pub normal: [f64; 3],
    pub material: usize,
    pub motion: Option<Motion>,
}

impl Wall {
    /// Gap between a grain centre and the surface (overlap = R - h), unit normal towards the
    /// grain, and R_eff, for `rel` = centre - rest point - displacement (as shaders/walls.wgsl).
    pub fn gap(&self, rel: [f64; 3], ri: f64) -> (f64, [f64; 3], f64) {
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let a = self.normal;
        if self.kind == WallKind::Plane {
            return (dot(rel, a), a, ri);
        }
        let z = dot(rel, a);
        let rho_v = [0, 1, 2].map(|k| rel[k] - z * a[k]);
        let rho = dot(rho_v, rho_v).sqrt();
        let rho_hat = if rho > 0.0 { rho_v.map(|x| x / rho) } else { [0.0; 3] };
        match self.kind {
            WallKind::Cylinder { radius_m } => {
                let rc = -2.0 * radius_m;
                (radius_m - rho, rho_hat.map(|x| -x), ri * rc / (rc + ri))
            }
            WallKind::Cone { slope_rad, apex_up } => {
                let (sb, cb) = slope_rad.sin_cos();
                let o = if apex_up { 1.0 } else { -1.0 };
                let t = rho * cb - o * z * sb;
                if t < 0.0 {
                    let d = dot(rel, rel).sqrt();
                    return (d, rel.map(|x| x / d.max(1e-300)), ri);
                }
                let n = [0, 1, 2].map(|k| o * sb * rho_hat[k] + cb * a[k]);
                let nl = dot(n, n).sqrt();
                (o * rho * sb + z * cb, n.map(|x| x / nl), ri)
            }
            WallKind::Plane => unreachable!(),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Particle {
    pub id: u64,
    pub material: usize,
    pub x_m: [f64; 3],
    pub v_m_s: [f64; 3],
    pub w_rad_s: [f64; 3],
    pub radius_m: f64,
    pub mass_kg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// Translation along z only.
    TranslateZ,
    /// Rotation about the vertical axis through the reference point only.
    RotateZ,
    /// Held in place (`prepare` holds bodies while the grains settle).
    Fixed,
}

/// A clump: member spheres at fixed offsets from the reference point, moving as one body.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
    pub center_m: [f64; 3],
    pub mass_kg: f64,
    pub inertia_kg_m2: f64,
    pub torque_n_m: f64,
    pub dof: Dof,
    pub material: usize,
    /// Member offsets from center_m at angle 0 (m) and radii (m).
    pub members: Vec<([f64; 3], f64)>,
}

impl Body {
    /// Offsets of a hexagonal layer of spheres of radius r filling a disc of radius `disc` (m).
    pub fn disc_members(disc: f64, r: f64) -> Vec<([f64; 3], f64)> {
        let d = 2.0 * r;
        let dy = d * 3f64.sqrt() / 2.0;
        let lim = disc - r;
        let n = (lim / dy).ceil() as i64 + 1;
        let mut v = Vec::new();
        for j in -n..=n {
            let shift = if j.rem_euclid(2) == 1 { d / 2.0 } else { 0.0 };
            let m = (lim / d).ceil() as i64 + 1;
            for i in -m..=m {
                let (x, y) = (i as f64 * d + shift, j as f64 * dy);
                if (x * x + y * y).sqrt() <= lim + 1e-12 {
                    v.push(([x, y, 0.0], r));
                }
            }
        }
        v
    }

    /// A blade along x of `rows` (vertical) x `cols` spheres overlapping by half a radius.
    pub fn vane_members(rows: u32, cols: u32, r: f64) -> Vec<([f64; 3], f64)> {
        let s = 1.5 * r;
        let mut v = Vec::new();
        for j in 0..rows {
            for i in 0..cols {
                let x = (i as f64 - (cols as f64 - 1.0) / 2.0) * s;
                let z = (j as f64 - (rows as f64 - 1.0) / 2.0) * s;
                v.push(([x, 0.0, z], r));
            }
        }
        v
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Positions {
    Compensated,
    Plain,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Effects {
    pub rotation: bool,
    pub friction: bool,
    pub gravity: bool,
    /// energy accounting
    pub energy: bool,
    /// grain-floor collision counting
    pub floor_count: bool,
}

/// A validated scene, everything resolved to indices and SI numbers.
#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub source: String,
    pub dt_s: f64,
    pub steps: u64,
    pub sample_every: u64,
    pub seed: u64,
    pub skin_m: f64,
    pub gravity_m_s2: [f64; 3],
    pub max_overlap_ratio: f64,
    pub positions: Positions,
    pub max_neighbors: u32,
    pub rebuild_every_step: bool,
    /// How the grains are laid out in GPU memory (src/sim/order.rs).
    pub grain_order: schema::GrainOrderKey,
    pub domain_lo_m: [f64; 3],
    pub domain_hi_m: [f64; 3],
    pub effects: Effects,
    /// Material names; a particle's or wall's `material` indexes this.
    pub materials: Vec<String>,
    /// Symmetric T x T table, row-major.
    pub pairs: Vec<PairCoeffs>,
    pub walls: Vec<Wall>,
    /// Free grains (the bodies' member spheres are not among them).
    pub particles: Vec<Particle>,
    pub bodies: Vec<Body>,
    /// Grains the scenario pours (particles.random.count), checked against a loaded state.
    pub expected_grains: Option<usize>,
    pub prepare: Prepare,
    /// Local indices of the grains whose xy positions each sample records (MSD).
    pub tracers: Vec<u32>,
    /// The scenario as loaded, --set overrides applied, in canonical TOML (scenario::resolved_text).
    pub resolved: String,
}

impl Scene {
    /// Picks `n` distinct tracer grains with the scene's seed.
    pub fn choose_tracers(&mut self, n: usize) {
        let n = n.min(self.particles.len());
        let mut rng = insert::Rng::new(self.seed ^ 0x7472_6163);
        let mut pool: Vec<u32> = (0..self.particles.len() as u32).collect();
        for k in 0..n {
            let j = k + (rng.next_u64() % (pool.len() - k) as u64) as usize;
            pool.swap(k, j);
        }
        pool.truncate(n);
        self.tracers = pool;
    }
}

/// How `vibrodem prepare` settles a poured bed.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepare {
    pub dt_s: f64,
    pub max_steps: u64,
    pub check_every: u64,
    /// Settled when the kinetic energy of grains and bodies is below this (J).
    pub settled_ke_j: f64,
    pub allow_large_dt: bool,
    pub impact_speed_m_s: Option<f64>,
}

impl Scene {
    /// Member spheres of all bodies.
    pub fn n_members(&self) -> usize {
        self.bodies.iter().map(|b| b.members.len()).sum()
    }
    pub fn n_types(&self) -> usize {
        self.materials.len()
    }
    pub fn pair(&self, a: usize, b: usize) -> PairCoeffs {
        self.pairs[a * self.n_types() + b]
    }
    pub fn r_max(&self) -> f64 {
        let m = self.bodies.iter().flat_map(|b| b.members.iter().map(|m| m.1));
        self.particles.iter().map(|p| p.radius_m).chain(m).fold(0.0, f64::max)
    }
    pub fn r_min(&self) -> f64 {
        self.particles.iter().map(|p| p.radius_m).fold(f64::INFINITY, f64::min)
    }
}

/// A scenario error names the file, the key and the valid range.
pub fn key_error(file: &str, key: &str, value: impl std::fmt::Display, range: &str) -> anyhow::Error {
    anyhow!("{file}: key `{key}` = {value} is invalid: {range}")
}

/// Parses scenario text, applies `--set key=value` overrides, validates, and resolves it.
/// `origin` names the file in messages; `base_dir` resolves relative paths (particle files).
pub fn load_str(text: &str, origin: &str, base_dir: &Path, overrides: &[String]) -> Result<Scene> {
    parse_and_resolve(text, origin, base_dir, overrides).map_err(crate::error::bad_input)
}

/// The scenario text with its `--set` overrides applied, in canonical TOML, with a relative
/// particle file made absolute: what a run records as scenario.resolved.toml, and what resuming
/// it reloads.
pub fn resolved_text(text: &str, origin: &str, base_dir: &Path, overrides: &[String]) -> Result<String> {
    let mut value: toml::Table = toml::from_str(text).map_err(|e| anyhow!("{origin}: {e}"))?;
    for o in overrides {
        apply_override(&mut value, o).map_err(|e| anyhow!("{origin}: --set {o}: {e}"))?;
    }
    if let Some(toml::Value::Table(p)) = value.get_mut("particles") {
        if let Some(toml::Value::String(f)) = p.get_mut("file") {
            let full = base_dir.join(&*f);
            *f = std::path::absolute(&full).unwrap_or(full).display().to_string();
        }
    }
    toml::to_string(&value).map_err(|e| anyhow!("{origin}: {e}"))
}

/// FNV-1a (64 bits) of a text: the identity of a resolved scenario.
pub fn text_hash(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

fn parse_and_resolve(text: &str, origin: &str, base_dir: &Path, overrides: &[String]) -> Result<Scene> {
    let resolved = resolved_text(text, origin, base_dir, overrides)?;
    let what = if overrides.is_empty() { origin.to_string() } else { format!("{origin} (after --set overrides)") };
    let file: ScenarioFile = toml::from_str(&resolved).map_err(|e| anyhow!("{what}: {e}"))?;
    let mut scene = resolve(file, origin, base_dir)?;
    scene.resolved = resolved;
    Ok(scene)
}

pub fn load_file(path: &Path, overrides: &[String]) -> Result<Scene> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scenario file {}", path.display()))
        .map_err(crate::error::bad_input)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    load_str(&text, &path.display().to_string(), &base, overrides)
}

/// `a.b.c=value`: value is read as a TOML value (number, bool, array, quoted string), or else as
/// a bare string. A numeric segment indexes an array (`walls.0.material=...`).
pub fn apply_override(root: &mut toml::Table, spec: &str) -> Result<()> {
    let (path, raw) = spec.split_once('=').ok_or_else(|| anyhow!("expected KEY=VALUE"))?;
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap(),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    // `pairs."grain:wall".k_n` as written in TOML, or without the quotes
    let segs: Vec<&str> = path.trim().split('.').map(|s| s.trim_matches('"')).collect();
    if segs.iter().any(|s| s.is_empty()) {
        bail!("empty key segment in `{path}`");
    }
    let mut node = toml::Value::Table(std::mem::take(root));
    let r = set_path(&mut node, &segs, value);
    if let toml::Value::Table(t) = node {
        *root = t;
    }
    r
}

fn set_path(node: &mut toml::Value, segs: &[&str], value: toml::Value) -> Result<()> {
    let (seg, rest) = (segs[0], &segs[1..]);
    let child = match node {
        toml::Value::Table(t) => {
            if rest.is_empty() {
                t.insert(seg.to_string(), value);
                return Ok(());
            }
            t.entry(seg.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()))
        }
        toml::Value::Array(a) => {
            let len = a.len();
            let idx: usize = seg.parse().map_err(|_| anyhow!("expected an array index, found `{seg}`"))?;
            let item = a.get_mut(idx).ok_or_else(|| anyhow!("the array has {len} entries, no index {idx}"))?;
            if rest.is_empty() {
                *item = value;
                return Ok(());
            }
            item
        }
        _ => bail!("`{seg}` is inside a value that is not a table"),
    };
    set_path(child, rest, value)
}

fn check_vec(file: &str, key: &str, v: [f64; 3]) -> Result<()> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(key_error(file, key, format!("{v:?}"), "must be finite numbers"));
    }
    Ok(())
}

fn contact(file: &str, key: &str, c: &schema::ContactSection) -> Result<PairCoeffs> {
    for (name, v) in [("k_n", c.k_n), ("k_t", c.k_t), ("gamma_n", c.gamma_n), ("gamma_t", c.gamma_t), ("mu", c.mu)] {
        keys::check(file, &format!("{key}.{name}"), &format!("materials.NAME.{name}"), v)?;
    }
    if c.mu > 0.0 && c.k_t == 0.0 {
        return Err(key_error(file, &format!("{key}.k_t"), c.k_t, "must be > 0 (Pa) when mu > 0"));
    }
    Ok(PairCoeffs { k_n: c.k_n, k_t: c.k_t, gamma_n: c.gamma_n, gamma_t: c.gamma_t, mu: c.mu })
}

fn unit(file: &str, key: &str, v: [f64; 3]) -> Result<[f64; 3]> {
    check_vec(file, key, v)?;
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n < 1e-12 {
        return Err(key_error(file, key, format!("{v:?}"), "must be a non-zero vector"));
    }
    Ok(v.map(|x| x / n))
}

fn resolve(f: ScenarioFile, file: &str, base_dir: &Path) -> Result<Scene> {
    let run = resolve_run(&f, file)?;
    let (materials, pairs) = resolve_materials(&f, file)?;
    let walls = resolve_walls(&f, file, &materials)?;
    let bodies = resolve_bodies(&f, file, &materials)?;
    let particles = resolve_particles(&f, file, base_dir, &materials, &bodies)?;
    let pairs = check_touching_pairs(file, &materials, pairs, &particles, &bodies, &walls)?;

    let member_r = bodies.iter().flat_map(|b| b.members.iter().map(|m| m.1));
    let r_max = particles.iter().map(|p| p.radius_m).chain(member_r.clone()).fold(0.0, f64::max);
    let r_min = particles.iter().map(|p| p.radius_m).chain(member_r).fold(f64::INFINITY, f64::min);
    let skin_m = f.run.skin_m.unwrap_or(keys::DEFAULT_SKIN_OF_RADIUS * r_max);
    keys::check(file, "run.skin_m", "run.skin_m", skin_m)?;
    let max_neighbors = capacity(&f.run, file, r_max, r_min, skin_m)?;

    let any_friction = pairs.iter().any(|p| p.mu > 0.0 && p.k_t > 0.0);
    let friction = f.effects.tangential_history.unwrap_or(any_friction);
    let effects = Effects {
        rotation: f.effects.rotation.unwrap_or(friction),
        friction,
        gravity: f.run.gravity_m_s2.iter().any(|g| *g != 0.0),
        energy: f.effects.energy_budget.unwrap_or(true),
        floor_count: f.effects.floor_collisions.unwrap_or(true),
    };
    let prepare = resolve_prepare(&f, file, particles.len())?;
    let scene = Scene {
        name: f.name.clone().unwrap_or_else(|| "unnamed".into()),
        source: file.to_string(),
        dt_s: f.run.dt_s,
        steps: f.run.steps,
        sample_every: f.run.sample_every,
        seed: f.run.seed,
        skin_m,
        gravity_m_s2: f.run.gravity_m_s2,
        max_overlap_ratio: f.run.max_overlap_ratio,
        positions: run.positions,
        max_neighbors,
        rebuild_every_step: f.run.rebuild_every_step,
        grain_order: f.run.grain_order,
        domain_lo_m: f.domain.lo_m,
        domain_hi_m: f.domain.hi_m,
        effects,
        materials,
        pairs,
        walls,
        expected_grains: f.particles.random.as_ref().map(|r| r.count as usize),
        particles,
        bodies,
        tracers: Vec::new(),
        prepare,
        resolved: String::new(),
    };
    check_time_step(&scene, &f.run, file)?;
    Ok(scene)
}

/// What `[run]` and `[domain]` resolve to beyond their plain numbers.
struct RunKeys {
    positions: Positions,
}

fn resolve_run(f: &ScenarioFile, file: &str) -> Result<RunKeys> {
    let run = &f.run;
    for (k, v) in [
        ("run.dt_s", run.dt_s),
        ("run.steps", run.steps as f64),
        ("run.sample_every", run.sample_every as f64),
        ("run.max_overlap_ratio", run.max_overlap_ratio),
    ] {
        keys::check(file, k, k, v)?;
    }
    if let Some(v) = run.impact_speed_m_s {
        keys::check(file, "run.impact_speed_m_s", "run.impact_speed_m_s", v)?;
    }
    check_vec(file, "run.gravity_m_s2", run.gravity_m_s2)?;
    check_vec(file, "domain.lo_m", f.domain.lo_m)?;
    check_vec(file, "domain.hi_m", f.domain.hi_m)?;
    if (0..3).any(|k| f.domain.hi_m[k] <= f.domain.lo_m[k]) {
        return Err(key_error(
            file,
            "domain.hi_m",
            format!("{:?}", f.domain.hi_m),
            "must exceed domain.lo_m on every axis",
        ));
    }
    let positions = match run.positions {
        schema::PositionsKey::Compensated => Positions::Compensated,
        schema::PositionsKey::Plain => Positions::Plain,
    };
    Ok(RunKeys { positions })
}

/// Material names (alphabetical) and the symmetric pair table, with holes where no
/// coefficients were given.
fn resolve_materials(f: &ScenarioFile, file: &str) -> Result<(Vec<String>, Vec<Option<PairCoeffs>>)> {
    if f.materials.is_empty() {
        return Err(key_error(file, "materials", "{}", "at least one material is needed"));
    }
    let names: Vec<String> = f.materials.keys().cloned().collect();
    let t = names.len();
    let mut pairs = vec![None; t * t];
    for (a, name) in names.iter().enumerate() {
        pairs[a * t + a] = Some(contact(file, &format!("materials.{name}"), &f.materials[name])?);
    }
    for (key, c) in &f.pairs {
        let bad = || {
            key_error(
                file,
                &format!("pairs.\"{key}\""),
                "",
                &format!("pair keys are \"a:b\", two different materials of {names:?}"),
            )
        };
        let (x, y) = key.split_once(':').ok_or_else(bad)?;
        let ia = names.iter().position(|n| n == x.trim());
        let ib = names.iter().position(|n| n == y.trim());
        let (ia, ib) = match (ia, ib) {
            (Some(a), Some(b)) if a != b => (a, b),
            _ => return Err(bad()),
        };
        let pc = contact(file, &format!("pairs.\"{key}\""), c)?;
        pairs[ia * t + ib] = Some(pc);
        pairs[ib * t + ia] = Some(pc);
    }
    Ok((names, pairs))
}

fn material_index(file: &str, names: &[String], key: &str, m: &str) -> Result<usize> {
    names
        .iter()
        .position(|n| n == m)
        .ok_or_else(|| key_error(file, key, format!("{m:?}"), &format!("must be one of the materials {names:?}")))
}

fn resolve_motion(file: &str, key: &str, m: Option<&schema::MotionSection>) -> Result<Option<Motion>> {
    let Some(m) = m else { return Ok(None) };
    for (k, v) in [("amplitude_m", m.amplitude_m), ("frequency_hz", m.frequency_hz), ("phase_rad", m.phase_rad)] {
        keys::check(file, &format!("{key}.motion.{k}"), &format!("walls[].motion.{k}"), v)?;
    }
    let axis = unit(file, &format!("{key}.motion.axis"), m.axis)?;
    Ok(Some(Motion { amplitude_m: m.amplitude_m, frequency_hz: m.frequency_hz, phase_rad: m.phase_rad, axis }))
}

/// Walls a scene may have: the kernels keep one bit per wall and grain in a u32 (wall_mask in
/// shaders/contact_walls.wgsl), so a 33rd wall would alias the first.
pub const MAX_WALLS: usize = 32;

fn resolve_walls(f: &ScenarioFile, file: &str, names: &[String]) -> Result<Vec<Wall>> {
    if f.walls.len() > MAX_WALLS {
        return Err(key_error(
            file,
            "walls",
            format!("{} walls", f.walls.len()),
            &format!("at most {MAX_WALLS} (a grain keeps one bit per wall)"),
        ));
    }
    let mut walls = Vec::new();
    for (k, w) in f.walls.iter().enumerate() {
        let key = format!("walls[{k}]");
        check_vec(file, &format!("{key}.point_m"), w.point_m())?;
        let axis_of = |a: &Option<[f64; 3]>| unit(file, &format!("{key}.axis"), a.unwrap_or([0.0, 0.0, 1.0]));
        let (kind, normal) = match w {
            schema::WallSection::Plane { normal, .. } => {
                (WallKind::Plane, unit(file, &format!("{key}.normal"), *normal)?)
            }
            schema::WallSection::Cylinder { radius_m, axis, .. } => {
                keys::check(file, &format!("{key}.radius_m"), "walls[].radius_m", *radius_m)?;
                (WallKind::Cylinder { radius_m: *radius_m }, axis_of(axis)?)
            }
            schema::WallSection::Cone { half_angle_deg: ha, axis, apex_up, .. } => {
                keys::check(file, &format!("{key}.half_angle_deg"), "walls[].half_angle_deg", *ha)?;
                if *ha == 90.0 {
                    (WallKind::Plane, axis_of(axis)?) // a flat floor: the plane through the apex
                } else {
                    (
                        WallKind::Cone { slope_rad: (90.0 - ha).to_radians(), apex_up: apex_up.unwrap_or(true) },
                        axis_of(axis)?,
                    )
                }
            }
        };
        let material = material_index(file, names, &format!("{key}.material"), w.material())?;
        let motion = resolve_motion(file, &key, w.motion())?;
        walls.push(Wall { kind, point_m: w.point_m(), normal, material, motion });
    }
    Ok(walls)
}

fn resolve_bodies(f: &ScenarioFile, file: &str, names: &[String]) -> Result<Vec<Body>> {
    let mut bodies = Vec::new();
    for (k, b) in f.bodies.iter().enumerate() {
        let key = format!("bodies[{k}]");
        let c = b.common();
        check_vec(file, &format!("{key}.center_m"), c.center_m)?;
        keys::check(file, &format!("{key}.sphere_radius_m"), "bodies[].sphere_radius_m", c.sphere_radius_m)?;
        keys::check(file, &format!("{key}.mass_kg"), "bodies[].mass_kg", c.mass_kg)?;
        let material = material_index(file, names, &format!("{key}.material"), c.material)?;
        let members = match b {
            schema::BodySection::Disc { disc_radius_m: d, .. } => {
                if !(*d > c.sphere_radius_m) {
                    return Err(key_error(file, &format!("{key}.disc_radius_m"), d, "must exceed sphere_radius_m (m)"));
                }
                Body::disc_members(*d, c.sphere_radius_m)
            }
            schema::BodySection::Vane { rows, columns, .. } => {
                keys::check(file, &format!("{key}.rows"), "bodies[].rows", *rows as f64)?;
                keys::check(file, &format!("{key}.columns"), "bodies[].columns", *columns as f64)?;
                if (*rows as u64) * (*columns as u64) > keys::MAX_BODY_SPHERES as u64 {
                    return Err(key_error(
                        file,
                        &format!("{key}.rows/columns"),
                        format!("{rows} x {columns}"),
                        &format!("must be at most {} spheres", keys::MAX_BODY_SPHERES),
                    ));
                }
                Body::vane_members(*rows, *columns, c.sphere_radius_m)
            }
        };
        let dof = match c.dof {
            schema::DofKey::Z => Dof::TranslateZ,
            schema::DofKey::RotZ => Dof::RotateZ,
        };
        let inertia = match dof {
            Dof::RotateZ => {
                let i = c.inertia_kg_m2.ok_or_else(|| {
                    key_error(
                        file,
                        &format!("{key}.inertia_kg_m2"),
                        "missing",
                        "a rotating body needs inertia_kg_m2 > 0",
                    )
                })?;
                keys::check(file, &format!("{key}.inertia_kg_m2"), "bodies[].inertia_kg_m2", i)?;
                i
            }
            Dof::TranslateZ | Dof::Fixed => 0.0,
        };
        if !c.torque_n_m.is_finite() || (dof == Dof::TranslateZ && c.torque_n_m != 0.0) {
            return Err(key_error(
                file,
                &format!("{key}.torque_n_m"),
                c.torque_n_m,
                "must be finite, and 0 unless dof = \"rot_z\"",
            ));
        }
        for (off, _) in &members {
            let x = [0, 1, 2].map(|a| c.center_m[a] + off[a]);
            if (0..3).any(|a| x[a] < f.domain.lo_m[a] || x[a] > f.domain.hi_m[a]) {
                return Err(key_error(
                    file,
                    &format!("{key}.center_m"),
                    format!("{:?}", c.center_m),
                    "every member sphere must lie inside the domain",
                ));
            }
        }
        bodies.push(Body {
            name: c.name.to_string(),
            center_m: c.center_m,
            mass_kg: c.mass_kg,
            inertia_kg_m2: inertia,
            torque_n_m: c.torque_n_m,
            dof,
            material,
            members,
        });
    }
    Ok(bodies)
}

fn resolve_particles(
    f: &ScenarioFile,
    file: &str,
    base_dir: &Path,
    names: &[String],
    bodies: &[Body],
) -> Result<Vec<Particle>> {
    let p = &f.particles;
    let given = [p.file.is_some(), p.list.is_some(), p.random.is_some()].iter().filter(|x| **x).count();
    if given != 1 {
        return Err(key_error(
            file,
            "particles",
            format!("{given} sources"),
            "give exactly one of particles.file, particles.list, particles.random",
        ));
    }
    let mut particles = Vec::new();
    if let Some(list) = &p.list {
        for (k, row) in list.iter().enumerate() {
            let material = material_index(file, names, &format!("particles.list[{k}].material"), &row.material)?;
            particles.push(Particle {
                id: row.id.unwrap_or(k as u64 + 1),
                material,
                x_m: row.x_m,
                v_m_s: row.v_m_s,
                w_rad_s: row.w_rad_s,
                radius_m: row.radius_m,
                mass_kg: row.mass_kg,
            });
        }
    } else if let Some(path) = &p.file {
        let full = base_dir.join(path);
        particles =
            insert::read_csv(&full, names).map_err(|e| anyhow!("{file}: key `particles.file` = {path:?}: {e:#}"))?;
    } else if let Some(r) = &p.random {
        let material = material_index(file, names, "particles.random.material", &r.material)?;
        // grains are poured around the bodies' spheres, not into them
        let obstacles: Vec<([f64; 3], f64)> = bodies
            .iter()
            .flat_map(|b: &Body| b.members.iter().map(move |(o, rad)| ([0, 1, 2].map(|a| b.center_m[a] + o[a]), *rad)))
            .collect();
        particles = insert::random_box(r, material, f.run.seed, file, &obstacles)?;
    }
    if particles.is_empty() && bodies.is_empty() {
        return Err(key_error(file, "particles", "0 particles", "at least one particle or body is needed"));
    }
    let mut ids = std::collections::HashSet::new();
    for (k, q) in particles.iter().enumerate() {
        let key = format!("particles[{k}] (id {})", q.id);
        keys::check(file, &format!("{key}.radius_m"), "particles.list[].radius_m", q.radius_m)?;
        keys::check(file, &format!("{key}.mass_kg"), "particles.list[].mass_kg", q.mass_kg)?;
        check_vec(file, &format!("{key}.x_m"), q.x_m)?;
        check_vec(file, &format!("{key}.v_m_s"), q.v_m_s)?;
        check_vec(file, &format!("{key}.w_rad_s"), q.w_rad_s)?;
        if (0..3).any(|a| q.x_m[a] < f.domain.lo_m[a] || q.x_m[a] > f.domain.hi_m[a]) {
            return Err(key_error(
                file,
                &format!("{key}.x_m"),
                format!("{:?}", q.x_m),
                "must lie inside [domain.lo_m, domain.hi_m]",
            ));
        }
        if !ids.insert(q.id) {
            return Err(key_error(file, &format!("{key}.id"), q.id, "ids must be unique"));
        }
    }
    Ok(particles)
}

/// Every pair of materials that can touch needs coefficients; the others are zero.
fn check_touching_pairs(
    file: &str,
    names: &[String],
    pairs: Vec<Option<PairCoeffs>>,
    particles: &[Particle],
    bodies: &[Body],
    walls: &[Wall],
) -> Result<Vec<PairCoeffs>> {
    let t = names.len();
    let mut grain_used = vec![false; t];
    for q in particles {
        grain_used[q.material] = true;
    }
    let mut used = grain_used.clone();
    for b in bodies {
        used[b.material] = true;
    }
    for a in 0..t {
        for b in 0..t {
            let touches = grain_used[a] && (used[b] || walls.iter().any(|w| w.material == b));
            if touches && pairs[a * t + b].is_none() {
                return Err(key_error(
                    file,
                    &format!("pairs.\"{}:{}\"", names[a], names[b]),
                    "missing",
                    "give the contact parameters of every pair of materials that touch",
                ));
            }
        }
    }
    let none = PairCoeffs { k_n: 0.0, k_t: 0.0, gamma_n: 0.0, gamma_t: 0.0, mu: 0.0 };
    Ok(pairs.into_iter().map(|p| p.unwrap_or(none)).collect())
}

/// Neighbour-list and grid-cell capacities: given, or from packing bounds (0.74 of the volume
/// in reach, plus a margin).
fn capacity(run: &schema::RunSection, file: &str, r_max: f64, r_min: f64, skin_m: f64) -> Result<u32> {
    let cut = 2.0 * r_max + skin_m;
    let pack = |vol: f64| (0.74 * vol / (4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3))).ceil() as u32;
    let cap = crate::gpu::abi::LIST_CAP;
    let est_nbr = (pack(4.0 / 3.0 * std::f64::consts::PI * (cut + r_min).powi(3)) + 8).clamp(16, cap);
    let max_neighbors = run.max_neighbors.unwrap_or(est_nbr);
    // the range (1..=LIST_CAP: the list build sorts each list in private memory of that many
    // entries) lives in the key table, keys::MAX_NEIGHBORS
    keys::check(file, "run.max_neighbors", "run.max_neighbors", max_neighbors as f64)?;
    Ok(max_neighbors)
}

fn resolve_prepare(f: &ScenarioFile, file: &str, n_grains: usize) -> Result<Prepare> {
    let p = f.prepare.clone().unwrap_or_default();
    let dt = p.dt_s.unwrap_or(f.run.dt_s);
    let pr = Prepare {
        dt_s: dt,
        max_steps: p.max_steps.unwrap_or(keys::DEFAULT_PREPARE_MAX_STEPS),
        check_every: p.check_every.unwrap_or(keys::DEFAULT_PREPARE_CHECK_EVERY),
        settled_ke_j: p.settled_ke_j.unwrap_or(keys::DEFAULT_SETTLED_KE_PER_GRAIN_J * n_grains.max(1) as f64),
        allow_large_dt: f.run.allow_large_dt,
        impact_speed_m_s: f.run.impact_speed_m_s,
    };
    for (k, v) in [
        ("prepare.dt_s", dt),
        ("prepare.max_steps", pr.max_steps as f64),
        ("prepare.check_every", pr.check_every as f64),
        ("prepare.settled_ke_j", pr.settled_ke_j),
    ] {
        keys::check(file, k, k, v)?;
    }
    Ok(pr)
}

/// The stability check on run.dt_s: refused, or a warning with run.allow_large_dt.
fn check_time_step(scene: &Scene, run: &schema::RunSection, file: &str) -> Result<()> {
    let report = stability::check(scene, run.impact_speed_m_s);
    if report.ok {
        return Ok(());
    }
    if run.allow_large_dt {
        eprintln!("warning: {file}: {}", report.message);
        return Ok(());
    }
    Err(anyhow!(
        "{file}: key `run.dt_s` = {} is too large: {} (valid: dt_s <= {:.3e}; set run.allow_large_dt = true to run anyway)",
        run.dt_s,
        report.message,
        report.dt_max_s
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "[domain]\nlo_m = [-0.05, -0.05, 0.0]\nhi_m = [0.05, 0.05, 0.1]\n[run]\ndt_s = 1e-6\nsteps = 10\n\
                        [materials.g]\nk_n = 6e7\n[[particles.list]]\nmaterial = \"g\"\nx_m = [0.0, 0.0, 0.05]\nradius_m = 2e-3\nmass_kg = 2.7e-4\n";

    fn load(text: &str, set: &[&str]) -> Result<Scene> {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        load_str(text, "s.toml", Path::new("."), &set)
    }

    #[test]
    fn overrides_reach_tables_arrays_and_new_keys() {
        let mut t: toml::Table = toml::from_str("a = 1\n[b]\nc = [1.0, 2.0]\n[[w]]\nk = \"x\"\n").unwrap();
        apply_override(&mut t, "a=2.5").unwrap();
        apply_override(&mut t, "b.c.1=7").unwrap();
        apply_override(&mut t, "w.0.k=y").unwrap(); // a bare word is a string
        apply_override(&mut t, "b.d.e=true").unwrap(); // new tables are made on the way
        assert_eq!(t["a"].as_float(), Some(2.5));
        assert_eq!(t["b"]["c"][1].as_integer(), Some(7));
        assert_eq!(t["w"][0]["k"].as_str(), Some("y"));
        assert_eq!(t["b"]["d"]["e"].as_bool(), Some(true));
        for (bad, why) in
            [("noequals", "KEY=VALUE"), ("b.c.9=1", "no index 9"), ("a.x=1", "not a table"), ("b..c=1", "empty key")]
        {
            let e = apply_override(&mut t, bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
        let s = load(BASE, &["materials.g.k_n=1.2e8", "run.steps=7"]).unwrap();
        assert_eq!((s.pairs[0].k_n, s.steps), (1.2e8, 7));
    }

    #[test]
    fn each_wall_and_body_kind_takes_only_its_own_keys() {
        let wall = |extra: &str| format!("{BASE}[[walls]]\npoint_m = [0.0, 0.0, 0.0]\nmaterial = \"g\"\n{extra}");
        assert!(
            load(&wall("kind = \"plane\"\nnormal = [0.0, 0.0, 2.0]\n"), &[]).unwrap().walls[0].normal
                == [0.0, 0.0, 1.0]
        );
        let cases = [
            (wall("kind = \"plane\"\nnormal = [0.0, 0.0, 1.0]\nradius_m = 0.04\n"), "unknown field `radius_m`"),
            (wall("kind = \"cylinder\"\n"), "missing field `radius_m`"),
            (wall("kind = \"sphere\"\n"), "unknown variant `sphere`"),
            (wall("kind = \"cone\"\nhalf_angle_deg = 95.0\n"), "walls[0].half_angle_deg"),
            (
                format!("{BASE}{}", "[[walls]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nmaterial = \"g\"\n".repeat(33)),
                "key `walls` = 33 walls is invalid: at most 32",
            ),
            (format!("{BASE}[[bodies]]\nkind = \"vane\"\nname = \"v\"\ncenter_m = [0.0, 0.0, 0.05]\nsphere_radius_m = 1e-3\n\
                      disc_radius_m = 0.01\nmass_kg = 0.01\ndof = \"rot_z\"\ninertia_kg_m2 = 1e-7\nmaterial = \"g\"\n"), "unknown field `disc_radius_m`"),
            (format!("{BASE}[[bodies]]\nkind = \"disc\"\nname = \"l\"\ncenter_m = [0.0, 0.0, 0.05]\nsphere_radius_m = 1e-3\n\
                      disc_radius_m = 0.01\nmass_kg = 0.01\ndof = \"x\"\nmaterial = \"g\"\n"), "unknown variant `x`"),
            (BASE.to_string(), ""),
        ];
        for (text, why) in cases {
            match load(&text, &[]) {
                Ok(_) => assert!(why.is_empty(), "accepted: {text}"),
                Err(e) => {
                    let e = format!("{e:#}");
                    assert!(!why.is_empty() && e.contains(why) && e.contains("s.toml"), "{why}: {e}");
                }
            }
        }
        let e = format!("{:#}", load(BASE, &["run.positions=double"]).unwrap_err());
        assert!(e.contains("unknown variant `double`"), "{e}");
    }
}
