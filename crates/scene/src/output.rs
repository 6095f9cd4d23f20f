//! The output directory of a run: never overwritten without `--force`.

use std::path::{Path, PathBuf};

use crate::bail;
use crate::error::{Context, Result};

/// Files a run writes into its output directory: HDF5 (H5MD) files and the run summary.
fn is_run_file(path: &Path) -> bool {
    path.is_file()
        && matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("h5") | Some("h5md")
        )
        || path.file_name().and_then(|n| n.to_str()) == Some(SUMMARY_FILE)
}

/// Name of the run summary a run writes beside its HDF5 files.
pub const SUMMARY_FILE: &str = "summary.json";

fn run_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_run_file(p))
        .collect();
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
