//! A scene's tasks: one per output file (an MD trajectory, a DSMC alpha), with a stable
//! name, file and seed. The list is ordered by sweep point (in sweep order), then alpha, then
//! trajectory; `haff run --tasks SPEC` and `haff plan` index into it.

use std::path::PathBuf;

use haff_io::config::{alpha_file_label, Scene, SceneBody};

use crate::bail;
use crate::error::Result;
use crate::md_run::md_point_key;
use crate::seeds::trajectory_seed;

/// One task of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskInfo {
    /// Position in the scene's task list.
    pub index: usize,
    /// Stable name: the file's path without `.h5` (`d2_N1000_phi0.1/alpha_0.9000_traj_003`).
    pub name: String,
    /// The sweep point's folder (empty without a sweep).
    pub point: String,
    /// Index of the point in [`Scene::points`].
    pub point_index: usize,
    /// Restitution coefficient.
    pub alpha: f64,
    /// Position of `alpha` in the point's alpha list.
    pub alpha_index: usize,
    /// Trajectory (MD; 0 for DSMC).
    pub trajectory: usize,
    /// Output file, relative to the scene's output directory.
    pub file: PathBuf,
    /// The task's RNG seed (MD: the trajectory's; DSMC: the alpha's master seed).
    pub seed: u64,
    /// Hash (hex) of everything the task's result depends on: the point's engine table with
    /// this alpha, the seed, the trajectory output settings. A manifest record with another
    /// spec is stale (the config was edited) and the task runs again.
    pub spec: String,
}

/// File name of an MD trajectory (inside its point's folder).
pub fn md_file_name(alpha: f64, trajectory: usize) -> String {
    format!("alpha_{}_traj_{trajectory:03}.h5", alpha_file_label(alpha))
}

/// File name of a DSMC alpha (inside its point's folder).
pub fn dsmc_file_name(alpha: f64) -> String {
    format!("alpha_{}.h5", alpha_file_label(alpha))
}

/// Every task of `scene`, in order.
pub fn task_list(scene: &Scene) -> Result<Vec<TaskInfo>> {
    let mut tasks = Vec::new();
    for (point_index, point) in scene.points().into_iter().enumerate() {
        let folder = PathBuf::from(&point.name);
        match &point.scene.body {
            SceneBody::Md(md) => {
                for (alpha_index, &alpha) in md.alpha.0.iter().enumerate() {
                    let key = md_point_key(md, alpha);
                    for trajectory in 0..md.trajectories {
                        let file = folder.join(md_file_name(alpha, trajectory));
                        let seed = trajectory_seed(point.scene.seed, &key, trajectory);
                        let mut one = md.clone();
                        one.alpha.0 = vec![alpha];
                        one.trajectories = 1;
                        tasks.push(TaskInfo {
                            index: tasks.len(),
                            name: task_name(&file),
                            point: point.name.clone(),
                            point_index,
                            alpha,
                            alpha_index,
                            trajectory,
                            file,
                            seed,
                            spec: spec_hash(&format!(
                                "{} {:?} {seed}",
                                md_spec_text(&one),
                                point.scene.output.trajectory
                            )),
                        });
                    }
                }
            }
            SceneBody::Dsmc(dsmc) => {
                for (alpha_index, &alpha) in dsmc.alpha.0.iter().enumerate() {
                    let file = folder.join(dsmc_file_name(alpha));
                    let mut one = dsmc.clone();
                    one.alpha.0 = vec![alpha];
                    tasks.push(TaskInfo {
                        index: tasks.len(),
                        name: task_name(&file),
                        point: point.name.clone(),
                        point_index,
                        alpha,
                        alpha_index,
                        trajectory: 0,
                        file,
                        seed: point.scene.seed,
                        spec: spec_hash(&format!(
                            "{} {}",
                            without_smooth_rough(format!("{one:?}"), one.rough.is_none()),
                            point.scene.seed
                        )),
                    });
                }
            }
        }
    }
    Ok(tasks)
}

/// The MD scene's description for its spec hash: its `Debug` text, without the keys of
/// `[[md.species]]` when a scene has none, so that a one-species run started before species
/// existed resumes with the same spec (its tasks are not run again).
fn md_spec_text(md: &haff_io::config::MdScene) -> String {
    let text = without_smooth_rough(format!("{md:?}"), md.rough.is_none());
    if md.species.is_empty() && md.alpha0.is_none() {
        if let Some(stripped) = text.strip_suffix(", species: [], alpha0: None }") {
            return format!("{stripped} }}");
        }
    }
    text
}

/// A scene's description without the `rough: None` of smooth particles: their spec text (and
/// so their tasks' identity, which resumes and manifests check) is what it was before rough
/// particles existed.
fn without_smooth_rough(text: String, smooth: bool) -> String {
    if smooth {
        if let Some(stripped) = text.strip_suffix(", rough: None }") {
            return format!("{stripped} }}");
        }
    }
    text
}

/// The spec hash of a task's description (SHA-256, first 16 hex digits: collisions between
/// two descriptions are not a practical concern at 64 bits).
fn spec_hash(description: &str) -> String {
    crate::manifest::sha256_bytes(description.as_bytes())[..16].to_string()
}

/// A task's name: its file's relative path without the extension, `/`-separated.
fn task_name(file: &std::path::Path) -> String {
    file.with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// What a run works on: the scene's points and tasks, the tasks it runs (those `options`
/// select, less the ones an earlier run finished, with `--resume`) and its manifest recorder.
pub struct RunPlan {
    /// The scene's points ([`Scene::points`]).
    pub points: Vec<haff_io::config::ScenePoint>,
    /// Every task of the scene.
    pub all_tasks: Vec<TaskInfo>,
    /// The tasks to run, in task order.
    pub todo: Vec<TaskInfo>,
    /// Where finished tasks are recorded.
    pub recorder: crate::manifest::ManifestRecorder,
}

/// Plans a run of `scene` into `out_dir`: `verified` says whether a task finished in an
/// earlier run (its record, checked against the task; see [`crate::manifest::tasks_to_run`]).
pub fn plan_run(
    scene: &Scene,
    out_dir: &std::path::Path,
    options: &crate::RunOptions,
    verified: impl Fn(&TaskInfo) -> Result<Option<crate::manifest::TaskRecord>>,
) -> Result<RunPlan> {
    let points = scene.points();
    let all_tasks = task_list(scene)?;
    let selected = select(&all_tasks, options.tasks.as_deref())?;
    let manifest = crate::manifest::Manifest::load(out_dir)?;
    let recorder = crate::manifest::ManifestRecorder::new(out_dir);
    let todo = crate::manifest::tasks_to_run(
        all_tasks.len(),
        selected,
        options,
        manifest.as_ref(),
        &recorder,
        verified,
    )?;
    Ok(RunPlan {
        points,
        all_tasks,
        todo,
        recorder,
    })
}

/// The tasks `selection` names (indices into `tasks`), or all of them; an index beyond the
/// list is an error naming it and the list's range.
pub fn select(tasks: &[TaskInfo], selection: Option<&[usize]>) -> Result<Vec<TaskInfo>> {
    let Some(indices) = selection else {
        return Ok(tasks.to_vec());
    };
    if let Some(&bad) = indices.iter().find(|&&i| i >= tasks.len()) {
        bail!(
            "--tasks: task {bad} does not exist; allowed: 0-{} (this scene has {} tasks; \
             `haff plan CONFIG` lists them)",
            tasks.len().saturating_sub(1),
            tasks.len()
        );
    }
    Ok(indices.iter().map(|&i| tasks[i].clone()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use haff_io::config::parse_scene;
    use std::path::Path;

    const BASE: &str = r#"
format_version = 1
kind = "md"
seed = 11
[md]
dim = 2
n_particles = 100
packing_fraction = 0.05
alpha = [0.9]
trajectories = 2
run = { collisions_per_particle = 1 }
"#;

    /// A one-species scene's spec text is what it was before `[[md.species]]` existed (its
    /// last field `start`), so its runs resume; a mixture's names its species.
    #[test]
    fn one_species_spec_text_is_unchanged_by_the_species_keys() {
        let scene = parse_scene(Path::new("base.toml"), BASE).expect("parse");
        let haff_io::config::SceneBody::Md(md) = &scene.body else {
            panic!("md scene")
        };
        let text = md_spec_text(md);
        assert!(text.ends_with("start: None }"), "{text}");
        assert!(!text.contains("species"), "{text}");
        let mut mixed = md.clone();
        mixed.alpha0 = Some(0.5);
        assert!(md_spec_text(&mixed).contains("alpha0: Some(0.5)"));
        let mut rough = md.clone();
        rough.rough = Some(haff_io::config::RoughConfig {
            beta: 0.5,
            kappa: None,
            start_ratio: 1.0,
            beta0: None,
        });
        assert!(md_spec_text(&rough).contains("rough: Some("));
    }

    /// A smooth DSMC scene's spec text ends as before rough particles existed.
    #[test]
    fn smooth_dsmc_spec_text_is_unchanged_by_the_rough_key() {
        let text = r#"
format_version = 2
kind = "dsmc"
seed = 3
[dsmc]
dim = 3
method = "msd"
alpha = 0.9
run = { tau = 10 }
"#;
        let scene = parse_scene(Path::new("d.toml"), text).expect("parse");
        let haff_io::config::SceneBody::Dsmc(d) = &scene.body else {
            panic!("dsmc scene")
        };
        let spec = without_smooth_rough(format!("{d:?}"), d.rough.is_none());
        assert!(spec.ends_with("intruder: None }"), "{spec}");
    }

    fn tasks(extra: &str) -> Vec<TaskInfo> {
        let scene = parse_scene(Path::new("t.toml"), &format!("{BASE}{extra}")).expect("valid");
        task_list(&scene).expect("tasks")
    }

    #[test]
    fn plain_scene_tasks_are_its_files() {
        let t = tasks("");
        let names: Vec<&str> = t.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["alpha_0.9000_traj_000", "alpha_0.9000_traj_001"]);
        assert_eq!(t[1].file, PathBuf::from("alpha_0.9000_traj_001.h5"));
        assert_ne!(t[0].seed, t[1].seed);
    }

    /// Adding points, alphas or trajectories never changes the seed of an existing task.
    #[test]
    fn seeds_do_not_depend_on_the_rest_of_the_sweep() {
        let small = tasks("[sweep]\npacking_fraction = [0.05]\nalpha = [0.9]\n");
        let large = tasks(
            "[sweep]\npacking_fraction = [0.01, 0.05]\nalpha = [0.5, 0.9]\ntrajectories = 5\n",
        );
        assert_eq!(large.len(), 20);
        for t in &small {
            let same = large.iter().find(|u| u.name == t.name).expect("kept");
            assert_eq!(same.seed, t.seed, "{}", t.name);
            assert_eq!(same.file, t.file);
        }
        assert_eq!(small[0].name, "d2_N100_phi0.05/alpha_0.9000_traj_000");
        // The plain scene with the same physics gives the same seeds.
        let plain = tasks("");
        assert_eq!(plain[0].seed, small[0].seed);
    }

    #[test]
    fn selection_out_of_range_names_the_range() {
        let t = tasks("");
        assert_eq!(select(&t, Some(&[1])).expect("ok")[0].index, 1);
        let err = select(&t, Some(&[0, 2])).expect_err("beyond").to_string();
        assert!(err.contains("task 2") && err.contains("0-1"), "{err}");
    }
}
