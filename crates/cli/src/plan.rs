//! `haff plan CONFIG`: the task list of a scene with each task's state in the output
//! directory's manifest, and with `--slurm` an `sbatch` job-array script whose elements run the
//! tasks the manifest still lacks.
//!
//! A task is one output file (an MD trajectory, a DSMC alpha); its index is the one
//! `haff run --tasks SPEC` takes. Array element `i` runs
//! `haff run CONFIG --out OUT --resume --tasks SPEC_i --threads C`, so an element that dies
//! leaves its tasks out of the manifest, and planning again after the array ends gives a script
//! over exactly those tasks.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use haff_io::config::load_scene;
use haff_scene::manifest::Manifest;
use haff_scene::tasks::{task_list, TaskInfo};

/// Options of `haff plan`, as parsed from the command line.
pub struct PlanArgs {
    pub config: PathBuf,
    pub out: Option<PathBuf>,
    pub slurm: bool,
    pub tasks_per_job: usize,
    pub cpus_per_task: usize,
    pub script: Option<PathBuf>,
    pub sbatch_options: Vec<String>,
}

/// What the array script needs besides the task list; every path absolute.
#[derive(Clone, Debug)]
pub struct ScriptOptions {
    /// The `haff` binary the elements run.
    pub haff: PathBuf,
    pub config: PathBuf,
    pub out_dir: PathBuf,
    /// Folder of the per-element stdout/stderr files.
    pub log_dir: PathBuf,
    pub job_name: String,
    pub tasks_per_job: usize,
    /// Slurm's `--cpus-per-task`, also each element's `haff run --threads`.
    pub cpus_per_task: usize,
    /// Extra `#SBATCH` options, written after haff's own so that e.g. `--job-name` or `--time`
    /// given here win (sbatch takes the last occurrence).
    pub sbatch_options: Vec<String>,
}

/// `sbatch` options the script sets itself and a user option must not replace: the array
/// range and task shares, the thread count and the log files are derived from each other.
const RESERVED_SBATCH_OPTIONS: [&str; 8] = [
    "--array",
    "-a",
    "--cpus-per-task",
    "-c",
    "--output",
    "-o",
    "--error",
    "-e",
];

pub fn run(args: &PlanArgs) -> Result<()> {
    if args.tasks_per_job == 0 {
        anyhow::bail!("--tasks-per-job: 0; allowed: an integer >= 1");
    }
    if args.cpus_per_task == 0 {
        anyhow::bail!("--cpus-per-task: 0; allowed: an integer >= 1");
    }
    for option in &args.sbatch_options {
        check_sbatch_option(option)?;
    }
    let scene = load_scene(&args.config)?;
    let out_dir = scene.output_dir(args.out.as_deref());
    let tasks = task_list(&scene)?;
    let manifest = Manifest::load(&out_dir)
        .with_context(|| format!("cannot read the manifest in {}", out_dir.display()))?;
    let done: BTreeSet<usize> = match &manifest {
        Some(m) => tasks
            .iter()
            .filter(|t| m.is_complete(&out_dir, t))
            .map(|t| t.index)
            .collect(),
        None => BTreeSet::new(),
    };
    let missing = tasks.len() - done.len();

    if !args.slurm {
        print!("{}", task_table(&tasks, &done));
        println!(
            "{} task(s): {} done, {missing} missing (output {})",
            tasks.len(),
            done.len(),
            out_dir.display()
        );
        return Ok(());
    }

    if missing == 0 {
        println!(
            "all {} task(s) of {} are done in {}; no script written",
            tasks.len(),
            args.config.display(),
            out_dir.display()
        );
        return Ok(());
    }
    let out_abs = absolute(&out_dir, "--out")?;
    let options = ScriptOptions {
        haff: std::env::current_exe().context("cannot find the path of the haff binary")?,
        config: absolute(&args.config, "CONFIG")?,
        log_dir: out_abs.join("slurm").join("logs"),
        out_dir: out_abs.clone(),
        job_name: format!(
            "haff-{}",
            args.config
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".to_string())
        ),
        tasks_per_job: args.tasks_per_job,
        cpus_per_task: args.cpus_per_task,
        sbatch_options: args.sbatch_options.clone(),
    };
    for (what, path) in [
        ("the haff binary", &options.haff),
        ("CONFIG", &options.config),
        ("--out", &options.out_dir),
    ] {
        check_script_path(what, path)?;
    }
    let script_path = match &args.script {
        Some(p) => absolute(p, "--script")?,
        None => out_abs.join("slurm").join("haff-array.sbatch"),
    };
    let text = slurm_script(&tasks, &done, &options);
    std::fs::create_dir_all(&options.log_dir)
        .with_context(|| format!("cannot create {}", options.log_dir.display()))?;
    write_atomic(&script_path, &text)?;
    let elements = missing.div_ceil(args.tasks_per_job);
    println!(
        "wrote {}: {elements} array element(s) over the {missing} missing task(s) of {} \
         ({} per element, {} CPU(s) each); logs in {}",
        script_path.display(),
        tasks.len(),
        args.tasks_per_job,
        args.cpus_per_task,
        options.log_dir.display()
    );
    println!(
        "submit with:\n  sbatch {}",
        sh_quote(&script_path.to_string_lossy())
    );
    println!(
        "after the array ends, run this `haff plan ... --slurm` again: it writes a script over \
         the tasks still missing, or says that none are"
    );
    Ok(())
}

/// The task list as a table: index, name, seed, done/missing.
pub fn task_table(tasks: &[TaskInfo], done: &BTreeSet<usize>) -> String {
    let width = tasks.iter().map(|t| t.name.len()).max().unwrap_or(4).max(4);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>6}  {:<width$}  {:>20}  status",
        "index", "task", "seed"
    );
    for t in tasks {
        let status = if done.contains(&t.index) {
            "done"
        } else {
            "missing"
        };
        let _ = writeln!(
            s,
            "{:>6}  {:<width$}  {:>20}  {status}",
            t.index, t.name, t.seed
        );
    }
    s
}

/// The `sbatch` array script over the tasks not in `done`, `tasks_per_job` per element in task
/// order; empty array when nothing is missing (the caller writes no script then).
///
/// Element `i` (`SLURM_ARRAY_TASK_ID`) runs the `--tasks` spec at index `i` of the script's
/// bash array `task_specs`; the array range is `0-(elements-1)`.
pub fn slurm_script(tasks: &[TaskInfo], done: &BTreeSet<usize>, options: &ScriptOptions) -> String {
    let missing: Vec<&TaskInfo> = tasks.iter().filter(|t| !done.contains(&t.index)).collect();
    let shares: Vec<&[&TaskInfo]> = missing.chunks(options.tasks_per_job.max(1)).collect();
    let log = |ext: &str| {
        options
            .log_dir
            .join(format!("{}_%A_%a.{ext}", options.job_name))
            .to_string_lossy()
            .into_owned()
    };
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(s, "#SBATCH --job-name={}", options.job_name);
    let _ = writeln!(s, "#SBATCH --array=0-{}", shares.len().saturating_sub(1));
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", options.cpus_per_task);
    let _ = writeln!(s, "#SBATCH --output={}", log("out"));
    let _ = writeln!(s, "#SBATCH --error={}", log("err"));
    for option in &options.sbatch_options {
        let _ = writeln!(s, "#SBATCH {option}");
    }
    let _ = writeln!(
        s,
        "# Written by `haff plan --slurm` (haff {}).\n\
         # {} of the scene's {} task(s) were missing from {}/manifest.json when it was written;\n\
         # element i runs the tasks task_specs[i], {} per element. After failures, plan again:\n\
         # the new script covers only the tasks the manifest still lacks.",
        haff_scene::CREATOR_VERSION,
        missing.len(),
        tasks.len(),
        options.out_dir.display(),
        options.tasks_per_job
    );
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "task_specs=(");
    for (i, share) in shares.iter().enumerate() {
        let indices: Vec<usize> = share.iter().map(|t| t.index).collect();
        let first = share.first().map(|t| t.name.as_str()).unwrap_or("");
        let last = share.last().map(|t| t.name.as_str()).unwrap_or("");
        let names = if share.len() > 1 {
            format!("{first} .. {last}")
        } else {
            first.to_string()
        };
        let _ = writeln!(
            s,
            "  {:<12} # element {i}: {names}",
            sh_quote(&index_spec(&indices))
        );
    }
    let _ = writeln!(s, ")");
    let _ = writeln!(
        s,
        "spec=\"${{task_specs[${{SLURM_ARRAY_TASK_ID:?not run as a Slurm array element}}]}}\""
    );
    let _ = writeln!(
        s,
        "echo \"haff array element $SLURM_ARRAY_TASK_ID on $(hostname): tasks $spec\" >&2"
    );
    let _ = writeln!(
        s,
        "exec {} run {} --out {} --resume --tasks \"$spec\" --threads {}",
        sh_quote(&options.haff.to_string_lossy()),
        sh_quote(&options.config.to_string_lossy()),
        sh_quote(&options.out_dir.to_string_lossy()),
        options.cpus_per_task
    );
    s
}

/// Sorted indices as a `--tasks` spec: runs of consecutive indices as ranges `a-b`.
pub fn index_spec(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        let mut end = start;
        while i + 1 < indices.len() && indices[i + 1] == end + 1 {
            i += 1;
            end = indices[i];
        }
        parts.push(if end == start {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    parts.join(",")
}

/// Quotes a word for bash: unchanged when it holds only safe characters, else in single quotes.
fn sh_quote(word: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./,:=+-@".contains(c);
    if !word.is_empty() && word.chars().all(safe) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// A user `--sbatch-option` must be one option (starting with `-`, one line) that the script
/// does not set itself.
fn check_sbatch_option(option: &str) -> Result<()> {
    let trimmed = option.trim();
    if !trimmed.starts_with('-') || trimmed.contains('\n') || trimmed.contains('\r') {
        anyhow::bail!(
            "--sbatch-option: {option:?}; allowed: one sbatch option on one line, e.g. \
             \"--time=02:00:00\" or \"--partition=long\""
        );
    }
    let name = trimmed
        .split(|c: char| c == '=' || c.is_whitespace())
        .next()
        .unwrap_or(trimmed);
    // Short options may carry their value attached (`-c4`).
    let reserved = RESERVED_SBATCH_OPTIONS
        .iter()
        .any(|r| name == *r || (r.len() == 2 && !name.starts_with("--") && name.starts_with(r)));
    if reserved {
        anyhow::bail!(
            "--sbatch-option: {option:?} sets {name}, which haff plan writes itself (the array \
             range from the missing tasks, --cpus-per-task from --cpus-per-task, --output and \
             --error under OUT/slurm/logs); allowed: any other sbatch option"
        );
    }
    Ok(())
}

/// Slurm's `#SBATCH` lines and file patterns cannot hold whitespace, quotes or `%` in a path.
fn check_script_path(what: &str, path: &Path) -> Result<()> {
    let text = path.to_str().ok_or_else(|| {
        anyhow::anyhow!(
            "{what}: {} is not valid UTF-8; allowed: a UTF-8 path",
            path.display()
        )
    })?;
    if let Some(c) = text
        .chars()
        .find(|c| c.is_whitespace() || "%'\"\\".contains(*c))
    {
        anyhow::bail!(
            "{what}: {text:?} contains {c:?}, which an sbatch script's #SBATCH lines and log \
             file patterns cannot hold; allowed: a path without whitespace, quotes, backslashes or %"
        );
    }
    Ok(())
}

fn absolute(path: &Path, what: &str) -> Result<PathBuf> {
    std::path::absolute(path)
        .with_context(|| format!("{what}: cannot make {} absolute", path.display()))
}

/// Writes `text` to `path` through a temporary file in the same folder and a rename, so a
/// reader never sees half a script; the script is made executable.
fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp.{}",
        path.file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "script".to_string()),
        std::process::id()
    ));
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", tmp.display()))?;
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tasks(n: usize) -> Vec<TaskInfo> {
        (0..n)
            .map(|i| TaskInfo {
                index: i,
                name: format!("d2_N200_phi0.1/alpha_0.9000_traj_{i:03}"),
                point: "d2_N200_phi0.1".to_string(),
                point_index: 0,
                alpha: 0.9,
                alpha_index: 0,
                trajectory: i,
                spec: format!("{i:016x}"),
                file: PathBuf::from(format!("d2_N200_phi0.1/alpha_0.9000_traj_{i:03}.h5")),
                seed: 1000 + i as u64,
            })
            .collect()
    }

    fn options(k: usize) -> ScriptOptions {
        ScriptOptions {
            haff: PathBuf::from("/opt/haff/bin/haff"),
            config: PathBuf::from("/home/u/sweep.toml"),
            out_dir: PathBuf::from("/scratch/u/out"),
            log_dir: PathBuf::from("/scratch/u/out/slurm/logs"),
            job_name: "haff-sweep".to_string(),
            tasks_per_job: k,
            cpus_per_task: 3,
            sbatch_options: vec!["--time=01:00:00".to_string()],
        }
    }

    /// The bash array's entries, in order.
    fn specs(script: &str) -> Vec<String> {
        let start = script.find("task_specs=(\n").unwrap() + "task_specs=(\n".len();
        let end = start + script[start..].find("\n)\n").unwrap();
        script[start..end]
            .lines()
            .map(|l| {
                l.split('#')
                    .next()
                    .unwrap()
                    .trim()
                    .trim_matches('\'')
                    .to_string()
            })
            .collect()
    }

    /// Expands a spec back into indices (the inverse of `index_spec`).
    fn expand(spec: &str) -> Vec<usize> {
        let mut v = Vec::new();
        for part in spec.split(',') {
            match part.split_once('-') {
                Some((a, b)) => v.extend(a.parse::<usize>().unwrap()..=b.parse().unwrap()),
                None => v.push(part.parse().unwrap()),
            }
        }
        v
    }

    #[test]
    fn index_spec_compresses_runs() {
        assert_eq!(index_spec(&[0, 1, 2, 5, 7, 8]), "0-2,5,7-8");
        assert_eq!(index_spec(&[4]), "4");
        assert_eq!(index_spec(&[]), "");
    }

    #[test]
    fn array_covers_exactly_the_missing_tasks_in_shares_of_k() {
        let all = tasks(12);
        let done: BTreeSet<usize> = [0, 1, 4, 9].into_iter().collect();
        for k in 1..=5 {
            let script = slurm_script(&all, &done, &options(k));
            let specs = specs(&script);
            let missing: Vec<usize> = (0..12).filter(|i| !done.contains(i)).collect();
            // One element per share of k missing tasks, and the array range indexes them all.
            assert_eq!(specs.len(), missing.len().div_ceil(k), "k = {k}");
            assert!(
                script.contains(&format!("#SBATCH --array=0-{}\n", specs.len() - 1)),
                "k = {k}:\n{script}"
            );
            let mut covered = Vec::new();
            for spec in &specs {
                let share = expand(spec);
                assert!(share.len() <= k && !share.is_empty(), "k = {k}: {spec}");
                covered.extend(share);
            }
            assert_eq!(covered, missing, "k = {k}");
        }
    }

    #[test]
    fn script_runs_haff_with_absolute_paths_resume_and_threads_equal_to_cpus() {
        let script = slurm_script(&tasks(3), &BTreeSet::new(), &options(2));
        assert!(script.starts_with("#!/bin/bash\n"));
        assert!(script.contains("#SBATCH --cpus-per-task=3\n"));
        assert!(
            script.contains("#SBATCH --output=/scratch/u/out/slurm/logs/haff-sweep_%A_%a.out\n")
        );
        assert!(script.contains("#SBATCH --error=/scratch/u/out/slurm/logs/haff-sweep_%A_%a.err\n"));
        assert!(script.contains(
            "exec /opt/haff/bin/haff run /home/u/sweep.toml --out /scratch/u/out --resume \
             --tasks \"$spec\" --threads 3\n"
        ));
        // User options come after haff's own #SBATCH lines (sbatch takes the last one) and
        // before the first command (sbatch stops reading directives there).
        let user = script.find("#SBATCH --time=01:00:00\n").unwrap();
        assert!(user > script.find("#SBATCH --error=").unwrap());
        assert!(user < script.find("set -euo pipefail").unwrap());
        assert_eq!(specs(&script), ["0-1", "2"]);
    }

    #[test]
    fn script_is_valid_bash_and_each_element_selects_its_share() {
        let done: BTreeSet<usize> = [2].into_iter().collect();
        let mut opts = options(2);
        // A stand-in for haff that prints its arguments.
        opts.haff = PathBuf::from("/bin/echo");
        let script = slurm_script(&tasks(6), &done, &opts);
        let expected = ["0-1", "3-4", "5"];
        for (element, spec) in expected.iter().enumerate() {
            let out = std::process::Command::new("bash")
                .arg("-c")
                .arg(&script)
                .env("SLURM_ARRAY_TASK_ID", element.to_string())
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert_eq!(
                String::from_utf8_lossy(&out.stdout),
                format!(
                    "run /home/u/sweep.toml --out /scratch/u/out --resume --tasks {spec} --threads 3\n"
                )
            );
        }
        // Outside Slurm the script refuses to guess an element.
        let out = std::process::Command::new("bash")
            .arg("-c")
            .arg(&script)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .output()
            .unwrap();
        assert!(!out.status.success());
    }

    #[test]
    fn sh_quote_quotes_what_bash_would_split() {
        assert_eq!(sh_quote("/a/b-c_d.toml"), "/a/b-c_d.toml");
        assert_eq!(sh_quote("/a b/it's"), r"'/a b/it'\''s'");
    }

    #[test]
    fn reserved_and_malformed_sbatch_options_are_rejected() {
        for bad in [
            "--array=0-3",
            "-a 0-3",
            "--cpus-per-task=4",
            "-c4",
            "-c 4",
            "--output=x",
            "-o x",
            "--error x",
            "-e x",
            "time=1",
            "--time=1\n#SBATCH --array=1",
        ] {
            assert!(check_sbatch_option(bad).is_err(), "{bad:?} accepted");
        }
        for good in [
            "--time=01:00:00",
            "--partition=long",
            "--mem=4G",
            "-p long",
            "--exclusive",
        ] {
            assert!(check_sbatch_option(good).is_ok(), "{good:?} rejected");
        }
    }

    #[test]
    fn paths_that_sbatch_lines_cannot_hold_are_rejected() {
        assert!(check_script_path("--out", Path::new("/a/b")).is_ok());
        for bad in ["/a b", "/a%b", "/a'b"] {
            assert!(check_script_path("--out", Path::new(bad)).is_err(), "{bad}");
        }
    }

    #[test]
    fn task_table_marks_done_and_missing() {
        let done: BTreeSet<usize> = [1].into_iter().collect();
        let table = task_table(&tasks(2), &done);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[1].ends_with("missing") && lines[1].contains("traj_000"));
        assert!(lines[2].ends_with("done") && lines[2].contains("1001"));
    }
}
