//! Spatial dimension and every dimension-dependent constant of the theory.
//!
//! The paper (Brey et al., Phys. Fluids 12, 876 (2000)) writes its formulas
//! for general `d` with Gamma functions. Only `d = 2` (hard disks) and
//! `d = 3` (hard spheres) are physical here, so each Gamma-function
//! combination is written as its closed value in one `match` arm; no Gamma
//! function implementation is needed. Keeping all of them in this module
//! means a dimension-dependent factor can be checked in exactly one place.

use std::f64::consts::PI;

/// Square root of pi, `sqrt(pi)`; `f64::consts` has no such constant.
const SQRT_PI: f64 = 1.772_453_850_905_516;

/// Error of the theory crate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TheoryError {
    /// The requested spatial dimension is not modelled.
    #[error(
        "unsupported spatial dimension d = {0}: the theory is implemented for d in {{2, 3}} only"
    )]
    UnsupportedDimension(u32),
}

/// Spatial dimension `d` of the gas: hard disks (`Two`) or hard spheres (`Three`).
///
/// Serialises as the plain integer `2` or `3`; deserialising any other
/// integer fails with [`TheoryError::UnsupportedDimension`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "u32", into = "u32")]
pub enum Dim {
    /// `d = 2`: hard disks.
    Two,
    /// `d = 3`: hard spheres.
    Three,
}

impl TryFrom<u32> for Dim {
    type Error = TheoryError;

    #[inline]
    fn try_from(d: u32) -> Result<Self, Self::Error> {
        match d {
            2 => Ok(Dim::Two),
            3 => Ok(Dim::Three),
            other => Err(TheoryError::UnsupportedDimension(other)),
        }
    }
}

impl From<Dim> for u32 {
    #[inline]
    fn from(dim: Dim) -> u32 {
        match dim {
            Dim::Two => 2,
            Dim::Three => 3,
        }
    }
}

impl Dim {
    /// Both supported dimensions, for loops in tests and sweeps.
    pub const ALL: [Dim; 2] = [Dim::Two, Dim::Three];

    /// The dimension from its integer value; `Err` unless `d` is 2 or 3.
    #[inline]
    pub fn new(d: u32) -> Result<Dim, TheoryError> {
        Dim::try_from(d)
    }

    /// `d` as an index type (e.g. for array lengths).
    #[inline]
    pub fn as_usize(self) -> usize {
        u32::from(self) as usize
    }

    /// `d` as a float, for formulas.
    #[inline]
    pub fn as_f64(self) -> f64 {
        f64::from(u32::from(self))
    }

    /// `Gamma(d/2)`: `1` (d = 2), `sqrt(pi)/2` (d = 3). Appears in (E 32) and (E 35).
    #[inline]
    pub fn gamma_half_dim(self) -> f64 {
        match self {
            Dim::Two => 1.0,
            Dim::Three => 0.5 * SQRT_PI,
        }
    }

    /// `Gamma((d+3)/2)`: `Gamma(5/2) = 3 sqrt(pi)/4` (d = 2), `Gamma(3) = 2` (d = 3).
    /// Appears in (E 10) and (E A5).
    #[inline]
    pub fn gamma_half_dim_plus_three_halves(self) -> f64 {
        match self {
            Dim::Two => 0.75 * SQRT_PI,
            Dim::Three => 2.0,
        }
    }

    /// `pi^((d-1)/2)`: `sqrt(pi)` (d = 2), `pi` (d = 3). Appears in (E 10), (E 14),
    /// (E 32), (E 35), (E A5).
    #[inline]
    pub fn pi_power_half_dim_minus_one(self) -> f64 {
        match self {
            Dim::Two => SQRT_PI,
            Dim::Three => PI,
        }
    }

    /// `K_d = 2 pi^((d-1)/2) / Gamma(d/2)`, the prefactor of the Maxwellian
    /// collision frequency `nu0 = K_d n sigma^(d-1) sqrt(T/m)` (E 35):
    /// `K_2 = 2 sqrt(pi)`, `K_3 = 4 sqrt(pi)`. Dimensionless.
    ///
    /// It equals `2^(d-1)/sqrt(pi)` times the mean Maxwellian relative speed
    /// factor; written here as closed values so tests can check it against
    /// the Gamma-function form independently.
    #[inline]
    pub fn collision_frequency_prefactor(self) -> f64 {
        match self {
            Dim::Two => 2.0 * SQRT_PI,
            Dim::Three => 4.0 * SQRT_PI,
        }
    }

    /// Volume of the unit `d`-ball `v_d`: `pi` (d = 2), `4 pi / 3` (d = 3). Dimensionless.
    #[inline]
    pub fn unit_ball_volume(self) -> f64 {
        match self {
            Dim::Two => PI,
            Dim::Three => 4.0 * PI / 3.0,
        }
    }

    /// Packing (solid) fraction `phi = n v_d (sigma/2)^d` of particles of
    /// diameter `sigma` at number density `n` (docs/physics.md, Notation).
    /// Units: `n` in length^-d, `sigma` in length; `phi` dimensionless.
    #[inline]
    pub fn packing_fraction(self, number_density: f64, sigma: f64) -> f64 {
        number_density * self.unit_ball_volume() * (0.5 * sigma).powi(self.as_usize() as i32)
    }

    /// Number density `n = phi / (v_d (sigma/2)^d)`, the inverse of
    /// [`Dim::packing_fraction`]. Units: `sigma` in length; `n` in length^-d.
    #[inline]
    pub fn number_density(self, packing_fraction: f64, sigma: f64) -> f64 {
        packing_fraction / (self.unit_ball_volume() * (0.5 * sigma).powi(self.as_usize() as i32))
    }

    /// Side `L` of the cubic (square) periodic box holding `n_particles` particles of diameter
    /// `sigma` at packing fraction `phi`: `L^d = N v_d (sigma/2)^d / phi` (docs/physics.md,
    /// Notation), i.e. `L = (N / n)^(1/d)` with the number density of [`Dim::number_density`].
    /// Units: `sigma` in length, `L` in length. The MD engine and the config checks both use
    /// this one formula.
    #[inline]
    pub fn box_side(self, n_particles: usize, packing_fraction: f64, sigma: f64) -> f64 {
        let volume = n_particles as f64 / self.number_density(packing_fraction, sigma);
        match self {
            Dim::Two => volume.sqrt(),
            Dim::Three => volume.cbrt(),
        }
    }

    /// Contact value `g_e(phi)` of the pair correlation function, the Enskog
    /// factor of (E 45)-(E 46). Dimensionless; `phi` in `[0, close packing)`.
    ///
    /// - d = 2: Henderson, Mol. Phys. 30, 971 (1975): `(1 - 7 phi/16) / (1 - phi)^2`.
    /// - d = 3: Carnahan & Starling, J. Chem. Phys. 51, 635 (1969):
    ///   `(1 - phi/2) / (1 - phi)^3`.
    #[inline]
    pub fn contact_value(self, packing_fraction: f64) -> f64 {
        let phi = packing_fraction;
        let one_minus_phi = 1.0 - phi;
        match self {
            Dim::Two => (1.0 - 7.0 * phi / 16.0) / (one_minus_phi * one_minus_phi),
            Dim::Three => (1.0 - 0.5 * phi) / (one_minus_phi * one_minus_phi * one_minus_phi),
        }
    }

    /// Close-packing fraction: hexagonal disks `pi / (2 sqrt 3)` (d = 2),
    /// fcc/hcp spheres `pi / (3 sqrt 2)` (d = 3). Dimensionless; an upper
    /// bound for any configured packing fraction.
    #[inline]
    pub fn close_packing_fraction(self) -> f64 {
        match self {
            Dim::Two => PI / (2.0 * 3.0_f64.sqrt()),
            Dim::Three => PI / (3.0 * std::f64::consts::SQRT_2),
        }
    }

    /// `beta_d = pi^((d-1)/2) / Gamma((d+3)/2)`, the angular integral of (E A4) -> (E A5):
    /// `integral ds Theta(s.g) (s.g)^2 s = beta_d |g|^2 g_hat` over the unit sphere;
    /// `beta_2 = 4/3`, `beta_3 = pi/2`. Dimensionless.
    ///
    /// (d = 2: `integral_{-pi/2}^{pi/2} cos^3 = 4/3`; d = 3: `2 pi integral_0^1 c^3 dc = pi/2`.)
    #[inline]
    pub fn collision_angular_factor(self) -> f64 {
        match self {
            Dim::Two => 4.0 / 3.0,
            Dim::Three => 0.5 * PI,
        }
    }

    /// `sigma^(d-1)`, the collision cross-section scale (length for disks,
    /// area for spheres) in (E 10), (E 14), (E 32), (E 35), (E 36).
    #[inline]
    pub fn sigma_power(self, sigma: f64) -> f64 {
        match self {
            Dim::Two => sigma,
            Dim::Three => sigma * sigma,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_accepts_two_and_three_and_names_bad_values() {
        assert_eq!(Dim::new(2), Ok(Dim::Two));
        assert_eq!(Dim::new(3), Ok(Dim::Three));
        for bad in [0, 1, 4, 7] {
            let err = Dim::new(bad).unwrap_err();
            assert_eq!(err, TheoryError::UnsupportedDimension(bad));
            let message = err.to_string();
            assert!(message.contains(&bad.to_string()), "{message}");
            assert!(message.contains("{2, 3}"), "{message}");
        }
        assert_eq!(Dim::Two.as_usize(), 2);
        assert_eq!(Dim::Three.as_f64(), 3.0);
        assert_eq!(u32::from(Dim::Three), 3);
    }

    #[test]
    fn gamma_combinations_match_their_definitions() {
        // Gamma(x+1) = x Gamma(x), Gamma(1/2) = sqrt(pi): independent of the match arms' shortcuts.
        let gamma_half = PI.sqrt();
        let gamma_five_halves = 1.5 * 0.5 * gamma_half;
        assert!((Dim::Two.gamma_half_dim_plus_three_halves() - gamma_five_halves).abs() < 1e-15);
        assert!((Dim::Three.gamma_half_dim() - 0.5 * gamma_half).abs() < 1e-15);
        for dim in Dim::ALL {
            let d = dim.as_f64();
            let pi_power = PI.powf(0.5 * (d - 1.0));
            assert!((dim.pi_power_half_dim_minus_one() - pi_power).abs() < 1e-14);
            // K_d = 2 pi^((d-1)/2) / Gamma(d/2)  (E 35)
            let k_d = 2.0 * pi_power / dim.gamma_half_dim();
            assert!(
                (dim.collision_frequency_prefactor() - k_d).abs() < 1e-14,
                "{dim:?}"
            );
            // beta_d = pi^((d-1)/2) / Gamma((d+3)/2)  (E A5)
            let beta_d = pi_power / dim.gamma_half_dim_plus_three_halves();
            assert!(
                (dim.collision_angular_factor() - beta_d).abs() < 1e-14,
                "{dim:?}"
            );
        }
    }

    #[test]
    fn angular_factor_equals_the_hemisphere_integral() {
        // d = 2: integral over theta in (-pi/2, pi/2) of cos^3 theta, midpoint rule (converges fast).
        let steps = 20_000;
        let h = PI / steps as f64;
        let beta_2: f64 = (0..steps)
            .map(|i| (-0.5 * PI + (i as f64 + 0.5) * h).cos().powi(3) * h)
            .sum();
        assert!((beta_2 - Dim::Two.collision_angular_factor()).abs() < 1e-8);
        // d = 3: 2 pi integral_0^1 c^3 dc, midpoint rule.
        let h = 1.0 / steps as f64;
        let beta_3: f64 = 2.0
            * PI
            * (0..steps)
                .map(|i| ((i as f64 + 0.5) * h).powi(3) * h)
                .sum::<f64>();
        assert!((beta_3 - Dim::Three.collision_angular_factor()).abs() < 1e-8);
    }

    #[test]
    fn packing_fraction_round_trip_and_known_values() {
        // docs/physics.md: phi = pi n sigma^2 / 4 (d = 2), pi n sigma^3 / 6 (d = 3).
        let (n, sigma) = (0.3, 1.7);
        assert!((Dim::Two.packing_fraction(n, sigma) - PI * n * sigma * sigma / 4.0).abs() < 1e-15);
        assert!(
            (Dim::Three.packing_fraction(n, sigma) - PI * n * sigma.powi(3) / 6.0).abs() < 1e-15
        );
        for dim in Dim::ALL {
            let phi = dim.packing_fraction(n, sigma);
            assert!((dim.number_density(phi, sigma) - n).abs() < 1e-15 * n.max(1.0));
        }
        // The paper's MD: phi = 5e-4 disks -> n sigma^2 = 4 phi / pi = 6.366e-4.
        assert!((Dim::Two.number_density(5e-4, 1.0) - 6.366e-4).abs() < 5e-8);
    }

    #[test]
    fn close_packing_values() {
        assert!((Dim::Two.close_packing_fraction() - 0.906_899_682_117_108_9).abs() < 1e-15);
        assert!((Dim::Three.close_packing_fraction() - 0.740_480_489_693_061).abs() < 1e-15);
    }

    #[test]
    fn contact_values() {
        // docs/physics.md: g_e(5e-4) = 1.00078 for disks (the paper quotes 1.0008).
        assert!((Dim::Two.contact_value(5e-4) - 1.00078).abs() < 1e-5);
        for dim in Dim::ALL {
            assert_eq!(dim.contact_value(0.0), 1.0);
        }
        // First order in phi: the exact low-density contact value is 1 + n A(sigma), A = overlap
        // of two exclusion disks/spheres (radius sigma) at distance sigma. Spheres: A = 5 pi sigma^3/12,
        // so g_e = 1 + (5/2) phi, which Carnahan-Starling reproduces exactly. Disks:
        // A = (2 pi/3 - sqrt(3)/2) sigma^2, so g_e = 1 + (8/3 - 2 sqrt(3)/pi) phi = 1 + 1.5640 phi,
        // while Henderson's form has 25/16 = 1.5625 (an approximation good to 0.1 %).
        let phi = 1e-7;
        let slope_2 = (Dim::Two.contact_value(phi) - 1.0) / phi;
        let slope_3 = (Dim::Three.contact_value(phi) - 1.0) / phi;
        assert!((slope_3 - 2.5).abs() < 1e-5, "{slope_3}");
        assert!((slope_2 - 25.0 / 16.0).abs() < 1e-5, "{slope_2}");
        let exact_disk_slope = 8.0 / 3.0 - 2.0 * 3.0_f64.sqrt() / PI;
        assert!(
            (slope_2 / exact_disk_slope - 1.0).abs() < 1.5e-3,
            "{slope_2} vs {exact_disk_slope}"
        );
    }

    #[test]
    fn sigma_power_is_cross_section_scale() {
        assert_eq!(Dim::Two.sigma_power(3.0), 3.0);
        assert_eq!(Dim::Three.sigma_power(3.0), 9.0);
    }

    #[test]
    fn serde_uses_plain_integers() {
        // No serde_json dev-dependency: serde's own value deserializers drive the derive.
        use serde::de::{value::Error, IntoDeserializer};
        use serde::Deserialize;
        let three: Result<Dim, Error> = Dim::deserialize(3u32.into_deserializer());
        assert_eq!(three.unwrap(), Dim::Three);
        let two: Result<Dim, Error> = Dim::deserialize(2u32.into_deserializer());
        assert_eq!(two.unwrap(), Dim::Two);
        let five: Result<Dim, Error> = Dim::deserialize(5u32.into_deserializer());
        let message = five.unwrap_err().to_string();
        assert!(
            message.contains('5') && message.contains("{2, 3}"),
            "{message}"
        );
        // Serialisation goes through `into = "u32"`.
        assert_eq!(u32::from(Dim::Two), 2);
    }

    /// `L^d = N v_d (sigma/2)^d / phi`: 1000 disks at phi = 0.1 fill a square of side
    /// sqrt(1000 pi / 4 / 0.1); 500 spheres at 0.2, a cube of side cbrt(500 pi / 6 / 0.2).
    #[test]
    fn box_side_holds_the_packing_fraction() {
        let l2 = Dim::Two.box_side(1000, 0.1, 1.0);
        assert!((l2 / (1000.0 * PI / 4.0 / 0.1).sqrt() - 1.0).abs() < 1e-14);
        let l3 = Dim::Three.box_side(500, 0.2, 1.0);
        assert!((l3 / (500.0 * PI / 6.0 / 0.2).cbrt() - 1.0).abs() < 1e-14);
        for dim in Dim::ALL {
            let side = dim.box_side(777, 0.3, 2.0);
            let volume = side.powi(dim.as_usize() as i32);
            assert!((dim.packing_fraction(777.0 / volume, 2.0) / 0.3 - 1.0).abs() < 1e-14);
        }
    }
}
