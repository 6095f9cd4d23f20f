//! The converged Boltzmann–Lorentz solution for an intruder (`haff_theory::intruder::converged`,
//! the Galerkin solver on the intruder's own thermal scale, docs/kinetic_theory.md §8.7) against
//! what is known independently: the self-diffusion solver for the gas's own particle (bit for
//! bit), the closed first-Sonine forms at K = 1 (whose collision integrals are checked by Monte
//! Carlo in `tests/intruder.rs`), equipartition of an elastic mixture, the exact Lorentz-gas
//! coefficient for a light elastic intruder, and the exactness of the first Sonine value for a
//! heavy one. The solver is deterministic; the bands are its quadrature and truncation errors.

use haff_theory::intruder::{
    converged, d0_first_sonine, d0_reference, gas_cooling_rate, lorentz_exact_over_first_sonine,
    temperature_ratio, GasModel, Intruder,
};
use haff_theory::lorentz::{CoolingRate, TracerState, Weight};
use haff_theory::{a2, Dim, IsotropicDistribution, LorentzProblem};

#[test]
fn the_gas_particle_as_intruder_is_the_self_diffusion_solver_bit_for_bit() {
    for dim in [Dim::Two, Dim::Three] {
        for alpha in [0.5, 0.9] {
            let p = Intruder::same_as_gas(alpha).unwrap();
            let bath = IsotropicDistribution::sonine(dim, &[a2(alpha, dim)]).unwrap();
            let mut reference = LorentzProblem::converged(dim, alpha, bath.clone());
            reference.tracer = TracerState::Stationary { terms: 6 };
            let mut intruder = LorentzProblem::intruder(
                dim,
                alpha,
                bath,
                CoolingRate::FirstSonine,
                (alpha, p.momentum_transfer(), p.cross_section_ratio(dim)),
                1.0,
                1.0,
                6,
            )
            .unwrap();
            intruder.weight = reference.weight;
            let a = reference.d_star_sequence(6).unwrap();
            let b = intruder.d_star_sequence(6).unwrap();
            assert_eq!(a, b, "d = {}, alpha = {alpha}", dim.as_usize());
            assert_eq!(
                reference.tracer_moments().unwrap(),
                intruder.tracer_moments().unwrap()
            );
        }
    }
}

#[test]
fn one_term_with_maxwellians_is_the_closed_first_sonine_form() {
    // Both quadrature branches: the partner (gas) integrated first (M <= 4) and the tracer first
    // (M = 100, where the gas is 10 times wider than the intruder in its unit).
    let cases = [
        (1.0 / 16.0, 1.0, 0.7, 0.7),
        (0.5, 2.0, 0.9, 0.6),
        (4.0, 0.5, 0.8, 1.0),
        (16.0, 1.0, 0.7, 0.7),
        (100.0, 1.0, 0.95, 0.9),
    ];
    for dim in [Dim::Two, Dim::Three] {
        for &(mass_ratio, size_ratio, alpha, alpha0) in &cases {
            let p = Intruder::new(mass_ratio, size_ratio, alpha, alpha0).unwrap();
            let gamma = temperature_ratio(&p, dim).unwrap();
            let mut problem = LorentzProblem::intruder(
                dim,
                alpha,
                IsotropicDistribution::maxwellian(dim),
                CoolingRate::Value(gas_cooling_rate(alpha, dim)),
                (alpha0, p.momentum_transfer(), p.cross_section_ratio(dim)),
                mass_ratio,
                gamma,
                2,
            )
            .unwrap();
            problem.tracer = TracerState::Maxwellian;
            problem.weight = Weight::Maxwellian;
            // D/D0 of the gas; the closed form is in (T/m)/nu0 = D0 (2/d).
            let galerkin = problem.d_star(1).unwrap() * 0.5 * dim.as_f64();
            let closed = d0_first_sonine(&p, gamma, dim).unwrap();
            assert!(
                (galerkin / closed - 1.0).abs() < 1e-9,
                "d = {}, M = {mass_ratio}: {galerkin} vs {closed}",
                dim.as_usize()
            );
        }
    }
}

#[test]
fn an_elastic_intruder_in_an_elastic_gas_is_in_equipartition() {
    for dim in [Dim::Two, Dim::Three] {
        for (mass_ratio, size_ratio) in [(1.0 / 16.0, 0.5), (16.0, 2.0), (100.0, 1.0)] {
            let p = Intruder::new(mass_ratio, size_ratio, 1.0, 1.0).unwrap();
            let c = converged(&p, dim, GasModel::Maxwellian, 4, 6, None).unwrap();
            assert!(
                (c.temperature_ratio - 1.0).abs() < 1e-8,
                "{}",
                c.temperature_ratio
            );
            assert!(c.tracer_a2.abs() < 1e-8, "{}", c.tracer_a2);
        }
    }
}

#[test]
fn a_light_elastic_intruder_converges_to_the_lorentz_gas() {
    // The Galerkin values of an elastic (symmetric, positive) problem rise monotonically to the
    // exact one (Rayleigh–Ritz); the Laguerre expansion of the exact a ~ phi_M (a/w ~ 1/c)
    // converges algebraically, so the remainder after K = 16 is estimated from the last two
    // steps as a power-law tail, d_K K/(p - 1), and must account for the gap to the exact ratio
    // 32/(9 pi) (spheres), 3 pi/8 (disks) within a quarter of itself.
    for dim in [Dim::Two, Dim::Three] {
        let p = Intruder::new(1e-5, 1.0, 1.0, 1.0).unwrap();
        let c = converged(&p, dim, GasModel::Maxwellian, 16, 4, None).unwrap();
        let s = &c.sequence;
        let exact = lorentz_exact_over_first_sonine(dim);
        for k in 1..s.len() {
            assert!(s[k] > s[k - 1] && s[k] < exact, "K = {}: {s:?}", k + 1);
        }
        let (d15, d16) = (s[14] - s[13], s[15] - s[14]);
        let power = (d16 / d15).ln() / (15.0f64 / 16.0).ln();
        let tail = d16 * 16.0 / (power - 1.0);
        let gap = exact - s[15];
        println!(
            "d = {}: D0*(16) = {:.6}, exact {exact:.6}, gap {gap:.2e}, power-law tail {tail:.2e} (p = {power:.2})",
            dim.as_usize(),
            s[15]
        );
        assert!((gap - tail).abs() < 0.25 * tail, "gap {gap} tail {tail}");
    }
}

#[test]
fn a_heavy_intruder_makes_the_first_sonine_value_exact() {
    // m0/m = 1000, an inelastic intruder in an elastic gas (gamma = (1 + alpha0)/2 + O(1/M)):
    // the converged D0 equals the first-Sonine one (the Brownian limit) to O(m/m0).
    for dim in [Dim::Two, Dim::Three] {
        let p = Intruder::new(1000.0, 1.0, 1.0, 0.8).unwrap();
        let gamma = temperature_ratio(&p, dim).unwrap();
        let first = d0_first_sonine(&p, gamma, dim).unwrap() / d0_reference(&p, dim);
        let c = converged(&p, dim, GasModel::Maxwellian, 8, 6, None).unwrap();
        assert!(
            (c.temperature_ratio / gamma - 1.0).abs() < 1e-3,
            "{} {gamma}",
            c.temperature_ratio
        );
        assert!(
            (c.d0_star / first - 1.0).abs() < 1e-3,
            "{} {first}",
            c.d0_star
        );
    }
}

#[test]
fn the_answer_does_not_depend_on_the_velocity_unit() {
    // The basis is built on a reference temperature; the converged gamma and D0* must not
    // depend on it beyond the truncation (spheres, M = 16, omega = 2, alpha = 0.7, first-Sonine
    // gas).
    let dim = Dim::Three;
    let p = Intruder::new(16.0, 2.0, 0.7, 0.7).unwrap();
    let gamma = temperature_ratio(&p, dim).unwrap();
    let a = converged(&p, dim, GasModel::FirstSonine, 12, 10, Some(gamma)).unwrap();
    let b = converged(&p, dim, GasModel::FirstSonine, 12, 10, Some(1.25 * gamma)).unwrap();
    assert!((a.temperature_ratio / b.temperature_ratio - 1.0).abs() < 1e-5);
    let band = 3.0 * (a.spread_last_terms + b.spread_last_terms);
    assert!(
        (a.d0_star - b.d0_star).abs() < band.max(1e-5),
        "{} {}",
        a.d0_star,
        b.d0_star
    );
}

/// The second Sonine approximation (`second_sonine`, docs/kinetic_theory.md §8.11) in its exact
/// limits: equal elastic particles give the classical second Chapman–Enskog approximation,
/// `59/58` (spheres) and `43/42` (disks) times the first (Chapman & Cowling §10.51); a light
/// elastic intruder gives the Lorentz gas's two-term Galerkin value `13/12` (spheres) and
/// `11/10` (disks), derived in §8.11 from `nu(c) ~ c` (mass corrections `O(M)`: band `0.2 M`,
/// the measured correction is `0.08 M`-`0.11 M`); a heavy intruder gives the first Sonine value
/// (exact in the Brownian limit; corrections `O(1/M)`: band `1/M`).
#[test]
fn the_second_sonine_approximation_meets_its_exact_limits() {
    use haff_theory::intruder::{d0_star_first_sonine, second_sonine};
    for (dim, equal, lorentz) in [
        (Dim::Three, 59.0 / 58.0, 13.0 / 12.0),
        (Dim::Two, 43.0 / 42.0, 11.0 / 10.0),
    ] {
        let same = Intruder::same_as_gas(1.0).unwrap();
        let (gamma, d) = second_sonine(&same, dim, GasModel::FirstSonine).unwrap();
        assert!((gamma - 1.0).abs() < 1e-12, "{gamma}");
        assert!((d - equal).abs() < 1e-12, "{dim:?}: {d} vs {equal}");
        for m in [1e-3, 1e-5] {
            let light = Intruder::new(m, 1.0, 1.0, 1.0).unwrap();
            let (_, d) = second_sonine(&light, dim, GasModel::Maxwellian).unwrap();
            assert!(
                (d - lorentz).abs() < 0.2 * m + 1e-9,
                "{dim:?}, M = {m}: {d} vs {lorentz}"
            );
        }
        for m in [1e3, 1e5] {
            let heavy = Intruder::new(m, 1.0, 1.0, 0.8).unwrap();
            let (gamma, d) = second_sonine(&heavy, dim, GasModel::Maxwellian).unwrap();
            let first = d0_star_first_sonine(&heavy, dim).unwrap().unwrap();
            let g = temperature_ratio(&heavy, dim).unwrap();
            assert!(
                (d / first - 1.0).abs() < 1.0 / m,
                "{dim:?}, M = {m}: {d} vs {first}"
            );
            assert!((gamma / g - 1.0).abs() < 1.0 / m, "{gamma} vs {g}");
        }
    }
}
