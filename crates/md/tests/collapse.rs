//! Pathological dynamics returns an error instead of hanging, and the collapse
//! protections prevent it.
//!
//! Three disks on a line with `alpha = 0.05` undergo inelastic collapse (in one
//! dimension three particles collapse for `alpha < 7 - 4 sqrt 3 = 0.072`,
//! McNamara & Young, Phys. Fluids A 4, 496 (1992)): infinitely many collisions in
//! a finite time, whose intervals shrink below the clock's resolution. The engine
//! must report `InelasticCollapse`, naming the particles, the time and the collision
//! rate, and suggesting the protections.
//!
//! The protections act in real units: the same scene with different `rescale_below`
//! makes the same share of its collisions elastic.

use haff_md::{
    CollisionRecord, DVec2, EventObserver, MdError, MdParams, NoObserver, Simulation, Stop,
    StopReason, Xoshiro256PlusPlus,
};
use rand::SeedableRng;

fn three_in_a_line(params: &MdParams) -> Simulation<DVec2> {
    let y = 5.0;
    let positions = [DVec2::new(2.0, y), DVec2::new(3.5, y), DVec2::new(5.0, y)];
    let velocities = [
        DVec2::new(1.0, 0.0),
        DVec2::new(0.0, 0.0),
        DVec2::new(-1.0, 0.0),
    ];
    Simulation::from_state(params, &positions, &velocities).expect("valid state")
}

fn collapse_params() -> MdParams {
    MdParams {
        n_particles: 3,
        packing_fraction: 0.01,
        alpha: 0.05,
        ..MdParams::default()
    }
}

#[test]
fn inelastic_collapse_is_an_error_not_a_hang() {
    let mut sim = three_in_a_line(&collapse_params());
    let result = sim.advance(Stop::at_collisions(10_000_000), &mut NoObserver);
    match &result {
        Err(MdError::InelasticCollapse {
            i,
            j,
            count,
            real_time,
            report,
            ..
        }) => {
            assert!(*i < 3 && *j < 3 && i != j);
            assert!(*count >= 1);
            assert!(real_time.is_finite());
            // The last collisions of the gas are among the three particles, at a rate far
            // beyond the gas's own (or beyond the clock's resolution).
            assert!(report.collisions > 1);
            assert!(report.particles.iter().all(|&p| p < 3), "{report:?}");
            assert!(!report.more_particles);
            assert!(
                report.rate_over_enskog.is_none_or(|r| r > 1e6),
                "{report:?}"
            );
            let message = result.as_ref().unwrap_err().to_string();
            for word in [
                "inelastic collapse",
                "tc > 0",
                "elastic_threshold > 0",
                "particles",
            ] {
                assert!(message.contains(word), "{word}: {message}");
            }
        }
        other => panic!(
            "expected an inelastic collapse, got {other:?} after {} collisions",
            sim.collisions()
        ),
    }
    // Far fewer collisions than asked for: it stopped at the loop.
    assert!(sim.collisions() < 100_000, "{}", sim.collisions());
}

#[test]
fn tc_model_prevents_the_collapse() {
    let params = MdParams {
        tc: 1e-3,
        ..collapse_params()
    };
    let mut sim = three_in_a_line(&params);
    let reason = sim
        .advance(Stop::at_real_time(1000.0), &mut NoObserver)
        .expect("no collapse with the TC model");
    assert_eq!(reason, StopReason::RealTime);
    assert!(sim.max_overlap() < 1e-9);
}

#[test]
fn elastic_threshold_prevents_the_collapse() {
    // The threshold is a real normal speed; the rescales (on by default) do not change it.
    let params = MdParams {
        elastic_threshold: 1e-3,
        ..collapse_params()
    };
    let mut sim = three_in_a_line(&params);
    let reason = sim
        .advance(Stop::at_real_time(1000.0), &mut NoObserver)
        .expect("no collapse with the elastic threshold");
    assert_eq!(reason, StopReason::RealTime);
    assert!(sim.max_overlap() < 1e-9);
}

/// Counts the collisions the protection made elastic (alpha applied 1 while the gas has
/// alpha < 1).
#[derive(Default)]
struct ElasticShare {
    collisions: u64,
    elastic: u64,
}

impl EventObserver for ElasticShare {
    fn on_collision(&mut self, record: &CollisionRecord) {
        self.collisions += 1;
        self.elastic += u64::from(record.alpha == 1.0);
    }
}

/// The share of protected (elastic) collisions of one trajectory cooled from T = 1 to
/// T = 1e-3 (real), with the TC model or the elastic threshold.
fn elastic_share(seed: u64, rescale_below: f64, tc: f64, threshold: f64) -> f64 {
    let params = MdParams {
        n_particles: 2000,
        packing_fraction: 0.1,
        alpha: 1.0,
        tc,
        elastic_threshold: threshold,
        rescale_below,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut sim: Simulation<DVec2> = Simulation::new(&params, &mut rng).expect("init");
    sim.equilibrate(10.0).expect("equilibrate");
    sim.set_alpha(0.8).expect("alpha");
    let mut share = ElasticShare::default();
    while sim.temperature() > 1e-3 {
        let target = sim.collisions() + 100;
        sim.advance(Stop::at_collisions(target), &mut share)
            .expect("advance");
    }
    share.elastic as f64 / share.collisions as f64
}

/// The protections' strength must not depend on when the engine rescales: with
/// `rescale_below` = 1e-1 and 1e-3 the protected share of the collisions is the same within
/// its statistical error. (In engine units, as before, their strength against the mean free
/// time and the thermal speed drifted by up to `1/sqrt(rescale_below)` between rescales:
/// over a cooling from 1 to 1e-3 the TC share with 1e-1 was about twice that with 1e-3, and
/// the threshold's share tens of times smaller; both tests fail by more than 6 standard errors
/// on that code.)
///
/// Same seeds for both settings (the trajectories start identical and decorrelate later),
/// so the paired differences have a small spread; the band is 4 standard errors of their
/// mean over 16 pairs, and the share itself (a few per cent) is far above it.
fn protection_is_independent_of_rescaling(tc: f64, threshold: f64) {
    let pairs: Vec<(f64, f64)> = (0..16)
        .map(|seed| {
            (
                elastic_share(seed, 1e-1, tc, threshold),
                elastic_share(seed, 1e-3, tc, threshold),
            )
        })
        .collect();
    let m = pairs.len() as f64;
    let diffs: Vec<f64> = pairs.iter().map(|(a, b)| a - b).collect();
    let mean_diff = diffs.iter().sum::<f64>() / m;
    let var = diffs.iter().map(|d| (d - mean_diff).powi(2)).sum::<f64>() / (m - 1.0);
    let se = (var / m).sqrt();
    let mean_share = pairs.iter().map(|(a, _)| a).sum::<f64>() / m;
    eprintln!(
        "tc = {tc}, threshold = {threshold}: protected share {mean_share:.4}, \
         difference (1e-1 minus 1e-3) {mean_diff:.2e} +- {se:.1e}"
    );
    assert!(
        mean_share > 0.01,
        "the protection must matter: share {mean_share}"
    );
    assert!(
        mean_diff.abs() <= 4.0 * se.max(1e-4),
        "the protected share depends on rescale_below: difference {mean_diff:e} +- {se:e} \
         (share {mean_share})"
    );
}

#[test]
fn tc_model_acts_in_real_time() {
    protection_is_independent_of_rescaling(0.1, 0.0);
}

#[test]
fn elastic_threshold_acts_in_real_velocity_units() {
    protection_is_independent_of_rescaling(0.0, 0.03);
}

/// Records the (real) time of each collision and its pair.
#[derive(Default)]
struct Log(Vec<(f64, usize, usize)>);

impl EventObserver for Log {
    fn on_collision(&mut self, record: &CollisionRecord) {
        self.0.push((
            record.real_time,
            record.i.min(record.j),
            record.i.max(record.j),
        ));
    }
}

/// After a collision with alpha = 0 the normal relative velocity is zero: the pair slides
/// apart and must not collide again at the same instant. (Its computed value is a few ulps
/// of either sign; taken as an approach, the pair re-collided at zero time until the run
/// stopped as an "inelastic collapse" of two particles, or cooled for ever at one instant.)
fn alpha_zero_pairs_slide_apart<V: haff_md::Vector>() {
    for seed in 0..10 {
        let params = MdParams {
            n_particles: 2,
            packing_fraction: 0.01,
            ..MdParams::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("init");
        sim.set_alpha(0.0).expect("alpha = 0 is valid");
        let mut log = Log::default();
        let reason = sim
            .advance(Stop::at_collisions(20).or_real_time(1e6), &mut log)
            .expect("no zero-time loop");
        let repeats = log.0.windows(2).filter(|w| w[0] == w[1]).count();
        assert_eq!(
            repeats,
            0,
            "d = {}, seed {seed}: {repeats} repeated collisions at one instant ({reason:?}): {:?}",
            V::D,
            &log.0[..log.0.len().min(6)]
        );
        assert!(sim.max_overlap() < 1e-9);
    }
}

#[test]
fn alpha_zero_pairs_slide_apart_in_2d() {
    alpha_zero_pairs_slide_apart::<DVec2>();
}

#[test]
fn alpha_zero_pairs_slide_apart_in_3d() {
    alpha_zero_pairs_slide_apart::<haff_md::DVec3>();
}

/// The collapse report names the particles of the gas's last collisions by their ids, also
/// across the slot renumberings at every re-basing (every 4 N collisions: many of them within
/// the last 128 collisions of a 12-particle gas): the set equals the ids an observer saw.
#[test]
fn collapse_report_names_the_particles_that_collided_last() {
    let mut collapses = 0;
    for seed in 0..40 {
        let params = MdParams {
            n_particles: 12,
            packing_fraction: 0.5,
            ..MdParams::default()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut sim: Simulation<DVec2> = Simulation::new(&params, &mut rng).expect("init");
        sim.set_alpha(0.05).expect("alpha");
        let mut log = Log::default();
        let Err(MdError::InelasticCollapse { i, j, report, .. }) =
            sim.advance(Stop::at_collisions(200_000), &mut log)
        else {
            continue;
        };
        collapses += 1;
        assert!(
            sim.event_counts().rebases >= 2,
            "re-basings must fall in the window"
        );
        // The ring: the logged collisions plus the one that raised the error.
        let last = &log.0[log.0.len().saturating_sub(report.collisions - 1)..];
        let mut ids: Vec<usize> = last.iter().flat_map(|&(_, a, b)| [a, b]).collect();
        ids.extend([i, j]);
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(report.particles, ids, "seed {seed}");
    }
    assert!(collapses >= 5, "only {collapses} of 40 seeds collapsed");
}
