use haff_md::order::{bond_order, default_cutoff};
use haff_md::{DVec2, DVec3, MdParams, Simulation, Vector, Xoshiro256PlusPlus};
use rand::SeedableRng;
use std::time::Instant;

fn probe<V: Vector>(n: usize, phi: f64, seed: u64) {
    let params = MdParams { n_particles: n, packing_fraction: phi, ..MdParams::default() };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let t = Instant::now();
    let mut sim: Simulation<V> = Simulation::new(&params, &mut rng).expect("start");
    let t_start = t.elapsed().as_secs_f64();
    let cutoff = default_cutoff(V::DIM, sim.number_density());
    let o = bond_order(&sim, cutoff).unwrap();
    let t = Instant::now();
    sim.equilibrate(20.0).unwrap();
    let t_eq = t.elapsed().as_secs_f64();
    let o2 = bond_order(&sim, cutoff).unwrap();
    let mut lat: Simulation<V> = Simulation::new_lattice(&params, &mut rng).expect("lattice");
    let o3 = bond_order(&lat, cutoff).unwrap();
    lat.equilibrate(20.0).unwrap();
    let o4 = bond_order(&lat, cutoff).unwrap();
    eprintln!("d={} N={n} phi={phi}: start {t_start:.2}s eq {t_eq:.2}s  value {:.4} (rand {:.4}, S6 {:.2}, z {:.2}) after eq {:.4} S6 {:.2} | lattice {:.4} after eq {:.4}",
        V::D, o.value, o.random_level(), o.correlated_bonds(), 2.0*o.bonds as f64/n as f64, o2.value, o2.correlated_bonds(), o3.value, o4.value);
}

#[test]
#[ignore]
fn probe_all() {
    for seed in 1..4 {
        probe::<DVec3>(4000, 0.45, seed);
        probe::<DVec3>(4000, 0.49, seed);
        probe::<DVec3>(4000, 0.50, seed);
        probe::<DVec2>(4000, 0.6, seed);
        probe::<DVec2>(4000, 0.7, seed);
    }
}

#[test]
#[ignore]
fn probe_2d() {
    for seed in 1..8 {
        probe::<DVec2>(4000, 0.6, seed);
        probe::<DVec2>(4000, 0.7, seed);
    }
    for seed in 1..3 {
        probe::<DVec2>(16000, 0.7, seed);
        probe::<DVec3>(16000, 0.49, seed);
    }
}

#[test]
#[ignore]
fn timing() {
    let case = std::env::var("DENSE_CASE").unwrap_or_default();
    let mut parts = case.split(':');
    let d: usize = parts.next().unwrap().parse().unwrap();
    let phi: f64 = parts.next().unwrap().parse().unwrap();
    let n: usize = parts.next().unwrap().parse().unwrap();
    let params = MdParams { n_particles: n, packing_fraction: phi, ..MdParams::default() };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let t = Instant::now();
    if d == 2 {
        let sim: Simulation<DVec2> = Simulation::new(&params, &mut rng).unwrap();
        eprintln!("start {:.2} s, mem {} B/particle", t.elapsed().as_secs_f64(), sim.memory_bytes() / n);
        let o = bond_order(&sim, default_cutoff(V2, sim.number_density())).unwrap();
        eprintln!("psi6 {:.5} random {:.5}", o.value, o.random_level());
    } else {
        let sim: Simulation<DVec3> = Simulation::new(&params, &mut rng).unwrap();
        eprintln!("start {:.2} s, mem {} B/particle", t.elapsed().as_secs_f64(), sim.memory_bytes() / n);
        let o = bond_order(&sim, default_cutoff(V3, sim.number_density())).unwrap();
        eprintln!("q6 {:.5} random {:.5}", o.value, o.random_level());
    }
    eprintln!("estimated peak {} B/particle", haff_md::estimated_peak_bytes(if d == 2 { V2 } else { V3 }, n, 0) / n as u64);
}
const V2: haff_theory::Dim = haff_theory::Dim::Two;
const V3: haff_theory::Dim = haff_theory::Dim::Three;
