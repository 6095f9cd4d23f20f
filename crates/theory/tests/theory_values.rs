//! Closed-form theory values and limits: the docs/physics.md table, the elastic
//! limit, Enskog factors, and the mutual consistency of (E 30)-(E 32),
//! (E 38)-(E 42) and (E 46).

use haff_theory::{
    c_star, d0, d0_enskog, d_star, d_star_elastic_form, d_star_first_sonine, d_star_gaussian_bath,
    diffusion_coefficient, msd_real, msd_reduced, msd_slope, nu0, nu_d, reduced_length_factor,
    reduced_slope_normalisation, reduced_wave_number, sine_decay_rate, zeta_star, DStarForm, Dim,
    HaffCooling, CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES,
    CHAPMAN_ENSKOG_SELF_DIFFUSION_SECOND_APPROX_SPHERES,
};
use std::f64::consts::PI;

/// docs/physics.md, "Theory values": alpha, c*(2), c*(3), D*(2), D*(3), zeta*(2), zeta*(3).
const TABLE: [[f64; 7]; 7] = [
    [0.5, 0.16580, 0.10492, 1.79326, 1.78755, 0.38083, 0.25246],
    [0.6, 0.07737, 0.04771, 1.56771, 1.56571, 0.32232, 0.21429],
    [0.7, 0.00437, 0.00261, 1.38429, 1.38421, 0.25510, 0.17004],
    [0.8, -0.04388, -0.02515, 1.23306, 1.23371, 0.17926, 0.11972],
    [0.9, -0.05372, -0.02912, 1.10676, 1.10734, 0.09452, 0.06316],
    [0.99, -0.00944, -0.00477, 1.00992, 1.01000, 0.00994, 0.00663],
    [1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0],
];

#[test]
fn physics_md_table_is_reproduced() {
    // The table is printed to 5 decimals, so a correct value differs from the printed
    // one by at most half a unit of the last digit, 5e-6 (plus float noise, 1e-12).
    // That is stricter than the brief's 1e-5 + 5e-6: a wrong coefficient anywhere in
    // (E 12), (E 14) or (E 31) shifts at least one entry by more than that.
    const ROUNDING: f64 = 5e-6 + 1e-12;
    let mut worst: f64 = 0.0;
    for row in TABLE {
        let alpha = row[0];
        for (k, dim) in Dim::ALL.into_iter().enumerate() {
            let checks = [
                ("c*", c_star(alpha, dim), row[1 + k]),
                ("D*", d_star_first_sonine(alpha, dim), row[3 + k]),
                ("zeta*", zeta_star(alpha, dim), row[5 + k]),
            ];
            for (what, computed, printed) in checks {
                let diff = (computed - printed).abs();
                worst = worst.max(diff);
                assert!(
                    diff <= ROUNDING,
                    "{what}(alpha = {alpha}, {dim:?}) = {computed:.8}, table {printed}"
                );
            }
        }
    }
    println!("largest |computed - table| = {worst:.2e}");
}

#[test]
fn elastic_limit() {
    for dim in Dim::ALL {
        assert_eq!(c_star(1.0, dim), 0.0);
        assert_eq!(zeta_star(1.0, dim), 0.0);
        for form in DStarForm::ALL {
            // The second Sonine approximation is the classical second Chapman–Enskog one at
            // alpha = 1: 59/58 (spheres; Chapman & Cowling, 3rd ed., §10.51), 43/42 (disks; the
            // same Galerkin problem in d = 2, docs/kinetic_theory.md §3.3, exact rationals).
            let elastic = match (form, dim) {
                (DStarForm::SecondSonine, Dim::Three) => 59.0 / 58.0,
                (DStarForm::SecondSonine, Dim::Two) => 43.0 / 42.0,
                _ => 1.0,
            };
            let got = d_star(form, 1.0, dim);
            assert!((got - elastic).abs() < 1e-15, "{form:?} {dim:?}: {got}");
        }
        // D = D0 and nu_D = 2 nu0 / d at alpha = 1 (E 30), (E 32).
        let (n, t, s, m) = (0.02, 1.3, 1.0, 2.0);
        let ratio = diffusion_coefficient(1.0, n, t, s, m, dim) / d0(n, t, s, m, dim);
        assert!((ratio - 1.0).abs() < 1e-15);
        let nu = nu0(n, t, s, m, dim);
        assert_eq!(nu_d(1.0, dim, nu), 2.0 * nu / dim.as_f64());
    }
}

#[test]
fn d_star_forms_agree_where_they_should() {
    for dim in Dim::ALL {
        for alpha in [0.3, 0.5, 0.8, 0.95] {
            // Gaussian bath = (E 31) with c* = 0; the first Sonine form differs from it by O(c*).
            let c = c_star(alpha, dim);
            let gaussian_by_hand = 4.0 / ((1.0 + alpha) * (1.0 + alpha));
            assert!((d_star_gaussian_bath(alpha) - gaussian_by_hand).abs() < 1e-15);
            let first = d_star_first_sonine(alpha, dim);
            let relative_shift = first / d_star_gaussian_bath(alpha) - 1.0;
            // (E 31): D*/D*_gauss = 1 / (1 - c (4 - 3 alpha) / (32 (1 + alpha))).
            let expected_shift =
                1.0 / (1.0 - c * (4.0 - 3.0 * alpha) / (32.0 * (1.0 + alpha))) - 1.0;
            assert!((relative_shift - expected_shift).abs() < 1e-14);
            // Cooling enhances diffusion beyond the elastic functional form (the paper's point).
            assert!(first > d_star_elastic_form(alpha));
            assert_eq!(d_star(DStarForm::FirstSonine, alpha, dim), first);
            assert_eq!(
                d_star(DStarForm::GaussianBath, alpha, dim),
                d_star_gaussian_bath(alpha)
            );
            assert_eq!(
                d_star(DStarForm::ElasticFunctionalForm, alpha, dim),
                2.0 / (1.0 + alpha)
            );
        }
    }
    let names: Vec<&str> = DStarForm::ALL.iter().map(|f| f.name()).collect();
    assert_eq!(
        names,
        [
            "first_sonine",
            "gaussian_bath",
            "elastic_form",
            "second_sonine",
            "modified_sonine"
        ]
    );
    for form in DStarForm::ALL {
        assert!(!form.description().is_empty());
    }
}

#[test]
fn d0_matches_the_collision_frequency_route() {
    // (E 32) is coded from Gamma(d/2) and pi^((d-1)/2); (d/2)(T/m)/nu0 uses K_d of (E 35).
    let (n, t, s, m): (f64, f64, f64, f64) = (0.013, 2.7, 1.4, 0.6);
    for dim in Dim::ALL {
        let d = dim.as_f64();
        let via_nu0 = 0.5 * d * (t / m) / nu0(n, t, s, m, dim);
        let e32 = d0(n, t, s, m, dim);
        assert!(
            (e32 / via_nu0 - 1.0).abs() < 1e-14,
            "{dim:?}: {e32} vs {via_nu0}"
        );
    }
    // docs/physics.md closed forms.
    let v = (t / m).sqrt();
    let sqrt_pi = PI.sqrt();
    assert!((d0(n, t, s, m, Dim::Two) / (v / (2.0 * sqrt_pi * n * s)) - 1.0).abs() < 1e-14);
    assert!(
        (d0(n, t, s, m, Dim::Three) / (3.0 * v / (8.0 * sqrt_pi * n * s * s)) - 1.0).abs() < 1e-14
    );
}

#[test]
fn e30_over_e32_is_e31() {
    let (n, t, s, m) = (0.04, 0.37, 1.1, 1.9);
    for dim in Dim::ALL {
        for alpha in [0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 1.0] {
            let ratio = diffusion_coefficient(alpha, n, t, s, m, dim) / d0(n, t, s, m, dim);
            let e31 = d_star_first_sonine(alpha, dim);
            assert!(
                (ratio / e31 - 1.0).abs() < 1e-13,
                "{dim:?} alpha {alpha}: {ratio} vs {e31}"
            );
        }
    }
}

#[test]
fn enskog_factors() {
    let (n, t, s, m, g) = (0.3, 1.0, 1.0, 1.0, 1.37);
    for dim in Dim::ALL {
        assert!((d0_enskog(n, t, s, m, dim, g) * g / d0(n, t, s, m, dim) - 1.0).abs() < 1e-15);
        let norm = reduced_slope_normalisation(n, t, s, m, dim, g);
        assert!((norm - 2.0 * dim.as_f64() * d0(n, t, s, m, dim) / g).abs() < 1e-14);
        // Enskog: nu0 and zeta both carry g_e (E 45); zeta* is unchanged.
        let boltzmann = HaffCooling::new(0.8, dim, n, t, s, m, 1.0);
        let enskog = HaffCooling::new(0.8, dim, n, t, s, m, g);
        assert!((enskog.zeta0() / boltzmann.zeta0() - g).abs() < 1e-14);
        assert_eq!(enskog.zeta_star, boltzmann.zeta_star);
    }
    // The paper's MD (Sec. IV): phi = 5e-4 disks, g_e = 1.0008 as quoted (1.00078 unrounded).
    assert!((Dim::Two.contact_value(5e-4) - 1.0008).abs() < 5e-5);
}

#[test]
fn msd_forms_are_mutually_consistent() {
    // d/dt of (E 40) along Haff's tau(t) must equal (E 39) with D0 at T(t): both
    // follow from (E 38) and (E 36); a central difference checks the chain rule.
    let (n, s, m, t0) = (0.01, 1.0, 1.0, 1.0);
    for dim in Dim::ALL {
        for alpha in [0.6, 0.9, 1.0] {
            let cooling = HaffCooling::new(alpha, dim, n, t0, s, m, 1.0);
            let ds = d_star_first_sonine(alpha, dim);
            let t = 7.0 / cooling.nu0_initial;
            let h = 1e-3 / cooling.nu0_initial;
            let real = |time: f64| msd_real(ds, cooling.tau(time), n, s, dim);
            let numeric = (real(t + h) - real(t - h)) / (2.0 * h);
            let predicted = msd_slope(ds, d0(n, cooling.temperature(t), s, m, dim), dim);
            // O(h^2) truncation of the difference: relative ~ (zeta0 h)^2 ~ 1e-6 * zeta*^2.
            assert!(
                (numeric / predicted - 1.0).abs() < 1e-7,
                "{dim:?} {alpha}: {numeric} vs {predicted}"
            );
            // (E 40) = (E 38) / factor^2.
            let f = reduced_length_factor(n, s, dim);
            assert!(
                (msd_real(ds, 3.0, n, s, dim) * f * f - msd_reduced(ds, 3.0, dim)).abs() < 1e-12
            );
        }
    }
    // Spheres: slope of <|dl|^2> against tau is 9/2 D* (docs/physics.md).
    assert_eq!(msd_reduced(1.0, 1.0, Dim::Three), 4.5);
    assert_eq!(msd_reduced(1.0, 1.0, Dim::Two), 2.0);
}

#[test]
fn sine_decay_matches_real_time_diffusion() {
    // In real time the amplitude obeys d ln A/dt = -D(t) q^2 (E 33); in tau, via dtau/dt = nu0/2,
    // the rate is D q^2 * 2/nu0, which must equal s_D = (d/4) D* k^2 (E 42).
    let (n, t, s, m) = (0.002, 0.45, 1.0, 1.0);
    let q = 2.0 * PI / 300.0;
    for dim in Dim::ALL {
        for alpha in [0.8, 1.0] {
            let ds = d_star_first_sonine(alpha, dim);
            let nu = nu0(n, t, s, m, dim);
            let per_tau = ds * d0(n, t, s, m, dim) * q * q * 2.0 / nu;
            let k = reduced_wave_number(q, n, s, dim);
            assert!((2.0 * q * (t / m).sqrt() / nu / k - 1.0).abs() < 1e-14);
            assert!((sine_decay_rate(ds, k, dim) / per_tau - 1.0).abs() < 1e-14);
        }
    }
}

// Successive Sonine approximations of the elastic hard-sphere D increase monotonically
// towards the converged value, which is a few percent above the first approximation
// (docs/physics.md): checked at compile time.
const _: () = {
    assert!(1.0 < CHAPMAN_ENSKOG_SELF_DIFFUSION_SECOND_APPROX_SPHERES);
    assert!(
        CHAPMAN_ENSKOG_SELF_DIFFUSION_SECOND_APPROX_SPHERES
            < CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES
    );
    assert!(CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES < 1.03);
};

#[test]
fn chapman_enskog_second_approximation_is_59_over_58() {
    let second = CHAPMAN_ENSKOG_SELF_DIFFUSION_SECOND_APPROX_SPHERES;
    assert!((second - 1.017_241_379_310_344_8).abs() < 1e-15);
}

/// docs/physics.md, "High-energy tail": `A zeta* = 2 sqrt2 Omega_d / K_d`, `sqrt(8/pi) = 1.596`
/// (disks) and `sqrt(pi/2) = 1.253` (spheres). `Omega_d`, the hemisphere integral of `s.g_hat`
/// in (E 2), is computed here by midpoint quadrature over the polar angle (not the crate's
/// constant), `K_d` from its definition (E 35) with `Gamma(1) = 1`, `Gamma(3/2) = sqrt(pi)/2`.
#[test]
fn tail_rate_is_the_loss_term_over_the_cooling_term() {
    let m = 200_000;
    let h = 0.5 * PI / m as f64;
    // d = 2: int_{-pi/2}^{pi/2} cos(t) dt; d = 3: 2 pi int_0^{pi/2} cos(t) sin(t) dt.
    let (mut omega2, mut omega3) = (0.0, 0.0);
    for k in 0..m {
        let t = (k as f64 + 0.5) * h;
        omega2 += 2.0 * t.cos() * h;
        omega3 += 2.0 * PI * t.cos() * t.sin() * h;
    }
    let k2 = 2.0 * PI.powf(0.5) / 1.0;
    let k3 = 2.0 * PI / (0.5 * PI.sqrt());
    for (dim, omega, k, quoted) in [
        (Dim::Two, omega2, k2, 1.596),
        (Dim::Three, omega3, k3, 1.253),
    ] {
        let zeta = zeta_star(0.5, dim);
        let a = haff_theory::lorentz::tail_rate(dim, zeta);
        let expected = 2.0 * 2f64.sqrt() * omega / (k * zeta);
        // Midpoint rule: relative error ~ h^2/24 ~ 2.6e-12.
        assert!(
            (a / expected - 1.0).abs() < 1e-9,
            "{dim:?}: {a} vs {expected}"
        );
        // The three decimals docs/physics.md quotes.
        assert!(
            (a * zeta - quoted).abs() < 5e-4,
            "{dim:?}: A zeta* = {}",
            a * zeta
        );
    }
    assert!(haff_theory::lorentz::tail_rate(Dim::Two, 0.0).is_infinite());
}
