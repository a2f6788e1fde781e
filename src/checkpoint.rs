//! Checkpoints: everything a run needs to continue exactly where it stopped — the GPU's whole
//! mutable state (positions to the bit, velocities, forces, histories, lists, grid, bodies,
//! accumulators, status words) at a full step, and the samples taken so far. A run resumed from
//! one gives bitwise the series of an uninterrupted run on the same adapter.
//!
//! File layout (little endian), like a state file: the line `VIBRODEM-CHECKPOINT <version>`, one
//! line of JSON (scenario hash, step, shapes, buffer lengths), the payload (the buffers, then the
//! samples), then `END` and a 64-bit FNV-1a checksum of the payload. Written atomically.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::observe::Sample;

pub const MAGIC: &str = "VIBRODEM-CHECKPOINT";
/// 8: the tangential histories and the energy accounts in textures (binding slots renumbered);
/// 7: the build positions in a texture (t_xbuild; binding slots renumbered), two more status
/// words; 6: positions, velocities and spins in textures only; 5: the lists' partners in a texture
/// (t_nbr); 4: force and torque held as textures (binding slots renumbered); 3: grains laid
/// out in cell order (src/sim/order.rs); 2: histories and build positions of 12 bytes, the
/// build_args buffer (1: before).
pub const VERSION: u32 = 8;

#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The resolved scenario's hash (provenance::scenario_hash) of every replica.
    pub scenario_hashes: Vec<String>,
    /// Time level of the state.
    pub step: u64,
    /// (binding slot, raw contents) of every checkpointed buffer.
    pub buffers: Vec<(u32, Vec<u8>)>,
    /// Samples taken so far, per replica.
    pub samples: Vec<Vec<Sample>>,
    /// Bytes of the dump file written so far (a resumed run truncates the dump there).
    pub dump_bytes: Option<u64>,
}

#[derive(Serialize, Deserialize)]
struct Header {
    scenario_hashes: Vec<String>,
    step: u64,
    buffers: Vec<(u32, usize)>,
    samples: Vec<usize>,
    stride: usize,
    dump_bytes: Option<u64>,
    payload_bytes: usize,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

impl Checkpoint {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::new();
        for (_, b) in &self.buffers {
            p.extend_from_slice(b);
        }
        let stride = self.samples.iter().flatten().next().map(|s| s.values.len()).unwrap_or(0);
        for s in self.samples.iter().flatten() {
            p.extend_from_slice(&s.step.to_le_bytes());
            p.extend_from_slice(&s.t_s.to_le_bytes());
            for v in &s.values {
                p.extend_from_slice(&v.to_le_bytes());
            }
        }
        let h = Header {
            scenario_hashes: self.scenario_hashes.clone(),
            step: self.step,
            buffers: self.buffers.iter().map(|(s, b)| (*s, b.len())).collect(),
            samples: self.samples.iter().map(Vec::len).collect(),
            stride,
            dump_bytes: self.dump_bytes,
            payload_bytes: p.len(),
        };
        let mut out = format!("{MAGIC} {VERSION}\n{}\n", serde_json::to_string(&h).expect("header")).into_bytes();
        let sum = fnv1a(&p);
        out.extend_from_slice(&p);
        out.extend_from_slice(b"END");
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Checkpoint> {
        let e = |m: String| crate::error::bad_input(anyhow!("{origin}: not a usable vibrodem checkpoint: {m}"));
        let nl = bytes.iter().position(|&c| c == b'\n').ok_or_else(|| e("no header line".into()))?;
        let first = std::str::from_utf8(&bytes[..nl]).map_err(|_| e("no header line".into()))?;
        let mut it = first.split(' ');
        if it.next() != Some(MAGIC) {
            return Err(e(format!("it does not start with {MAGIC}")));
        }
        let version: u32 = it.next().and_then(|v| v.parse().ok()).ok_or_else(|| e("no version".into()))?;
        if version != VERSION {
            return Err(e(format!("version {version}, this vibrodem reads version {VERSION}")));
        }
        let rest = &bytes[nl + 1..];
        let nl2 = rest.iter().position(|&c| c == b'\n').ok_or_else(|| e("the file is truncated (header)".into()))?;
        let h: Header = serde_json::from_slice(&rest[..nl2]).map_err(|x| e(format!("bad header: {x}")))?;
        let payload = &rest[nl2 + 1..];
        if payload.len() != h.payload_bytes + 11 {
            return Err(e(format!(
                "the file is truncated: {} payload bytes, the header says {}",
                payload.len().saturating_sub(11),
                h.payload_bytes
            )));
        }
        let (p, tail) = payload.split_at(h.payload_bytes);
        if &tail[..3] != b"END" || u64::from_le_bytes(tail[3..11].try_into().unwrap()) != fnv1a(p) {
            return Err(e("checksum mismatch (the file is damaged)".into()));
        }
        let mut at = 0;
        let mut take = |n: usize| -> Result<&[u8]> {
            let s = p.get(at..at + n).ok_or_else(|| e("the payload is shorter than its header says".into()))?;
            at += n;
            Ok(s)
        };
        let mut buffers = Vec::new();
        for (slot, len) in &h.buffers {
            buffers.push((*slot, take(*len)?.to_vec()));
        }
        let f64_at = |b: &[u8]| f64::from_le_bytes(b.try_into().unwrap());
        let mut samples = Vec::new();
        for n in &h.samples {
            let mut v = Vec::with_capacity(*n);
            for _ in 0..*n {
                let step = u64::from_le_bytes(take(8)?.try_into().unwrap());
                let t_s = f64_at(take(8)?);
                let values = take(8 * h.stride)?.chunks(8).map(f64_at).collect();
                v.push(Sample { step, t_s, values });
            }
            samples.push(v);
        }
        if at != p.len() {
            return Err(e("the payload is longer than its header says".into()));
        }
        Ok(Checkpoint { scenario_hashes: h.scenario_hashes, step: h.step, buffers, samples, dump_bytes: h.dump_bytes })
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        crate::files::write_atomic(path, &self.to_bytes())
    }

    /// Loads a checkpoint and checks it was made by these (resolved) scenarios.
    pub fn load(path: &Path, scenario_hashes: &[String]) -> Result<Checkpoint> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("cannot read checkpoint {}", path.display()))
            .map_err(crate::error::bad_input)?;
        let c = Checkpoint::from_bytes(&bytes, &path.display().to_string())?;
        if c.scenario_hashes != scenario_hashes {
            bail!(crate::error::BadInput(format!(
                "{}: the checkpoint was made by another scenario (hash {:?}, this one {:?}): resume with the scenario it was made with, or start afresh in a new folder",
                path.display(),
                c.scenario_hashes,
                scenario_hashes
            )));
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_round_trips_and_damage_is_refused() {
        let s = |k: u64| Sample { step: k, t_s: k as f64 * 1e-6, values: vec![1.5, -2.0, k as f64] };
        let c = Checkpoint {
            scenario_hashes: vec!["00ab".into()],
            step: 1234,
            buffers: vec![(1, vec![1, 2, 3, 4]), (7, vec![9; 12])],
            samples: vec![vec![s(100), s(200)]],
            dump_bytes: Some(77),
        };
        let b = c.to_bytes();
        assert_eq!(Checkpoint::from_bytes(&b, "x").unwrap(), c);
        let mut bad = b.clone();
        let k = bad.len() - 20;
        bad[k] ^= 4;
        assert!(Checkpoint::from_bytes(&bad, "c").unwrap_err().to_string().contains("checksum"));
        assert!(Checkpoint::from_bytes(&b[..b.len() - 3], "c").unwrap_err().to_string().contains("truncated"));
        let p = std::env::temp_dir().join(format!("vibrodem-ckpt-{}", std::process::id()));
        c.save(&p).unwrap();
        assert!(Checkpoint::load(&p, &["00ab".into()]).is_ok());
        let e = Checkpoint::load(&p, &["ffff".into()]).unwrap_err().to_string();
        assert!(e.contains("another scenario"), "{e}");
        let _ = std::fs::remove_file(&p);
    }
}
