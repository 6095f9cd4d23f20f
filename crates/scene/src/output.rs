//! The output directory of a run: never overwritten without `--force`.

use std::path::{Path, PathBuf};

use crate::bail;
use crate::error::{Context, Result};

/// Files a run writes into its output directory and its point folders: HDF5 (H5MD) files,
/// their checkpoints and unfinished files, the summaries and the manifest.
fn is_run_file(path: &Path) -> bool {
    path.is_file()
        && (matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("h5") | Some("h5md") | Some("ckpt") | Some("partial") | Some("unverified")
        ) || matches!(
            path.file_name().and_then(|n| n.to_str()),
            Some(SUMMARY_FILE)
                | Some(crate::manifest::MANIFEST_FILE)
                | Some(crate::md_run::SWEEP_SUMMARY_FILE)
        ))
}

/// Name of the run summary a run writes beside its HDF5 files.
pub const SUMMARY_FILE: &str = "summary.json";

/// Run files in `dir` and in its subfolders (a sweep's point folders), and the result
/// records of the run's results folder.
fn run_files(dir: &Path) -> Vec<PathBuf> {
    fn scan(dir: &Path, depth: usize, files: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
            let in_results =
                path.file_name().and_then(|n| n.to_str()) == Some(crate::md_run::RESULTS_DIR);
            if in_results {
                collect_all(&path, files);
            } else if path.is_dir() && depth > 0 {
                scan(&path, depth - 1, files);
            } else if is_run_file(&path) {
                files.push(path);
            }
        }
    }
    fn collect_all(dir: &Path, files: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
            if path.is_dir() {
                collect_all(&path, files);
            } else {
                files.push(path);
            }
        }
    }
    let mut files = Vec::new();
    scan(dir, 1, &mut files);
    files.sort();
    files
}

/// True if `dir` holds files of an earlier run.
pub fn holds_run_files(dir: &Path) -> bool {
    !run_files(dir).is_empty()
}

/// Creates `dir` if needed. If it holds run files of an earlier run, refuses unless `force`,
/// in which case exactly those files (HDF5 files and the summary) are removed; anything else
/// in the directory is left alone. With `resume` the earlier files stay: the run continues
/// them (its manifest says which are complete).
pub fn prepare_dir(dir: &Path, force: bool, resume: bool) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!(
            "output {}: exists and is not a directory; allowed: a directory path",
            dir.display()
        );
    }
    let existing = if resume { Vec::new() } else { run_files(dir) };
    if !existing.is_empty() {
        if !force {
            let names: Vec<String> = existing
                .iter()
                .take(5)
                .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                .collect();
            let more = if existing.len() > 5 { ", ..." } else { "" };
            bail!(
                "output {} already holds {} run file(s) ({}{more}); nothing was changed. \
                 Use --force to replace them, or --out DIR to write elsewhere",
                dir.display(),
                existing.len(),
                names.join(", ")
            );
        }
        for file in &existing {
            std::fs::remove_file(file)
                .with_context(|| format!("--force: cannot remove {}", file.display()))?;
        }
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    Ok(())
}
