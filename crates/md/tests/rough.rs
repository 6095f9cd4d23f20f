//! Rough particles in the MD engine (`Simulation::enable_rotation`) against mechanics and the
//! smooth engine (docs/kinetic_theory.md §9.1):
//!
//! - `beta = -1`: the translational state is the smooth engine's bit for bit, and the real
//!   spins never change.
//! - Per collision, at every `(alpha, beta)`: linear momentum conserved, the pair's angular
//!   momentum about the contact `r_ij x (m dv_i) + I (d omega_i + d omega_j)` conserved to
//!   1e-12, and the energy lost equal to `(1/4)(1 - alpha^2) g_n^2 + (m_t/2)(1 - beta^2) g_t^2`
//!   (`haff_theory::rough::Rough::energy_loss`) to 1e-12 relative, with `g_n`, `g_t` from the
//!   state before the collision.
//! - `alpha = 1`, `beta = +1`: total energy (translation + rotation) conserved to 1e-10 over
//!   2e5 collisions (both elastic limits: `beta = -1` is the smooth engine's test).
//! - The state round trip: a rough engine saved and restored continues bit for bit.

use haff_md::{
    CollisionRecord, DVec2, DVec3, EventObserver, MdParams, NoObserver, Roughness, Simulation,
    Stop, Vector, Xoshiro256PlusPlus,
};
use haff_theory::rough::Rough;
use haff_theory::Dim;
use rand::SeedableRng;

fn params(n: usize, phi: f64, alpha: f64) -> MdParams {
    MdParams {
        n_particles: n,
        packing_fraction: phi,
        alpha,
        // No rescale inside the per-collision checks (velocities must keep their units).
        rescale_below: 1e-12,
        ..MdParams::default()
    }
}

fn rough_sim<V: Vector>(
    p: &MdParams,
    beta: f64,
    kappa: f64,
    start_ratio: f64,
    seed: u64,
) -> Simulation<V> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut sim: Simulation<V> = Simulation::new(p, &mut rng).expect("init");
    let mut spin_rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5eed);
    sim.enable_rotation(Roughness { beta, kappa }, start_ratio, &mut spin_rng)
        .expect("rough");
    sim
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn embed<V: Vector>(v: V) -> [f64; 3] {
    let mut e = [0.0; 3];
    for (k, x) in e.iter_mut().enumerate().take(V::D) {
        *x = v.get(k);
    }
    e
}

#[derive(Default)]
struct Last(Option<CollisionRecord>);
impl EventObserver for Last {
    fn on_collision(&mut self, r: &CollisionRecord) {
        self.0 = Some(*r);
    }
}

fn per_collision_mechanics<V: Vector>(alpha: f64, beta: f64, kappa: f64) {
    let dim = Dim::new(V::D as u32).unwrap();
    let p = params(400, 0.2, alpha);
    let mut sim = rough_sim::<V>(&p, beta, kappa, 1.0, 31);
    let theory = Rough::new(alpha, beta, kappa, dim).unwrap();
    let l = sim.box_side();
    for k in 1..=300u64 {
        let before_v: Vec<V> = sim.velocities().collect();
        let before_w: Vec<[f64; 3]> = (0..sim.n()).map(|i| sim.spin(i).unwrap()).collect();
        let mut last = Last::default();
        sim.advance(Stop::at_collisions(k), &mut last)
            .expect("advance");
        let rec = last.0.expect("a collision");
        let (i, j) = (rec.i, rec.j);
        // At contact (the engine stops right after the collision).
        let r = embed((sim.position(i) - sim.position(j)).minimum_image(l));
        let rn = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let s = r.map(|x| x / rn);
        let dvi = embed(sim.velocity(i) - before_v[i]);
        let dvj = embed(sim.velocity(j) - before_v[j]);
        for c in 0..3 {
            assert!((dvi[c] + dvj[c]).abs() < 1e-12, "momentum, collision {k}");
        }
        let (wi, wj) = (sim.spin(i).unwrap(), sim.spin(j).unwrap());
        // L about the contact: r_ij x dv_i + (kappa sigma/2)(dW_i + dW_j), sigma = 1.
        let orbital = cross(r, dvi);
        for c in 0..3 {
            let spin = 0.5 * kappa * (wi[c] - before_w[i][c] + wj[c] - before_w[j][c]);
            assert!(
                (orbital[c] + spin).abs() < 1e-12,
                "angular momentum, collision {k}: {} vs {}",
                orbital[c],
                spin
            );
        }
        // The energy lost against the closed form with the pre-collision g_n and g_t.
        let g = embed(before_v[i] - before_v[j]);
        let wsum = [
            before_w[i][0] + before_w[j][0],
            before_w[i][1] + before_w[j][1],
            before_w[i][2] + before_w[j][2],
        ];
        let sw = cross(s, wsum);
        let gn = g[0] * s[0] + g[1] * s[1] + g[2] * s[2];
        let gt: Vec<f64> = (0..3).map(|c| g[c] - gn * s[c] + sw[c]).collect();
        let gt_norm = gt.iter().map(|x| x * x).sum::<f64>().sqrt();
        let expected = theory.energy_loss(1.0, gn, gt_norm);
        let scale = 0.5 * (gn * gn + gt_norm * gt_norm) + 1e-300;
        assert!(
            (rec.energy_loss - expected).abs() < 1e-12 * scale.max(1.0),
            "energy loss, collision {k}: {} vs {expected}",
            rec.energy_loss
        );
    }
}

#[test]
fn every_collision_conserves_momentum_and_angular_momentum_and_loses_the_right_energy() {
    for (alpha, beta) in [(0.8, 0.4), (1.0, 1.0), (0.5, -0.6), (0.9, 0.0)] {
        per_collision_mechanics::<DVec2>(alpha, beta, 0.5);
        per_collision_mechanics::<DVec3>(alpha, beta, 0.4);
    }
}

fn elastic_rough_energy<V: Vector>(kappa: f64) {
    let p = params(2000, 0.1, 1.0);
    let mut sim = rough_sim::<V>(&p, 1.0, kappa, 2.5, 44);
    let e0 = sim.kinetic_energy_exact() + sim.rotational_kinetic_energy().unwrap();
    for c in 1..=10u64 {
        sim.advance(Stop::at_collisions(20_000 * c), &mut NoObserver)
            .expect("advance");
        let e = sim.kinetic_energy_exact() + sim.rotational_kinetic_energy().unwrap();
        assert!(
            ((e - e0) / e0).abs() < 1e-10,
            "d = {}: energy {e} vs {e0}",
            V::D
        );
        let tracked = sim.kinetic_energy() + sim.rotational_kinetic_energy().unwrap();
        assert!(((tracked - e0) / e0).abs() < 1e-10, "tracked {tracked}");
    }
}

#[test]
fn elastic_perfectly_rough_particles_conserve_energy() {
    elastic_rough_energy::<DVec2>(0.5);
    elastic_rough_energy::<DVec3>(0.4);
}

fn smooth_limit<V: Vector>() {
    let p = MdParams {
        n_particles: 1000,
        packing_fraction: 0.1,
        alpha: 0.7,
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut smooth: Simulation<V> = Simulation::new(&p, &mut rng).expect("init");
    let mut spun = rough_sim::<V>(&p, -1.0, 0.4, 3.0, 5);
    let w0: Vec<[f64; 3]> = (0..spun.n())
        .map(|i| spun.angular_velocity_real(i).unwrap())
        .collect();
    smooth
        .advance(Stop::at_collisions(100_000), &mut NoObserver)
        .expect("advance");
    spun.advance(Stop::at_collisions(100_000), &mut NoObserver)
        .expect("advance");
    let (a, b) = (smooth.snapshot(), spun.snapshot());
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.velocities, b.velocities);
    assert_eq!(a.real_time.to_bits(), b.real_time.to_bits());
    assert!(
        spun.event_counts().rescales > 0,
        "the run must cross rescales"
    );
    for (i, w) in w0.iter().enumerate() {
        let now = spun.angular_velocity_real(i).unwrap();
        for c in 0..3 {
            assert!(
                (now[c] - w[c]).abs() <= 1e-12 * w[c].abs().max(1.0),
                "spin {i}"
            );
        }
    }
}

#[test]
fn smooth_rough_particles_are_the_smooth_engine() {
    smooth_limit::<DVec2>();
    smooth_limit::<DVec3>();
}

fn roundtrip<V: Vector>() {
    let p = MdParams {
        n_particles: 500,
        packing_fraction: 0.15,
        alpha: 0.8,
        ..MdParams::default()
    };
    let mut a = rough_sim::<V>(&p, 0.3, 0.4, 1.0, 9);
    a.advance(Stop::at_collisions(20_000), &mut NoObserver)
        .expect("advance");
    let bytes = a.state_bytes();
    let mut b: Simulation<V> = Simulation::from_state_bytes(&bytes).expect("restore");
    assert_eq!(b.roughness(), a.roughness());
    a.advance(Stop::at_collisions(60_000), &mut NoObserver)
        .expect("advance");
    b.advance(Stop::at_collisions(60_000), &mut NoObserver)
        .expect("advance");
    assert_eq!(a.snapshot().bits(), b.snapshot().bits());
    // A truncated rough section is refused, not read as smooth.
    let cut = &bytes[..bytes.len() - 16];
    assert!(Simulation::<V>::from_state_bytes(cut).is_err());
}

#[test]
fn a_rough_state_round_trips_bit_for_bit() {
    roundtrip::<DVec2>();
    roundtrip::<DVec3>();
}

/// A mixture: per collision, momentum `m_i dv_i + m_j dv_j`, the pair's angular momentum about
/// the contact `r_ij x m_i dv_i + (kappa m sigma/2)_i dW_i + (kappa m sigma/2)_j dW_j` (to
/// 1e-12) and the energy lost `(mu/2)(1 - alpha^2) g_n^2 + (m_t/2)(1 - beta^2) g_t^2`,
/// `m_t = 1/(1/mu + 1/(kappa_i m_i) + 1/(kappa_j m_j))`, with the pair's `beta` (like or
/// unlike), from the state before the collision, written out here from the mechanics.
fn mixture_mechanics<V: Vector>() {
    use haff_md::params::{Mixture, Species};
    let (masses, diameters, kappas) = ([1.0, 3.0], [1.0, 1.6], [0.4_f64, 0.25]);
    let (beta, beta0, alpha) = (0.3, -0.2, 0.8);
    let p = MdParams {
        n_particles: 400,
        packing_fraction: 0.2,
        alpha,
        rescale_below: 1e-12,
        mixture: Some(Mixture {
            species: vec![
                Species {
                    name: "gas".into(),
                    count: 360,
                    mass: masses[0],
                    diameter: diameters[0],
                },
                Species {
                    name: "big".into(),
                    count: 40,
                    mass: masses[1],
                    diameter: diameters[1],
                },
            ],
            alpha0: None,
        }),
        ..MdParams::default()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(77);
    let mut sim: Simulation<V> = Simulation::new(&p, &mut rng).expect("init");
    let mut spin_rng = Xoshiro256PlusPlus::seed_from_u64(78);
    let kappa = if V::D == 2 { [0.5, 1.0] } else { kappas };
    sim.enable_rotation_species(
        &haff_md::SpeciesRoughness {
            beta,
            beta0: Some(beta0),
            kappa: kappa.to_vec(),
        },
        1.0,
        &mut spin_rng,
    )
    .expect("rough mixture");
    let l = sim.box_side();
    let mut unlike = 0;
    for k in 1..=400u64 {
        let before_v: Vec<V> = sim.velocities().collect();
        let before_w: Vec<[f64; 3]> = (0..sim.n()).map(|i| sim.spin(i).unwrap()).collect();
        let mut last = Last::default();
        sim.advance(Stop::at_collisions(k), &mut last)
            .expect("advance");
        let rec = last.0.expect("a collision");
        let (i, j) = (rec.i, rec.j);
        let (a, b) = (sim.species(i), sim.species(j));
        unlike += usize::from(a != b);
        let (mi, mj) = (masses[a], masses[b]);
        let r = embed((sim.position(i) - sim.position(j)).minimum_image(l));
        let rn = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let s = r.map(|x| x / rn);
        let dvi = embed(sim.velocity(i) - before_v[i]);
        let dvj = embed(sim.velocity(j) - before_v[j]);
        let scale = 1.0 + embed(before_v[i]).iter().map(|x| x.abs()).sum::<f64>();
        for c in 0..3 {
            assert!(
                (mi * dvi[c] + mj * dvj[c]).abs() < 1e-12 * scale,
                "momentum, collision {k}"
            );
        }
        let (wi, wj) = (sim.spin(i).unwrap(), sim.spin(j).unwrap());
        let orbital = cross(r, dvi.map(|x| x * mi));
        for c in 0..3 {
            let spin = 0.5 * kappa[a] * mi * diameters[a] * (wi[c] - before_w[i][c])
                + 0.5 * kappa[b] * mj * diameters[b] * (wj[c] - before_w[j][c]);
            assert!(
                (orbital[c] + spin).abs() < 1e-12 * scale,
                "angular momentum, collision {k}: {} vs {spin}",
                orbital[c]
            );
        }
        let g = embed(before_v[i] - before_v[j]);
        let wsum: Vec<f64> = (0..3).map(|c| before_w[i][c] + before_w[j][c]).collect();
        let sw = cross(s, [wsum[0], wsum[1], wsum[2]]);
        let gn = g[0] * s[0] + g[1] * s[1] + g[2] * s[2];
        let gt2: f64 = (0..3).map(|c| (g[c] - gn * s[c] + sw[c]).powi(2)).sum();
        let mu = mi * mj / (mi + mj);
        let m_t = 1.0 / (1.0 / mu + 1.0 / (kappa[a] * mi) + 1.0 / (kappa[b] * mj));
        let bt = if a == b { beta } else { beta0 };
        let expected =
            0.5 * mu * (1.0 - alpha * alpha) * gn * gn + 0.5 * m_t * (1.0 - bt * bt) * gt2;
        assert!(
            (rec.energy_loss - expected).abs() < 1e-12 * (1.0 + gn * gn + gt2),
            "energy loss, collision {k}: {} vs {expected}",
            rec.energy_loss
        );
    }
    assert!(
        unlike > 10,
        "too few unlike collisions ({unlike}) to test them"
    );
    // The state round trip keeps the mixture's spins and tables.
    let bytes = sim.state_bytes();
    let mut back: Simulation<V> = Simulation::from_state_bytes(&bytes).expect("restore");
    assert_eq!(back.species_roughness(), sim.species_roughness());
    sim.advance(Stop::at_collisions(2_000), &mut NoObserver)
        .expect("advance");
    back.advance(Stop::at_collisions(2_000), &mut NoObserver)
        .expect("advance");
    assert_eq!(sim.snapshot().bits(), back.snapshot().bits());
}

#[test]
fn rough_mixture_collisions_conserve_momentum_and_angular_momentum_with_masses() {
    mixture_mechanics::<DVec2>();
    mixture_mechanics::<DVec3>();
}
