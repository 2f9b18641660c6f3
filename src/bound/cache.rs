//! A store of solved bounds shared by every check of a campaign, keyed by exactly what
//! determines a solve: the plant's test conditions, the bound settings (conventions, mesh,
//! weights) and the current limit, bit for bit, with the gfmcheck version. In memory always;
//! optionally also on disk (one file per solve under a folder), so that a rerun or another
//! shard of the same campaign reuses the solves instead of repeating them.
//!
//! The store never changes a result: a hit returns the very bits a solve would return (the
//! solver is deterministic; the disk format stores every `f64` exactly). A failed solve is not
//! stored (the next request tries again and reports the failure itself). A disk entry that is
//! unreadable, truncated or of another version is ignored and replaced. Two threads asking for
//! the same key wait for one solve. This module solves nothing itself: the caller passes the
//! solve.

use super::trajectory::Sample;
use super::{Bound, BoundSettings};
use crate::conditions::TestConditions;
use crate::error::Result;
use sha2::{Digest, Sha256};
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// First bytes of a disk entry (format version 2: `opposing_sign`, and P_min^ph2 as the
/// non-opposing extreme for positive jumps).
const MAGIC: &[u8; 8] = b"GFMBND03";

/// Bytes per trajectory sample on disk: five `f64` and the phase byte.
const SAMPLE_BYTES: usize = 5 * 8 + 1;

type Slot = Arc<Mutex<Option<Arc<Bound>>>>;

/// Memory the store keeps bounds in (bytes, estimated from their trajectories); beyond it the
/// oldest are dropped from memory (they stay on disk, or are solved again: same bits).
pub const MEMORY_BYTES: usize = 256 << 20;

/// Readings of a bound kept ([`BoundCache::reading_or`]); beyond it the memo starts afresh.
const MAX_READINGS: usize = 1 << 20;

/// The slots and, oldest first, the bounds held in memory with their estimated size.
#[derive(Debug, Default)]
struct Slots {
    map: HashMap<String, Slot>,
    held: VecDeque<(String, usize)>,
    bytes: usize,
}

/// Solved bounds by key; see the module documentation.
#[derive(Debug, Default)]
pub struct BoundCache {
    slots: Mutex<Slots>,
    /// A number read off a bound the same way by several checks (the optimum's P_min as a
    /// trace with one filter and one set of sample instants shows it), by bound key and
    /// reading fingerprint.
    readings: Mutex<HashMap<(String, [u8; 32]), f64>>,
    dir: Option<PathBuf>,
    stats: Counters,
}

#[derive(Debug, Default)]
struct Counters {
    memory: AtomicU64,
    disk: AtomicU64,
    solved: AtomicU64,
}

/// How the requests to a store were served.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct CacheStats {
    /// Served from memory.
    pub memory_hits: u64,
    /// Read from the disk folder.
    pub disk_hits: u64,
    /// Solved (a miss in both).
    pub solved: u64,
}

impl BoundCache {
    /// A store in memory only.
    pub fn new() -> Self {
        Self::default()
    }

    /// A store that also reads and writes solves under `dir` (created on first write).
    pub fn on_disk(dir: &Path) -> Self {
        Self {
            dir: Some(dir.to_path_buf()),
            ..Self::default()
        }
    }

    /// How the requests so far were served.
    pub fn stats(&self) -> CacheStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        CacheStats {
            memory_hits: get(&self.stats.memory),
            disk_hits: get(&self.stats.disk),
            solved: get(&self.stats.solved),
        }
    }

    /// The bound of `key` ([`key`]): from memory, else from disk, else `solve()` (stored
    /// when it succeeds).
    pub fn get_or_solve(
        &self,
        key: &str,
        solve: impl FnOnce() -> Result<Arc<Bound>>,
    ) -> Result<Arc<Bound>> {
        let key = key.to_string();
        let slot = {
            let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
            slots.map.entry(key.clone()).or_default().clone()
        };
        let mut held = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(b) = held.as_ref() {
            self.stats.memory.fetch_add(1, Ordering::Relaxed);
            return Ok(b.clone());
        }
        let path = self.dir.as_ref().map(|d| d.join(format!("{key}.bin")));
        if let Some(b) = path.as_deref().and_then(read_entry) {
            self.stats.disk.fetch_add(1, Ordering::Relaxed);
            let b = Arc::new(b);
            *held = Some(b.clone());
            self.account(key, &b);
            return Ok(b);
        }
        let b = solve()?;
        self.stats.solved.fetch_add(1, Ordering::Relaxed);
        if let Some(p) = &path {
            // A store that cannot be written is only slower: the result is the same.
            let _ = write_entry(p, &b);
        }
        *held = Some(b.clone());
        self.account(key, &b);
        Ok(b)
    }

    /// What `read()` gives for the bound of `key` read the way `fingerprint` names (a hash of
    /// everything `read` depends on besides the bound): computed once per campaign.
    pub fn reading_or(&self, key: &str, fingerprint: [u8; 32], read: impl FnOnce() -> f64) -> f64 {
        let k = (key.to_string(), fingerprint);
        let known = self.readings.lock().ok().and_then(|m| m.get(&k).copied());
        known.unwrap_or_else(|| {
            let v = read();
            if let Ok(mut m) = self.readings.lock() {
                if m.len() >= MAX_READINGS {
                    m.clear();
                }
                m.insert(k, v);
            }
            v
        })
    }

    /// Counts a bound just stored in memory; drops the oldest beyond [`MEMORY_BYTES`].
    fn account(&self, key: String, b: &Bound) {
        let size = 512 + b.trajectory.len() * std::mem::size_of::<Sample>();
        let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        slots.held.push_back((key, size));
        slots.bytes += size;
        while slots.bytes > MEMORY_BYTES && slots.held.len() > 1 {
            if let Some((old, n)) = slots.held.pop_front() {
                slots.map.remove(&old);
                slots.bytes -= n;
            }
        }
    }
}

/// SHA-256 (hex) of the version, the conditions, the settings (their JSON, every number
/// printed round-trip exactly) and the bits of `i_max_pu`. The source impedance is left out:
/// the bound never uses it (it only predicts the geometric dip), so traces whose declared or
/// inferred source reactances differ share their solves.
pub fn key(conditions: &TestConditions, settings: &BoundSettings, i_max_pu: f64) -> String {
    let mut c = conditions.clone();
    (c.source_x_pu, c.source_r_pu) = (0.0, 0.0);
    let mut h = Sha256::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(b"\0");
    h.update(serde_json::to_vec(&c).unwrap_or_default());
    h.update(b"\0");
    h.update(serde_json::to_vec(settings).unwrap_or_default());
    h.update(b"\0");
    h.update(i_max_pu.to_bits().to_le_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of an entry's name (its key) and its bytes: a damaged or edited entry, or one
/// copied under another key, is a miss.
fn seal(path: &Path, body: &[u8]) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(path.file_stem().map_or(&[][..], |s| s.as_encoded_bytes()));
    h.update(body);
    h.finalize().into()
}

/// Entry layout: MAGIC, u64 length of the JSON header, the bound as JSON (without its
/// trajectory), u64 sample count, the samples (five little-endian `f64`, the phase byte),
/// then the [`seal`] of all that.
fn write_entry(path: &Path, b: &Bound) -> std::io::Result<()> {
    let head = serde_json::to_vec(b).map_err(std::io::Error::other)?;
    let mut out = Vec::with_capacity(32 + head.len() + b.trajectory.len() * SAMPLE_BYTES);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(head.len() as u64).to_le_bytes());
    out.extend_from_slice(&head);
    out.extend_from_slice(&(b.trajectory.len() as u64).to_le_bytes());
    for s in &b.trajectory {
        for x in [s.t_s, s.p_poi_pu, s.i2_mag_pu, s.vc_mag_pu, s.vc_angle_rad] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.push(s.phase);
    }
    let sealed = seal(path, &out);
    out.extend_from_slice(&sealed);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    // Written beside and renamed, so that a reader (another shard) never sees half a file.
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, &out)?;
    std::fs::rename(&tmp, path)
}

fn read_entry(path: &Path) -> Option<Bound> {
    let bytes = std::fs::read(path).ok()?;
    let (body, sealed) = bytes.split_last_chunk::<32>()?;
    if seal(path, body) != *sealed {
        return None;
    }
    let rest = body.strip_prefix(MAGIC.as_slice())?;
    let (head_len, rest) = take_u64(rest)?;
    let head_len = usize::try_from(head_len).ok()?;
    let head = rest.get(..head_len)?;
    let mut b: Bound = serde_json::from_slice(head).ok()?;
    let (n, samples) = take_u64(&rest[head_len..])?;
    let n = usize::try_from(n).ok()?;
    if samples.len() != n.checked_mul(SAMPLE_BYTES)? {
        return None;
    }
    b.trajectory = samples
        .chunks_exact(SAMPLE_BYTES)
        .map(|c| {
            let f = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]));
            Sample {
                t_s: f(0),
                p_poi_pu: f(1),
                i2_mag_pu: f(2),
                vc_mag_pu: f(3),
                vc_angle_rad: f(4),
                phase: c[40],
            }
        })
        .collect();
    Some(b)
}

fn take_u64(b: &[u8]) -> Option<(u64, &[u8])> {
    let (n, rest) = b.split_first_chunk::<8>()?;
    Some((u64::from_le_bytes(*n), rest))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::Plant;

    fn solve(c: &TestConditions, s: &BoundSettings, i: f64) -> Result<Arc<Bound>> {
        crate::mono::solve_direct(&Plant::new(c)?, s, i)
    }

    #[test]
    fn disk_entry_returns_the_same_bits_and_counts_each_source() {
        let dir = std::env::temp_dir().join(format!("gfmcheck-cache-{}", std::process::id()));
        let c = TestConditions::new();
        let s = BoundSettings::default();
        let first = BoundCache::on_disk(&dir);
        let a = first
            .get_or_solve(&key(&c, &s, 1.3), || solve(&c, &s, 1.3))
            .unwrap();
        let again = first
            .get_or_solve(&key(&c, &s, 1.3), || panic!("solved twice"))
            .unwrap();
        assert!(Arc::ptr_eq(&a, &again));
        let second = BoundCache::on_disk(&dir);
        let b = second
            .get_or_solve(&key(&c, &s, 1.3), || panic!("not read from disk"))
            .unwrap();
        assert_eq!(
            serde_json::to_string(&*a).unwrap(),
            serde_json::to_string(&*b).unwrap()
        );
        assert_eq!(a.trajectory.len(), b.trajectory.len());
        assert!(a
            .trajectory
            .iter()
            .zip(&b.trajectory)
            .all(|(x, y)| x.t_s.to_bits() == y.t_s.to_bits()
                && x.p_poi_pu.to_bits() == y.p_poi_pu.to_bits()
                && x.phase == y.phase));
        assert_eq!(
            (first.stats(), second.stats()),
            (
                CacheStats {
                    memory_hits: 1,
                    disk_hits: 0,
                    solved: 1
                },
                CacheStats {
                    memory_hits: 0,
                    disk_hits: 1,
                    solved: 0
                }
            )
        );
        // Another limit or another condition is another key.
        let mut c2 = c.clone();
        c2.scr *= 1.0 + f64::EPSILON;
        assert_ne!(key(&c, &s, 1.3), key(&c2, &s, 1.3));
        assert_ne!(key(&c, &s, 1.3), key(&c, &s, 1.3 + 1e-15));
        // The source impedance, which the bound never reads, is not.
        let mut c3 = c.clone();
        (c3.source_x_pu, c3.source_r_pu) = (0.1, 0.02);
        assert_eq!(key(&c, &s, 1.3), key(&c3, &s, 1.3));
        // A truncated entry is a miss, never a wrong bound.
        let file = std::fs::read_dir(&dir)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let bytes = std::fs::read(&file).unwrap();
        std::fs::write(&file, &bytes[..bytes.len() - 3]).unwrap();
        assert!(read_entry(&file).is_none());
        // Nor is an edited one (a value's last byte flipped), or one under another key.
        let mut edited = bytes.clone();
        edited[bytes.len() - 40] ^= 1;
        std::fs::write(&file, &edited).unwrap();
        assert!(read_entry(&file).is_none());
        std::fs::write(&file, &bytes).unwrap();
        assert!(read_entry(&file).is_some());
        let moved = file.with_file_name("0000.bin");
        std::fs::rename(&file, &moved).unwrap();
        assert!(read_entry(&moved).is_none());
        std::fs::remove_dir_all(&dir).ok();
    }
}
