//! Helpers shared by the end-to-end tests that drive the `haff` binary.

// Each test binary uses only some of them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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
