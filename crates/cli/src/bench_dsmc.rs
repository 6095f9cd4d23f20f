//! `haff bench dsmc`: collisions per second of the two DSMC engines on 1, 2, ... threads, for
//! disks and spheres, with the machine it ran on and the memory per particle.
//!
//! - `first_sonine`: tagged particles in the prescribed first-Sonine bath, the MSD method at
//!   alpha = 0.8 sampled every 0.1 in `tau` (the paper's Fig. 1 workload, see
//!   `haff_dsmc::bench::run_case`); a collision is one tagged particle's event.
//! - `hcs`: the gas itself (`bath = "hcs"`, `haff_dsmc::hcs_gas`), the same workload in 10
//!   gases (`haff_dsmc::bench::run_hcs_case`); a binary collision changes two particles, so both
//!   binary and particle collisions (2 per binary) per second are printed, with the candidate
//!   pairs tested per binary collision.
//!
//! The wall time includes the set-up. Results are bit-identical for every thread count, so the
//! collision counts of a row pair agree.
//!
//! `--scheme-error` prints instead the step error of the paper's time-stepped DSMC
//! (`scheme = "fixed_step"`) against its run time, next to the exact scheme, on the paper's
//! MSD scene for spheres (`configs/paper/fig2_msd_spheres.toml`: first-Sonine bath, 10 replicas,
//! sampling every 0.1 in `tau`, fit from `tau = 5`) at alpha = 0.5, shortened (see
//! [`run_scheme_error`]).

use anyhow::{Context, Result};
use haff_dsmc::bench::{run_case, run_hcs_case, run_scheme_case};
use haff_dsmc::Scheme;
use haff_theory::Dim;

/// Default number of tagged particles of a case (the paper's).
pub const DEFAULT_PARTICLES: usize = 250_000;
/// Default run length in `tau` (each tagged particle suffers about `2 tau` collisions).
pub const DEFAULT_TAU: f64 = 40.0;
/// Restitution coefficient of the benchmark cases.
pub const BENCH_ALPHA: f64 = 0.8;

/// Runs the cases of `bath` (`first_sonine`, `hcs` or `both`; d = 2 and 3, each thread count
/// of `threads`) with `n_particles` particles to `tau`, and prints the tables. `threads` empty
/// means `[1, 2]`.
pub fn run(n_particles: usize, tau: f64, threads: &[usize], bath: &str) -> Result<()> {
    if n_particles < 2 {
        anyhow::bail!("--particles: {n_particles} is not allowed; allowed: an integer >= 2");
    }
    if !(tau.is_finite() && tau > 0.0) {
        anyhow::bail!("--tau: {tau} is not allowed; allowed: a finite number > 0");
    }
    let (prescribed, gas) = match bath {
        "first_sonine" => (true, false),
        "hcs" => (false, true),
        "both" => (true, true),
        other => anyhow::bail!(
            "--bath: {other:?} is not allowed; allowed: \"first_sonine\", \"hcs\" or \"both\""
        ),
    };
    let threads: Vec<usize> = if threads.is_empty() {
        vec![1, 2]
    } else {
        threads.to_vec()
    };
    if threads.contains(&0) {
        anyhow::bail!("--threads: 0 is not allowed; allowed: integers >= 1");
    }
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the worker threads")
    };
    println!("haff bench dsmc: exact event-driven DSMC (no time step)");
    println!("machine: {}", crate::bench_cmd::machine_description());
    if prescribed {
        println!(
            "prescribed bath: MSD method, alpha = {BENCH_ALPHA}, first-Sonine bath, N = \
             {n_particles} tagged particles, tau = {tau} (~{:.0} collisions per tagged particle), \
             sampling every 0.1 tau; memory ~{} bytes per particle (3D, engine estimate)",
            2.0 * tau,
            haff_dsmc::estimated_peak_bytes(Dim::Three, 1_000_000, 10, 0, 0) / 1_000_000
        );
        println!(
            "{:>2} {:>7} {:>13} {:>9} {:>14} {:>14} {:>8}",
            "d", "threads", "collisions", "wall s", "collisions/s", "per thread", "speedup"
        );
        for dim in [Dim::Two, Dim::Three] {
            let mut single = None;
            for &n_threads in &threads {
                let r =
                    pool(n_threads)?.install(|| run_case(dim, n_particles, BENCH_ALPHA, tau))?;
                let base = *single.get_or_insert(r.collisions_per_s);
                println!(
                    "{:>2} {:>7} {:>13} {:>9.3} {:>14.4e} {:>14.4e} {:>7.2}x",
                    u32::from(dim),
                    n_threads,
                    r.collisions,
                    r.wall_s,
                    r.collisions_per_s,
                    r.collisions_per_s / n_threads as f64,
                    r.collisions_per_s / base
                );
            }
        }
    }
    if gas {
        println!(
            "gas (bath = \"hcs\"): MSD method, alpha = {BENCH_ALPHA}, N = {n_particles} gas \
             particles in 10 gases, tau = {tau} (~{:.0} collisions per particle), sampling every \
             0.1 tau; memory {} (2D) / {} (3D) bytes per particle",
            2.0 * tau,
            haff_dsmc::hcs_gas::bytes_per_particle(Dim::Two),
            haff_dsmc::hcs_gas::bytes_per_particle(Dim::Three)
        );
        println!(
            "{:>2} {:>7} {:>13} {:>9} {:>14} {:>14} {:>11} {:>8}",
            "d",
            "threads",
            "binary coll.",
            "wall s",
            "binary/s",
            "particle c./s",
            "cand./coll.",
            "speedup"
        );
        for dim in [Dim::Two, Dim::Three] {
            let mut single = None;
            for &n_threads in &threads {
                let r = pool(n_threads)?
                    .install(|| run_hcs_case(dim, n_particles, BENCH_ALPHA, tau))?;
                let base = *single.get_or_insert(r.collisions_per_s);
                println!(
                    "{:>2} {:>7} {:>13} {:>9.3} {:>14.4e} {:>14.4e} {:>11.3} {:>7.2}x",
                    u32::from(dim),
                    n_threads,
                    r.collisions,
                    r.wall_s,
                    r.collisions_per_s,
                    r.particle_collisions_per_s,
                    r.candidates as f64 / r.collisions.max(1) as f64,
                    r.collisions_per_s / base
                );
            }
        }
    }
    println!(
        "(speedup: collisions/s relative to the first thread count listed, same d and engine)"
    );
    Ok(())
}

/// Default tagged particles of the `--scheme-error` cases (the paper's).
pub const SCHEME_ERROR_PARTICLES: usize = 250_000;
/// Default run length of the `--scheme-error` cases, `tau` (the fixed step's cost grows as
/// `exp(zeta* tau)`: its steps are fixed in time while the mean free time grows).
pub const SCHEME_ERROR_TAU: f64 = 15.0;
/// Start of the `D*` fit of the `--scheme-error` cases, `tau` (the paper's transient).
pub const SCHEME_ERROR_FIT_FROM_TAU: f64 = 5.0;
/// Restitution coefficient of the `--scheme-error` cases.
pub const SCHEME_ERROR_ALPHA: f64 = 0.5;

/// `haff bench dsmc --scheme-error`: the exact scheme and the fixed step at each of `steps`
/// (initial mean free times) on the same scene (spheres, MSD, first-Sonine bath, alpha =
/// [`SCHEME_ERROR_ALPHA`], `n_particles` in 10 replicas, to `tau`, fit from
/// [`SCHEME_ERROR_FIT_FROM_TAU`]), each case an independent random stream, in a pool of
/// `threads` threads. Prints per case D*, its standard error (10 replicas), the deviation from
/// the exact scheme in combined standard errors, CPU and wall seconds, and collisions per CPU
/// second, and the standard error scaled to one CPU second (`s.e. sqrt(CPU s)`: the standard
/// error falls as `1/sqrt(N)` and the cost grows as `N`, so this compares the schemes' statistical
/// error at equal cost).
pub fn run_scheme_error(n_particles: usize, tau: f64, threads: usize, steps: &[f64]) -> Result<()> {
    if n_particles < 10 {
        anyhow::bail!("--particles: {n_particles} is not allowed; allowed: an integer >= 10");
    }
    if !(tau.is_finite() && tau > SCHEME_ERROR_FIT_FROM_TAU) {
        anyhow::bail!(
            "--tau: {tau} is not allowed; allowed: a finite number > {SCHEME_ERROR_FIT_FROM_TAU} \
             (the fit starts there)"
        );
    }
    if threads == 0 {
        anyhow::bail!("--threads: 0 is not allowed; allowed: an integer >= 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let alpha = SCHEME_ERROR_ALPHA;
    println!(
        "haff bench dsmc --scheme-error: step error of the paper's fixed-step DSMC against the \
         exact scheme"
    );
    println!("machine: {}", crate::bench_cmd::machine_description());
    println!(
        "scene: configs/paper/fig2_msd_spheres.toml at alpha = {alpha}: d = 3, MSD (E 38), \
         first-Sonine bath, N = {n_particles} tagged particles in 10 replicas, tau = {tau}, \
         sampling every 0.1 tau, D* fitted over tau >= {SCHEME_ERROR_FIT_FROM_TAU}; {threads} \
         thread(s); each case its own random stream"
    );
    println!(
        "time_step in initial mean free times lambda/sqrt(2 T(0)/m) (the paper's: 0.05); \
         dev = (D* - D*_exact) / combined s.e.; theory (E 31): D* = {:.5}",
        haff_theory::d_star_first_sonine(alpha, Dim::Three)
    );
    println!(
        "{:<22} {:>9} {:>9} {:>8} {:>10} {:>9} {:>9} {:>13} {:>14}",
        "scheme", "D*", "s.e.", "dev", "D*-exact", "CPU s", "wall s", "collisions", "collisions/s"
    );
    let mut cases = vec![Scheme::Exact];
    cases.extend(
        steps
            .iter()
            .map(|&time_step| Scheme::FixedStep { time_step }),
    );
    let mut exact: Option<(f64, f64)> = None;
    for (stream, &scheme) in cases.iter().enumerate() {
        let r = pool.install(|| {
            run_scheme_case(
                Dim::Three,
                n_particles,
                alpha,
                tau,
                SCHEME_ERROR_FIT_FROM_TAU,
                scheme,
                stream as u64,
            )
        })?;
        let se = r.std_error.unwrap_or(f64::NAN);
        let (dev, diff) = match exact {
            None => {
                exact = Some((r.d_star, se));
                ("-".to_string(), "-".to_string())
            }
            Some((d0, se0)) => (
                format!("{:+.1}", (r.d_star - d0) / (se * se + se0 * se0).sqrt()),
                format!("{:+.5}", r.d_star - d0),
            ),
        };
        let label = match scheme.time_step() {
            None => "exact".to_string(),
            Some(h) => format!("fixed_step dt={h}"),
        };
        let cpu = r.cpu_s.unwrap_or(f64::NAN);
        println!(
            "{:<22} {:>9.5} {:>9.5} {:>8} {:>10} {:>9.2} {:>9.2} {:>13} {:>14.4e} {:>11.5}",
            label,
            r.d_star,
            se,
            dev,
            diff,
            cpu,
            r.wall_s,
            r.collisions,
            r.collisions as f64 / cpu,
            se * cpu.sqrt()
        );
    }
    println!(
        "(collisions/s: tagged-particle collisions per CPU second, all threads; s.e.@1CPUs = \
         s.e. x sqrt(CPU s), the standard error of a run of one CPU second)"
    );
    Ok(())
}
