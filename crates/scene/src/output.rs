//! The output directory of a run: never overwritten without `--force`.

use std::path::{Path, PathBuf};

use crate::bail;
use crate::error::{Context, Result};

/// Files a run writes into its output directory and its point folders: HDF5 (H5MD) files,
/// their checkpoints, unfinished and set-aside copies (`<file>.h5.ckpt`, `.h5.partial`,
/// `.h5.unverified`), the summaries and the manifest.
fn is_run_file(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    path.is_file()
        && (name.ends_with(".h5")
            || name.ends_with(".h5md")
            || [".h5.ckpt", ".h5.partial", ".h5.unverified"]
                .iter()
                .any(|suffix| name.ends_with(suffix))
            || matches!(
                name,
                SUMMARY_FILE | crate::manifest::MANIFEST_FILE | crate::md_run::SWEEP_SUMMARY_FILE
            ))
}

/// Name of the run summary a run writes beside its HDF5 files.
pub const SUMMARY_FILE: &str = "summary.json";

/// The subfolders of `dir` a run writes into: the scene's point folders, and those of the
/// files the directory's manifest records (an earlier sweep's points). Other subfolders are
/// the user's and are never scanned or emptied.
fn point_folders(dir: &Path, scene_points: &[String]) -> Vec<PathBuf> {
    let mut names: std::collections::BTreeSet<String> = scene_points
        .iter()
        .filter(|n| !n.is_empty())
        .cloned()
        .collect();
    if let Ok(Some(manifest)) = crate::manifest::Manifest::load(dir) {
        for record in manifest.tasks.values() {
            let mut parts = Path::new(&record.file).components();
            if let (Some(first), Some(_)) = (parts.next(), parts.next()) {
                names.insert(first.as_os_str().to_string_lossy().into_owned());
            }
        }
    }
    names.into_iter().map(|n| dir.join(n)).collect()
}

/// Run files in `dir` and in the run's point folders ([`point_folders`]), and every file of
/// the run's results folder.
fn run_files(dir: &Path, scene_points: &[String]) -> Vec<PathBuf> {
    fn scan(dir: &Path, files: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        files.extend(
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| is_run_file(p)),
        );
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
    scan(dir, &mut files);
    for folder in point_folders(dir, scene_points) {
        scan(&folder, &mut files);
    }
    collect_all(&dir.join(crate::md_run::RESULTS_DIR), &mut files);
    files.sort();
    files.dedup();
    files
}

/// True if `dir` holds files of an earlier run (in it, or in the point folders of a scene
/// with points `scene_points`, see [`crate::tasks::TaskInfo::point`]).
pub fn holds_run_files(dir: &Path, scene_points: &[String]) -> bool {
    !run_files(dir, scene_points).is_empty()
}

/// Creates `dir` if needed. If it holds run files of an earlier run, refuses unless `force`,
/// in which case exactly those files ([`run_files`]: in `dir`, its point folders and its results
/// folder) are removed; anything else in the directory is left alone. With `resume` the earlier files stay: the run continues
/// them (its manifest says which are complete).
pub fn prepare_dir(dir: &Path, force: bool, resume: bool, scene_points: &[String]) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!(
            "output {}: exists and is not a directory; allowed: a directory path",
            dir.display()
        );
    }
    let existing = if resume {
        Vec::new()
    } else {
        run_files(dir, scene_points)
    };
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
