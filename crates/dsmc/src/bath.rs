//! The bath: the prescribed homogeneous-cooling-state velocity distribution the collision
//! partners are drawn from, at unit temperature (velocities in units of `sqrt(T/m)`; scale by
//! the thermal speed of the current Haff temperature).
//!
//! # Distribution
//! In the reduced energy `x = m v^2 / (2 T)` every isotropic distribution of this module has the
//! form `f(v) = f_M(v) P(x)`, with `f_M` the Maxwellian at temperature `T` and
//!
//! - Maxwellian: `P = 1`;
//! - first Sonine (E 11): `P(x) = 1 + (c*/4)(x^2 - (d+2) x + d(d+2)/4)` = [`sonine_factor`],
//!   clipped at zero where it is negative (only for `c* < 0`, i.e. `1/sqrt 2 < alpha < 1`, at
//!   large `x`), and renormalised. The clipped mass `integral f_M max(0, -P) dv` (relative to
//!   the unclipped total, which is 1) is reported. For `0 <= alpha <= 1/sqrt 2`, `c* >= 0` and
//!   `P >= 1 - c* (d+2)/8 > 0` everywhere (its minimum, at `x = (d+2)/2`), so nothing is
//!   clipped; the largest `c*` is at `alpha = 0`, `c* = 32/(9 + 24 d)` (0.395 for spheres, 0.561
//!   for disks; minimum of `P` 0.753 and 0.719).
//!
//! # Exact sampling by composition and rejection
//! Under `f_M`, `x` is Gamma(d/2) distributed and the direction is uniform. Write
//! `P(x) = p0 + p1 x + p2 x^2` and `P+(x) = sum_k max(p_k, 0) x^k >= max(P, 0)`. Then
//! `f_M P+` is a positive mixture of Gamma(d/2 + k) laws in `x` with weights
//! `max(p_k, 0) (d/2)_k` (rising factorials: `integral x^(a-1+k) e^-x = Gamma(a) (a)_k`).
//! Draw a component, draw `x` from it, accept with probability `max(P(x), 0) / P+(x)`: the
//! accepted `x` has the clipped density exactly (von Neumann rejection, e.g. Devroye,
//! *Non-Uniform Random Variate Generation* (1986), II.3). The acceptance rate is
//! `integral f_M max(P,0) / integral f_M P+`, `1 / (1 + c* d (d+2)/8)` for `c* > 0` (0.84 at
//! alpha = 0.5, d = 3) and above 0.99 for `c* < 0`.
//!
//! The *speed-biased* bath `|v| f(v) / <|v|>` (the partner law of the second thinning stream,
//! see the `engine` module documentation) is the same construction with `x^((d-1)/2)` in place of `x^(d/2 - 1)`,
//! i.e. Gamma((d+1)/2 + k) components.
//!
//! # Moments
//! Normalisation, clipped mass, `<|c|>`, `<c^2>` and `<c^4>` of the clipped law are computed by
//! composite Simpson quadrature in `u = sqrt(x)`, split at the root of `P` (where `max(P, 0)` has
//! a kink), to ~1e-13 relative accuracy.

use haff_theory::{c_star, sonine_factor, Dim};
use rand::RngCore;

use crate::rng::{open01, unit_vector, Variates};

/// Which bath shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BathKind {
    /// First-Sonine HCS distribution (E 11), clipped at zero where negative.
    FirstSonine,
    /// Maxwellian at the Haff temperature.
    Maxwellian,
}

impl BathKind {
    /// Stable name, as in configs: `first_sonine` or `maxwellian`.
    pub fn name(self) -> &'static str {
        match self {
            BathKind::FirstSonine => "first_sonine",
            BathKind::Maxwellian => "maxwellian",
        }
    }
}

/// Upper limit of the quadrature in `u = sqrt(x)`: `e^(-144)` is far below double precision.
const U_MAX: f64 = 12.0;
/// Simpson intervals per quadrature piece (even).
const SIMPSON_INTERVALS: usize = 20_000;

/// One mixture for composition-rejection sampling of `x`.
#[derive(Clone, Debug)]
struct Mixture {
    /// Cumulative component probabilities (last = 1).
    cumulative: [f64; 3],
    /// Whether the rejection step is needed (`P+ != max(P, 0)` somewhere).
    reject: bool,
}

/// The bath at unit temperature: shape, its moments, and exact samplers.
#[derive(Clone, Debug)]
pub struct Bath {
    kind: BathKind,
    dim: Dim,
    c_star: f64,
    /// `P(x) = p[0] + p[1] x + p[2] x^2`.
    p: [f64; 3],
    /// `max(p_k, 0)`.
    p_plus: [f64; 3],
    clipped_mass: f64,
    mean_speed: f64,
    mean_square_speed: f64,
    mean_fourth_speed: f64,
    plain: Mixture,
    biased: Mixture,
}

/// Rising factorial `(a)_k` for `k` in 0..=2.
fn rising(a: f64, k: usize) -> f64 {
    match k {
        0 => 1.0,
        1 => a,
        _ => a * (a + 1.0),
    }
}

impl Bath {
    /// The bath of restitution coefficient `alpha` in dimension `dim`. For
    /// [`BathKind::FirstSonine`], `c*` is (E 12) ([`c_star`]); [`BathKind::Maxwellian`] has
    /// `c* = 0`.
    pub fn new(kind: BathKind, alpha: f64, dim: Dim) -> Bath {
        let c = match kind {
            BathKind::FirstSonine => c_star(alpha, dim),
            BathKind::Maxwellian => 0.0,
        };
        // Coefficients of the quadratic P from its values at x = 0, 1, 2 (second differences),
        // so that the polynomial itself is only written once, in haff_theory::sonine_factor.
        let (f0, f1, f2) = (
            sonine_factor(0.0, c, dim),
            sonine_factor(1.0, c, dim),
            sonine_factor(2.0, c, dim),
        );
        let p2 = 0.5 * (f2 - 2.0 * f1 + f0);
        let p1 = f1 - f0 - p2;
        let p = [f0, p1, p2];
        let p_plus = p.map(|pk| pk.max(0.0));
        let d = dim.as_f64();
        let mixture = |a: f64| {
            let w: [f64; 3] = std::array::from_fn(|k| p_plus[k] * rising(a, k));
            let total: f64 = w.iter().sum();
            let cumulative = [w[0] / total, (w[0] + w[1]) / total, 1.0];
            Mixture {
                cumulative,
                reject: p.iter().any(|&pk| pk < 0.0),
            }
        };
        let mut bath = Bath {
            kind,
            dim,
            c_star: c,
            p,
            p_plus,
            clipped_mass: 0.0,
            mean_speed: 0.0,
            mean_square_speed: 0.0,
            mean_fourth_speed: 0.0,
            plain: mixture(0.5 * d),
            biased: mixture(0.5 * (d + 1.0)),
        };
        let clipped = bath.maxwellian_mean(|x| (-bath.polynomial(x)).max(0.0));
        let norm = bath.maxwellian_mean(|x| bath.polynomial(x).max(0.0));
        bath.clipped_mass = clipped;
        bath.mean_speed =
            bath.maxwellian_mean(|x| bath.polynomial(x).max(0.0) * (2.0 * x).sqrt()) / norm;
        bath.mean_square_speed =
            bath.maxwellian_mean(|x| bath.polynomial(x).max(0.0) * 2.0 * x) / norm;
        bath.mean_fourth_speed =
            bath.maxwellian_mean(|x| bath.polynomial(x).max(0.0) * 4.0 * x * x) / norm;
        bath
    }

    /// The shape.
    pub fn kind(&self) -> BathKind {
        self.kind
    }

    /// The Sonine coefficient used (`0` for the Maxwellian).
    pub fn c_star(&self) -> f64 {
        self.c_star
    }

    /// `P(x)` unclipped (the bracket of (E 11)).
    #[inline]
    pub fn polynomial(&self, x: f64) -> f64 {
        self.p[0] + x * (self.p[1] + x * self.p[2])
    }

    /// Clipped mass `integral f_M max(0, -P) dv` (dimensionless, relative to the unclipped total
    /// 1): zero unless `c* < 0`.
    pub fn clipped_mass(&self) -> f64 {
        self.clipped_mass
    }

    /// `<|c|>` of the (clipped, normalised) bath, `c = v / sqrt(T/m)`. Maxwellian:
    /// `sqrt(8/pi)` (d = 3), `sqrt(pi/2)` (d = 2).
    pub fn mean_speed(&self) -> f64 {
        self.mean_speed
    }

    /// `<c^2>` of the clipped bath (`d` up to the clipped mass).
    pub fn mean_square_speed(&self) -> f64 {
        self.mean_square_speed
    }

    /// `<c^4>` of the clipped bath.
    pub fn mean_fourth_speed(&self) -> f64 {
        self.mean_fourth_speed
    }

    /// Kurtosis coefficient `a2 = d <c^4> / ((d+2) <c^2>^2) - 1` of the clipped bath
    /// (van Noije & Ernst 1998; `c*/2` up to the clipped mass).
    pub fn a2(&self) -> f64 {
        let d = self.dim.as_f64();
        d * self.mean_fourth_speed / ((d + 2.0) * self.mean_square_speed.powi(2)) - 1.0
    }

    /// Mean relative speed of two independent bath particles over that of two Maxwellians at
    /// the same temperature, `R = <|c - c1|>_f / <|c - c1|>_M`: the factor by which the collision
    /// frequency of the bath differs from `nu0` (E 35). A tagged particle distributed like the bath
    /// therefore suffers on average `2 tau R` collisions by reduced time `tau` (E 36).
    ///
    /// First Sonine (E 11), `a2 = c*/2`: `R = 1 - a2/16 - 15 a2^2/1024`, exact for the unclipped
    /// polynomial in any dimension (Gaussian moments over the centre-of-mass and relative
    /// velocities `G = (c + c1)/2`, `g = c - c1`, which are independent under `f_M f_M`; the linear
    /// term is the known first-Sonine correction of the collision frequency, van Noije & Ernst,
    /// Granular Matter 1, 57 (1998); the same computation with `|g|^3` gives the cooling-rate
    /// factor `1 + 3 a2/16 + 9 a2^2/1024` of Brilliantov & Pöschel, Kinetic Theory of Granular
    /// Gases (OUP 2004)). For `c* < 0` (`alpha > 1/sqrt 2`) the clipping removes the mass
    /// [`Bath::clipped_mass`] (below 1e-4) at high speeds, which changes `R` by a few times that
    /// mass, i.e. below 1e-3 of `R` (not included). Maxwellian bath: 1. Dimensionless.
    pub fn collision_rate_factor(&self) -> f64 {
        let a2 = 0.5 * self.c_star;
        1.0 - a2 / 16.0 - 15.0 * a2 * a2 / 1024.0
    }

    /// Largest positive root of `P`, if any (where the clipping starts).
    fn positive_root(&self) -> Option<f64> {
        let [c0, c1, c2] = self.p;
        if c2 >= 0.0 {
            // c* >= 0: P stays positive (its minimum is 1 - c*(d+2)/8 > 0 for alpha in [0,1]).
            return None;
        }
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc <= 0.0 {
            return None;
        }
        let root = (-c1 - disc.sqrt()) / (2.0 * c2);
        (root > 0.0).then_some(root)
    }

    /// `E_M[g(x)]`, the mean of `g(x)` under the unit Maxwellian, `x = c^2/2` (Gamma(d/2)):
    /// `(2 / Gamma(d/2)) integral_0^inf u^(d-1) e^(-u^2) g(u^2) du`, composite Simpson, split at
    /// the root of `P`.
    pub fn maxwellian_mean(&self, g: impl Fn(f64) -> f64) -> f64 {
        let d = self.dim.as_usize() as i32;
        let prefactor = 2.0 / self.dim.gamma_half_dim();
        let integrand = |u: f64| u.powi(d - 1) * (-u * u).exp() * g(u * u);
        let mut edges = vec![0.0];
        if let Some(root) = self.positive_root() {
            if root.sqrt() < U_MAX {
                edges.push(root.sqrt());
            }
        }
        edges.push(U_MAX);
        let mut total = 0.0;
        for w in edges.windows(2) {
            total += simpson(&integrand, w[0], w[1], SIMPSON_INTERVALS);
        }
        prefactor * total
    }

    /// Draws `x` from the mixture of Gamma(`a0` + k) components (`a0` = d/2 or (d+1)/2) and
    /// accepts with probability `max(P, 0)/P+`. `draw(k)` returns a Gamma(a0 + k) variate plus
    /// whatever the caller needs to build the velocity.
    #[inline]
    fn compose<R: RngCore, T>(
        &self,
        mixture: &Mixture,
        rng: &mut R,
        mut draw: impl FnMut(&mut R, usize) -> (f64, T),
    ) -> (f64, T) {
        loop {
            let k = if mixture.cumulative[0] >= 1.0 {
                0
            } else {
                let u = open01(rng);
                // Explicit comparisons: an iterator search costs more than the draw here.
                if u < mixture.cumulative[0] {
                    0
                } else if u < mixture.cumulative[1] {
                    1
                } else {
                    2
                }
            };
            let (x, extra) = draw(rng, k);
            if !mixture.reject {
                return (x, extra);
            }
            let plus = self.p_plus[0] + x * (self.p_plus[1] + x * self.p_plus[2]);
            if open01(rng) * plus < self.polynomial(x) {
                return (x, extra);
            }
        }
    }

    /// A velocity from the bath at unit temperature (units `sqrt(T/m)`).
    #[inline]
    pub fn sample<R: RngCore, const D: usize>(&self, rng: &mut R, variates: &Variates) -> [f64; D] {
        self.sample_with_speed(rng, variates).0
    }

    /// [`Bath::sample`] and the speed `|c|` of the velocity.
    #[inline]
    pub fn sample_with_speed<R: RngCore, const D: usize>(
        &self,
        rng: &mut R,
        variates: &Variates,
    ) -> ([f64; D], f64) {
        let (x, c) = self.compose(&self.plain, rng, |rng, k| {
            // Gamma(d/2) in x is |N|^2/2 of a d-dimensional normal vector, whose direction is
            // uniform; a Gamma(d/2 + k) speed keeps that direction and adds k exponentials.
            // Plain loops in the hot paths: `array::from_fn` is not always inlined.
            let mut c0 = [0.0; D];
            for c in c0.iter_mut() {
                *c = variates.normal.sample(rng);
            }
            let x0 = 0.5 * c0.iter().map(|v| v * v).sum::<f64>();
            if k == 0 {
                return (x0, c0);
            }
            let x = x0 + variates.gamma_int(rng, k as u32);
            let scale = (x / x0).sqrt();
            (x, c0.map(|v| v * scale))
        });
        (c, (2.0 * x).sqrt())
    }

    /// A velocity from the speed-biased bath `|c| f(c) / <|c|>` at unit temperature.
    #[inline]
    pub fn sample_speed_biased<R: RngCore, const D: usize>(
        &self,
        rng: &mut R,
        variates: &Variates,
    ) -> [f64; D] {
        self.sample_speed_biased_with_speed(rng, variates).0
    }

    /// [`Bath::sample_speed_biased`] and the speed `|c|` of the velocity.
    #[inline]
    pub fn sample_speed_biased_with_speed<R: RngCore, const D: usize>(
        &self,
        rng: &mut R,
        variates: &Variates,
    ) -> ([f64; D], f64) {
        let (x, _) = self.compose(&self.biased, rng, |rng, k| {
            // Gamma((d+1)/2 + k): integer shape 2 + k for d = 3; 3/2 + k = N^2/2 + Gamma(1 + k)
            // for d = 2.
            let x = if D == 3 {
                variates.gamma_int(rng, 2 + k as u32)
            } else {
                let z = variates.normal.sample(rng);
                0.5 * z * z + variates.gamma_int(rng, 1 + k as u32)
            };
            (x, ())
        });
        let speed = (2.0 * x).sqrt();
        (unit_vector::<R, D>(rng).map(|u| u * speed), speed)
    }
}

/// Composite Simpson rule of `f` on `[a, b]` with `n` (even) intervals.
fn simpson(f: &impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut sum = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(a + i as f64 * h);
    }
    sum * h / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use haff_theory::a2;
    use std::f64::consts::PI;

    #[test]
    fn polynomial_matches_theory() {
        for dim in Dim::ALL {
            let bath = Bath::new(BathKind::FirstSonine, 0.6, dim);
            for x in [0.0, 0.3, 2.5, 11.0] {
                let expected = sonine_factor(x, c_star(0.6, dim), dim);
                assert!((bath.polynomial(x) - expected).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn quadrature_reproduces_closed_moments() {
        for dim in Dim::ALL {
            let d = dim.as_f64();
            // Maxwellian: <|c|> closed forms, <c^2> = d, a2 = 0.
            let m = Bath::new(BathKind::Maxwellian, 0.8, dim);
            let mean_speed = match dim {
                Dim::Three => (8.0 / PI).sqrt(),
                Dim::Two => (PI / 2.0).sqrt(),
            };
            assert!((m.mean_speed() - mean_speed).abs() < 1e-12);
            assert!((m.mean_square_speed() - d).abs() < 1e-12);
            assert!(m.a2().abs() < 1e-12);
            assert_eq!(m.clipped_mass(), 0.0);
            // First Sonine without clipping: normalised, <c^2> = d, a2 = c*/2 exactly.
            for alpha in [0.3, 0.5, 0.6] {
                let b = Bath::new(BathKind::FirstSonine, alpha, dim);
                assert_eq!(b.clipped_mass(), 0.0);
                assert!((b.maxwellian_mean(|x| b.polynomial(x)) - 1.0).abs() < 1e-12);
                assert!((b.mean_square_speed() - d).abs() < 1e-11);
                assert!((b.a2() - a2(alpha, dim)).abs() < 1e-11, "{}", b.a2());
            }
        }
    }

    #[test]
    fn clipping_happens_only_for_negative_c_star() {
        for dim in Dim::ALL {
            for alpha in [0.75, 0.8, 0.9, 0.95, 0.99] {
                let b = Bath::new(BathKind::FirstSonine, alpha, dim);
                assert!(b.c_star() < 0.0);
                assert!(b.clipped_mass() > 0.0 && b.clipped_mass() < 1e-4, "{alpha}");
            }
            assert_eq!(
                Bath::new(BathKind::FirstSonine, 1.0, dim).clipped_mass(),
                0.0
            );
        }
    }
}
