//! Helpers of the synthetic-data tests: a seeded RNG and Gaussian noise.
#![allow(dead_code)]

use haff_analysis::slope::Ensemble;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A seeded RNG.
pub fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// A standard normal variate (Box-Muller).
pub fn gauss<R: Rng>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// An ensemble of `members` with a unit clock `c = t` on `samples + 1` samples over
/// `t in [0, t_end]`, whose local slope per sample interval is `s(t_mid) + sigma xi`
/// (independent noise of known standard deviation `sigma` per interval).
pub fn slope_ensemble(
    members: usize,
    samples: usize,
    t_end: f64,
    sigma: f64,
    s: impl Fn(f64) -> f64,
    seed: u64,
) -> Ensemble {
    let mut r = rng(seed);
    let dt = t_end / samples as f64;
    let t: Vec<f64> = (0..=samples).map(|i| i as f64 * dt).collect();
    let mut y = Vec::new();
    for _ in 0..members {
        let mut acc = 0.0;
        let mut v = vec![0.0];
        for i in 0..samples {
            let mid = 0.5 * (t[i] + t[i + 1]);
            acc += (s(mid) + sigma * gauss(&mut r)) * dt;
            v.push(acc);
        }
        y.push(v);
    }
    Ensemble {
        tau: t.clone(),
        t_nu0: t.clone(),
        y,
        clock: vec![t; members],
    }
}

/// A synthetic MD run file as `haff run` writes it (one trajectory), with a known answer:
/// Haff's law (E 9) with the first-Sonine, Enskog zeta* (E 14), `T(tau) = exp(-2 zeta* tau)` on
/// a grid equal in tau (E 36) and the exact Haff times `t(tau)`, optionally with a random walk
/// in ln T and a later slow-down of the cooling; an MSD growing at `D* = (E 31)` times the
/// Enskog D0_E of (E 46) at the member's own T (trapezoid in sqrt T), with relative noise.
#[derive(Clone, Debug)]
pub struct SynthMd {
    /// Restitution coefficient.
    pub alpha: f64,
    /// Packing fraction (disks).
    pub packing_fraction: f64,
    /// Trajectory index.
    pub trajectory: i64,
    /// RNG seed of the noise (also the file's trajectory_seed).
    pub seed: u64,
    /// Intervals of the sample grid.
    pub samples: usize,
    /// Last tau.
    pub tau_end: f64,
    /// Standard deviation of each step of the random walk of ln T.
    pub ln_t_walk: f64,
    /// Relative noise of each MSD increment.
    pub msd_noise: f64,
    /// From tau_c on, the cooling rate is reduced by the fraction s: `(tau_c, s)`.
    pub slow_down: Option<(f64, f64)>,
    /// From this tau on, the density rms grows above ideal by 0.2 per unit tau.
    pub cluster_from_tau: Option<f64>,
    /// Write observables/ln_temperature.
    pub ln_temperature: bool,
    /// Write observables/tau (the exact (E 36) of the grid when the walk and slow-down are off;
    /// otherwise the trapezoid of the writer).
    pub tau: bool,
    /// Write observables/homogeneity/*.
    pub homogeneity: bool,
    /// Attributes of /parameters to leave out.
    pub omit: Vec<&'static str>,
    /// /parameters@outcome and outcome_message.
    pub outcome: Option<(&'static str, Option<&'static str>)>,
    /// Keep only the first samples (a run that stopped).
    pub keep: Option<usize>,
    /// A `/vacf` to write (the Green–Kubo contract's layout), if any.
    pub vacf: Option<SynthVacf>,
}

impl SynthMd {
    /// Haff's law at alpha, 2D, phi = 0.01, 400 intervals to tau = 20, noise-free T, 5 % MSD noise.
    pub fn new(alpha: f64, trajectory: i64) -> Self {
        Self {
            alpha,
            packing_fraction: 0.01,
            trajectory,
            seed: 1000 + trajectory as u64,
            samples: 400,
            tau_end: 20.0,
            ln_t_walk: 0.0,
            msd_noise: 0.05,
            slow_down: None,
            cluster_from_tau: None,
            ln_temperature: true,
            tau: true,
            homogeneity: false,
            omit: Vec::new(),
            outcome: Some(("completed", None)),
            keep: None,
            vacf: None,
        }
    }

    /// The scene's number density, contact value, and nu0 (E 35) at T = 1.
    pub fn scene(&self) -> (f64, f64, f64) {
        let dim = haff_theory::Dim::Two;
        let n = dim.number_density(self.packing_fraction, 1.0);
        (
            n,
            dim.contact_value(self.packing_fraction),
            haff_theory::nu0(n, 1.0, 1.0, 1.0, dim),
        )
    }

    /// (time, ln T, tau, msd) per sample.
    pub fn series(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        use haff_theory::{d_star_first_sonine, reduced_slope_normalisation, zeta_star, Dim};
        let dim = Dim::Two;
        let (n, g_e, nu_unit) = self.scene();
        let haff = haff_theory::HaffCooling::new(self.alpha, dim, n, 1.0, 1.0, 1.0, g_e);
        let zs = zeta_star(self.alpha, dim);
        let mut r = rng(self.seed);
        let grid: Vec<f64> = (0..=self.samples)
            .map(|i| self.tau_end * i as f64 / self.samples as f64)
            .collect();
        let time: Vec<f64> = grid.iter().map(|&t| haff.time(t)).collect();
        let mut walk = 0.0;
        let ln_t: Vec<f64> = grid
            .iter()
            .enumerate()
            .map(|(i, &ta)| {
                if i > 0 {
                    walk += self.ln_t_walk * gauss(&mut r);
                }
                let slow = match self.slow_down {
                    Some((tc, s)) if ta > tc => 2.0 * zs * s * (ta - tc),
                    _ => 0.0,
                };
                -2.0 * zs * ta + walk + slow
            })
            .collect();
        let exact = self.ln_t_walk == 0.0 && self.slow_down.is_none();
        let tau: Vec<f64> = if exact {
            grid.clone()
        } else {
            let mut acc = 0.0;
            (0..grid.len())
                .map(|i| {
                    if i > 0 {
                        // As the MD writer records tau (E 36).
                        acc += 0.5
                            * g_e
                            * nu_unit
                            * haff_theory::sqrt_temperature_integral(
                                time[i - 1],
                                ln_t[i - 1],
                                time[i],
                                ln_t[i],
                            );
                    }
                    acc
                })
                .collect()
        };
        let d_star = d_star_first_sonine(self.alpha, dim);
        let unit = reduced_slope_normalisation(n, 1.0, 1.0, 1.0, dim, g_e);
        let mut msd = vec![0.0];
        for i in 1..grid.len() {
            let inc = d_star
                * unit
                * haff_theory::sqrt_temperature_integral(
                    time[i - 1],
                    ln_t[i - 1],
                    time[i],
                    ln_t[i],
                );
            msd.push(msd[i - 1] + inc * (1.0 + self.msd_noise * gauss(&mut r)));
        }
        (time, ln_t, tau, msd)
    }

    /// Writes the file into `dir` and returns its path.
    pub fn write(&self, dir: &std::path::Path) -> std::path::PathBuf {
        use haff_io::h5md::{H5mdWriter, RunInfo};
        let path = dir.join(format!(
            "alpha_{:.4}_traj_{:03}.h5",
            self.alpha, self.trajectory
        ));
        let (n_density, g_e, nu_unit) = self.scene();
        let (time, ln_t, tau, msd) = self.series();
        let keep = self.keep.unwrap_or(time.len()).min(time.len());
        let w = H5mdWriter::create(
            &path,
            &RunInfo {
                author: "test",
                creator_version: "test",
                config_text: "",
                seed: self.seed,
            },
        )
        .expect("create");
        let omit = |name: &str| self.omit.contains(&name);
        for (name, v) in [
            ("dim", 2),
            ("n_particles", 1000),
            ("trajectory", self.trajectory),
        ] {
            if !omit(name) {
                w.set_parameter_i64(name, v).expect("parameter");
            }
        }
        for (name, v) in [
            ("packing_fraction", self.packing_fraction),
            ("number_density", n_density),
            ("alpha", self.alpha),
            ("contact_value", g_e),
            ("nu0_initial", nu_unit),
            ("equilibration_collisions_per_particle", 5.0),
        ] {
            if !omit(name) {
                w.set_parameter_f64(name, v).expect("parameter");
            }
        }
        let seed = self.seed.to_string();
        let mut strings = vec![("kind", "md"), ("trajectory_seed", seed.as_str())];
        if let Some((o, m)) = self.outcome {
            strings.push(("outcome", o));
            if let Some(m) = m {
                strings.push(("outcome_message", m));
            }
        }
        for (name, v) in strings {
            if !omit(name) {
                w.set_parameter_str(name, v).expect("parameter");
            }
        }
        let mut t_obs = w
            .add_scalar_observable("temperature", Some("T(0)"))
            .unwrap();
        let mut l_obs = self.ln_temperature.then(|| {
            w.add_scalar_observable("ln_temperature", Some("1"))
                .unwrap()
        });
        let mut tau_obs = self
            .tau
            .then(|| w.add_scalar_observable("tau", Some("1")).unwrap());
        let mut m_obs = w.add_scalar_observable("msd", Some("sigma^2")).unwrap();
        let mut h_obs = self.homogeneity.then(|| {
            [
                "homogeneity/density_rms",
                "homogeneity/density_rms_ideal",
                "homogeneity/flow_energy_ratio",
                "homogeneity/flow_energy_ratio_ideal",
            ]
            .map(|n| w.add_scalar_observable(n, Some("1")).unwrap())
        });
        let mut r = rng(self.seed ^ 0x5eed);
        for i in 0..keep {
            let step = 100 * i as i64;
            t_obs.append_scalar(step, time[i], ln_t[i].exp()).unwrap();
            if let Some(o) = l_obs.as_mut() {
                o.append_scalar(step, time[i], ln_t[i]).unwrap();
            }
            if let Some(o) = tau_obs.as_mut() {
                o.append_scalar(step, time[i], tau[i]).unwrap();
            }
            m_obs.append_scalar(step, time[i], msd[i]).unwrap();
            if let Some([d, di, f, fi]) = h_obs.as_mut() {
                let cluster = match self.cluster_from_tau {
                    Some(c) if tau[i] > c => 0.2 * (tau[i] - c),
                    _ => 0.0,
                };
                d.append_scalar(step, time[i], 0.1 * (1.0 + cluster + 0.05 * gauss(&mut r)))
                    .unwrap();
                di.append_scalar(step, time[i], 0.1).unwrap();
                f.append_scalar(step, time[i], 0.01 * (1.0 + 0.05 * gauss(&mut r)))
                    .unwrap();
                fi.append_scalar(step, time[i], 0.01).unwrap();
            }
        }
        drop((t_obs, l_obs, tau_obs, m_obs, h_obs));
        if let Some(v) = &self.vacf {
            v.write(&w, 100 * (keep as i64 - 1), time[keep - 1]);
        }
        w.finish().expect("finish");
        path
    }
}

/// A `/vacf` in the layout of the Green–Kubo contract (docs/physics.md, Green–Kubo form of
/// (E 38); `haff_analysis::vacf`): written with `add_vector_series("vacf", ...)` and the
/// `vacf_*` parameters, one row, unit-major.
#[derive(Clone, Debug)]
pub struct SynthVacf {
    /// vacf_window_tau.
    pub window_tau: f64,
    /// vacf_origins_every_tau.
    pub origins_every_tau: f64,
    /// vacf_from_tau.
    pub from_tau: f64,
    /// vacf_unit.
    pub unit: &'static str,
    /// The units' sums.
    pub units: Vec<haff_analysis::vacf::VacfUnit>,
    /// Elements (`value`, `lag_tau`, `origins`) or attributes (`vacf_*`) to leave out.
    pub omit: Vec<&'static str>,
    /// vacf_lags to write instead of the true one (a malformed file).
    pub lags_attr: Option<i64>,
}

impl SynthVacf {
    /// Writes it into `w` (one row at `step`, `time`).
    pub fn write(&self, w: &haff_io::h5md::H5mdWriter, step: i64, time: f64) {
        let lags = self.units[0].value.len();
        let omit = |n: &str| self.omit.contains(&n);
        let flat = |f: &dyn Fn(&haff_analysis::vacf::VacfUnit) -> &Vec<f64>| -> Vec<f64> {
            self.units
                .iter()
                .flat_map(|u| f(u).iter().copied())
                .collect()
        };
        let width = self.units.len() * lags;
        for (name, row, what) in [
            (
                "value",
                flat(&|u| &u.value),
                "sum over origins of mean w(tau0+s).w(tau0)",
            ),
            (
                "lag_tau",
                flat(&|u| &u.lag_tau),
                "sum over origins of the lag, tau",
            ),
            (
                "origins",
                flat(&|u| &u.origins),
                "origins that reached the lag",
            ),
        ] {
            if !omit(name) {
                let mut o = w
                    .add_vector_series("vacf", name, width, Some(what))
                    .unwrap();
                o.append(step, time, &row).unwrap();
            }
        }
        for (name, v) in [
            ("vacf_window_tau", self.window_tau),
            ("vacf_origins_every_tau", self.origins_every_tau),
            ("vacf_from_tau", self.from_tau),
        ] {
            if !omit(name) {
                w.set_parameter_f64(name, v).unwrap();
            }
        }
        for (name, v) in [
            ("vacf_units", self.units.len() as i64),
            ("vacf_lags", self.lags_attr.unwrap_or(lags as i64)),
        ] {
            if !omit(name) {
                w.set_parameter_i64(name, v).unwrap();
            }
        }
        for (name, v) in [
            ("vacf_unit", self.unit),
            (
                "vacf_temperature",
                "measured kinetic temperature of the frame",
            ),
            (
                "vacf_definition",
                "C(s) = <w(tau0+s).w(tau0)>, w = v/sqrt(T(t)/m); D*_GK = (4/d^2) int_0^inf C(s) ds",
            ),
        ] {
            if !omit(name) {
                w.set_parameter_str(name, v).unwrap();
            }
        }
    }
}

/// An Ornstein–Uhlenbeck velocity in `tau` (stationary, `dim` components of unit variance, so
/// `C(s) = dim exp(-s/t_v)` and `D*_GK = (4/d^2) int C = 4 t_v/d`, docs/physics.md, Green–Kubo
/// form of (E 38)), sampled every `h` by its exact AR(1) update
/// `w' = phi w + sqrt(1 - phi^2) xi`, `phi = exp(-h/t_v)`, for `particles` particles and
/// `samples` samples per unit; origins every `origin_every` samples from sample 0, each open
/// for `lags` lags (while the run lasts). Returns the units' sums in the contract's layout.
#[allow(clippy::too_many_arguments)]
pub fn ou_units(
    units: usize,
    particles: usize,
    dim: usize,
    t_v: f64,
    h: f64,
    samples: usize,
    origin_every: usize,
    lags: usize,
    seed: u64,
) -> Vec<haff_analysis::vacf::VacfUnit> {
    let mut r = rng(seed);
    let phi = (-h / t_v).exp();
    let kick = (1.0 - phi * phi).sqrt();
    let comps = particles * dim;
    (0..units)
        .map(|_| {
            let mut w: Vec<f64> = Vec::with_capacity(samples * comps);
            for _ in 0..comps {
                w.push(gauss(&mut r));
            }
            for i in 1..samples {
                for c in 0..comps {
                    let prev = w[(i - 1) * comps + c];
                    w.push(phi * prev + kick * gauss(&mut r));
                }
            }
            let mut u = haff_analysis::vacf::VacfUnit {
                value: vec![0.0; lags],
                lag_tau: vec![0.0; lags],
                origins: vec![0.0; lags],
            };
            for o in (0..samples).step_by(origin_every) {
                let w0 = &w[o * comps..(o + 1) * comps];
                for j in 0..lags.min(samples - o) {
                    let wj = &w[(o + j) * comps..(o + j + 1) * comps];
                    let dot: f64 = w0.iter().zip(wj).map(|(a, b)| a * b).sum();
                    u.value[j] += dot / particles as f64;
                    u.lag_tau[j] += j as f64 * h;
                    u.origins[j] += 1.0;
                }
            }
            u
        })
        .collect()
}

/// A synthetic DSMC MSD file (3D, `replicas` replicas, first-Sonine bath): the reduced MSD of
/// each replica grows as `(d^2/2) D* tau` (E 38) with D* of (E 31), plus noise.
pub fn write_dsmc_msd(
    dir: &std::path::Path,
    alpha: f64,
    outcome: Option<(&str, Option<&str>)>,
    omit: &[&str],
    seed: u64,
) -> std::path::PathBuf {
    write_dsmc_msd_vacf(dir, alpha, outcome, omit, seed, None)
}

/// [`write_dsmc_msd`] with a `/vacf` (its units should be the file's 8 replicas).
pub fn write_dsmc_msd_vacf(
    dir: &std::path::Path,
    alpha: f64,
    outcome: Option<(&str, Option<&str>)>,
    omit: &[&str],
    seed: u64,
    vacf: Option<&SynthVacf>,
) -> std::path::PathBuf {
    use haff_io::h5md::{H5mdWriter, RunInfo};
    use haff_theory::{d_star_first_sonine, msd_reduced, Dim};
    let dim = Dim::Three;
    let replicas = 8usize;
    let path = dir.join(format!("alpha_{alpha:.4}.h5"));
    let w = H5mdWriter::create(
        &path,
        &RunInfo {
            author: "test",
            creator_version: "test",
            config_text: "",
            seed,
        },
    )
    .expect("create");
    let omit = |name: &str| omit.contains(&name);
    let mut strings = vec![
        ("kind", "dsmc"),
        ("method", "msd"),
        ("bath", "first_sonine"),
    ];
    if let Some((o, m)) = outcome {
        strings.push(("outcome", o));
        if let Some(m) = m {
            strings.push(("outcome_message", m));
        }
    }
    for (name, v) in strings {
        if !omit(name) {
            w.set_parameter_str(name, v).unwrap();
        }
    }
    for (name, v) in [
        ("dim", 3),
        ("n_particles", 8000),
        ("replicas", replicas as i64),
    ] {
        if !omit(name) {
            w.set_parameter_i64(name, v).unwrap();
        }
    }
    for (name, v) in [
        ("alpha", alpha),
        ("number_density", 1e-3),
        ("nu0_initial", haff_theory::nu0(1e-3, 1.0, 1.0, 1.0, dim)),
    ] {
        if !omit(name) {
            w.set_parameter_f64(name, v).unwrap();
        }
    }
    let d = d_star_first_sonine(alpha, dim);
    let mut tau_obs = w.add_scalar_observable("tau", Some("1")).unwrap();
    let mut msd_obs = w
        .add_vector_observable("msd/replicas", replicas, Some("1"))
        .unwrap();
    let mut coll = w
        .add_scalar_observable("tagged_collisions_per_particle", Some("1"))
        .unwrap();
    let mut r = rng(seed);
    let mut acc = vec![0.0; replicas];
    for i in 0..=200 {
        let tau = 0.1 * i as f64;
        if i > 0 {
            for a in acc.iter_mut() {
                *a += msd_reduced(d, 0.1, dim) * (1.0 + 0.3 * gauss(&mut r));
            }
        }
        let t = 2.0 * tau;
        tau_obs.append_scalar(i, t, tau).unwrap();
        msd_obs.append(i, t, &acc).unwrap();
        coll.append_scalar(i, t, 2.0 * tau).unwrap();
    }
    drop((tau_obs, msd_obs, coll));
    if let Some(v) = vacf {
        v.write(&w, 200, 40.0);
    }
    w.finish().expect("finish");
    path
}
