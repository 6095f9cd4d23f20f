//! `haff run` for `kind = "dsmc"` scenes: one DSMC run per restitution coefficient, each written
//! to `alpha_<alpha>.h5` (H5MD), with a printed summary and `summary.json`.
//!
//! The engine runs the scheme the scene names: the exact event-driven thinning of `haff_dsmc`
//! (default, no time step) or the stepped variant with the configured `time_step`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use haff_dsmc::{
    BathKind, Method, Observables, Outcome, Params, Scheme, Simulation, SineGeometry, Units,
    BLOCK_SIZE,
};
use haff_io::config::{BathDistribution, DsmcMethod, DsmcScene, SamplingGrid, Scene};
use haff_io::h5md::{H5mdWriter, ObservableWriter, RunInfo};
use haff_theory::{
    c_star, d_star, zeta_star, DStarForm, HaffCooling,
    CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES,
};
use serde_json::{json, Value};

use crate::output::SUMMARY_FILE;
use crate::progress::Progress;

/// Runs a DSMC scene and writes its output into `out_dir` (which exists and holds no earlier
/// run files).
pub fn run(scene: &Scene, dsmc: &DsmcScene, out_dir: &Path) -> Result<()> {
    let config = scene.source_path.display().to_string();
    let mut results = Vec::new();
    let batch_start = Instant::now();
    let batch_cpu = cpu_seconds();
    for (index, &alpha) in dsmc.alpha.0.iter().enumerate() {
        let result = run_alpha(scene, dsmc, out_dir, index, alpha)
            .with_context(|| format!("{config}: dsmc.alpha[{index}] = {alpha}"))?;
        print_summary(&result);
        results.push(result);
    }
    let summary = json!({
        "config": config,
        "title": scene.title,
        "seed": scene.seed,
        "dim": u32::from(dsmc.dim),
        "method": method_name(dsmc.method),
        "bath": bath_kind(dsmc.bath).name(),
        "scheme": match dsmc.stepped_time_step() {
            Some(time_step) => Scheme::Stepped { time_step }.name(),
            None => Scheme::Exact.name(),
        },
        "n_particles": dsmc.n_particles,
        "replicas": dsmc.replicas,
        "fit_from_tau": dsmc.fit_from_tau,
        "threads": rayon::current_num_threads(),
        "wall_seconds": batch_start.elapsed().as_secs_f64(),
        "cpu_seconds": cpu_seconds().zip(batch_cpu).map(|(b, a)| b - a),
        "results": results.iter().map(AlphaResult::to_json).collect::<Vec<_>>(),
    });
    let path = out_dir.join(SUMMARY_FILE);
    let text = serde_json::to_string_pretty(&summary).context("cannot format the summary")?;
    std::fs::write(&path, text + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    eprintln!(
        "haff: wrote {} and {} HDF5 file(s)",
        path.display(),
        results.len()
    );
    Ok(())
}

/// The numbers of one finished alpha.
struct AlphaResult {
    alpha: f64,
    file: PathBuf,
    dim: haff_theory::Dim,
    outcome: Outcome,
    fit_from_tau: f64,
    tau_end: f64,
    clipped_mass: f64,
    n_particles: usize,
    wall_seconds: f64,
    cpu_seconds: Option<f64>,
}

impl AlphaResult {
    fn theory(&self) -> [(DStarForm, f64); 3] {
        DStarForm::ALL.map(|f| (f, d_star(f, self.alpha, self.dim)))
    }

    fn deviation(&self) -> (f64, f64) {
        let theory = d_star(DStarForm::FirstSonine, self.alpha, self.dim);
        let e = &self.outcome.d_star;
        (
            100.0 * (e.value / theory - 1.0),
            (e.value - theory) / e.std_error,
        )
    }

    fn to_json(&self) -> Value {
        let e = &self.outcome.d_star;
        let (percent, sigmas) = self.deviation();
        let theory: serde_json::Map<String, Value> = self
            .theory()
            .iter()
            .map(|(f, v)| (f.name().to_string(), json!(v)))
            .collect();
        json!({
            "alpha": self.alpha,
            "file": self.file.file_name().map(|n| n.to_string_lossy().into_owned()),
            "d_star": e.value,
            "d_star_std_error": finite(e.std_error),
            "d_star_replicas": e.replicas,
            "theory": theory,
            "deviation_from_first_sonine_percent": percent,
            "deviation_from_first_sonine_std_errors": finite(sigmas),
            "fit_from_tau": self.fit_from_tau,
            "fit_to_tau": self.tau_end,
            "fit_points": self.outcome.fit_points,
            "clipped_mass": self.clipped_mass,
            "collisions": self.outcome.collisions,
            "tagged_collisions_per_particle": self.outcome.collisions as f64 / self.n_particles as f64,
            "wall_seconds": self.wall_seconds,
            "cpu_seconds": self.cpu_seconds,
            "collisions_per_second": self.outcome.collisions as f64 / self.wall_seconds,
        })
    }
}

/// JSON has no NaN: `null` instead.
fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

fn print_summary(r: &AlphaResult) {
    let e = &r.outcome.d_star;
    let (percent, sigmas) = r.deviation();
    println!(
        "alpha {:.4}: D* = {:.5} +- {:.5} ({} replicas; fit over tau in [{}, {:.4}], {} samples)",
        r.alpha,
        e.value,
        e.std_error,
        e.replicas.len(),
        r.fit_from_tau,
        r.tau_end,
        r.outcome.fit_points
    );
    let theory: Vec<String> = r
        .theory()
        .iter()
        .map(|(f, v)| format!("{} {v:.5}", f.name()))
        .collect();
    println!("  theory: {}", theory.join(", "));
    println!("  deviation from first Sonine: {percent:+.2}% = {sigmas:+.1} standard errors");
    if r.dim == haff_theory::Dim::Three && r.alpha == 1.0 {
        println!(
            "  elastic spheres: converged Chapman-Enskog D* = {CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES} \
             (deviation {:+.2}%)",
            100.0 * (e.value / CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES - 1.0)
        );
    }
    let cpu = r
        .cpu_seconds
        .map(|c| format!("{c:.1}"))
        .unwrap_or_else(|| "?".into());
    println!(
        "  clipped mass {:.3e}; {} collisions ({:.2} per tagged particle); wall {:.2} s, CPU {cpu} s",
        r.clipped_mass,
        r.outcome.collisions,
        r.outcome.collisions as f64 / r.n_particles as f64,
        r.wall_seconds
    );
    println!("  -> {}", r.file.display());
}

fn method_name(method: DsmcMethod) -> &'static str {
    match method {
        DsmcMethod::Msd => "msd",
        DsmcMethod::Sine => "sine",
    }
}

fn bath_kind(bath: BathDistribution) -> BathKind {
    match bath {
        BathDistribution::FirstSonine => BathKind::FirstSonine,
        BathDistribution::Maxwellian => BathKind::Maxwellian,
    }
}

/// End of the run in time and in `tau`.
pub(crate) fn run_end(dsmc: &DsmcScene, haff: &HaffCooling) -> Result<(f64, f64)> {
    match (dsmc.run.collisions_per_particle, dsmc.run.time) {
        (Some(tau), _) => Ok((haff.time(tau), tau)),
        (None, Some(t)) => Ok((t, haff.tau(t))),
        (None, None) => anyhow::bail!("dsmc.run: neither collisions_per_particle nor time"),
    }
}

/// The sampling times (time units), from `t = 0` to the end of the run. Every grid starts with
/// a sample at `t = 0`; the end of the run is always sampled.
pub(crate) fn sample_times(
    grid: SamplingGrid,
    haff: &HaffCooling,
    t_end: f64,
    tau_end: f64,
) -> Result<Vec<f64>> {
    let mut times = match grid {
        SamplingGrid::EveryTau(dtau) => {
            let m = (tau_end / dtau + 1e-9).floor() as usize;
            (0..=m)
                .map(|k| haff.time(k as f64 * dtau))
                .collect::<Vec<_>>()
        }
        SamplingGrid::EveryTime(dt) => {
            let m = (t_end / dt + 1e-9).floor() as usize;
            (0..=m).map(|k| k as f64 * dt).collect()
        }
        SamplingGrid::Log { points, first_time } => {
            let first = first_time.unwrap_or(0.01 * t_end);
            if first >= t_end {
                anyhow::bail!(
                    "dsmc.sampling.log_first_time = {first}: allowed: below the run length in time ({t_end})"
                );
            }
            let ratio = t_end / first;
            let mut v = vec![0.0];
            v.extend(
                (0..points).map(|j| first * ratio.powf(j as f64 / (points - 1).max(1) as f64)),
            );
            v
        }
    };
    times.retain(|&t| t <= t_end * (1.0 + 1e-12));
    if let Some(last) = times.last_mut() {
        if *last >= t_end * (1.0 - 1e-12) {
            *last = t_end;
        } else {
            times.push(t_end);
        }
    }
    times.dedup();
    Ok(times)
}

/// The scalar and vector observables of one file.
struct Writers {
    tau: ObservableWriter,
    temperature_bath: ObservableWriter,
    temperature: ObservableWriter,
    collisions: ObservableWriter,
    series: Vec<ObservableWriter>,
}

fn run_alpha(
    scene: &Scene,
    dsmc: &DsmcScene,
    out_dir: &Path,
    index: usize,
    alpha: f64,
) -> Result<AlphaResult> {
    let start = Instant::now();
    let cpu_start = cpu_seconds();
    let units = Units::new(dsmc.dim);
    let haff = units.haff(alpha);
    let (t_end, tau_end) = run_end(dsmc, &haff)?;
    let times = sample_times(dsmc.sampling.grid(), &haff, t_end, tau_end)?;
    let method = match dsmc.method {
        DsmcMethod::Msd => Method::Msd,
        DsmcMethod::Sine => {
            let sine = dsmc.sine.clone().unwrap_or_default();
            Method::Sine(SineGeometry {
                length_mfp: sine.length_mfp,
                layers: sine.layers,
                amplitude: sine.amplitude,
            })
        }
    };
    let n_samples = times.len();
    let params = Params {
        dim: dsmc.dim,
        alpha,
        bath: bath_kind(dsmc.bath),
        method,
        scheme: match dsmc.stepped_time_step() {
            Some(time_step) => Scheme::Stepped { time_step },
            None => Scheme::Exact,
        },
        n_particles: dsmc.n_particles,
        replicas: dsmc.replicas,
        sample_times: times,
        fit_from_tau: dsmc.fit_from_tau,
        seed: scene.seed,
        stream: index as u64,
        number_density: None,
    };
    let sim = Simulation::new(params)?;
    let clipped_mass = sim.bath().clipped_mass();

    let file = out_dir.join(format!("alpha_{alpha:.4}.h5"));
    let writer = H5mdWriter::create(
        &file,
        &RunInfo {
            author: scene.output.author_name(),
            creator_version: crate::CREATOR_VERSION,
            config_text: &scene.source_text,
            seed: scene.seed,
        },
    )?;
    write_parameters(&writer, &sim, dsmc, index, t_end, tau_end)?;
    let replicas = dsmc.replicas;
    let series = match method {
        Method::Msd => vec![
            writer.add_scalar_observable("msd/all", Some("reduced length^2 (E 36)"))?,
            writer.add_vector_observable(
                "msd/replicas",
                replicas,
                Some("reduced length^2 (E 36)"),
            )?,
        ],
        Method::Sine(g) => vec![
            writer.add_scalar_observable("sine/amplitude/all", Some("n0"))?,
            writer.add_vector_observable("sine/amplitude/replicas", replicas, Some("n0"))?,
            writer.add_scalar_observable("sine/cos/all", Some("n0"))?,
            writer.add_vector_observable("sine/cos/replicas", replicas, Some("n0"))?,
            writer.add_vector_observable("sine/profile", g.layers, Some("n0"))?,
        ],
    };
    let mut w = Writers {
        tau: writer.add_scalar_observable("tau", Some("collisions per particle (E 36)"))?,
        temperature_bath: writer.add_scalar_observable("temperature_bath", Some("T(0)"))?,
        temperature: writer.add_scalar_observable("temperature", Some("T(0)"))?,
        collisions: writer.add_scalar_observable(
            "tagged_collisions_per_particle",
            Some("collisions suffered per tagged particle"),
        )?,
        series,
    };

    let progress = Progress::new(&format!("dsmc alpha {alpha:.4}"), n_samples as u64);
    let outcome = sim.run(|s| -> Result<()> {
        let mut sample = writer.sample(s.index as i64, s.time);
        sample
            .scalar(&mut w.tau, s.tau)?
            .scalar(&mut w.temperature_bath, s.temperature_bath)?
            .scalar(&mut w.temperature, s.temperature)?
            .scalar(&mut w.collisions, s.tagged_collisions_per_particle)?;
        match s.observables {
            Observables::Msd { all, replicas } => {
                let [a, r] = &mut w.series[..] else {
                    unreachable!("two MSD series")
                };
                sample.scalar(a, all)?.observable(r, replicas)?;
            }
            Observables::Sine {
                amplitude,
                amplitude_replicas,
                cos,
                cos_replicas,
                profile,
            } => {
                let [a, ar, c, cr, p] = &mut w.series[..] else {
                    unreachable!("five sine series")
                };
                sample
                    .scalar(a, amplitude)?
                    .observable(ar, amplitude_replicas)?
                    .scalar(c, cos)?
                    .observable(cr, cos_replicas)?
                    .observable(p, profile)?;
            }
        }
        sample.flush()?;
        progress.advance(1);
        Ok(())
    })?;
    progress.finish();
    let e = &outcome.d_star;
    writer.set_parameter_f64("d_star", e.value)?;
    writer.set_parameter_f64("d_star_std_error", e.std_error)?;
    writer.set_parameter_i64("fit_points", outcome.fit_points as i64)?;
    writer.set_parameter_i64(
        "collisions",
        i64::try_from(outcome.collisions).unwrap_or(i64::MAX),
    )?;
    drop(w);
    writer.finish()?;
    Ok(AlphaResult {
        alpha,
        file,
        dim: dsmc.dim,
        outcome,
        fit_from_tau: dsmc.fit_from_tau,
        tau_end,
        clipped_mass,
        n_particles: dsmc.n_particles,
        wall_seconds: start.elapsed().as_secs_f64(),
        cpu_seconds: cpu_seconds().zip(cpu_start).map(|(b, a)| b - a),
    })
}

/// Everything a reader needs to interpret the file, in `/parameters`.
fn write_parameters(
    w: &H5mdWriter,
    sim: &Simulation,
    dsmc: &DsmcScene,
    index: usize,
    t_end: f64,
    tau_end: f64,
) -> Result<()> {
    let p = sim.params();
    let u = sim.units();
    w.set_parameter_str("kind", "dsmc")?;
    w.set_parameter_f64("alpha", p.alpha)?;
    w.set_parameter_i64("alpha_index", index as i64)?;
    w.set_parameter_i64("dim", i64::from(u32::from(p.dim)))?;
    w.set_parameter_str("method", p.method.name())?;
    w.set_parameter_str("bath", p.bath.name())?;
    w.set_parameter_str("scheme", p.scheme.name())?;
    w.set_parameter_i64("n_particles", p.n_particles as i64)?;
    w.set_parameter_i64("replicas", p.replicas as i64)?;
    w.set_parameter_i64("block_size", BLOCK_SIZE as i64)?;
    w.set_parameter_str(
        "rng",
        "xoshiro256++ per block, seeded by splitmix64 of (seed, alpha_index, block)",
    )?;
    if let Some(time_step) = dsmc.stepped_time_step() {
        w.set_parameter_f64("time_step", time_step)?;
        w.set_parameter_str(
            "time_step_unit",
            "initial mean free time lambda/sqrt(2 T(0)/m)",
        )?;
    }
    w.set_parameter_f64("number_density", u.number_density)?;
    w.set_parameter_f64("sigma", u.sigma)?;
    w.set_parameter_f64("mass", u.mass)?;
    w.set_parameter_f64("temperature0", u.temperature0)?;
    w.set_parameter_f64("mean_free_path", u.mean_free_path)?;
    w.set_parameter_f64("mean_free_time", u.mean_free_time)?;
    w.set_parameter_f64("nu0_initial", u.nu0_initial)?;
    w.set_parameter_f64("reduced_length_factor", u.length_factor)?;
    w.set_parameter_f64("c_star", c_star(p.alpha, p.dim))?;
    w.set_parameter_f64("bath_c_star", sim.bath().c_star())?;
    w.set_parameter_f64("zeta_star", zeta_star(p.alpha, p.dim))?;
    w.set_parameter_f64("clipped_mass", sim.bath().clipped_mass())?;
    w.set_parameter_f64("fit_from_tau", p.fit_from_tau)?;
    w.set_parameter_f64("run_tau", tau_end)?;
    w.set_parameter_f64("run_time", t_end)?;
    w.set_parameter_f64(
        "d_star_first_sonine",
        d_star(DStarForm::FirstSonine, p.alpha, p.dim),
    )?;
    if let (Method::Sine(g), Some((length, q, k))) = (p.method, sim.sine_wave()) {
        w.set_parameter_f64("sine_length_mfp", g.length_mfp)?;
        w.set_parameter_f64("sine_box_length", length)?;
        w.set_parameter_i64("sine_layers", g.layers as i64)?;
        w.set_parameter_f64("sine_amplitude", g.amplitude)?;
        w.set_parameter_f64("sine_wave_number", q)?;
        w.set_parameter_f64("sine_reduced_wave_number", k)?;
    }
    Ok(())
}

/// CPU time of this process (all threads) in seconds, from `/proc/self/stat` (utime + stime, in
/// clock ticks of 1/100 s, the Linux `USER_HZ`); `None` where that file is not readable.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) may contain spaces: fields are counted after its ')'.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // After ')': field 3 is at index 0, so utime (14) and stime (15) are at 11 and 12.
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}
