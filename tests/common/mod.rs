//! Helpers shared by the end-to-end tests that drive the `haff` binary.

// Each test binary uses only some of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `haff` with `args` in `dir`.
pub fn haff(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the haff binary runs")
}

/// Runs `haff` and asserts success; returns stdout.
pub fn run_ok(dir: &Path, args: &[&str]) -> String {
    let out = haff(dir, args);
    assert!(
        out.status.success(),
        "haff {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The `*.h5` files of `dir`, sorted.
pub fn h5_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("output dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "h5"))
        .collect();
    files.sort();
    files
}

/// Writes `config` (a scene whose `[output] dir = "out"` gives one file) to `dir/scene.toml`,
/// runs it and returns its one `*.h5` file.
pub fn run_one_file(dir: &Path, config: &str) -> PathBuf {
    std::fs::write(dir.join("scene.toml"), config).expect("config");
    run_ok(dir, &["run", "scene.toml"]);
    let files = h5_files(&dir.join("out"));
    assert_eq!(files.len(), 1, "{files:?}");
    files[0].clone()
}

/// Starts `haff run scene.toml --out OUT --threads THREADS` in `dir` and kills it with SIGKILL
/// (no chance to clean up) as soon as its first checkpoint `*.h5.ckpt` is in `dir/OUT`, asserting
/// that no trajectory file was finished by then; returns the checkpoint's file name.
pub fn kill_at_first_checkpoint(dir: &Path, out: &str, threads: &str) -> String {
    let mut child = Command::new(env!("CARGO_BIN_EXE_haff"))
        .args(["run", "scene.toml", "--out", out, "--threads", threads])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn haff");
    let out_dir = dir.join(out);
    let deadline = Instant::now() + Duration::from_secs(60);
    let first = loop {
        let found = std::fs::read_dir(&out_dir).ok().and_then(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .find(|n| n.ends_with(".h5.ckpt"))
        });
        if let Some(name) = found {
            break name;
        }
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the run ended before its first checkpoint: the scene is too short for this machine"
        );
        assert!(Instant::now() < deadline, "no checkpoint within 60 s");
        std::thread::sleep(Duration::from_millis(10));
    };
    // `Child::kill` is SIGKILL on Unix.
    child.kill().expect("SIGKILL");
    child.wait().expect("reap");
    assert!(
        h5_files(&out_dir).is_empty(),
        "a trajectory finished before the kill: the scene is too short for this machine"
    );
    first
}

/// The `haff-analyze` binary: `HAFF_ANALYZE_BIN`, or next to this test's target directory
/// (another package's binary; `cargo test --workspace` builds it).
pub fn analyze_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("HAFF_ANALYZE_BIN") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().expect("the test executable's path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>")
        .to_path_buf();
    let bin = dir.join(format!("haff-analyze{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.is_file(),
        "haff-analyze is missing at {}: build it first (`cargo build -p haff-analysis` with the \
         same profile, or run `cargo test --workspace`), or set HAFF_ANALYZE_BIN",
        bin.display()
    );
    bin
}

/// Asserts that `dir/a` and `dir/b` hold `count` `*.h5` files each, pairwise byte-identical (in
/// name order); `what` names the second run in the message (e.g. "after the resume").
pub fn assert_same_h5_files(dir: &Path, a: &str, b: &str, count: usize, what: &str) {
    let fa = h5_files(&dir.join(a));
    let fb = h5_files(&dir.join(b));
    assert_eq!(fa.len(), count, "{a}: {fa:?}");
    assert_eq!(fb.len(), count, "{b}: {fb:?}");
    for (x, y) in fa.iter().zip(&fb) {
        assert!(
            std::fs::read(x).expect("read") == std::fs::read(y).expect("read"),
            "{} differs {what}",
            x.display()
        );
    }
}
