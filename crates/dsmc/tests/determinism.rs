//! Same seed, same numbers, for any thread count: every sample and the fitted D* are
//! bit-identical on 1 and 2 threads.

mod common;

use common::Setup;
use haff_dsmc::{DsmcError, Method, Observables, Scheme, Simulation, SineGeometry};

/// Every number of every sample, as bits.
fn fingerprint(setup: &Setup, threads: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let sim = Simulation::new(setup.params()).expect("valid");
        let mut bits = Vec::new();
        let outcome = sim
            .run(|s| {
                let mut push = |x: f64| bits.push(x.to_bits());
                push(s.time);
                push(s.tau);
                push(s.temperature);
                push(s.ln_temperature);
                push(s.ln_temperature_bath);
                push(s.temperature_ratio);
                push(s.temperature_ratio_std_error.expect("N > 1"));
                push(s.tagged_a2);
                push(s.tagged_a3);
                push(s.tagged_collisions_per_particle);
                push(s.tagged_collisions_std_error.expect("N > 1"));
                match s.observables {
                    Observables::Msd { all, replicas } => {
                        push(all);
                        replicas.iter().for_each(|&x| push(x));
                    }
                    Observables::Sine {
                        amplitude,
                        amplitude_replicas,
                        cos,
                        cos_replicas,
                        profile,
                    } => {
                        push(amplitude);
                        push(cos);
                        for v in [amplitude_replicas, cos_replicas, profile] {
                            v.iter().for_each(|&x| push(x));
                        }
                    }
                }
                Ok::<(), DsmcError>(())
            })
            .expect("run");
        bits.push(outcome.d_star.value.to_bits());
        bits.push(outcome.d_star.std_error.expect("10 replicas").to_bits());
        bits.push(outcome.collisions);
        bits
    })
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let msd = Setup {
        fit_from_tau: 2.0,
        ..Setup::msd(0.7, 5_000, 6.0)
    };
    let sine = Setup {
        method: Method::Sine(SineGeometry {
            length_mfp: 20.0,
            layers: 10,
            amplitude: 0.5,
        }),
        ..msd
    };
    let refreshed = Setup {
        scheme: Scheme::Refreshed { time_step: 0.1 },
        ..msd
    };
    // The paper's fixed step, with the MSD and (samples inside the steps, at positions
    // streamed from the step's start) the sine method.
    let fixed_step = Setup {
        scheme: Scheme::FixedStep { time_step: 0.1 },
        ..msd
    };
    let fixed_step_sine = Setup {
        scheme: Scheme::FixedStep { time_step: 0.3 },
        ..sine
    };
    for setup in [msd, sine, refreshed, fixed_step, fixed_step_sine] {
        let one = fingerprint(&setup, 1);
        let two = fingerprint(&setup, 2);
        assert!(one.len() > 100);
        assert_eq!(one, two);
    }
    // A different seed gives different numbers, and so does another scheme or step.
    let other = fingerprint(&Setup { seed: 1, ..msd }, 2);
    assert_ne!(fingerprint(&msd, 2), other);
    let half = Setup {
        scheme: Scheme::FixedStep { time_step: 0.05 },
        ..msd
    };
    assert_ne!(fingerprint(&fixed_step, 2), fingerprint(&half, 2));
    assert_ne!(fingerprint(&fixed_step, 2), fingerprint(&msd, 2));
}

/// Only `n sigma^(d-1)` enters the Boltzmann–Lorentz equation, and the reduced variables absorb
/// it (E 36): with the same random numbers, a bath 3.7 times denser gives the same reduced MSD
/// and D* up to rounding.
#[test]
fn reduced_results_do_not_depend_on_the_density() {
    let setup = Setup {
        fit_from_tau: 2.0,
        ..Setup::msd(0.7, 3_000, 6.0)
    };
    let run = |n: Option<f64>| {
        let mut p = setup.params();
        p.number_density = n;
        let haff = haff_dsmc::Units::with_density(
            p.dim,
            n.unwrap_or(1.0 / (2f64.sqrt() * std::f64::consts::PI)),
        )
        .haff(p.alpha);
        let samples = p.sample_times.len();
        p.sample_times = (0..samples)
            .map(|i| haff.time(i as f64 * setup.every_tau))
            .collect();
        Simulation::new(p)
            .expect("valid")
            .run(|_| Ok::<(), DsmcError>(()))
            .expect("run")
    };
    let (a, b) = (run(None), run(Some(3.7)));
    for (x, y) in a.series.iter().zip(&b.series) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1e-3), "{x} vs {y}");
    }
    assert!((a.d_star.value / b.d_star.value - 1.0).abs() < 1e-9);
    assert_eq!(a.collisions, b.collisions);
}

#[test]
fn invalid_parameters_are_named() {
    let mut p = Setup::msd(0.7, 100, 6.0).params();
    p.alpha = 1.5;
    let err = Simulation::new(p).err().expect("rejected").to_string();
    assert!(
        err.contains("alpha = 1.5") && err.contains("0 <= alpha <= 1"),
        "{err}"
    );
    let mut p = Setup::msd(0.7, 100, 6.0).params();
    p.fit_from_tau = 5.9;
    let sim = Simulation::new(p).expect("valid");
    let err = sim
        .run(|_| Ok::<(), DsmcError>(()))
        .expect_err("fit window too short")
        .to_string();
    assert!(err.contains("fit window"), "{err}");
}
