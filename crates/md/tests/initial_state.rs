//! The start protocol: no overlaps up to the densest allowed packing (0.70 disks,
//! 0.50 spheres), zero total momentum, `T = 1`; clear errors outside the ranges;
//! the equilibration resets the origin; time limits stop the clock exactly; free flights
//! displace particles by their real velocity times the real time (unwrapped bookkeeping).

use haff_md::{DVec2, DVec3};
use haff_md::{
    MdError, MdParams, NoObserver, Simulation, Stop, StopReason, Vector, Xoshiro256PlusPlus,
};
use rand::SeedableRng;

fn check_start<V: Vector>(n: usize, phi: f64) {
    let params = MdParams {
        n_particles: n,
        packing_fraction: phi,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(n as u64);
    let sim: Simulation<V> = Simulation::new(&params, &mut rng)
        .unwrap_or_else(|e| panic!("d={} N={n} phi={phi}: {e}", V::D));
    let overlap = sim.max_overlap();
    assert!(
        overlap < 0.0,
        "d={} N={n} phi={phi}: overlap {overlap}",
        V::D
    );
    let p = sim.total_momentum();
    assert!(p.length_squared().sqrt() < 1e-12, "momentum {p:?}");
    assert!(
        (sim.temperature() - 1.0).abs() < 1e-14,
        "T = {}",
        sim.temperature()
    );
    assert!((sim.kinetic_energy_exact() - 0.5 * (n * V::D) as f64).abs() < 1e-10 * n as f64);
    // The actual packing fraction is the asked one.
    let dim = V::DIM;
    let actual = dim.packing_fraction(sim.number_density(), 1.0);
    assert!((actual / phi - 1.0).abs() < 1e-12);
    for x in sim.positions() {
        for k in 0..V::D {
            assert!(x.get(k) >= 0.0 && x.get(k) < sim.box_side());
        }
    }
}

#[test]
fn densest_starts_have_no_overlap_2d() {
    // Awkward N (no perfect lattice), the densest allowed phi, and the insertion regime.
    for n in [10, 99, 1000, 1373, 4096] {
        check_start::<DVec2>(n, 0.70);
    }
    check_start::<DVec2>(2000, 0.40);
    check_start::<DVec2>(2000, 5e-4);
}

#[test]
fn densest_starts_have_no_overlap_3d() {
    for n in [30, 100, 1000, 1373, 4000] {
        check_start::<DVec3>(n, 0.50);
    }
    check_start::<DVec3>(2000, 0.25);
    check_start::<DVec3>(2000, 5e-4);
}

#[test]
fn dense_starts_melt_without_overlaps() {
    let params = MdParams {
        n_particles: 1000,
        packing_fraction: 0.70,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut sim: Simulation<DVec2> = Simulation::new(&params, &mut rng).expect("init");
    sim.equilibrate(10.0).expect("equilibrate");
    assert!(sim.max_overlap() < 1e-9);
    let params = MdParams {
        n_particles: 1000,
        packing_fraction: 0.50,
        ..MdParams::default()
    };
    let mut sim: Simulation<DVec3> = Simulation::new(&params, &mut rng).expect("init");
    sim.equilibrate(10.0).expect("equilibrate");
    assert!(sim.max_overlap() < 1e-9);
}

fn invalid_name<V: Vector>(params: MdParams) -> &'static str {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    match Simulation::<V>::new(&params, &mut rng) {
        Err(MdError::InvalidParameter { name, .. }) => name,
        Err(other) => panic!("expected InvalidParameter, got {other}"),
        Ok(_) => panic!("expected an error for {params:?}"),
    }
}

#[test]
fn invalid_parameters_are_named() {
    let ok = MdParams {
        n_particles: 500,
        packing_fraction: 0.1,
        ..MdParams::default()
    };
    let cases: Vec<(MdParams, &str)> = vec![
        (
            MdParams {
                packing_fraction: 0.71,
                ..ok.clone()
            },
            "packing_fraction",
        ),
        (
            MdParams {
                packing_fraction: 0.0,
                ..ok.clone()
            },
            "packing_fraction",
        ),
        (
            MdParams {
                alpha: -0.1,
                ..ok.clone()
            },
            "alpha",
        ),
        (
            MdParams {
                alpha: 1.5,
                ..ok.clone()
            },
            "alpha",
        ),
        (
            MdParams {
                alpha: f64::NAN,
                ..ok.clone()
            },
            "alpha",
        ),
        (
            MdParams {
                n_particles: 1,
                ..ok.clone()
            },
            "n_particles",
        ),
        (
            MdParams {
                cell_side: Some(0.5),
                ..ok.clone()
            },
            "cell_side",
        ),
        (
            MdParams {
                tc: -1.0,
                ..ok.clone()
            },
            "tc",
        ),
        (
            MdParams {
                elastic_threshold: f64::INFINITY,
                ..ok.clone()
            },
            "elastic_threshold",
        ),
        (
            MdParams {
                rescale_below: 1.0,
                ..ok.clone()
            },
            "rescale_below",
        ),
        // A box below 3 sigma: 4 disks at phi = 0.5 give L = 2.5.
        (
            MdParams {
                n_particles: 4,
                packing_fraction: 0.5,
                ..ok.clone()
            },
            "n_particles",
        ),
    ];
    for (params, name) in cases {
        assert_eq!(invalid_name::<DVec2>(params), name);
    }
    assert_eq!(
        invalid_name::<DVec3>(MdParams {
            packing_fraction: 0.51,
            ..ok.clone()
        }),
        "packing_fraction"
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut sim = Simulation::<DVec2>::new(&ok, &mut rng).expect("init");
    assert!(matches!(
        sim.set_alpha(-1e-9),
        Err(MdError::InvalidParameter { name: "alpha", .. })
    ));
    assert!(sim.advance(Stop::default(), &mut NoObserver).is_err());
    let message = invalid_message();
    assert!(message.contains("0 <= alpha <= 1"), "{message}");
}

fn invalid_message() -> String {
    let params = MdParams {
        alpha: 2.0,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    Simulation::<DVec2>::new(&params, &mut rng)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default()
}

#[test]
fn equilibration_resets_the_origin_and_time_limits_are_exact() {
    let params = MdParams {
        n_particles: 1000,
        packing_fraction: 0.1,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let mut sim: Simulation<DVec3> = Simulation::new(&params, &mut rng).expect("init");
    let unwrapped_before: Vec<DVec3> = sim.unwrapped_positions().collect();
    sim.equilibrate(6.0).expect("equilibrate");
    assert_eq!(sim.collisions(), 0);
    assert_eq!(sim.real_time(), 0.0);
    assert!((sim.temperature() - 1.0).abs() < 1e-12);
    assert!(sim.total_momentum().length() < 1e-12);
    // Particles moved (unwrapped positions are continuous through the reset).
    let moved = sim
        .unwrapped_positions()
        .zip(&unwrapped_before)
        .filter(|(a, b)| (*a - **b).length() > 0.1)
        .count();
    assert!(moved > 900);
    sim.set_alpha(0.8).expect("alpha");
    let reason = sim
        .advance(Stop::at_real_time(3.25), &mut NoObserver)
        .expect("advance");
    assert_eq!(reason, StopReason::RealTime);
    assert!(
        (sim.real_time() - 3.25).abs() < 1e-12,
        "{}",
        sim.real_time()
    );
    let reason = sim
        .advance(Stop::at_collisions(sim.collisions() + 777), &mut NoObserver)
        .expect("advance");
    assert_eq!(reason, StopReason::Collisions);
}

/// The displacement bookkeeping against the dynamics it records: a particle that suffers no
/// collision in `[t0, t1]` flies straight, so its unwrapped displacement is its real velocity
/// times the real time elapsed, whatever boundary crossings (image changes) and velocity
/// rescalings happened in between. Checked in a gas so dilute that the box side is 0.3 mean
/// free paths (disks: L / lambda = (4 sqrt2 / sqrt pi) sqrt(N phi), lambda = 1/(2 sqrt2 n sigma))
/// over a flight of one box side at the rms speed, so that most particles fly free and most of
/// those cross a wall: real velocities, real time, wrapped positions and image counters must
/// all agree.
#[test]
fn free_flights_displace_particles_by_real_velocity_times_real_time() {
    let params = MdParams {
        n_particles: 400,
        packing_fraction: 2e-5,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let mut sim: Simulation<DVec2> = Simulation::new(&params, &mut rng).expect("init");
    sim.equilibrate(2.0).expect("equilibrate");
    sim.set_alpha(0.5).expect("alpha");
    // Cool until the engine has rescaled its velocities at least once (T below 1e-2 of T(0)),
    // so that real and engine velocities differ.
    let mut rescaled = false;
    for _ in 0..200 {
        let target = sim.collisions() + 400;
        sim.advance(Stop::at_collisions(target), &mut NoObserver)
            .expect("advance");
        if sim.velocity_scale() != 1.0 {
            rescaled = true;
            break;
        }
    }
    assert!(
        rescaled,
        "no rescaling happened (T = {})",
        sim.temperature()
    );
    let n = params.n_particles;
    let l = sim.box_side();
    let before: Vec<(DVec2, DVec2)> = (0..n)
        .map(|i| (sim.unwrapped_position(i), sim.velocity_real(i)))
        .collect();
    let images_before: Vec<_> = (0..n).map(|i| sim.image(i)).collect();
    let t0 = sim.real_time();
    // A flight of one box side at the rms speed.
    let dt = l / (2.0 * sim.temperature()).sqrt();
    sim.advance(Stop::at_real_time(t0 + dt), &mut NoObserver)
        .expect("advance");
    let elapsed = sim.real_time() - t0;
    let (mut free, mut crossed) = (0, 0);
    for (i, (u0, v0)) in before.iter().enumerate() {
        let v1 = sim.velocity_real(i);
        // A collision changes the velocity by O(|v|); a rescaling only by round-off.
        if (v1 - *v0).length() > 1e-9 * v0.length() {
            continue;
        }
        free += 1;
        if sim.image(i) != images_before[i] {
            crossed += 1;
        }
        let moved = sim.unwrapped_position(i) - *u0;
        let expected = *v0 * elapsed;
        assert!(
            (moved - expected).length() < 1e-9 * (l + expected.length()),
            "particle {i}: moved {moved:?}, v t = {expected:?}"
        );
        // The wrapped position lies in the box.
        let w = sim.position(i);
        assert!((0..2).all(|k| w[k] >= -1e-9 * l && w[k] < l * (1.0 + 1e-12)));
    }
    // Free paths are exponential with mean lambda ~ 3.3 L: about 70 % of the particles fly
    // free over ~L, and a flight of ~L crosses a wall unless it is short or along an axis.
    eprintln!("{free} of {n} particles flew free, {crossed} of them across a wall");
    assert!(free > n / 2, "only {free} of {n} particles flew free");
    assert!(
        crossed > free / 3,
        "only {crossed} of {free} free particles crossed a wall"
    );
}
