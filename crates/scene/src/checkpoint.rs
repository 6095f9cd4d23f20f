//! Checkpoints of running MD trajectories: `<file>.ckpt` beside the trajectory's output file,
//! written atomically (temporary file, fsync, rename, fsync of the directory), so a killed run
//! leaves either the previous checkpoint or the new one, never a half-written one.
//!
//! ```text
//! magic "HAFFCKPT" | version u32 | task file name (u32 length, UTF-8) | trajectory seed u64
//! | FNV-1a 64 of the config text u64 | loop state (u64 length, bytes)
//! | engine state (u64 length, bytes; haff_md::Simulation::state_bytes)
//! | FNV-1a 64 of all preceding bytes u64
//! ```
//!
//! A checkpoint is accepted only for the same task, seed and config text (a checkpoint of
//! another config is refused, naming which field differs).

use std::io::Write;
use std::path::{Path, PathBuf};

use haff_md::state::fnv1a64;

/// The first bytes of a checkpoint.
const MAGIC: &[u8; 8] = b"HAFFCKPT";

/// The layout version this build writes and reads.
/// 2: the loop state carries the CPU and wall seconds of earlier segments.
const VERSION: u32 = 2;

/// Who a checkpoint belongs to: it resumes only the same task of the same config.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Owner {
    /// The task's output file name (relative to the output directory).
    pub task: String,
    /// The trajectory's seed.
    pub seed: u64,
    /// FNV-1a 64 of the scene's config text.
    pub config_hash: u64,
}

/// The checkpoint path of an output file: `<file>.ckpt`.
pub fn checkpoint_path(file: &Path) -> PathBuf {
    with_suffix(file, ".ckpt")
}

/// Removes the `.partial` file a killed run left (none: nothing to do).
pub fn remove_stale_partial(partial: &Path) -> crate::Result<()> {
    use crate::Context;
    match std::fs::remove_file(partial) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e)
            .with_context(|| format!("cannot remove the stale partial file {}", partial.display())),
    }
}

/// The path the output file is written to before it is renamed into place: `<file>.partial`.
pub fn partial_path(file: &Path) -> PathBuf {
    with_suffix(file, ".partial")
}

fn with_suffix(file: &Path, suffix: &str) -> PathBuf {
    let mut s = file.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Encodes a checkpoint.
pub fn encode(owner: &Owner, loop_state: &[u8], engine_state: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(loop_state.len() + engine_state.len() + 128);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&(owner.task.len() as u32).to_le_bytes());
    b.extend_from_slice(owner.task.as_bytes());
    b.extend_from_slice(&owner.seed.to_le_bytes());
    b.extend_from_slice(&owner.config_hash.to_le_bytes());
    for part in [loop_state, engine_state] {
        b.extend_from_slice(&(part.len() as u64).to_le_bytes());
        b.extend_from_slice(part);
    }
    let sum = fnv1a64(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

/// Decodes a checkpoint of `expected`: `(loop state, engine state)`, or why it is refused.
pub fn decode<'a>(bytes: &'a [u8], expected: &Owner) -> Result<(&'a [u8], &'a [u8]), String> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a haff checkpoint (wrong magic number)".to_string());
    }
    if bytes.len() < MAGIC.len() + 4 + 8 {
        return Err(format!("truncated ({} bytes)", bytes.len()));
    }
    let body_end = bytes.len() - 8;
    let stored = u64::from_le_bytes(bytes[body_end..].try_into().map_err(|_| "truncated")?);
    let computed = fnv1a64(&bytes[..body_end]);
    let mut r = Reader {
        bytes: &bytes[..body_end],
        at: MAGIC.len(),
    };
    let version = r.u32()?;
    if version != VERSION {
        return Err(format!(
            "format version {version}; this build reads version {VERSION}"
        ));
    }
    if stored != computed {
        return Err(format!(
            "checksum mismatch (stored {stored:016x}, computed {computed:016x}): truncated or \
             altered"
        ));
    }
    let len = r.u32()? as usize;
    let task = String::from_utf8(r.take(len)?.to_vec()).map_err(|_| "task name not UTF-8")?;
    let seed = r.u64()?;
    let config_hash = r.u64()?;
    if task != expected.task {
        return Err(format!(
            "it belongs to task {task:?}, not {:?}",
            expected.task
        ));
    }
    if seed != expected.seed {
        return Err(format!(
            "it was written with trajectory seed {seed}, this task's seed is {}",
            expected.seed
        ));
    }
    if config_hash != expected.config_hash {
        return Err(format!(
            "it was written for another config text (FNV-1a {config_hash:016x}, this config \
             has {:016x})",
            expected.config_hash
        ));
    }
    let loop_len = r.u64()? as usize;
    let loop_state = r.take(loop_len)?;
    let engine_len = r.u64()? as usize;
    let engine_state = r.take(engine_len)?;
    if r.at != r.bytes.len() {
        return Err(format!(
            "{} unexpected bytes at the end",
            r.bytes.len() - r.at
        ));
    }
    Ok((loop_state, engine_state))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename over `path`,
/// fsync of the directory (so the rename itself survives a crash).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = with_suffix(path, &format!(".tmp.{}", crate::manifest::unique_suffix()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)?;
    sync_parent(path)
}

/// Fsync of the directory holding `path` (makes a rename durable).
pub fn sync_parent(path: &Path) -> std::io::Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::File::open(dir)?.sync_all(),
        _ => Ok(()),
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        match self.at.checked_add(n) {
            Some(end) if end <= self.bytes.len() => {
                let s = &self.bytes[self.at..end];
                self.at = end;
                Ok(s)
            }
            _ => Err(format!(
                "truncated: ends at byte {} inside a field of {n} bytes",
                self.bytes.len()
            )),
        }
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().map_err(|_| "truncated")?,
        ))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().map_err(|_| "truncated")?,
        ))
    }
}

/// Little-endian encoding of the runner's loop state (see `md_run::LoopState`).
#[derive(Default)]
pub struct Enc {
    /// The bytes so far.
    pub bytes: Vec<u8>,
}

impl Enc {
    /// An unsigned integer.
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// A float, by its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// A length, then the floats.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.f64(x);
        }
    }
    /// A length, then the integers.
    pub fn i64s(&mut self, v: &[i64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.u64(x as u64);
        }
    }
    /// A length, then the integers.
    pub fn i32s(&mut self, v: &[i32]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
}

/// Reads what [`Enc`] wrote; every read fails with a message instead of panicking.
pub struct Dec<'a> {
    r: Reader<'a>,
}

impl<'a> Dec<'a> {
    /// Reads `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Dec {
            r: Reader { bytes, at: 0 },
        }
    }
    /// An unsigned integer.
    pub fn u64(&mut self) -> Result<u64, String> {
        self.r.u64()
    }
    /// A float.
    pub fn f64(&mut self) -> Result<f64, String> {
        self.r.u64().map(f64::from_bits)
    }
    fn len(&mut self, each: usize) -> Result<usize, String> {
        let n = self.r.u64()? as usize;
        if n.saturating_mul(each) > self.r.bytes.len() - self.r.at {
            return Err(format!("a list of {n} entries runs past the end"));
        }
        Ok(n)
    }
    /// Floats.
    pub fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    /// Integers.
    pub fn i64s(&mut self) -> Result<Vec<i64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.u64().map(|x| x as i64)).collect()
    }
    /// Integers.
    pub fn i32s(&mut self) -> Result<Vec<i32>, String> {
        let n = self.len(4)?;
        (0..n)
            .map(|_| {
                let b = self.r.take(4)?;
                Ok(i32::from_le_bytes(b.try_into().map_err(|_| "truncated")?))
            })
            .collect()
    }
    /// Whether every byte was read (a field that later versions append may be absent).
    pub fn at_end(&self) -> bool {
        self.r.at == self.r.bytes.len()
    }
    /// Fails unless every byte was read.
    pub fn finish(self) -> Result<(), String> {
        if self.r.at == self.r.bytes.len() {
            Ok(())
        } else {
            Err(format!(
                "{} unexpected bytes after the loop state",
                self.r.bytes.len() - self.r.at
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn owner() -> Owner {
        Owner {
            task: "alpha_0.9000_traj_000.h5".into(),
            seed: 42,
            config_hash: 7,
        }
    }

    #[test]
    fn checkpoints_of_another_task_seed_or_config_are_refused() {
        let bytes = encode(&owner(), b"loop", b"engine");
        assert_eq!(
            decode(&bytes, &owner()).expect("own"),
            (&b"loop"[..], &b"engine"[..])
        );
        for (other, word) in [
            (
                Owner {
                    task: "x.h5".into(),
                    ..owner()
                },
                "task",
            ),
            (
                Owner {
                    seed: 43,
                    ..owner()
                },
                "seed",
            ),
            (
                Owner {
                    config_hash: 8,
                    ..owner()
                },
                "config",
            ),
        ] {
            let e = decode(&bytes, &other).expect_err("foreign");
            assert!(e.contains(word), "{e}");
        }
        for cut in [0, 5, 12, 20, bytes.len() - 1] {
            assert!(decode(&bytes[..cut], &owner()).is_err(), "cut {cut}");
        }
        let mut flipped = bytes.clone();
        flipped[30] ^= 1;
        assert!(decode(&flipped, &owner())
            .expect_err("altered")
            .contains("checksum"));
    }
}
