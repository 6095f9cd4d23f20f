//! The manifest of a run's output directory (`manifest.json`): one record per finished task
//! (file, SHA-256, outcome, seed, cost). It is rewritten atomically (temporary file, fsync,
//! rename) under an exclusive `flock` on `.manifest.lock`, so that several processes (array
//! jobs of a cluster, a resumed run) can record tasks of one directory at once without
//! losing a record. A task counts as complete when its record is there, its spec (the
//! physics and seed it ran with) matches the task's, and its file's checksum verifies.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::bail;
use crate::error::{Context, Result, SceneError};
use crate::tasks::TaskInfo;

/// Folder (in the output directory) of the per-task result records: each finished task's
/// manifest record with its result, written atomically after its file; what `--resume`
/// verifies and what point summaries are built from. Part of the run's output.
pub const RESULTS_DIR: &str = ".haff-results";

/// Where the result record of `task` lives.
pub fn result_record_path(out_dir: &Path, task: &TaskInfo) -> PathBuf {
    out_dir
        .join(RESULTS_DIR)
        .join(format!("{}.json", task.name))
}

/// The manifest's file name in the output directory.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The lock file guarding manifest updates.
pub const LOCK_FILE: &str = ".manifest.lock";
/// Format tag of the manifest.
pub const MANIFEST_FORMAT: &str = "haff-manifest/1";

/// The record of one finished task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    /// The output file, relative to the output directory.
    pub file: String,
    /// SHA-256 of the file, lower-case hex.
    pub sha256: String,
    /// File size in bytes.
    pub bytes: u64,
    /// How the task ended (`completed`, `at_rest`, or a typed stop).
    pub outcome: String,
    /// The task's seed (decimal: JSON numbers lose bits beyond 2^53).
    pub seed: String,
    /// The task's spec hash ([`TaskInfo::spec`]): what it ran, so an edited config reruns it.
    pub spec: String,
    /// Collision events the engine processed (MD: binary collisions; DSMC: tagged-particle
    /// collisions, one event each).
    pub collisions: u64,
    /// CPU seconds the task used (null when not measured).
    pub cpu_seconds: Option<f64>,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
}

/// The manifest: records by task name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// Finished tasks by name.
    pub tasks: BTreeMap<String, TaskRecord>,
}

impl Manifest {
    /// Reads `out_dir`'s manifest; `None` if there is none. A manifest that cannot be read is
    /// an error naming the file (never treated as empty: that would rerun finished work
    /// and overwrite its files).
    pub fn load(out_dir: &Path) -> Result<Option<Manifest>> {
        let path = out_dir.join(MANIFEST_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        };
        let manifest: Manifest = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a haff manifest; move it away or repair it (nothing was changed)",
                path.display()
            )
        })?;
        if manifest.format != MANIFEST_FORMAT {
            bail!(
                "{}: format {:?}; allowed: {MANIFEST_FORMAT:?} (written by another haff version)",
                path.display(),
                manifest.format
            );
        }
        Ok(Some(manifest))
    }

    /// True if `task` finished: recorded with its spec, its result record (which `haff run
    /// --resume` reads: [`result_record_path`]) present, and its file's checksum verifies.
    /// This is the test `haff run --resume` applies, so `haff plan` and the runner agree.
    pub fn is_complete(&self, out_dir: &Path, task: &TaskInfo) -> bool {
        self.tasks.get(&task.name).is_some_and(|r| {
            r.spec == task.spec
                && result_record_path(out_dir, task).is_file()
                && sha256_file(&out_dir.join(&r.file)).is_ok_and(|sum| sum == r.sha256)
        })
    }

    /// Adds (or replaces) the record of `name` in `out_dir`'s manifest: under the lock, the
    /// manifest is re-read, updated and replaced atomically.
    pub fn record(out_dir: &Path, name: &str, record: TaskRecord) -> Result<()> {
        Manifest::record_many(out_dir, vec![(name.to_string(), record)])
    }

    /// Adds (or replaces) several records at once, under one lock and one rewrite.
    pub fn record_many(out_dir: &Path, records: Vec<(String, TaskRecord)>) -> Result<()> {
        if records.is_empty() {
            return Ok(());
        }
        let _lock = DirLock::acquire(out_dir)?;
        let mut manifest = Manifest::load(out_dir)?.unwrap_or_else(|| Manifest {
            format: MANIFEST_FORMAT.to_string(),
            tasks: BTreeMap::new(),
        });
        manifest.tasks.extend(records);
        let text = serde_json::to_string_pretty(&manifest)? + "\n";
        write_atomically(&out_dir.join(MANIFEST_FILE), text.as_bytes())
    }
}

/// Shortest interval between two manifest rewrites of one run: a sweep of many short tasks
/// would otherwise rewrite a manifest of every task after each one (quadratic in the tasks).
pub const MANIFEST_FLUSH_INTERVAL: Duration = Duration::from_secs(2);

/// Collects the records of a run's finished tasks and writes them to the manifest at most
/// every [`MANIFEST_FLUSH_INTERVAL`] and at [`ManifestRecorder::flush`]. A task killed
/// between its record and the next flush is still known complete: its result record (written
/// atomically beside the file, with the file's checksum) is what `--resume` verifies; the
/// resumed run adds it to the manifest.
pub struct ManifestRecorder {
    out_dir: PathBuf,
    pending: Mutex<(Vec<(String, TaskRecord)>, Instant)>,
}

impl ManifestRecorder {
    /// A recorder for `out_dir`'s manifest.
    pub fn new(out_dir: &Path) -> ManifestRecorder {
        ManifestRecorder {
            out_dir: out_dir.to_path_buf(),
            pending: Mutex::new((Vec::new(), Instant::now())),
        }
    }

    /// Adds a record; rewrites the manifest if the last rewrite is old enough.
    pub fn record(&self, name: &str, record: TaskRecord) -> Result<()> {
        let batch = {
            let mut guard = self.pending.lock().map_err(|_| {
                SceneError::Message("the manifest recorder's lock is poisoned".into())
            })?;
            guard.0.push((name.to_string(), record));
            if guard.1.elapsed() < MANIFEST_FLUSH_INTERVAL {
                return Ok(());
            }
            guard.1 = Instant::now();
            std::mem::take(&mut guard.0)
        };
        Manifest::record_many(&self.out_dir, batch)
    }

    /// Writes every pending record.
    pub fn flush(&self) -> Result<()> {
        let batch = {
            let mut guard = self.pending.lock().map_err(|_| {
                SceneError::Message("the manifest recorder's lock is poisoned".into())
            })?;
            guard.1 = Instant::now();
            std::mem::take(&mut guard.0)
        };
        Manifest::record_many(&self.out_dir, batch)
    }
}

/// An exclusive `flock` on the output directory's lock file, released on drop.
pub struct DirLock {
    file: File,
}

impl DirLock {
    /// Blocks until the lock of `out_dir` is held.
    pub fn acquire(out_dir: &Path) -> Result<DirLock> {
        let path = out_dir.join(LOCK_FILE);
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .with_context(|| format!("cannot open the lock file {}", path.display()))?;
        // SAFETY: flock on a file descriptor this function owns; no memory is shared.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
        if rc != 0 {
            return Err(std::io::Error::last_os_error())
                .with_context(|| format!("cannot lock {}", path.display()));
        }
        Ok(DirLock { file })
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // SAFETY: as in `acquire`; closing the file would release it too.
        unsafe {
            libc::flock(self.file.as_raw_fd(), libc::LOCK_UN);
        }
    }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename; a reader
/// sees the old content or the new, never a part.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp: PathBuf = dir.join(format!(".{name}.tmp.{}", unique_suffix()));
    let result = (|| -> Result<()> {
        let mut file =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        file.write_all(bytes)
            .and_then(|()| file.sync_all())
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Checks a finished task's `record` against the task: the same spec (what it ran) and a file
/// whose SHA-256 is the recorded one; the error says which does not hold.
pub fn verify_task_record(out_dir: &Path, task: &TaskInfo, record: &TaskRecord) -> Result<()> {
    if record.spec != task.spec {
        bail!(
            "its result record is of another spec ({}, now {}): the config changed what the \
             task runs",
            record.spec,
            task.spec
        );
    }
    let file = out_dir.join(&task.file);
    let sum = sha256_file(&file)?;
    if sum != record.sha256 {
        bail!(
            "{} does not match its recorded checksum (sha256 {sum}, recorded {})",
            file.display(),
            record.sha256
        );
    }
    Ok(())
}

/// The tasks of `selected` a run must run: with `resume`, those `verified` does not find
/// complete (a task whose record fails to verify is named and runs again); a verified task
/// missing from the manifest (finished just before a kill) is recorded. Prints the count.
pub fn tasks_to_run(
    total: usize,
    selected: Vec<TaskInfo>,
    options: &crate::RunOptions,
    manifest: Option<&Manifest>,
    recorder: &ManifestRecorder,
    verified: impl Fn(&TaskInfo) -> Result<Option<TaskRecord>>,
) -> Result<Vec<TaskInfo>> {
    let mut todo = Vec::new();
    let mut skipped = 0usize;
    for task in selected {
        if options.resume {
            match verified(&task) {
                Ok(Some(record)) => {
                    skipped += 1;
                    if manifest.and_then(|m| m.tasks.get(&task.name)) != Some(&record) {
                        recorder.record(&task.name, record)?;
                    }
                    continue;
                }
                Ok(None) => {}
                Err(err) => eprintln!("haff: warning: task {}: {err}; running it again", task.name),
            }
        }
        todo.push(task);
    }
    if options.resume || options.tasks.is_some() {
        eprintln!(
            "haff: {} task(s) of {total} selected: {skipped} already complete (verified), {} to \
             run",
            skipped + todo.len(),
            todo.len()
        );
    }
    Ok(todo)
}

/// Moves an existing, unverified file of a task that is about to run aside (never
/// overwriting it) and says so.
pub fn keep_unverified_aside(file: &Path) -> Result<()> {
    if file.exists() {
        let aside = move_aside(file)?;
        eprintln!(
            "haff: warning: {} was not verified complete; kept as {} and the task runs again",
            file.display(),
            aside.display()
        );
    }
    Ok(())
}

/// A suffix no other writer of the same directory uses at the same time: host name, process
/// and thread (array jobs on several nodes of a shared file system can share a pid).
pub fn unique_suffix() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "host".to_string());
    let thread = format!("{:?}", std::thread::current().id());
    let thread: String = thread.chars().filter(char::is_ascii_digit).collect();
    format!("{host}.{}.{thread}", std::process::id())
}

/// Moves `file` aside as `<file>.unverified` (or `.unverified.1`, `.2`, ... if that exists),
/// never replacing an earlier copy; returns where it went.
pub fn move_aside(file: &Path) -> Result<PathBuf> {
    let base = file.with_extension("h5.unverified");
    let mut aside = base.clone();
    let mut k = 1;
    while aside.exists() {
        aside = PathBuf::from(format!("{}.{k}", base.display()));
        k += 1;
    }
    std::fs::rename(file, &aside)
        .with_context(|| format!("cannot move the unverified {} aside", file.display()))?;
    Ok(aside)
}

/// SHA-256 of a file, lower-case hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let mut file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        let n = file
            .read(&mut buffer)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// SHA-256 of bytes, lower-case hex.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(file: &str, sha256: String) -> TaskRecord {
        TaskRecord {
            file: file.into(),
            sha256,
            bytes: 3,
            outcome: "completed".into(),
            seed: "1".into(),
            spec: "s".into(),
            collisions: 0,
            cpu_seconds: None,
            wall_seconds: 0.0,
        }
    }

    /// NIST's SHA-256 test vector for "abc".
    #[test]
    fn sha256_matches_the_standard_vector() {
        assert_eq!(
            sha256_bytes(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    /// Records written from many threads at once are all kept (the lock serialises them).
    #[test]
    fn concurrent_records_are_all_kept() {
        let dir = tempfile::tempdir().expect("tmp");
        std::thread::scope(|s| {
            for i in 0..16 {
                let dir = dir.path();
                s.spawn(move || {
                    Manifest::record(dir, &format!("task{i}"), record("f", String::new()))
                        .expect("record")
                });
            }
        });
        let m = Manifest::load(dir.path()).expect("load").expect("exists");
        assert_eq!(m.tasks.len(), 16);
    }

    #[test]
    fn completeness_needs_the_spec_and_the_checksum() {
        let dir = tempfile::tempdir().expect("tmp");
        std::fs::write(dir.path().join("a.h5"), b"abc").expect("write");
        Manifest::record(dir.path(), "a", record("a.h5", sha256_bytes(b"abc"))).expect("record");
        let m = Manifest::load(dir.path()).expect("load").expect("exists");
        let mut task = TaskInfo {
            index: 0,
            name: "a".into(),
            point: String::new(),
            point_index: 0,
            alpha: 1.0,
            alpha_index: 0,
            trajectory: 0,
            file: "a.h5".into(),
            seed: 1,
            spec: "s".into(),
        };
        // Without its result record the task is not complete (what --resume reads).
        assert!(!m.is_complete(dir.path(), &task), "no result record");
        let record = result_record_path(dir.path(), &task);
        std::fs::create_dir_all(record.parent().expect("dir")).expect("mkdir");
        std::fs::write(&record, "{}").expect("record");
        assert!(m.is_complete(dir.path(), &task));
        task.spec = "other".into();
        assert!(!m.is_complete(dir.path(), &task), "spec changed");
        task.spec = "s".into();
        std::fs::write(dir.path().join("a.h5"), b"abd").expect("write");
        assert!(!m.is_complete(dir.path(), &task), "file changed");
    }

    #[test]
    fn an_unreadable_manifest_is_an_error_not_an_empty_one() {
        let dir = tempfile::tempdir().expect("tmp");
        std::fs::write(dir.path().join(MANIFEST_FILE), "{ not json").expect("write");
        let err = Manifest::load(dir.path()).expect_err("corrupt").to_string();
        assert!(err.contains("manifest.json"), "{err}");
    }
}
