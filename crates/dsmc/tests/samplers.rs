//! The samplers: bath distributions, impact directions, collision rate, clipped mass.

use haff_dsmc::rng::{block_rng, Variates, Ziggurat};
use haff_dsmc::{impact, Bath, BathKind, Units};
use haff_theory::{a2, c_star, nu0, sonine_factor, Dim};

/// Mean and standard error of a batch of per-batch means.
fn batch_stats(batches: &[f64]) -> (f64, f64) {
    let n = batches.len() as f64;
    let m = batches.iter().sum::<f64>() / n;
    let var = batches.iter().map(|b| (b - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Draws `batches x per_batch` velocities and returns per-batch estimates of
/// (<c^2>, a2, <1/|c|>, <|c|>).
fn moments<const D: usize>(
    bath: &Bath,
    biased: bool,
    batches: usize,
    per_batch: usize,
) -> Vec<[f64; 4]> {
    let variates = Variates::new();
    let mut rng = block_rng(99, D as u64, biased as u64);
    let d = D as f64;
    (0..batches)
        .map(|_| {
            let (mut m2, mut m4, mut inv, mut m1) = (0.0, 0.0, 0.0, 0.0);
            for _ in 0..per_batch {
                let c: [f64; D] = if biased {
                    bath.sample_speed_biased(&mut rng, &variates)
                } else {
                    bath.sample(&mut rng, &variates)
                };
                let c2: f64 = c.iter().map(|x| x * x).sum();
                m2 += c2;
                m4 += c2 * c2;
                inv += 1.0 / c2.sqrt();
                m1 += c2.sqrt();
            }
            let n = per_batch as f64;
            let (m2, m4) = (m2 / n, m4 / n);
            [m2, d * m4 / ((d + 2.0) * m2 * m2) - 1.0, inv / n, m1 / n]
        })
        .collect()
}

fn check_plain_sampler<const D: usize>(dim: Dim) {
    for alpha in [0.5, 0.6] {
        let bath = Bath::new(BathKind::FirstSonine, alpha, dim);
        assert_eq!(bath.clipped_mass(), 0.0, "no clipping for c* > 0");
        let est = moments::<D>(&bath, false, 20, 100_000);
        let (m2, e2) = batch_stats(&est.iter().map(|e| e[0]).collect::<Vec<_>>());
        let (k, ek) = batch_stats(&est.iter().map(|e| e[1]).collect::<Vec<_>>());
        let expected_a2 = a2(alpha, dim);
        println!(
            "d={} alpha {alpha}: <c^2> = {m2:.5} +- {e2:.5} (d), a2 = {k:.5} +- {ek:.5} (c*/2 = {expected_a2:.5})",
            D
        );
        // <v^2> = d T/m and a2 = c*/2 (docs/physics.md) within 4 standard errors...
        assert!((m2 - D as f64).abs() < 4.0 * e2);
        assert!((k - expected_a2).abs() < 4.0 * ek);
        // ... and the kurtosis is resolved: a2 differs from the Maxwellian's 0 by > 10 s.e.
        assert!(k.abs() > 10.0 * ek);
    }
}

#[test]
fn first_sonine_sampler_has_the_right_temperature_and_kurtosis() {
    check_plain_sampler::<3>(Dim::Three);
    check_plain_sampler::<2>(Dim::Two);
}

fn check_biased_sampler<const D: usize>(dim: Dim) {
    // The speed-biased law |c| f(c)/<|c|> has <1/|c|> = 1/<|c|>_f and <|c|> = <c^2>_f/<|c|>_f.
    for (kind, alpha) in [
        (BathKind::Maxwellian, 0.8),
        (BathKind::FirstSonine, 0.5),
        (BathKind::FirstSonine, 0.9),
    ] {
        let bath = Bath::new(kind, alpha, dim);
        let est = moments::<D>(&bath, true, 20, 50_000);
        let (inv, e_inv) = batch_stats(&est.iter().map(|e| e[2]).collect::<Vec<_>>());
        let (m1, e_m1) = batch_stats(&est.iter().map(|e| e[3]).collect::<Vec<_>>());
        let mean = bath.mean_speed();
        assert!(
            (inv - 1.0 / mean).abs() < 4.0 * e_inv,
            "{kind:?} {alpha}: {inv}"
        );
        let expected = bath.mean_square_speed() / mean;
        assert!((m1 - expected).abs() < 4.0 * e_m1, "{kind:?} {alpha}: {m1}");
        // Also the plain sampler with clipping (alpha = 0.9) reproduces the clipped <c^2>.
        let plain = moments::<D>(&bath, false, 20, 50_000);
        let (m2, e2) = batch_stats(&plain.iter().map(|e| e[0]).collect::<Vec<_>>());
        assert!((m2 - bath.mean_square_speed()).abs() < 4.0 * e2);
    }
}

#[test]
fn speed_biased_sampler_is_the_speed_weighted_bath() {
    check_biased_sampler::<3>(Dim::Three);
    check_biased_sampler::<2>(Dim::Two);
}

/// Chi-square statistic of counts against a uniform expectation.
fn chi_square(counts: &[u64]) -> f64 {
    let n: u64 = counts.iter().sum();
    let e = n as f64 / counts.len() as f64;
    counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum()
}

/// Chi-square bound for `bins - 1` degrees of freedom: mean + 5 standard deviations.
fn chi_bound(bins: usize) -> f64 {
    let dof = (bins - 1) as f64;
    dof + 5.0 * (2.0 * dof).sqrt()
}

#[test]
fn impact_direction_has_the_hard_particle_weight() {
    let mut rng = block_rng(7, 0, 0);
    let n = 1_000_000;
    let bins = 20;
    // d = 3: s.g_hat = cos(theta) with density 2 cos(theta) on (0, 1), i.e. cos^2 uniform, and
    // a uniform azimuth about g.
    let g: [f64; 3] = [0.3, -1.2, 0.7];
    let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let gh = g.map(|x| x / gn);
    // An orthonormal basis (e1, e2) perpendicular to g_hat.
    let a = [1.0, 0.0, 0.0];
    let adot = a[0] * gh[0];
    let e1n = [a[0] - adot * gh[0], -adot * gh[1], -adot * gh[2]];
    let l = (e1n.iter().map(|x| x * x).sum::<f64>()).sqrt();
    let e1 = e1n.map(|x| x / l);
    let e2 = [
        gh[1] * e1[2] - gh[2] * e1[1],
        gh[2] * e1[0] - gh[0] * e1[2],
        gh[0] * e1[1] - gh[1] * e1[0],
    ];
    let mut cos2_counts = vec![0u64; bins];
    let mut phi_counts = vec![0u64; bins];
    for _ in 0..n {
        let w = impact(&g, gn, &mut rng);
        let wn = (w.iter().map(|x| x * x).sum::<f64>()).sqrt();
        let s = w.map(|x| x / wn);
        let mu = s[0] * gh[0] + s[1] * gh[1] + s[2] * gh[2];
        assert!(mu >= -1e-12, "w = (s.g) s points along g");
        // |w| = |s.g| = |g| cos(theta).
        assert!((wn - gn * mu).abs() < 1e-9 * gn);
        cos2_counts[((mu * mu * bins as f64) as usize).min(bins - 1)] += 1;
        let phi = (s[0] * e2[0] + s[1] * e2[1] + s[2] * e2[2])
            .atan2(s[0] * e1[0] + s[1] * e1[1] + s[2] * e1[2]);
        let u = (phi + std::f64::consts::PI) / (2.0 * std::f64::consts::PI);
        phi_counts[((u * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let (c1, c2) = (chi_square(&cos2_counts), chi_square(&phi_counts));
    println!(
        "d=3 impact: chi2(cos^2) = {c1:.1}, chi2(azimuth) = {c2:.1}, bound {:.1}",
        chi_bound(bins)
    );
    assert!(c1 < chi_bound(bins) && c2 < chi_bound(bins));

    // d = 2: s = cos t g_hat + sin t g_perp with density cos(t)/2: sin t uniform on (-1, 1).
    let g2: [f64; 2] = [-0.4, 0.9];
    let gn2 = (g2[0] * g2[0] + g2[1] * g2[1]).sqrt();
    let (gh2, gp2) = ([g2[0] / gn2, g2[1] / gn2], [-g2[1] / gn2, g2[0] / gn2]);
    let mut sin_counts = vec![0u64; bins];
    for _ in 0..n {
        let w = impact(&g2, gn2, &mut rng);
        let wn = (w[0] * w[0] + w[1] * w[1]).sqrt();
        let (c, s) = (
            (w[0] * gh2[0] + w[1] * gh2[1]) / wn,
            (w[0] * gp2[0] + w[1] * gp2[1]) / wn,
        );
        assert!(c >= -1e-12);
        assert!((wn - gn2 * c).abs() < 1e-9 * gn2);
        sin_counts[(((s + 1.0) * 0.5 * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let c3 = chi_square(&sin_counts);
    println!("d=2 impact: chi2(sin) = {c3:.1}");
    assert!(c3 < chi_bound(bins));
}

#[test]
fn collision_rule_conserves_momentum_and_loses_the_stated_energy() {
    // Applying w to both partners, v' = v - (1+alpha)/2 w, v1' = v1 + (1+alpha)/2 w, conserves
    // momentum and loses (m/4)(1 - alpha^2)(s.g)^2 (docs/physics.md), with |w| = |s.g|.
    let mut rng = block_rng(8, 0, 0);
    let alpha: f64 = 0.7;
    let v = [0.5, -0.2, 1.1];
    let v1 = [-0.3, 0.4, 0.2];
    let g: [f64; 3] = std::array::from_fn(|k| v[k] - v1[k]);
    let gn = g.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _ in 0..1000 {
        let w = impact(&g, gn, &mut rng);
        let h = 0.5 * (1.0 + alpha);
        let vp: [f64; 3] = std::array::from_fn(|k| v[k] - h * w[k]);
        let v1p: [f64; 3] = std::array::from_fn(|k| v1[k] + h * w[k]);
        let e = |a: &[f64; 3]| 0.5 * a.iter().map(|x| x * x).sum::<f64>();
        let sg2 = w.iter().map(|x| x * x).sum::<f64>();
        for k in 0..3 {
            assert!((vp[k] + v1p[k] - v[k] - v1[k]).abs() < 1e-14);
        }
        let loss = e(&v) + e(&v1) - e(&vp) - e(&v1p);
        assert!((loss - 0.25 * (1.0 - alpha * alpha) * sg2).abs() < 1e-13);
    }
}

/// The collision rate `n sigma^(d-1) Omega_d <|v - v1|>` averaged over a Maxwellian tagged
/// population and a Maxwellian bath equals nu0 of (E 35).
#[test]
fn maxwellian_collision_rate_is_nu0() {
    for dim in Dim::ALL {
        let units = Units::new(dim);
        let normal = Ziggurat::new();
        let mut rng = block_rng(4, 0, 0);
        let n = 1_000_000;
        let d = dim.as_usize();
        let (mut sum, mut sum2) = (0.0, 0.0);
        for _ in 0..n {
            let mut g2 = 0.0;
            for _ in 0..d {
                let g = normal.sample(&mut rng) - normal.sample(&mut rng);
                g2 += g * g;
            }
            let rate = units.rate_per_speed * g2.sqrt();
            sum += rate;
            sum2 += rate * rate;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        let expected = nu0(units.number_density, 1.0, 1.0, 1.0, dim);
        println!("d={d}: rate {mean:.5} +- {se:.5}, nu0 {expected:.5}");
        assert!((mean - expected).abs() < 4.0 * se);
    }
}

/// alpha = 0.9: the first-Sonine bracket is negative at large speeds; the clipped mass is
/// positive, tiny, and equal to an independent quadrature (midpoint rule over the speed in
/// velocity space, Maxwellian normalised explicitly).
#[test]
fn clipped_mass_at_alpha_0_9() {
    for dim in Dim::ALL {
        let alpha = 0.9;
        let bath = Bath::new(BathKind::FirstSonine, alpha, dim);
        let c = c_star(alpha, dim);
        let steps = 2_000_000;
        let h = 20.0 / steps as f64;
        let mut mass = 0.0;
        for i in 0..steps {
            let v = (i as f64 + 0.5) * h;
            // Shell measure times the unit Maxwellian: 4 pi v^2 (2 pi)^(-3/2) or 2 pi v (2 pi)^-1.
            let shell = match dim {
                Dim::Three => {
                    4.0 * std::f64::consts::PI * v * v / (2.0 * std::f64::consts::PI).powf(1.5)
                }
                Dim::Two => v,
            };
            let p = sonine_factor(0.5 * v * v, c, dim);
            mass += shell * (-0.5 * v * v).exp() * (-p).max(0.0) * h;
        }
        println!(
            "d={}: clipped mass {:.6e} (library), {:.6e} (independent quadrature)",
            dim.as_usize(),
            bath.clipped_mass(),
            mass
        );
        assert!(bath.clipped_mass() > 0.0 && bath.clipped_mass() < 1e-4);
        assert!((bath.clipped_mass() / mass - 1.0).abs() < 1e-5);
    }
}

/// The closed forms of `haff_dsmc::tracer` against Monte Carlo with this crate's samplers:
/// tagged velocities from the first-Sonine bath scaled to temperature `gamma` (so `a_t = a2`,
/// `a3 = 0`), partners from the bath at unit temperature, impact directions from the kernel.
/// `R = <|g|> / <|g|>_M` and `Z = -<|g| dv^2> / (d gamma <|g|>_M)`, with `<|g|>_M = 2
/// Gamma((d+1)/2) / Gamma(d/2)` for two unit Maxwellians (`nu0 / (n sigma^(d-1) Omega_d)`,
/// (E 35)). 2e6 pairs: standard errors ~5e-4 relative; checked at 4 of them.
#[test]
fn tracer_closed_forms_match_monte_carlo() {
    check_tracer::<2>(Dim::Two);
    check_tracer::<3>(Dim::Three);
}

fn check_tracer<const D: usize>(dim: Dim) {
    use haff_dsmc::tracer::{collision_rate, cooling_rate};
    let (alpha, gamma): (f64, f64) = (0.2, 1.3);
    let bath = Bath::new(BathKind::FirstSonine, alpha, dim);
    let a = bath.a2();
    let variates = Variates::new();
    let mut rng = block_rng(7, 3, D as u64);
    let d = D as f64;
    let mean_g_maxwell = match dim {
        Dim::Two => std::f64::consts::PI.sqrt(),
        Dim::Three => 4.0 / std::f64::consts::PI.sqrt(),
    };
    let (batches, per_batch) = (20, 100_000);
    let (mut rates, mut coolings) = (Vec::new(), Vec::new());
    for _ in 0..batches {
        let (mut sum_g, mut sum_gdv) = (0.0, 0.0);
        for _ in 0..per_batch {
            let v: [f64; D] = bath
                .sample::<_, D>(&mut rng, &variates)
                .map(|c| c * gamma.sqrt());
            let v1: [f64; D] = bath.sample(&mut rng, &variates);
            let mut g = [0.0; D];
            for k in 0..D {
                g[k] = v[k] - v1[k];
            }
            let g_norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
            let w = impact(&g, g_norm, &mut rng);
            let (mut v2, mut v2_after) = (0.0, 0.0);
            for k in 0..D {
                let after = v[k] - 0.5 * (1.0 + alpha) * w[k];
                v2 += v[k] * v[k];
                v2_after += after * after;
            }
            sum_g += g_norm;
            sum_gdv += g_norm * (v2_after - v2);
        }
        let n = per_batch as f64;
        rates.push(sum_g / n / mean_g_maxwell);
        coolings.push(-sum_gdv / n / (d * gamma * mean_g_maxwell));
    }
    let (r, er) = batch_stats(&rates);
    let (z, ez) = batch_stats(&coolings);
    let (r_theory, z_theory) = (
        collision_rate(gamma, a, 0.0, a),
        cooling_rate(gamma, a, 0.0, a, alpha, dim),
    );
    println!(
        "d={D}: R = {r:.5} +- {er:.5} (closed form {r_theory:.5}); Z = {z:.5} +- {ez:.5} \
         (closed form {z_theory:.5})"
    );
    assert!((r - r_theory).abs() < 4.0 * er, "R");
    assert!((z - z_theory).abs() < 4.0 * ez, "Z");
}
