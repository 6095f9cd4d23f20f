//! Long cooling runs: the velocity rescale keeps engine numbers O(1) while the
//! real temperature falls by 40 orders of magnitude along Haff's law, and a
//! rescale does not change the sequence of collisions.

use haff_md::{
    CollisionRecord, EventObserver, MdParams, NoObserver, Simulation, Stop, Vector,
    Xoshiro256PlusPlus,
};
use haff_md::{DVec2, DVec3};
use haff_theory::zeta_star;
use rand::SeedableRng;

#[derive(Default)]
struct Pairs(Vec<(usize, usize)>);

impl EventObserver for Pairs {
    fn on_collision(&mut self, ev: &CollisionRecord) {
        // Unordered: when both partners hold the same candidate, which one's event it is
        // depends on the last bit of the two (equal up to round-off) times.
        self.0.push((ev.i.min(ev.j), ev.i.max(ev.j)));
    }
}

/// Collision pairs of a run from the same seed until the real temperature has fallen by 1e-3.
fn pairs_until_cooled<V: Vector>(rescale_below: f64) -> (Vec<(usize, usize)>, u64, f64) {
    let params = MdParams {
        n_particles: 300,
        packing_fraction: 0.2,
        alpha: 0.5,
        rescale_below,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("init");
    let mut pairs = Pairs::default();
    while sim.temperature() > 1e-3 {
        let target = sim.collisions() + 10;
        sim.advance(Stop::at_collisions(target), &mut pairs)
            .expect("advance");
    }
    (pairs.0, sim.event_counts().rescales, sim.temperature())
}

fn rescale_keeps_the_sequence<V: Vector>() {
    let (with, rescales, t_with) = pairs_until_cooled::<V>(1e-2);
    // The smallest rescale_below: no rescale before T has fallen by 1e-12.
    let (without, none, t_without) = pairs_until_cooled::<V>(haff_md::params::MIN_RESCALE_BELOW);
    assert!(rescales >= 1, "the run must cross a rescale");
    assert_eq!(none, 0);
    let same = with
        .iter()
        .zip(&without)
        .take_while(|(a, b)| a == b)
        .count();
    eprintln!(
        "d={}: {} and {} collisions, identical for the first {same}; T = {t_with:e} / {t_without:e}",
        V::D,
        with.len(),
        without.len()
    );
    assert_eq!(with.len(), without.len(), "collision counts differ");
    assert_eq!(
        same,
        with.len(),
        "the collision sequences differ from collision {same} on"
    );
}

#[test]
fn rescale_does_not_change_the_collision_sequence_2d() {
    rescale_keeps_the_sequence::<DVec2>();
}

#[test]
fn rescale_does_not_change_the_collision_sequence_3d() {
    rescale_keeps_the_sequence::<DVec3>();
}

/// 2D, 200 disks at phi = 0.02, alpha = 0.5: cool until T_real < 1e-40. ln T_real
/// must fall linearly in tau = collisions / N with slope -2 zeta*(alpha) (Haff's
/// law in the reduced time of (E 36)), within 3%; real time and T stay finite and
/// positive, and the engine temperature stays O(1).
#[test]
fn cooling_by_forty_orders_of_magnitude_follows_haff() {
    let alpha = 0.5;
    let params = MdParams {
        n_particles: 200,
        packing_fraction: 0.02,
        alpha,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(40);
    let mut sim: Simulation<DVec2> = Simulation::new(&params, &mut rng).expect("init");
    sim.set_alpha(1.0).expect("alpha");
    sim.equilibrate(20.0).expect("equilibrate");
    sim.set_alpha(alpha).expect("alpha");
    let n = sim.n() as u64;
    let mut samples = Vec::new();
    let mut last_time = 0.0;
    while sim.ln_temperature() > (1e-40f64).ln() {
        sim.advance(
            Stop::at_collisions(sim.collisions() + n / 2),
            &mut NoObserver,
        )
        .expect("advance");
        let t = sim.real_time();
        let temp = sim.temperature();
        assert!(
            t.is_finite() && t > last_time,
            "real time {t} after {last_time}"
        );
        assert!(temp.is_finite() && temp > 0.0, "T_real = {temp}");
        assert!((sim.ln_temperature() - temp.ln()).abs() < 1e-9 * temp.ln().abs().max(1.0));
        let te = sim.engine_temperature();
        assert!(te > 1e-3 && te <= 1.0 + 1e-9, "engine temperature {te}");
        last_time = t;
        // tau (E 36) is half the collisions per particle in the dilute limit.
        samples.push((0.5 * sim.collisions_per_particle(), sim.ln_temperature()));
    }
    assert!(sim.temperature() < 1e-40);
    assert!(sim.event_counts().rescales > 15);
    // Least-squares slope of ln T vs tau after the first 5 collisions per particle.
    let fit: Vec<(f64, f64)> = samples.into_iter().filter(|s| s.0 > 5.0).collect();
    let m = fit.len() as f64;
    let (sx, sy) = fit.iter().fold((0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1));
    let (mx, my) = (sx / m, sy / m);
    let sxy: f64 = fit.iter().map(|s| (s.0 - mx) * (s.1 - my)).sum();
    let sxx: f64 = fit.iter().map(|s| (s.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let expected = -2.0 * zeta_star(alpha, haff_theory::Dim::Two);
    eprintln!(
        "ln T slope {slope:.5} vs -2 zeta* = {expected:.5} (rel. {:+.4}); tau = {:.1}, real time {:e}, {} rescales",
        slope / expected - 1.0,
        0.5 * sim.collisions_per_particle(),
        sim.real_time(),
        sim.event_counts().rescales
    );
    assert!(
        (slope / expected - 1.0).abs() < 0.03,
        "slope {slope} vs {expected}"
    );
    assert!(sim.max_overlap() < 1e-9);
}
