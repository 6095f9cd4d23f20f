//! `haff`: kinetic-theory tables, scene checks and runs for freely cooling granular gases.

mod bench_cmd;
mod bench_dsmc;
mod export;
mod intruder_cmd;
mod plan;
mod rough_cmd;
mod stress;
mod theory_cmd;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use haff_io::config::{check_output_writable, load_scene, Scene, SceneBody};
use haff_theory::Dim;

use haff_scene::{output, resources, CREATOR_VERSION};

#[derive(Parser)]
#[command(
    name = "haff",
    version = CREATOR_VERSION,
    about = "Simulate freely cooling granular gases and compare with kinetic theory",
    long_about = "haff: event-driven MD and DSMC of inelastic hard disks and spheres in the \
homogeneous cooling state, and the kinetic theory of their self-diffusion \
(Brey et al., Phys. Fluids 12, 876 (2000)). Units: sigma = m = T(0) = 1, k_B = 1."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print c*, a2, zeta*, the HCS cumulants and each form of D* per restitution coefficient.
    Theory {
        /// Dimension: 2 (disks) or 3 (spheres).
        #[arg(long)]
        dim: u32,
        /// Restitution coefficients in [0, 1]: a comma-separated list and/or ranges
        /// START:STOP:STEP (ends included), e.g. 0:1:0.1.
        #[arg(long, value_name = "LIST")]
        alpha: String,
        /// Packing fraction: adds the contact value g_e and the Enskog cooling rate.
        #[arg(long)]
        phi: Option<f64>,
        /// Also solve the Boltzmann-Lorentz equation numerically for the converged D* (first-Sonine
        /// bath; the bath of the prescribed-bath DSMC; a Sonine HCS bath): about a second per
        /// alpha and form.
        #[arg(long)]
        converged: bool,
        /// K_max of the converged Galerkin sequences, 2..16 (with --converged).
        #[arg(long, value_name = "K", default_value_t = theory_cmd::DEFAULT_TERMS, requires = "converged")]
        terms: usize,
        /// HCS cumulant approximation of the Sonine HCS bath (with --converged): van_noije_ernst,
        /// nonlinear_a2, linear_a2_a3 or nonlinear_a2_a3.
        #[arg(
            long,
            value_name = "NAME",
            default_value = "linear_a2_a3",
            requires = "converged"
        )]
        hcs_cumulants: String,
        /// An intruder against the gas instead of the gas's own self-diffusion:
        /// mass_ratio=M (m0/m, required), size_ratio=W (sigma0/sigma, default 1), alpha0=A
        /// (intruder-gas restitution, default alpha); its temperature ratio and D0 in the
        /// Maxwellian and first-Sonine approximations, and with --converged the Boltzmann-Lorentz
        /// solution for a Maxwellian and a first-Sonine gas (docs/kinetic_theory.md §8).
        #[arg(long, value_name = "KEY=VALUE,..", conflicts_with = "phi")]
        intruder: Option<String>,
        /// Rough particles: the tangential restitution in [-1, 1] (-1 smooth, +1 perfectly
        /// rough); the HCS temperature ratio T_rot/T_tr, cooling rate and first-Sonine D*
        /// (Maxwellian approximation, docs/kinetic_theory.md §9).
        #[arg(long, conflicts_with_all = ["phi", "intruder", "converged"], allow_negative_numbers = true)]
        beta: Option<f64>,
        /// Reduced moment of inertia 4 I/(m sigma^2) (with --beta): default 1/2 for disks, 2/5
        /// for spheres (uniform solids); at most 1 (disks) or 2/3 (spheres).
        #[arg(long, requires = "beta")]
        kappa: Option<f64>,
        /// Output format.
        #[arg(long, value_enum, default_value = "table")]
        format: theory_cmd::Format,
    },
    /// Validate scene configs completely, without running them.
    Check {
        /// Scene config files (TOML).
        #[arg(required = true)]
        configs: Vec<PathBuf>,
    },
    /// Run a scene and write its HDF5 (H5MD) output.
    Run {
        /// Scene config file (TOML).
        config: PathBuf,
        /// Output directory (overrides [output] dir).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Replace the output files of an earlier run in the output directory.
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// Continue an earlier run in the output directory: skip the tasks its manifest
        /// records as completed (files verified by checksum), resume tasks from their
        /// checkpoints, run the rest.
        #[arg(long)]
        resume: bool,
        /// Run only these tasks: indices into the task list `haff plan CONFIG` prints, as a
        /// comma-separated list of indices and ranges (e.g. `0-9,15`).
        #[arg(long, value_name = "SPEC")]
        tasks: Option<String>,
    },
    /// List a scene's tasks with their state in the output directory's manifest; with
    /// --slurm, write an sbatch job-array script over the tasks still missing.
    Plan {
        /// Scene config file (TOML).
        config: PathBuf,
        /// Output directory (overrides [output] dir).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write an sbatch array script whose elements run the missing tasks
        /// (`haff run CONFIG --out DIR --resume --tasks SPEC`).
        #[arg(long)]
        slurm: bool,
        /// Tasks each array element runs, one after the other.
        #[arg(long, value_name = "K", default_value_t = 1, requires = "slurm")]
        tasks_per_job: usize,
        /// CPUs per array element (sbatch --cpus-per-task), also its `haff run --threads`.
        #[arg(long, value_name = "N", default_value_t = 1, requires = "slurm")]
        cpus_per_task: usize,
        /// Where to write the script (default: DIR/slurm/haff-array.sbatch).
        #[arg(long, value_name = "FILE", requires = "slurm")]
        script: Option<PathBuf>,
        /// An extra `#SBATCH` option, e.g. "--time=02:00:00" or "--partition=long";
        /// repeatable.
        #[arg(
            long,
            value_name = "OPTION",
            requires = "slurm",
            allow_hyphen_values = true
        )]
        sbatch_option: Vec<String>,
    },
    /// Run the engines on stiff and extreme cases and check their invariants: each case
    /// ends in one named outcome; exits non-zero if an invariant or requirement fails.
    Stress {
        /// The short matrix (a few minutes; the one CI runs).
        #[arg(long)]
        quick: bool,
        /// Only the cases whose name contains this text.
        #[arg(long, value_name = "TEXT")]
        cases: Option<String>,
        /// Also write the report as JSON to this file.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Measure engine throughput on this machine (collisions/s, memory per particle).
    Bench {
        #[command(subcommand)]
        engine: BenchEngine,
    },
    /// Write the frames of an MD trajectory file as extended XYZ or a LAMMPS text dump (for
    /// OVITO, VMD and other viewers; reduced units, every number exact).
    Export {
        /// The H5MD file of an MD trajectory (written with an [output.trajectory] table).
        file: PathBuf,
        /// `xyz` (extended XYZ) or `lammps-dump`.
        #[arg(long)]
        format: String,
        /// Output file (default: standard output); an existing file is not replaced.
        #[arg(short, long, value_name = "FILE")]
        output: Option<PathBuf>,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Subcommand)]
enum BenchEngine {
    /// Event-driven MD, one core: d, phi, N, alpha sweep.
    Md {
        /// Dimensions, comma separated.
        #[arg(long, default_value = "2,3")]
        dim: String,
        /// Packing fractions, comma separated.
        #[arg(long, default_value = "5e-4,0.01,0.1,0.3")]
        phi: String,
        /// Particle numbers, comma separated.
        #[arg(long, default_value = "10000,100000")]
        n: String,
        /// Restitution coefficients, comma separated.
        #[arg(long, default_value = "1,0.9")]
        alpha: String,
        /// Collisions per particle (2 x binary collisions / N, each collision counts for both
        /// partners) timed in each case.
        #[arg(long, default_value_t = 40.0)]
        collisions_per_particle: f64,
        /// Cell side override (sigma); default: the engine's rule.
        #[arg(long)]
        cell_side: Option<f64>,
        /// TC model's contact duration (real time units sigma sqrt(m/T(0)); 0 = off).
        #[arg(long, default_value_t = 0.0)]
        tc: f64,
        /// Elastic threshold (real velocity units sqrt(T(0)/m); 0 = off).
        #[arg(long, default_value_t = 0.0)]
        elastic_threshold: f64,
        /// Elastic warm-up before timing, collisions per particle (2 x binary collisions / N).
        #[arg(long, default_value_t = haff_md::bench::WARMUP_COLLISIONS_PER_PARTICLE)]
        warmup: f64,
        /// Named case lists instead of the d x phi x N x alpha grid, comma separated:
        /// `dilute` (disks phi = 5e-4 N = 6400, spheres phi = 5e-4 N = 1e4), `dense` (spheres
        /// phi = 0.3, 0.45, 0.49 and disks 0.3, 0.6, 0.7 at N = 3e4, with the order parameter
        /// of the timed state), `large` (phi = 0.1, N = 1e4 and 1e6, d = 2 and 3, with the rate
        /// ratio), `huge` (disks phi = 0.1, N = 1e7), `all` (dilute, dense, large).
        #[arg(long, conflicts_with_all = ["dim", "phi", "n", "alpha", "collisions_per_particle", "warmup"])]
        suite: Option<String>,
        /// Event queue: `fast` (the engine's default), `block` or `heap`.
        #[arg(long, default_value = "fast")]
        queue: String,
    },
    /// DSMC tagged particles, on 1 and 2 threads, d = 2 and 3; or (`--scheme-error`) the step
    /// error of the paper's fixed-step DSMC against the exact scheme.
    Dsmc {
        /// Tagged particles per case (default 250000).
        #[arg(long)]
        particles: Option<usize>,
        /// Run length in tau (default 40; 15 with --scheme-error).
        #[arg(long)]
        tau: Option<f64>,
        /// Thread counts, comma separated (default 1,2; with --scheme-error one count, default
        /// 2).
        #[arg(long)]
        threads: Option<String>,
        /// Instead of the throughput: D*, its standard error, the deviation from the exact
        /// scheme, CPU seconds and collisions per second of the exact scheme and the fixed step
        /// (`scheme = "fixed_step"`) at each of --steps, spheres, MSD, alpha = 0.5.
        #[arg(long)]
        scheme_error: bool,
        /// Fixed steps of --scheme-error, initial mean free times, comma separated.
        #[arg(long, default_value = "0.2,0.1,0.05,0.025", requires = "scheme_error")]
        steps: String,
        /// Which engines: `first_sonine` (tagged particles in the prescribed bath), `hcs`
        /// (the gas itself, `bath = "hcs"`) or `both`.
        #[arg(long, default_value = "both")]
        bath: String,
    },
}

fn main() -> ExitCode {
    // Output piped into `head` and the like: end quietly on a closed pipe, as Unix tools do,
    // instead of panicking in println!.
    // SAFETY: setting a signal disposition to its default at the start of main, before any
    // thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("haff: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(command: Command) -> Result<()> {
    match command {
        Command::Theory {
            dim,
            alpha,
            phi,
            converged,
            terms,
            hcs_cumulants,
            intruder,
            beta,
            kappa,
            format,
        } => {
            let alpha = theory_cmd::parse_alpha_list(&alpha)?;
            if let Some(beta) = beta {
                print!("{}", rough_cmd::rough(dim, &alpha, beta, kappa, format)?);
                return Ok(());
            }
            if let Some(intruder) = intruder {
                let spec = intruder_cmd::parse_intruder(&intruder)?;
                let converged_terms = converged.then_some(terms);
                print!(
                    "{}",
                    intruder_cmd::intruder(dim, &alpha, &spec, converged_terms, format)?
                );
                return Ok(());
            }
            let converged = if converged {
                Some(theory_cmd::ConvergedOptions {
                    terms,
                    hcs_cumulants: theory_cmd::parse_cumulants(&hcs_cumulants)?,
                })
            } else {
                None
            };
            print!(
                "{}",
                theory_cmd::theory(dim, &alpha, phi, converged, format)?
            );
            Ok(())
        }
        Command::Check { configs } => check(&configs),
        Command::Export {
            file,
            format,
            output,
            force,
        } => export::run(&export::ExportArgs {
            file,
            format: export::ExportFormat::parse(&format)?,
            output,
            force,
        }),
        Command::Run {
            config,
            out,
            threads,
            force,
            resume,
            tasks,
        } => {
            let options = haff_scene::RunOptions {
                resume,
                tasks: tasks.as_deref().map(parse_task_spec).transpose()?,
                checkpoint_every: None,
            };
            run(&config, out.as_deref(), threads, force, &options)
        }
        Command::Plan {
            config,
            out,
            slurm,
            tasks_per_job,
            cpus_per_task,
            script,
            sbatch_option,
        } => plan::run(&plan::PlanArgs {
            config,
            out,
            slurm,
            tasks_per_job,
            cpus_per_task,
            script,
            sbatch_options: sbatch_option,
        }),
        Command::Stress { quick, cases, json } => stress::run(&stress::StressArgs {
            quick,
            filter: cases,
            json,
        }),
        Command::Bench { engine } => match engine {
            BenchEngine::Md {
                dim,
                phi,
                n,
                alpha,
                collisions_per_particle,
                cell_side,
                tc,
                elastic_threshold,
                warmup,
                suite,
                queue,
            } => {
                let dims = parse_list::<u32>("--dim", &dim)?
                    .into_iter()
                    .map(|d| Dim::new(d).map_err(|e| anyhow::anyhow!("--dim: {e}")))
                    .collect::<Result<Vec<_>>>()?;
                if !(warmup.is_finite() && warmup >= 0.0) {
                    anyhow::bail!("--warmup: {warmup}; allowed: a number >= 0");
                }
                if !(collisions_per_particle.is_finite() && collisions_per_particle > 0.0) {
                    anyhow::bail!("--collisions-per-particle: {collisions_per_particle}; allowed: a number > 0");
                }
                let cases = match suite {
                    Some(names) => bench_cmd::suite_cases(&names)?,
                    None => bench_cmd::grid_cases(
                        &dims,
                        &parse_list("--phi", &phi)?,
                        &parse_list("--n", &n)?,
                        &parse_list("--alpha", &alpha)?,
                        collisions_per_particle,
                        warmup,
                    ),
                };
                let queue = match queue.as_str() {
                    "fast" => haff_md::bench::QueueKind::Fast,
                    "block" => haff_md::bench::QueueKind::Block,
                    "heap" => haff_md::bench::QueueKind::Heap,
                    other => {
                        anyhow::bail!("--queue: {other:?}; allowed: fast, block, heap")
                    }
                };
                bench_cmd::bench_md(&bench_cmd::MdBenchArgs {
                    cases,
                    queue,
                    cell_side,
                    tc,
                    elastic_threshold,
                })
            }
            BenchEngine::Dsmc {
                particles,
                tau,
                threads,
                bath,
                scheme_error,
                steps,
            } => {
                if scheme_error {
                    let threads = parse_list("--threads", threads.as_deref().unwrap_or("2"))?;
                    let [threads] = threads[..] else {
                        anyhow::bail!(
                            "--threads: {threads:?} is not allowed with --scheme-error; allowed: \
                             one thread count"
                        );
                    };
                    let steps: Vec<f64> = parse_list("--steps", &steps)?;
                    bench_dsmc::run_scheme_error(
                        particles.unwrap_or(bench_dsmc::SCHEME_ERROR_PARTICLES),
                        tau.unwrap_or(bench_dsmc::SCHEME_ERROR_TAU),
                        threads,
                        &steps,
                    )
                } else {
                    bench_dsmc::run(
                        particles.unwrap_or(bench_dsmc::DEFAULT_PARTICLES),
                        tau.unwrap_or(bench_dsmc::DEFAULT_TAU),
                        &parse_list("--threads", threads.as_deref().unwrap_or("1,2"))?,
                        &bath,
                    )
                }
            }
        },
    }
}

/// Parses `--tasks SPEC`: comma-separated task indices and inclusive ranges `a-b`, sorted and
/// without repeats.
fn parse_task_spec(spec: &str) -> Result<Vec<usize>> {
    let mut tasks = Vec::new();
    for part in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let bad = || {
            anyhow::anyhow!(
                "--tasks: {part:?} in {spec:?}; allowed: task indices and ranges a-b (a <= b), \
                 comma separated, as `haff plan CONFIG` lists them"
            )
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (usize, usize) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if a > b {
                    return Err(bad());
                }
                check_task_index(b)?;
                tasks.extend(a..=b);
            }
            None => {
                let index = part.parse().map_err(|_| bad())?;
                check_task_index(index)?;
                tasks.push(index);
            }
        }
    }
    if tasks.is_empty() {
        anyhow::bail!("--tasks: {spec:?} names no task; allowed: indices and ranges a-b");
    }
    tasks.sort_unstable();
    tasks.dedup();
    Ok(tasks)
}

/// An index no scene's task list reaches (a scene has at most
/// [`haff_scene::resources::MAX_FILES_PER_SCENE`] tasks) is refused before a range is
/// expanded: `0-100000000000` would otherwise allocate the whole range.
fn check_task_index(index: usize) -> Result<()> {
    let most = haff_scene::resources::MAX_FILES_PER_SCENE;
    if index as u64 >= most {
        anyhow::bail!(
            "--tasks: task {index} does not exist; allowed: indices below {most} (a scene has \
             at most {most} tasks; `haff plan CONFIG` lists them)"
        );
    }
    Ok(())
}

/// Parses a comma-separated list, naming the option on error.
fn parse_list<T: std::str::FromStr>(option: &str, text: &str) -> Result<Vec<T>> {
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<T>()
                .map_err(|_| anyhow::anyhow!("{option}: {s:?} is not a valid value"))
        })
        .collect()
}

/// Loads a scene and checks its output location and its resources on this machine with
/// `threads` worker threads (`None`: the default pool); the error names the file and every
/// problem, and nothing is written.
fn load_checked(
    config: &Path,
    out: Option<&Path>,
    threads: Option<usize>,
) -> Result<(Scene, PathBuf)> {
    let scene = load_scene(config)?;
    // How the file was read (version 1 keys translated to their version 2 meaning).
    for note in &scene.notes {
        eprintln!("haff: {}: note: {note}", config.display());
    }
    let dir = scene.output_dir(out);
    let mut problems = Vec::new();
    if let Err(v) = check_output_writable(&dir) {
        problems.push(v);
    }
    match haff_scene::check_points(&scene, resources::Machine::this(threads)) {
        Ok(report) => {
            if let Some(note) = report.memory_note() {
                eprintln!("haff: warning: {}: {note}", config.display());
            }
        }
        Err(violations) => problems.extend(violations),
    }
    if !problems.is_empty() {
        return Err(haff_io::config::ConfigError::Invalid {
            path: config.to_path_buf(),
            violations: problems,
        }
        .into());
    }
    Ok((scene, dir))
}

fn check(configs: &[PathBuf]) -> Result<()> {
    let mut failures = 0usize;
    for config in configs {
        match load_checked(config, None, None) {
            Ok((scene, dir)) => {
                // The estimates load_checked accepted, recomputed for the user to see.
                let report = match haff_scene::check_points(&scene, resources::Machine::this(None))
                {
                    Ok(report) => report,
                    Err(violations) => {
                        let err = haff_io::config::ConfigError::Invalid {
                            path: config.clone(),
                            violations,
                        };
                        eprintln!("haff: error: {err}");
                        failures += 1;
                        continue;
                    }
                };
                println!("{}: ok: {}", config.display(), describe(&scene));
                println!("  output: {}", dir.display());
                println!("  {}", report.summary());
                if output::holds_run_files(&dir, &point_names(&scene)) {
                    println!(
                        "  note: {} already holds run files; `haff run` will refuse to replace them without --force",
                        dir.display()
                    );
                }
            }
            Err(err) => {
                eprintln!("haff: error: {err:#}");
                failures += 1;
            }
        }
    }
    if failures > 0 {
        anyhow::bail!("{failures} of {} config(s) invalid", configs.len());
    }
    Ok(())
}

/// A one-line summary of a scene.
fn describe(scene: &Scene) -> String {
    if scene.sweep.is_some() {
        let points = scene.points();
        let tasks = haff_scene::tasks::task_list(scene).map_or(0, |t| t.len());
        let names: Vec<&str> = points.iter().take(4).map(|p| p.name.as_str()).collect();
        return format!(
            "{} sweep: {} points ({}{}), {tasks} tasks, seed {}",
            scene.kind().name(),
            points.len(),
            names.join(", "),
            if points.len() > 4 { ", ..." } else { "" },
            scene.seed
        );
    }
    match &scene.body {
        SceneBody::Md(md) => format!(
            "md scene: d = {}, N = {}, packing fraction {}, alpha {:?}, {} trajectories per alpha, seed {}",
            u32::from(md.dim),
            md.n_particles,
            md.packing_fraction,
            md.alpha.0,
            md.trajectories,
            scene.seed
        ),
        SceneBody::Dsmc(dsmc) => format!(
            "dsmc scene: method {:?}, d = {}, N = {}, alpha {:?}, {} replicas, seed {}",
            dsmc.method,
            u32::from(dsmc.dim),
            dsmc.n_particles,
            dsmc.alpha.0,
            dsmc.replicas,
            scene.seed
        ),
    }
}

fn run(
    config: &Path,
    out: Option<&Path>,
    threads: Option<usize>,
    force: bool,
    options: &haff_scene::RunOptions,
) -> Result<()> {
    let (scene, dir) = load_checked(config, out, threads)?;
    if threads == Some(0) {
        anyhow::bail!("--threads: 0 is not allowed; allowed: an integer >= 1");
    }
    let pool = {
        let mut builder = rayon_pool_builder();
        if let Some(n) = threads {
            builder = builder.num_threads(n);
        }
        builder.build().context("cannot start the worker threads")?
    };
    output::prepare_dir(&dir, force, options.resume, &point_names(&scene))?;
    eprintln!("haff: {}: {}", config.display(), describe(&scene));
    eprintln!(
        "haff: writing to {} with {} thread(s)",
        dir.display(),
        pool.current_num_threads()
    );
    pool.install(|| haff_scene::run_scene(&scene, &dir, options))?;
    Ok(())
}

/// The folders (relative to the output directory) of a scene's sweep points; empty for a
/// scene without a sweep (its files are in the output directory itself).
fn point_names(scene: &haff_io::config::Scene) -> Vec<String> {
    scene.points().into_iter().map(|p| p.name).collect()
}

fn rayon_pool_builder() -> rayon::ThreadPoolBuilder {
    rayon::ThreadPoolBuilder::new()
}
