//! Physics of the self-consistent HCS bath (`haff_dsmc::hcs_gas`): the nonlinear homogeneous
//! DSMC of the inelastic gas itself. Every tolerance is derived from the run's own statistics
//! (standard errors between independent gases, "s.e.") or from a stated theory precision.
//!
//! - `alpha = 1`: the gas stays Maxwellian (`a2`, `a3` within 4 s.e. of 0; the microcanonical
//!   bias `-2/(d N_g)` = -7e-5 is far below the s.e.), its temperature is conserved to round-off
//!   (`|ln T| < 1e-12`), the centre-of-mass speed stays at round-off (< 1e-12 thermal speeds),
//!   the speed histogram is the Maxwell speed law, and `D*` by MSD is the converged
//!   Chapman–Enskog value 1.019 for elastic spheres (Chapman & Cowling §10.51) within
//!   4 s.e. + 0.001 (the 3rd digit is the theory's precision): an independent check of the whole
//!   collision process (rates, impact law, collision rule, tau clock, reduced length).
//! - Cooling (`alpha` = 0.9, 0.5, 0; spheres and disks): the measured `zeta*` equals the exact
//!   cooling rate of the Sonine-truncated measured distribution `phi_M [1 + a2 S2 + a3 S3]`
//!   colliding with itself (`haff_theory::cooling_rate_sonine`, docs/kinetic_theory.md §5.1,
//!   independent of the DSMC) within that formula's truncation allowance (the size of its
//!   `a3` terms, standing for the omitted `a4, a5, ...`) + 4 s.e.;
//!   the real time follows Haff's law with the measured `zeta*` (tolerance below); momentum
//!   stays at round-off.
//! - `a2` against van Noije–Ernst (E 12): the first-Sonine solution drops the `a3` and `a2^2`
//!   terms of the fourth-moment balance (coefficients of order one), so the band is
//!   `|a3| + a2^2 + 4 s.e.` with the measured `a3`.
//! - The engine's rescaling parameter does not change `D*` or `a2` (4 combined s.e.);
//!   1 and 2 threads give identical results; bad input is refused naming the key.

use haff_dsmc::hcs_gas::{
    HcsOutcome, HcsParams, HcsSimulation, SpeedHistogramParams, DEFAULT_RESCALE_DROP,
};
use haff_dsmc::{DsmcError, Method, SineGeometry, Units};
use haff_theory::{cooling_rate_sonine, Dim, CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES};

/// A run with what the tests need per sample.
struct Run {
    out: HcsOutcome,
    tau: Vec<f64>,
    /// `ln T` per sample (all gases).
    ln_t: Vec<f64>,
    /// `[sample][replica]` ln T and real time.
    ln_t_rep: Vec<Vec<f64>>,
    time_rep: Vec<Vec<f64>>,
    max_com: f64,
}

#[derive(Clone, Copy)]
struct Setup {
    dim: Dim,
    alpha: f64,
    method: Method,
    n: usize,
    replicas: usize,
    tau_end: f64,
    every: f64,
    fit_from: f64,
    seed: u64,
    drop: f64,
}

impl Setup {
    fn msd(dim: Dim, alpha: f64, n: usize, tau_end: f64) -> Setup {
        Setup {
            dim,
            alpha,
            method: Method::Msd,
            n,
            replicas: 10,
            tau_end,
            every: 0.25,
            fit_from: 5.0,
            seed: 7,
            drop: DEFAULT_RESCALE_DROP,
        }
    }

    fn params(&self) -> HcsParams {
        let k = (self.tau_end / self.every).round() as usize;
        HcsParams {
            dim: self.dim,
            alpha: self.alpha,
            method: self.method,
            n_particles: self.n,
            replicas: self.replicas,
            sample_taus: (0..=k).map(|i| i as f64 * self.every).collect(),
            fit_from_tau: self.fit_from,
            seed: self.seed,
            stream: 3,
            rescale_drop: self.drop,
            speed_histogram: Some(SpeedHistogramParams {
                bins: 240,
                c_max: 6.0,
                from_tau: self.fit_from,
            }),
            intruders: None,
            rotation: None,
        }
    }

    fn run(&self) -> Run {
        let sim = HcsSimulation::new(self.params()).expect("valid parameters");
        let (mut tau, mut ln_t, mut ln_t_rep, mut time_rep, mut max_com) =
            (vec![], vec![], vec![], vec![], 0.0f64);
        let out = sim
            .run(|s, e| {
                tau.push(s.tau);
                ln_t.push(s.ln_temperature);
                ln_t_rep.push(e.ln_temperature_replicas.to_vec());
                time_rep.push(e.time_replicas.to_vec());
                max_com = max_com.max(e.max_com_speed);
                Ok::<(), DsmcError>(())
            })
            .expect("run");
        Run {
            out,
            tau,
            ln_t,
            ln_t_rep,
            time_rep,
            max_com,
        }
    }
}

fn se(e: &haff_dsmc::Estimate) -> f64 {
    e.std_error.expect("replicas >= 2")
}

#[test]
fn elastic_gas_stays_maxwellian_and_gives_the_chapman_enskog_d_star() {
    // 2e5 spheres in 20 gases to tau = 30: s.e. of D* ~ 0.002.
    let setup = Setup {
        replicas: 20,
        ..Setup::msd(Dim::Three, 1.0, 200_000, 30.0)
    };
    let r = setup.run();
    let (a2, a3) = (&r.out.a2, &r.out.a3);
    assert!(
        a2.value.abs() < 4.0 * se(a2),
        "a2 = {} +- {}",
        a2.value,
        se(a2)
    );
    assert!(
        a3.value.abs() < 4.0 * se(a3),
        "a3 = {} +- {}",
        a3.value,
        se(a3)
    );
    // Elastic: the kinetic energy is conserved by every collision; the rescales (every 20
    // collisions per particle) only clean round-off.
    for (k, l) in r.ln_t.iter().enumerate() {
        assert!(l.abs() < 1e-12, "ln T = {l} at sample {k}");
    }
    assert!(r.max_com < 1e-12, "centre-of-mass speed {}", r.max_com);
    let d = &r.out.outcome.d_star;
    let band = 4.0 * se(d) + 0.001;
    assert!(
        (d.value - CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES).abs() < band,
        "D* = {} +- {} vs 1.019 (band {band})",
        d.value,
        se(d)
    );
    // Collisions per particle = 2 x binary / N = 2 tau for an elastic Maxwellian gas (E 36):
    // exact in expectation; the count of 6e6 events has a Poisson s.e. of 1/sqrt(3e6).
    let per_particle = 2.0 * r.out.outcome.collisions as f64 / setup.n as f64;
    assert!(
        (per_particle / (2.0 * 30.0) - 1.0).abs() < 4.0 / (3e6f64).sqrt(),
        "{per_particle}"
    );
    // The speed histogram is the Maxwell law of c = v/v0, P(c) = (4/sqrt pi) c^2 exp(-c^2):
    // the probability of c < 1 and of c > 2 (from the bins) against the exact values. The
    // histogram's counts are correlated over successive samples (a particle's speed changes
    // once per collision, 2 per unit tau, samples every 0.25): effective independent draws
    // >= N x (window in tau) x 2 = 2e5 x 25 x 2; binomial s.e. with that count.
    let mut hists = r
        .out
        .outcome
        .speed_histograms
        .clone()
        .expect("asked for")
        .into_iter();
    let mut h = hists.next().expect("a gas");
    hists.for_each(|x| h.merge(&x));
    let total = (h.counts.iter().sum::<u64>() + h.overflow) as f64;
    let below1: u64 = h.counts[..40].iter().sum(); // 40 bins of 0.025
    let above2: u64 = h.counts[80..].iter().sum::<u64>() + h.overflow;
    // P(c < x) for the 3D Maxwell speed law: erf(x) - (2/sqrt pi) x exp(-x^2).
    let cdf = |x: f64| erf(x) - 2.0 / std::f64::consts::PI.sqrt() * x * (-x * x).exp();
    let n_eff = 2e5 * 25.0 * 2.0;
    for (p_measured, p_exact) in [
        (below1 as f64 / total, cdf(1.0)),
        (above2 as f64 / total, 1.0 - cdf(2.0)),
    ] {
        let s = (p_exact * (1.0 - p_exact) / n_eff).sqrt();
        assert!(
            (p_measured - p_exact).abs() < 5.0 * s,
            "{p_measured} vs {p_exact} (s.e. {s})"
        );
    }
}

/// erf by Abramowitz & Stegun 7.1.26 is too coarse here; this is the series / continued
/// fraction to 1e-15 (Numerical Recipes' erfc via the Chebyshev fit is 1.2e-7): use the
/// Taylor series, converging for |x| <= 3 in < 60 terms.
fn erf(x: f64) -> f64 {
    let mut term = x;
    let mut sum = x;
    for n in 1..200 {
        term *= -x * x / n as f64;
        let add = term / (2 * n + 1) as f64;
        sum += add;
        if add.abs() < 1e-17 {
            break;
        }
    }
    2.0 / std::f64::consts::PI.sqrt() * sum
}

/// The cooling checks of one run (module docs).
fn check_cooling(setup: Setup) -> Run {
    let r = setup.run();
    let (dim, alpha) = (setup.dim, setup.alpha);
    let (a2, a3, z) = (&r.out.a2, &r.out.a3, &r.out.cooling_rate);
    // The gas collides with itself: both partners have the measured a2 and a3. (The tracer
    // formula `tracer::cooling_rate` puts the tracer in a first-Sonine bath and so drops the
    // bath's a3 terms, an error as large as its own a3 term.)
    let zeta_of = |a2v: f64, a3v: f64| cooling_rate_sonine(alpha, dim, a2v, a3v);
    let predicted = zeta_of(a2.value, a3.value);
    let allowance = (predicted - zeta_of(a2.value, 0.0)).abs();
    // Error propagation of the predicted value from the s.e. of a2 and a3 (derivatives by
    // central differences).
    let h = 1e-4;
    let da2 = (zeta_of(a2.value + h, a3.value) - zeta_of(a2.value - h, a3.value)) / (2.0 * h);
    let da3 = (zeta_of(a2.value, a3.value + h) - zeta_of(a2.value, a3.value - h)) / (2.0 * h);
    let s = (se(z).powi(2) + (da2 * se(a2)).powi(2) + (da3 * se(a3)).powi(2)).sqrt();
    println!(
        "d = {} alpha = {alpha}: zeta* = {} +- {} vs {predicted} (allowance {allowance}); a2 = \
         {} +- {}, a3 = {} +- {}, D* = {} +- {}",
        u32::from(dim),
        z.value,
        se(z),
        a2.value,
        se(a2),
        a3.value,
        se(a3),
        r.out.outcome.d_star.value,
        se(&r.out.outcome.d_star)
    );
    assert!(
        (z.value - predicted).abs() < allowance + 4.0 * s,
        "zeta* = {} vs {predicted} (allowance {allowance}, s.e. {s})",
        z.value
    );
    // Haff's law with the measured zeta*, per gas over the window [tau_a, tau_b]:
    // t_b - t_a = 2 (exp(zeta* dtau) - 1) / (zeta* nu0(T_a)), nu0(T_a) = nu0(T(0)) e^(ln T_a/2)
    // (E 9), (E 35), (E 36). zeta* of the gas's own interval (its ln T difference) makes the
    // endpoints exact; what is left is the fluctuation of the instantaneous zeta* inside the
    // window, which moves t_b - t_a by at most ~ dtau x (spread of zeta* between gases)
    // relatively; 4 times that is the tolerance.
    let nu0 = Units::new(dim).nu0_initial;
    let a = r
        .tau
        .iter()
        .position(|&t| t >= setup.fit_from)
        .expect("window");
    let b = r.tau.len() - 1;
    let dtau = r.tau[b] - r.tau[a];
    let spread = se(z) * (setup.replicas as f64).sqrt();
    for j in 0..setup.replicas {
        let (la, lb) = (r.ln_t_rep[a][j], r.ln_t_rep[b][j]);
        let zeta = -(lb - la) / (2.0 * dtau);
        let predicted_dt = if zeta > 0.0 {
            2.0 * (zeta * dtau).exp_m1() / (zeta * nu0 * (0.5 * la).exp())
        } else {
            2.0 * dtau / (nu0 * (0.5 * la).exp())
        };
        let measured_dt = r.time_rep[b][j] - r.time_rep[a][j];
        let tolerance = 4.0 * dtau * spread.max(1e-9);
        assert!(
            (measured_dt / predicted_dt - 1.0).abs() < tolerance,
            "gas {j}: t_b - t_a = {measured_dt} vs Haff {predicted_dt} (tolerance {tolerance})"
        );
    }
    assert!(r.max_com < 1e-12, "centre-of-mass speed {}", r.max_com);
    r
}

fn check_a2_against_van_noije_ernst(r: &Run, dim: Dim, alpha: f64) {
    let (a2, a3) = (&r.out.a2, &r.out.a3);
    let theory = haff_theory::a2(alpha, dim);
    let band = a3.value.abs() + theory * theory + 4.0 * se(a2);
    assert!(
        (a2.value - theory).abs() < band,
        "a2 = {} +- {} vs van Noije-Ernst {theory} (band {band})",
        a2.value,
        se(a2)
    );
}

#[test]
fn spheres_cool_at_the_rate_of_their_measured_distribution() {
    for alpha in [0.9, 0.5, 0.0] {
        let r = check_cooling(Setup::msd(Dim::Three, alpha, 100_000, 25.0));
        if alpha > 0.0 {
            check_a2_against_van_noije_ernst(&r, Dim::Three, alpha);
        }
        // alpha = 0 runs: finite, cooling, a2 positive and large (the largest of the range).
        if alpha == 0.0 {
            assert!(r.out.a2.value > 0.1 && r.out.outcome.d_star.value.is_finite());
        }
    }
}

#[test]
fn disks_cool_at_the_rate_of_their_measured_distribution() {
    for alpha in [0.9, 0.5, 0.0] {
        let r = check_cooling(Setup::msd(Dim::Two, alpha, 100_000, 25.0));
        if alpha > 0.0 {
            check_a2_against_van_noije_ernst(&r, Dim::Two, alpha);
        }
    }
}

#[test]
fn the_rescaling_interval_changes_nothing() {
    let base = Setup::msd(Dim::Three, 0.5, 100_000, 25.0);
    let coarse = Setup { drop: 0.3, ..base }.run();
    let fine = Setup {
        drop: 0.01,
        seed: 8,
        ..base
    }
    .run();
    assert!(fine.out.rescales > 5 * coarse.out.rescales);
    for (what, x, y) in [
        ("D*", &coarse.out.outcome.d_star, &fine.out.outcome.d_star),
        ("a2", &coarse.out.a2, &fine.out.a2),
        ("zeta*", &coarse.out.cooling_rate, &fine.out.cooling_rate),
    ] {
        let s = (se(x).powi(2) + se(y).powi(2)).sqrt();
        assert!(
            (x.value - y.value).abs() < 4.0 * s,
            "{what}: {} vs {} (combined s.e. {s})",
            x.value,
            y.value
        );
    }
}

#[test]
fn msd_and_sine_give_the_same_d_star_at_alpha_0_8() {
    let msd = Setup::msd(Dim::Three, 0.8, 200_000, 15.0).run();
    let sine = Setup {
        method: Method::Sine(SineGeometry {
            length_mfp: 40.0,
            layers: 10,
            amplitude: 0.5,
        }),
        seed: 9,
        ..Setup::msd(Dim::Three, 0.8, 200_000, 15.0)
    }
    .run();
    let (x, y) = (&msd.out.outcome.d_star, &sine.out.outcome.d_star);
    let s = (se(x).powi(2) + se(y).powi(2)).sqrt();
    assert!(
        (x.value - y.value).abs() < 4.0 * s,
        "MSD {} +- {} vs sine {} +- {}",
        x.value,
        se(x),
        y.value,
        se(y)
    );
}

#[test]
fn one_and_two_threads_give_identical_results() {
    let setup = Setup {
        replicas: 4,
        ..Setup::msd(Dim::Two, 0.7, 8_000, 8.0)
    };
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| setup.run())
    };
    let (a, b) = (run_on(1), run_on(2));
    assert_eq!(a.out, b.out);
    assert_eq!(a.ln_t, b.ln_t);
    assert_eq!(a.time_rep, b.time_rep);
}

#[test]
fn bad_parameters_are_refused_naming_the_parameter() {
    let base = Setup::msd(Dim::Three, 0.5, 100, 10.0);
    for (setup, name) in [
        // 100 particles in 60 gases: some gas would have one particle.
        (
            Setup {
                replicas: 60,
                ..base
            },
            "replicas",
        ),
        (
            Setup {
                replicas: 0,
                ..base
            },
            "replicas",
        ),
        (Setup { alpha: 1.5, ..base }, "alpha"),
        (Setup { drop: 1.0, ..base }, "rescale_drop"),
        (
            Setup {
                fit_from: -1.0,
                ..base
            },
            "fit_from_tau",
        ),
    ] {
        match HcsSimulation::check(&setup.params()) {
            Err(DsmcError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    // Two particles per gas is the smallest gas that collides: accepted, and it runs.
    let smallest = Setup {
        replicas: 50,
        ..base
    };
    let r = smallest.run();
    assert!(r.out.outcome.collisions > 0);
}
