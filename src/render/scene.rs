//! What a picture shows: the spheres (grains and the bodies' member spheres, with velocity and
//! spin for the colourings) and the walls, built from a state file + scenario, from a running
//! simulation, or from the last frame of a LAMMPS text dump (src/output/mod.rs writes them).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};

use crate::error::bad_input;
use crate::scenario::{self, Dof, Scene, Wall};
use crate::sim::GrainState;
use crate::state::State;

/// Whose sphere it is: a grain of a material (index into `Frame::materials`) or a member of a
/// body (index into `Frame::bodies`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    Grain(usize),
    Body(usize),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Ball {
    pub x_m: [f64; 3],
    pub radius_m: f64,
    pub v_m_s: [f64; 3],
    pub w_rad_s: [f64; 3],
    pub owner: Owner,
}

/// One picture's content. Walls are drawn at rest (the drive's ~10 um displacement is not).
#[derive(Debug, Clone, Default)]
pub struct Frame {
    pub balls: Vec<Ball>,
    pub materials: Vec<String>,
    pub bodies: Vec<String>,
    pub walls: Vec<Wall>,
    /// The scenario's domain box (lo, hi; m): plane walls are drawn inside it.
    pub domain: Option<([f64; 3], [f64; 3])>,
    /// Shown at the top left (e.g. the simulated time).
    pub caption: Option<String>,
}

fn rot_z(o: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    [c * o[0] - s * o[1], s * o[0] + c * o[1], o[2]]
}

impl Frame {
    fn empty(scene: &Scene) -> Frame {
        Frame {
            balls: Vec::new(),
            materials: scene.materials.clone(),
            bodies: scene.bodies.iter().map(|b| b.name.clone()).collect(),
            walls: scene.walls.clone(),
            domain: Some((scene.domain_lo_m, scene.domain_hi_m)),
            caption: None,
        }
    }

    /// A saved state in its scenario: grains as saved, members placed from each body's centre
    /// and angle as `sim::rigid::pack_bodies` places them (the vane turned about z; member
    /// velocity v_z z + omega z x r, spin omega z).
    pub fn from_state(scene: &Scene, st: &State, origin: &str) -> Result<Frame> {
        let mut sc = scene.clone();
        st.apply(&mut sc, origin)?;
        let mut f = Frame::empty(&sc);
        f.balls = sc
            .particles
            .iter()
            .map(|p| Ball {
                x_m: p.x_m,
                radius_m: p.radius_m,
                v_m_s: p.v_m_s,
                w_rad_s: p.w_rad_s,
                owner: Owner::Grain(p.material),
            })
            .collect();
        for (bi, (b, bs)) in sc.bodies.iter().zip(&st.bodies).enumerate() {
            let angle = if b.dof == Dof::RotateZ {
                2.0 * std::f64::consts::PI * (bs.angle_turns as f64 / 4294967296.0 + bs.angle_frac_turns)
            } else {
                0.0
            };
            for (off, r) in &b.members {
                // the GPU keeps f32 offsets; so does this
                let o = rot_z(off.map(|x| x as f32 as f64), angle);
                f.balls.push(Ball {
                    x_m: [0, 1, 2].map(|a| bs.center_m[a] + o[a]),
                    radius_m: *r,
                    v_m_s: [-bs.omega_rad_s * o[1], bs.omega_rad_s * o[0], bs.vz_m_s],
                    w_rad_s: [0.0, 0.0, bs.omega_rad_s],
                    owner: Owner::Body(bi),
                });
            }
        }
        Ok(f)
    }

    /// A running simulation's spheres (one replica's `Simulation::read_state`: grains, then the
    /// members of each body in order).
    pub fn from_sim(scene: &Scene, st: &[GrainState]) -> Frame {
        let mut f = Frame::empty(scene);
        let owners = scene.particles.iter().map(|p| (Owner::Grain(p.material), p.radius_m)).chain(
            scene.bodies.iter().enumerate().flat_map(|(bi, b)| b.members.iter().map(move |m| (Owner::Body(bi), m.1))),
        );
        f.balls = st
            .iter()
            .zip(owners)
            .map(|(g, (owner, radius_m))| Ball { x_m: g.x_m, radius_m, v_m_s: g.v_m_s, w_rad_s: g.w_rad_s, owner })
            .collect();
        f
    }

    /// The last frame of a LAMMPS text dump. With the scenario, the types name its materials,
    /// the last atoms are the bodies' members (the order vibrodem writes) and the walls are
    /// drawn; without it every atom is a grain of "type N" and no container is drawn.
    pub fn from_dump(text: &str, origin: &str, scene: Option<&Scene>) -> Result<Frame> {
        let d = parse_last_frame(text, origin)?;
        let mut f = match scene {
            Some(s) => Frame::empty(s),
            None => Frame {
                materials: (1..=d.atoms.iter().map(|a| a.0).max().unwrap_or(1)).map(|t| format!("type {t}")).collect(),
                ..Frame::default()
            },
        };
        let members: Vec<usize> = scene
            .map(|s| s.bodies.iter().enumerate().flat_map(|(bi, b)| b.members.iter().map(move |_| bi)).collect())
            .unwrap_or_default();
        if members.len() > d.atoms.len() {
            bail!(
                "{origin}: the frame at step {} has {} atoms, fewer than the scenario's {} body spheres",
                d.step,
                d.atoms.len(),
                members.len()
            );
        }
        let first_member = d.atoms.len() - members.len();
        for (k, (ty, ball)) in d.atoms.into_iter().enumerate() {
            let m = ty - 1;
            if m >= f.materials.len() {
                bail!("{origin}: atom {} has type {ty}; the scenario has {} materials", k + 1, f.materials.len());
            }
            let owner = if k >= first_member { Owner::Body(members[k - first_member]) } else { Owner::Grain(m) };
            if let (Owner::Body(b), Some(s)) = (owner, scene) {
                if s.bodies[b].material != m {
                    bail!(
                        "{origin}: atom {} (type {ty}) should be a sphere of body {:?} (type {}): the dump does not fit scenario {}",
                        k + 1,
                        s.bodies[b].name,
                        s.bodies[b].material + 1,
                        s.source
                    );
                }
            }
            f.balls.push(Ball { owner, ..ball });
        }
        f.caption = Some(format!("step {}", d.step));
        Ok(f)
    }
}

struct DumpFrame {
    step: u64,
    /// (type, ball with a placeholder owner)
    atoms: Vec<(usize, Ball)>,
}

/// Parses the last `ITEM: TIMESTEP` frame; columns are found by name (id, type, x y z, radius;
/// vx vy vz and wx wy wz when present, else zero).
fn parse_last_frame(text: &str, origin: &str) -> Result<DumpFrame> {
    let at = text.rfind("ITEM: TIMESTEP").ok_or_else(|| anyhow!("{origin}: no ITEM: TIMESTEP (not a LAMMPS dump)"))?;
    let line0 = text[..at].lines().count();
    let mut lines = text[at..].lines().enumerate().map(|(k, l)| (k + line0 + 1, l));
    let mut next = |what: &str| lines.next().ok_or_else(|| anyhow!("{origin}: the last frame ends before {what}"));
    next("TIMESTEP")?;
    let (ln, s) = next("the step")?;
    let step: u64 = s.trim().parse().map_err(|_| anyhow!("{origin}:{ln}: step {s:?} is not a number"))?;
    let mut n = None;
    let cols: Vec<String> = loop {
        let (ln, l) = next("ITEM: ATOMS")?;
        if l.starts_with("ITEM: NUMBER OF ATOMS") {
            let (ln, s) = next("the number of atoms")?;
            n = Some(s.trim().parse::<usize>().map_err(|_| anyhow!("{origin}:{ln}: {s:?} is not a count"))?);
        } else if l.starts_with("ITEM: TIME") && !l.starts_with("ITEM: TIMESTEP") {
            next("the time")?; // LAMMPS `dump_modify time yes`, as vibrodem writes it
        } else if let Some(c) = l.strip_prefix("ITEM: ATOMS") {
            break c.split_whitespace().map(str::to_string).collect();
        } else if l.starts_with("ITEM:") && !l.starts_with("ITEM: BOX") {
            bail!("{origin}:{ln}: unexpected {l:?}");
        }
    };
    let n = n.ok_or_else(|| anyhow!("{origin}: the last frame has no ITEM: NUMBER OF ATOMS"))?;
    let col = |name: &str| cols.iter().position(|c| c == name);
    let need = |name: &str| {
        col(name).ok_or_else(|| anyhow!("{origin}: the dump has no column {name:?} (columns: {})", cols.join(" ")))
    };
    let (ty, x, r) = (need("type")?, [need("x")?, need("y")?, need("z")?], need("radius")?);
    let v = [col("vx"), col("vy"), col("vz")];
    // angular velocity as vibrodem writes it (omegax, LAMMPS's name) or as wx
    let w = [col("omegax").or(col("wx")), col("omegay").or(col("wy")), col("omegaz").or(col("wz"))];
    let mut atoms = Vec::with_capacity(n);
    for _ in 0..n {
        let (ln, l) = next("all its atoms (truncated)")?;
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() != cols.len() {
            bail!("{origin}:{ln}: {} values, the header names {} columns", f.len(), cols.len());
        }
        let num = |k: usize| -> Result<f64> {
            let x: f64 =
                f[k].parse().map_err(|_| anyhow!("{origin}:{ln}: {} = {:?} is not a number", cols[k], f[k]))?;
            if !x.is_finite() {
                bail!("{origin}:{ln}: {} = {} is not finite", cols[k], f[k]);
            }
            Ok(x)
        };
        let opt = |c: [Option<usize>; 3]| -> Result<[f64; 3]> {
            Ok([
                c[0].map(num).transpose()?.unwrap_or(0.0),
                c[1].map(num).transpose()?.unwrap_or(0.0),
                c[2].map(num).transpose()?.unwrap_or(0.0),
            ])
        };
        let t = num(ty)?;
        if t < 1.0 || t.fract() != 0.0 {
            bail!("{origin}:{ln}: type {} is not a positive integer", f[ty]);
        }
        let radius_m = num(r)?;
        if !(radius_m > 0.0) {
            bail!("{origin}:{ln}: radius {} must be > 0 (m)", f[r]);
        }
        atoms.push((
            t as usize,
            Ball {
                x_m: [num(x[0])?, num(x[1])?, num(x[2])?],
                radius_m,
                v_m_s: opt(v)?,
                w_rad_s: opt(w)?,
                owner: Owner::Grain(0),
            },
        ));
    }
    Ok(DumpFrame { step, atoms })
}

/// Loads a snapshot's input: a state file (needs `scenario`, unless it sits in a run folder,
/// whose scenario.resolved.toml is then used), a run folder (its dump's last frame, or its
/// final.state when it has no dump; the scenario from `scenario` or else the folder's) or a dump
/// file (the container only with `scenario`). Every failure is bad input naming the file.
pub fn load_input(input: &Path, scenario: Option<&Path>) -> Result<Frame> {
    load(input, scenario).map_err(bad_input)
}

fn load(input: &Path, scenario: Option<&Path>) -> Result<Frame> {
    let scene = scenario.map(|p| scenario::load_file(p, &[])).transpose()?;
    if input.is_dir() {
        let dump = input.join("dump.lammpstrj");
        let summary = input.join("summary.json");
        if !summary.exists() && !dump.exists() {
            bail!("{} is a folder but not a run folder (no summary.json, no dump.lammpstrj)", input.display());
        }
        let fin = input.join(crate::run::FINAL);
        if !dump.exists() && fin.exists() {
            let scene = match scene {
                Some(s) => s,
                None => folder_scenario(input)?.map_or_else(|| run_scenario(&summary), Ok)?,
            };
            let st = State::load(&fin)?;
            return Frame::from_state(&scene, &st, &fin.display().to_string());
        }
        if !dump.exists() {
            bail!(
                "run folder {} has no dump.lammpstrj and no {}: rerun with --dump-every N, or render a state file",
                input.display(),
                crate::run::FINAL
            );
        }
        let scene = match scene {
            Some(s) => Some(s),
            None => Some(run_scenario(&summary)?),
        };
        let text = std::fs::read_to_string(&dump).with_context(|| format!("cannot read {}", dump.display()))?;
        return Frame::from_dump(&text, &dump.display().to_string(), scene.as_ref());
    }
    let bytes = std::fs::read(input).with_context(|| format!("cannot read input {}", input.display()))?;
    let origin = input.display().to_string();
    if bytes.starts_with(crate::state::MAGIC.as_bytes()) {
        let folder = input.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let scene = match scene {
            Some(s) => Some(s),
            None => folder_scenario(folder)?,
        };
        let scene = scene.ok_or_else(|| {
            anyhow!("{origin} is a state file: pass --scenario FILE (the scenario it was prepared from) for its walls and bodies")
        })?;
        let st = State::from_bytes(&bytes, &origin)?;
        return Frame::from_state(&scene, &st, &origin);
    }
    let text = std::str::from_utf8(&bytes).map_err(|_| not_input(&origin))?;
    if !text.trim_start().starts_with("ITEM: TIMESTEP") {
        return Err(not_input(&origin));
    }
    Frame::from_dump(text, &origin, scene.as_ref())
}

fn not_input(origin: &str) -> anyhow::Error {
    anyhow!("{origin} is neither a state file (vibrodem prepare), a run folder nor a LAMMPS text dump")
}

/// The scenario a run folder recorded (scenario.resolved.toml: as run, overrides applied), if
/// it has one.
fn folder_scenario(dir: &Path) -> Result<Option<Scene>> {
    let p = dir.join(crate::run::RESOLVED);
    if !p.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    scenario::load_str(&text, &p.display().to_string(), Path::new("."), &[]).map(Some)
}

/// The scenario a run folder's summary.json names (as the run was given it: relative to the
/// folder the run was started in).
fn run_scenario(summary: &Path) -> Result<Scene> {
    let bytes = std::fs::read(summary).with_context(|| format!("cannot read {}", summary.display()))?;
    let v: serde_json::Value =
        serde_json::from_slice(&bytes).with_context(|| format!("{} is not JSON", summary.display()))?;
    let src = v["scenario"].as_str().ok_or_else(|| anyhow!("{} names no \"scenario\"", summary.display()))?;
    if src == "<embedded default scenario>" {
        return scenario::load_str(scenario::DEFAULT_SCENARIO, src, Path::new("."), &[]);
    }
    let p = PathBuf::from(src);
    if !p.exists() {
        bail!(
            "{} names scenario {src}, which is not there (relative to here): pass --scenario FILE",
            summary.display()
        );
    }
    scenario::load_file(&p, &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    const DUMP: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n\
ITEM: ATOMS id type x y z radius\n1 1 0.1 0.2 0.3 0.002\n\
ITEM: TIMESTEP\n500\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n\
ITEM: ATOMS radius z y x type id vx vy vz\n0.002 0.03 0.02 0.01 2 7 1 2 3\n0.001 0.06 0.05 0.04 1 8 0 0 0\n";

    #[test]
    fn the_last_dump_frame_is_read_by_column_names() {
        let f = Frame::from_dump(DUMP, "d.lammpstrj", None).unwrap();
        assert_eq!(f.caption.as_deref(), Some("step 500"));
        assert_eq!(f.balls.len(), 2);
        assert_eq!(f.balls[0].x_m, [0.01, 0.02, 0.03]);
        assert_eq!(f.balls[0].v_m_s, [1.0, 2.0, 3.0]);
        assert_eq!(f.balls[0].w_rad_s, [0.0; 3]);
        assert_eq!(f.balls[0].owner, Owner::Grain(1));
        assert_eq!(f.balls[1].radius_m, 0.001);
        assert_eq!(f.materials, vec!["type 1", "type 2"]);
        assert!(f.walls.is_empty());
    }

    #[test]
    fn damaged_dumps_are_refused_with_the_line() {
        let cut = &DUMP[..DUMP.len() - 30];
        let e = Frame::from_dump(cut, "d.lammpstrj", None).unwrap_err().to_string();
        assert!(e.contains("d.lammpstrj:"), "{e}");
        let bad = DUMP.replace("0.06 0.05", "0.06 x");
        let e = Frame::from_dump(&bad, "d.lammpstrj", None).unwrap_err().to_string();
        assert!(e.contains("d.lammpstrj:21") && e.contains("not a number"), "{e}");
        let e = Frame::from_dump("hello", "d", None).unwrap_err().to_string();
        assert!(e.contains("TIMESTEP"), "{e}");
    }
}
