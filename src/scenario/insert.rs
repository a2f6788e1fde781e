//! Particle sources: CSV files and seeded random insertion.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};

use super::schema::RandomSection;
use super::{key_error, Particle};

/// SplitMix64: tiny, seedable, and the same on every platform.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// A uniformly random unit vector.
    pub fn direction(&mut self) -> [f64; 3] {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, 2.0 * std::f64::consts::PI);
        let s = (1.0 - z * z).sqrt();
        [s * phi.cos(), s * phi.sin(), z]
    }
}

/// The columns `vibrodem export --format csv` writes; a particle file may give them in any
/// order, and `density` (kg/m^3) in place of `mass`.
pub const CSV_HEADER: &str = "id,type,x,y,z,vx,vy,vz,wx,wy,wz,radius,mass";

/// Reads a particle CSV (SI units), header-driven: `id,type,x,y,z,radius` and `mass` or
/// `density` are required, `vx,vy,vz,wx,wy,wz` default to 0, other columns are refused.
/// `type` is a material name or its 1-based index in the scenario's (alphabetical) material
/// order, as the dumps write it. Lines starting with `#` are comments.
pub fn read_csv(path: &Path, materials: &[String]) -> Result<Vec<Particle>> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot read particle file {}", path.display()))?;
    let mut rd = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(file);
    let where_ = |line: u64| format!("{}:{line}", path.display());
    let header: Vec<String> =
        rd.headers().map_err(|e| anyhow!("{}: {e}", path.display()))?.iter().map(|h| h.to_lowercase()).collect();
    const KNOWN: [&str; 14] =
        ["id", "type", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "radius", "mass", "density"];
    let mut col: HashMap<&str, usize> = HashMap::new();
    for (k, h) in header.iter().enumerate() {
        let name = KNOWN.iter().find(|n| **n == h.as_str()).ok_or_else(|| {
            anyhow!(
                "{}: unknown column `{h}` (columns: {}, or density in place of mass)",
                where_(1),
                CSV_HEADER.replace(',', ", ")
            )
        })?;
        if col.insert(name, k).is_some() {
            bail!("{}: column `{h}` is given twice", where_(1));
        }
    }
    for need in ["id", "type", "x", "y", "z", "radius"] {
        if !col.contains_key(need) {
            bail!("{}: the header lacks the column `{need}` (columns: {CSV_HEADER})", where_(1));
        }
    }
    match (col.contains_key("mass"), col.contains_key("density")) {
        (true, true) => bail!("{}: give `mass` or `density`, not both", where_(1)),
        (false, false) => bail!("{}: the header needs a `mass` (kg) or a `density` (kg/m^3) column", where_(1)),
        _ => {}
    }
    let mut out = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(|e| anyhow!("{}: {e}", path.display()))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let field = |name: &str| col.get(name).map(|&k| rec.get(k).unwrap_or(""));
        let num = |name: &str| -> Result<f64> {
            match field(name) {
                None => Ok(0.0),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| anyhow!("{}: column `{name}` = {v:?} is not a finite number", where_(line))),
            }
        };
        let id_text = field("id").unwrap_or("");
        let id: u64 = id_text
            .parse()
            .map_err(|_| anyhow!("{}: column `id` = {id_text:?} is not a non-negative integer", where_(line)))?;
        let ty = field("type").unwrap_or("");
        let material = match materials.iter().position(|m| m == ty) {
            Some(m) => m,
            None => match ty.parse::<usize>() {
                Ok(k) if (1..=materials.len()).contains(&k) => k - 1,
                _ => bail!(
                    "{}: column `type` = {ty:?} must be a material name or index 1..={} of {materials:?}",
                    where_(line),
                    materials.len()
                ),
            },
        };
        let radius_m = num("radius")?;
        let mass_kg = if col.contains_key("mass") {
            num("mass")?
        } else {
            let rho = num("density")?;
            if !(rho > 0.0) {
                bail!("{}: column `density` = {rho} must be > 0 (kg/m^3)", where_(line));
            }
            rho * 4.0 / 3.0 * std::f64::consts::PI * radius_m.powi(3)
        };
        out.push(Particle {
            id,
            material,
            x_m: [num("x")?, num("y")?, num("z")?],
            v_m_s: [num("vx")?, num("vy")?, num("vz")?],
            w_rad_s: [num("wx")?, num("wy")?, num("wz")?],
            radius_m,
            mass_kg,
        });
    }
    if out.is_empty() {
        bail!("{}: no particles", path.display());
    }
    Ok(out)
}

/// Non-overlapping random spheres in a box (rejection sampling on a hash grid).
/// `obstacles` (centre, radius) are spheres already in place (bodies) that grains must not overlap.
pub fn random_box(
    r: &RandomSection,
    material: usize,
    seed: u64,
    file: &str,
    obstacles: &[([f64; 3], f64)],
) -> Result<Vec<Particle>> {
    let k = "particles.random";
    use super::keys::check;
    check(file, &format!("{k}.count"), "particles.random.count", r.count as f64)?;
    check(file, &format!("{k}.radius_m"), "particles.random.radius_m", r.radius_m)?;
    let r_hi = r.radius_max_m.unwrap_or(r.radius_m);
    if !(r_hi >= r.radius_m && r_hi.is_finite()) {
        return Err(key_error(file, &format!("{k}.radius_max_m"), r_hi, "must be >= radius_m (m)"));
    }
    check(file, &format!("{k}.min_gap_m"), "particles.random.min_gap_m", r.min_gap_m)?;
    check(file, &format!("{k}.speed_m_s"), "particles.random.speed_m_s", r.speed_m_s)?;
    let mass_of: Box<dyn Fn(f64) -> f64> = match (r.mass_kg, r.density_kg_m3) {
        (Some(m), None) if m > 0.0 => Box::new(move |_| m),
        (None, Some(rho)) if rho > 0.0 => {
            Box::new(move |rad: f64| rho * 4.0 / 3.0 * std::f64::consts::PI * rad.powi(3))
        }
        _ => {
            return Err(key_error(
                file,
                &format!("{k}.mass_kg / {k}.density_kg_m3"),
                "",
                "give exactly one of them, > 0 (kg or kg/m^3)",
            ))
        }
    };
    for a in 0..3 {
        if r.box_hi_m[a] - r.box_lo_m[a] < 2.0 * r_hi {
            return Err(key_error(
                file,
                &format!("{k}.box_hi_m"),
                format!("{:?}", r.box_hi_m),
                "the box must be wider than one diameter on every axis",
            ));
        }
    }
    let mut rng = Rng::new(seed);
    let cell = 2.0 * r_hi + r.min_gap_m;
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut out: Vec<Particle> = Vec::with_capacity(r.count as usize);
    let key_of =
        |x: &[f64; 3]| [(x[0] / cell).floor() as i64, (x[1] / cell).floor() as i64, (x[2] / cell).floor() as i64];
    let max_tries = 2000 * r.count.max(100);
    // obstacles go into their own hash grid (any size: scanned with their own reach)
    let obs_cell = cell.max(obstacles.iter().map(|o| 2.0 * o.1).fold(0.0, f64::max));
    let okey = |x: &[f64; 3]| {
        [(x[0] / obs_cell).floor() as i64, (x[1] / obs_cell).floor() as i64, (x[2] / obs_cell).floor() as i64]
    };
    let mut ogrid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (k, o) in obstacles.iter().enumerate() {
        ogrid.entry(okey(&o.0)).or_default().push(k);
    }
    let mut tries = 0u64;
    while (out.len() as u64) < r.count {
        tries += 1;
        if tries > max_tries {
            return Err(key_error(
                file,
                &format!("{k}.count"),
                r.count,
                &format!(
                    "only {} spheres fit in the box without overlap; enlarge box_lo_m/box_hi_m or lower count",
                    out.len()
                ),
            ));
        }
        let rad = if r_hi > r.radius_m { rng.range(r.radius_m, r_hi) } else { r.radius_m };
        let x = [0, 1, 2].map(|a| rng.range(r.box_lo_m[a] + rad, r.box_hi_m[a] - rad));
        let c = key_of(&x);
        let oc = okey(&x);
        let mut ok = true;
        'obs: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    for &k in ogrid.get(&[oc[0] + dx, oc[1] + dy, oc[2] + dz]).map(|v| v.as_slice()).unwrap_or(&[]) {
                        let (oxy, orad) = obstacles[k];
                        let d2: f64 = (0..3).map(|a| (oxy[a] - x[a]).powi(2)).sum();
                        let min = orad + rad + r.min_gap_m;
                        if d2 < min * min {
                            ok = false;
                            break 'obs;
                        }
                    }
                }
            }
        }
        if !ok {
            continue;
        }
        'scan: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(v) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &j in v {
                            let q = &out[j];
                            let d2: f64 = (0..3).map(|a| (q.x_m[a] - x[a]).powi(2)).sum();
                            let min = q.radius_m + rad + r.min_gap_m;
                            if d2 < min * min {
                                ok = false;
                                break 'scan;
                            }
                        }
                    }
                }
            }
        }
        if !ok {
            continue;
        }
        let v = if r.speed_m_s > 0.0 { rng.direction().map(|d| d * r.speed_m_s) } else { [0.0; 3] };
        grid.entry(c).or_default().push(out.len());
        out.push(Particle {
            id: out.len() as u64 + 1,
            material,
            x_m: x,
            v_m_s: v,
            w_rad_s: [0.0; 3],
            radius_m: rad,
            mass_kg: mass_of(rad),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Vec<Particle>> {
        let p = std::env::temp_dir().join(format!("vibrodem-csv-{}-{}.csv", std::process::id(), text.len()));
        std::fs::write(&p, text).unwrap();
        let r = read_csv(&p, &["grain".to_string(), "wall".to_string()]);
        let _ = std::fs::remove_file(&p);
        r
    }

    #[test]
    fn columns_in_any_order_density_for_mass_and_clear_errors() {
        let ps =
            read("# a comment\nradius,z,y,x,type,id,density\n0.002,0.01,0,0,grain,7,7850\n0.002,0.02,0,0,2,8,7850\n")
                .unwrap();
        assert_eq!(ps.len(), 2);
        assert_eq!((ps[0].id, ps[0].material, ps[1].material, ps[1].x_m[2]), (7, 0, 1, 0.02));
        let m = 7850.0 * 4.0 / 3.0 * std::f64::consts::PI * 8e-9;
        assert!((ps[0].mass_kg / m - 1.0).abs() < 1e-12 && ps[0].v_m_s == [0.0; 3]);
        let full = read(&format!("{CSV_HEADER}\n1,grain,0,0,0.01,0.1,0,0,0,0,5,0.002,2.7e-4\n")).unwrap();
        assert_eq!((full[0].v_m_s[0], full[0].w_rad_s[2], full[0].mass_kg), (0.1, 5.0, 2.7e-4));
        for (text, why) in [
            ("id,type,x,y,z,radius\n1,grain,0,0,0,0.002\n", "`mass` (kg) or a `density`"),
            ("id,type,x,y,z,radius,mass,colour\n", "unknown column `colour`"),
            (
                "id,type,x,y,z,radius,mass\n1,grain,0,0,0,0.002,2.7e-4\n2,grain,0,0,0.01,oops,2.7e-4\n",
                ":3: column `radius` = \"oops\"",
            ),
            ("id,type,x,y,z,radius,mass\n1,grain,0,0,0,0.002\n", "found record with 6 fields"),
            ("id,type,x,y,z,radius,mass\n1,steel,0,0,0,0.002,1\n", "column `type` = \"steel\""),
            ("id,type,x,y,z,radius,mass\n-1,grain,0,0,0,0.002,1\n", "column `id`"),
        ] {
            let e = format!("{:#}", read(text).unwrap_err());
            assert!(e.contains(why) && e.contains("vibrodem-csv"), "{why}: {e}");
        }
    }
}
