//! An intruder (impurity, tracer limit) in the homogeneous cooling state of a dilute gas of
//! smooth inelastic hard disks or spheres: its temperature ratio `gamma = T0/T` and its
//! diffusion coefficient `D0` in the Maxwellian and first-Sonine approximations, the two
//! limits where the answer is known exactly (the Lorentz gas, the Brownian particle), and the
//! converged Boltzmann–Lorentz solution ([`converged`], the Galerkin solver of
//! [`crate::lorentz`] on the intruder's thermal scale).
//!
//! Derivations in docs/kinetic_theory.md §8 ("Intruders"); every formula below is derived there
//! from the Boltzmann–Lorentz collision integral with Maxwellian distributions of both species
//! (the intruder at `T0`, the gas at `T`). The sources the field uses for the same quantities —
//! Garzó & Dufty, Phys. Rev. E 60, 5706 (1999) (the temperature ratio), Garzó & Montanero,
//! Phys. Rev. E 69, 021301 (2004) (`D0`), Santos & Dufty, Phys. Rev. Lett. 86, 4823 (2001) (the
//! heavy intruder) — could not be read for this work, so no equation of theirs is cited; the
//! cooling rate and the collision frequency agree term by term with the polydisperse kinetic
//! theory implemented in the MFiX code (docs/kinetic_theory.md §8.6), and the collision
//! integrals are checked by Monte Carlo in `tests/intruder.rs`.
//!
//! # Parameters and units
//! Gas: mass `m`, diameter `sigma`, restitution `alpha`, temperature `T`, number density `n`.
//! Intruder: `mass_ratio M = m0/m`, `size_ratio omega = sigma0/sigma`, restitution `alpha0`
//! against the gas; contact distance `sigma12 = (sigma + sigma0)/2 = sigma (1 + omega)/2`.
//! Rates are in units of the gas's Maxwellian collision frequency `nu0` (E 35) at `T`;
//! diffusion coefficients in units of `(T/m)/nu0` unless said otherwise (reduced, like `D*`).

use crate::dim::Dim;
use std::f64::consts::{PI, SQRT_2};

/// Largest mass ratio `m0/m` (and smallest, its inverse) accepted: beyond it the root of the
/// temperature balance loses digits to the `1 + M/gamma` cancellation.
pub const MAX_MASS_RATIO: f64 = 1e8;

/// Largest size ratio `sigma0/sigma` (and smallest, its inverse) accepted.
pub const MAX_SIZE_RATIO: f64 = 1e4;

/// Errors of the intruder formulas: a parameter out of its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntruderError {
    /// A parameter outside its allowed range.
    #[error("{name} = {value}: allowed range is {allowed}")]
    OutOfRange {
        /// The parameter (`mass_ratio`, `size_ratio`, `alpha`, `alpha0`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The temperature balance has no root in the searched range (a heating intruder in an
    /// elastic gas cannot be stationary, e.g. never for valid parameters; reported, not hidden).
    #[error(
        "the cooling rates of intruder and gas do not balance for gamma in [{low:e}, {high:e}]"
    )]
    NoBalance {
        /// Lower end of the search.
        low: f64,
        /// Upper end of the search.
        high: f64,
    },
    /// A mixture's balance of cooling rates changes sign more than once (several HCS
    /// temperature ratios in the Maxwellian approximation; never seen, reported if met).
    #[error("the mixture's cooling rates balance at {changes} temperature ratios: no unique HCS")]
    SeveralRoots {
        /// Sign changes of the excess cooling rate on the grid.
        changes: usize,
    },
}

/// The intruder's parameters against the gas (module docs), validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intruder {
    /// `M = m0/m`, `[1/MAX_MASS_RATIO, MAX_MASS_RATIO]`.
    pub mass_ratio: f64,
    /// `omega = sigma0/sigma`, `[1/MAX_SIZE_RATIO, MAX_SIZE_RATIO]`.
    pub size_ratio: f64,
    /// Gas-gas restitution `alpha`, `[0, 1]`.
    pub alpha: f64,
    /// Intruder-gas restitution `alpha0`, `[0, 1]`.
    pub alpha0: f64,
}

impl Intruder {
    /// Checks every parameter against its range (module docs).
    pub fn new(
        mass_ratio: f64,
        size_ratio: f64,
        alpha: f64,
        alpha0: f64,
    ) -> Result<Intruder, IntruderError> {
        let ratio_ok = |x: f64, max: f64| x.is_finite() && x >= 1.0 / max && x <= max;
        if !ratio_ok(mass_ratio, MAX_MASS_RATIO) {
            return Err(IntruderError::OutOfRange {
                name: "mass_ratio",
                value: mass_ratio,
                allowed: "[1e-8, 1e8]",
            });
        }
        if !ratio_ok(size_ratio, MAX_SIZE_RATIO) {
            return Err(IntruderError::OutOfRange {
                name: "size_ratio",
                value: size_ratio,
                allowed: "[1e-4, 1e4]",
            });
        }
        for (name, value) in [("alpha", alpha), ("alpha0", alpha0)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(IntruderError::OutOfRange {
                    name,
                    value,
                    allowed: "[0, 1]",
                });
            }
        }
        Ok(Intruder {
            mass_ratio,
            size_ratio,
            alpha,
            alpha0,
        })
    }

    /// The gas's own particle as an intruder (`M = omega = 1`, `alpha0 = alpha`): self-diffusion.
    pub fn same_as_gas(alpha: f64) -> Result<Intruder, IntruderError> {
        Intruder::new(1.0, 1.0, alpha, alpha)
    }

    /// `(sigma12/sigma)^(d-1) = ((1 + omega)/2)^(d-1)`: the intruder-gas cross section over the
    /// gas's (dimensionless).
    pub fn cross_section_ratio(&self, dim: Dim) -> f64 {
        let half_sum = 0.5 * (1.0 + self.size_ratio);
        match dim {
            Dim::Two => half_sum,
            Dim::Three => half_sum * half_sum,
        }
    }

    /// `lambda = (1 + alpha0) m/(m + m0) = (1 + alpha0)/(1 + M)`: the intruder's velocity change
    /// per collision is `lambda (s.g) s` (dimensionless).
    pub fn momentum_transfer(&self) -> f64 {
        (1.0 + self.alpha0) / (1.0 + self.mass_ratio)
    }
}

/// The gas's cooling rate in the Maxwellian approximation, `zeta/nu0 = (1 - alpha^2)/d`
/// ((E 14) with `c* = 0`; docs/kinetic_theory.md §8.1). Dimensionless.
pub fn gas_cooling_rate(alpha: f64, dim: Dim) -> f64 {
    (1.0 - alpha) * (1.0 + alpha) / dim.as_f64()
}

/// The intruder's collision frequency for momentum, Maxwellian approximation
/// (docs/kinetic_theory.md §8.2): `nu_D/nu0 = (sqrt 2/d) (sigma12/sigma)^(d-1) (1 + alpha0)
/// sqrt(1 + gamma/M)/(1 + M)`, with `gamma = T0/T`. The intruder's mean velocity relaxes at
/// this rate. Equal particles: `(1 + alpha)/d`, the `nu_D` of (E A6) with `c* = 0`.
/// Dimensionless.
pub fn collision_frequency(intruder: &Intruder, gamma: f64, dim: Dim) -> f64 {
    SQRT_2 / dim.as_f64()
        * intruder.cross_section_ratio(dim)
        * intruder.momentum_transfer()
        * (1.0 + gamma / intruder.mass_ratio).sqrt()
}

/// The intruder's cooling rate `zeta0 = -d ln T0/dt` in units of `nu0`, Maxwellian
/// approximation (docs/kinetic_theory.md §8.1):
/// `zeta0/nu0 = 2 (nu_D/nu0) [1 - (lambda/2)(1 + M/gamma)]`, `lambda = (1 + alpha0)/(1 + M)`.
/// Negative where the gas heats the intruder (`gamma` small). Equal particles at `gamma = 1`:
/// `(1 - alpha^2)/d`. Dimensionless.
pub fn intruder_cooling_rate(intruder: &Intruder, gamma: f64, dim: Dim) -> f64 {
    let lambda = intruder.momentum_transfer();
    2.0 * collision_frequency(intruder, gamma, dim)
        * (1.0 - 0.5 * lambda * (1.0 + intruder.mass_ratio / gamma))
}

/// The HCS temperature ratio `gamma = T0/T` in the Maxwellian approximation: the root of
/// `zeta0(gamma) = zeta` (both species cool at the gas's rate; docs/kinetic_theory.md §8.1).
/// `zeta0 - zeta` increases with `gamma` from `-inf` to `+inf` (§8.1), so the root is unique; it
/// is found by bisection in `ln gamma` to the last bit. Elastic gas and intruder: `gamma = 1`
/// exactly (equipartition); equal particles: `gamma = 1`.
pub fn temperature_ratio(intruder: &Intruder, dim: Dim) -> Result<f64, IntruderError> {
    // The two exact cases (§8.1) exactly, not to the bisection's last bit: an engine that starts
    // its intruders at this ratio then starts equal particles as the gas's, bit for bit.
    let equal = intruder.mass_ratio == 1.0
        && intruder.size_ratio == 1.0
        && intruder.alpha0 == intruder.alpha;
    if equal || (intruder.alpha == 1.0 && intruder.alpha0 == 1.0) {
        return Ok(1.0);
    }
    let zeta = gas_cooling_rate(intruder.alpha, dim);
    balance_root(|gamma| intruder_cooling_rate(intruder, gamma, dim) - zeta)
}

/// The root in `gamma` of an excess cooling rate that increases from `<= 0` at `1e-30` to
/// `>= 0` at `1e30`: bisection on `ln gamma` (200 halvings of a range of 138 in `ln` reach the
/// float spacing), the end with the smaller excess.
fn balance_root(excess: impl Fn(f64) -> f64) -> Result<f64, IntruderError> {
    let (mut low, mut high) = (1e-30_f64, 1e30_f64);
    if !(excess(low) <= 0.0 && excess(high) >= 0.0) {
        return Err(IntruderError::NoBalance { low, high });
    }
    for _ in 0..200 {
        let mid = (low * high).sqrt();
        if mid <= low || mid >= high {
            break;
        }
        if excess(mid) < 0.0 {
            low = mid;
        } else {
            high = mid;
        }
    }
    Ok(if excess(high).abs() < excess(low).abs() {
        high
    } else {
        low
    })
}

/// The cooling rate of species `i` by its collisions with species `j`, per unit number
/// fraction of `j`, Maxwellian approximation (docs/kinetic_theory.md §8.9): with masses and
/// temperatures in units of the gas's `m` and `T`, `contact` = `sigma_ij/sigma` and `alpha_ij`,
/// `zeta_ij/nu0 = 2 nu_ij [1 - (lambda_ij/2)(1 + m_i T_j/(m_j T_i))]`,
/// `nu_ij = (sqrt 2/d) contact^(d-1) lambda_ij sqrt(T_i/m_i + T_j/m_j)`,
/// `lambda_ij = (1 + alpha_ij) m_j/(m_i + m_j)`; `nu0` of the gas (E 35) at `T` and the density
/// of all particles. §8.1's intruder is `i = (M, gamma)` against `j = (1, 1)`. Dimensionless.
pub fn pair_cooling_rate(
    (mass_i, temperature_i): (f64, f64),
    (mass_j, temperature_j): (f64, f64),
    contact: f64,
    alpha_ij: f64,
    dim: Dim,
) -> f64 {
    let lambda = (1.0 + alpha_ij) * mass_j / (mass_i + mass_j);
    let cross = match dim {
        Dim::Two => contact,
        Dim::Three => contact * contact,
    };
    let nu = SQRT_2 / dim.as_f64()
        * cross
        * lambda
        * (temperature_i / mass_i + temperature_j / mass_j).sqrt();
    2.0 * nu * (1.0 - 0.5 * lambda * (1.0 + mass_i * temperature_j / (mass_j * temperature_i)))
}

/// The HCS temperature ratio `gamma = T0/T_gas` of a binary mixture in which a number fraction
/// `fraction` of the particles are the intruder's species (the rest the gas), Maxwellian
/// approximation (docs/kinetic_theory.md §8.9): both species cool at one rate,
/// `x_g zeta_0g + x_0 zeta_00 = x_g zeta_gg + x_0 zeta_g0` ([`pair_cooling_rate`]); like pairs
/// of intruders collide with `alpha`, intruder–gas pairs with `alpha0`. The difference runs
/// from `-inf` to `+inf` in `gamma`; a second sign change on a grid is an error
/// ([`IntruderError::SeveralRoots`], §8.9), the root is found by bisection in `ln gamma`.
/// `fraction -> 0` gives [`temperature_ratio`]; elastic mixtures give 1. `fraction` in `[0, 1)`.
pub fn mixture_temperature_ratio(
    intruder: &Intruder,
    fraction: f64,
    dim: Dim,
) -> Result<f64, IntruderError> {
    if !(0.0..1.0).contains(&fraction) {
        return Err(IntruderError::OutOfRange {
            name: "fraction",
            value: fraction,
            allowed: "[0, 1)",
        });
    }
    let (m, omega) = (intruder.mass_ratio, intruder.size_ratio);
    let (x0, xg) = (fraction, 1.0 - fraction);
    let half = 0.5 * (1.0 + omega);
    let excess = |gamma: f64| {
        let zeta0 = xg * pair_cooling_rate((m, gamma), (1.0, 1.0), half, intruder.alpha0, dim)
            + x0 * pair_cooling_rate((m, gamma), (m, gamma), omega, intruder.alpha, dim);
        let zeta = xg * pair_cooling_rate((1.0, 1.0), (1.0, 1.0), 1.0, intruder.alpha, dim)
            + x0 * pair_cooling_rate((1.0, 1.0), (m, gamma), half, intruder.alpha0, dim);
        zeta0 - zeta
    };
    // Uniqueness is proved in the tracer limit only (§8.1): a second sign change on a grid of
    // 400 points in ln gamma is reported, not hidden behind one of the roots.
    let changes = (0..400)
        .map(|k| excess((10f64).powf(-30.0 + 60.0 * k as f64 / 399.0)).signum())
        .collect::<Vec<f64>>()
        .windows(2)
        .filter(|w| w[0] != w[1] && w[0] != 0.0 && w[1] != 0.0)
        .count();
    if changes > 1 {
        return Err(IntruderError::SeveralRoots { changes });
    }
    balance_root(excess)
}

/// The intruder's diffusion coefficient in the first Sonine approximation with Maxwellian
/// distributions (docs/kinetic_theory.md §8.2): `D0 = (T0/m0)/(nu_D - zeta/2)`, in units of
/// `(T/m)/nu0`: `(gamma/M)/(nu_D/nu0 - zeta/(2 nu0))`, for the number flux `j0 = -D0 grad n0`.
/// `gamma` is the temperature ratio used (normally [`temperature_ratio`]). Equal particles:
/// `(d/2) 4/(1+alpha)^2`, i.e. `D* = 4/(1+alpha)^2` ((E 31) with `c* = 0`) in units of `D0`
/// (E 32). `None` where `nu_D <= zeta/2` (no finite first-Sonine value).
pub fn d0_first_sonine(intruder: &Intruder, gamma: f64, dim: Dim) -> Option<f64> {
    let denominator =
        collision_frequency(intruder, gamma, dim) - 0.5 * gas_cooling_rate(intruder.alpha, dim);
    (denominator > 0.0).then(|| gamma / intruder.mass_ratio / denominator)
}

/// The reference of the reduced intruder coefficient: the elastic first Chapman–Enskog tracer
/// coefficient at the gas temperature, `D0_ref = (T/m0)/nu_D(gamma = 1, alpha0 = 1)`, in units
/// of `(T/m)/nu0` (docs/physics.md "Intruders"; docs/kinetic_theory.md §8.3). In d = 3 it is
/// `(3/(8 n sigma12^2)) sqrt(T (m + m0)/(2 pi m m0))`; equal particles: `D0` of (E 32).
pub fn d0_reference(intruder: &Intruder, dim: Dim) -> f64 {
    let elastic = Intruder {
        alpha: 1.0,
        alpha0: 1.0,
        ..*intruder
    };
    1.0 / intruder.mass_ratio / collision_frequency(&elastic, 1.0, dim)
}

/// `D0* = D0/D0_ref` (dimensionless) in the first Sonine approximation at the Maxwellian
/// temperature ratio; equal particles give [`crate::d_star_gaussian_bath`].
pub fn d0_star_first_sonine(intruder: &Intruder, dim: Dim) -> Result<Option<f64>, IntruderError> {
    let gamma = temperature_ratio(intruder, dim)?;
    Ok(d0_first_sonine(intruder, gamma, dim).map(|d| d / d0_reference(intruder, dim)))
}

/// Transport cross section `sigma_tr = integral (1 - cos theta) dsigma` of a hard scatterer of
/// contact radius `radius` for a point particle (docs/kinetic_theory.md §8.4): `pi R^2` for a
/// sphere (isotropic scattering), `8R/3` for a disk (backscattering favoured). Units: length^(d-1).
pub fn transport_cross_section(radius: f64, dim: Dim) -> f64 {
    match dim {
        Dim::Two => 8.0 * radius / 3.0,
        Dim::Three => PI * radius * radius,
    }
}

/// Exact diffusion coefficient of the Lorentz gas (docs/kinetic_theory.md §8.4): a point
/// particle of mass `mass0` and Maxwellian speeds at `temperature0` among fixed hard scatterers
/// of contact radius `radius` at number density `number_density`, elastic:
/// `D = <v>/(d n sigma_tr)`, `<v> = sqrt(2 T0/m0) Gamma((d+1)/2)/Gamma(d/2)`; exact for the
/// Boltzmann–Lorentz equation (the collision operator has `v` as an eigenfunction on each speed
/// shell). Units: length^2/time from length, energy, mass.
pub fn lorentz_gas_diffusion(
    number_density: f64,
    radius: f64,
    temperature0: f64,
    mass0: f64,
    dim: Dim,
) -> f64 {
    let thermal = (2.0 * temperature0 / mass0).sqrt();
    let mean_speed = match dim {
        // Gamma(3/2)/Gamma(1) = sqrt(pi)/2.
        Dim::Two => thermal * 0.5 * PI.sqrt(),
        // Gamma(2)/Gamma(3/2) = 2/sqrt(pi).
        Dim::Three => thermal * 2.0 / PI.sqrt(),
    };
    mean_speed / (dim.as_f64() * number_density * transport_cross_section(radius, dim))
}

/// The Lorentz gas's exact coefficient over its first Sonine approximation (the limit
/// `M -> 0`, `alpha = alpha0 = 1` of [`d0_first_sonine`]; docs/kinetic_theory.md §8.4):
/// `32/(9 pi)` for spheres, `3 pi/8` for disks. Dimensionless.
pub fn lorentz_exact_over_first_sonine(dim: Dim) -> f64 {
    match dim {
        Dim::Two => 3.0 * PI / 8.0,
        Dim::Three => 32.0 / (9.0 * PI),
    }
}

/// `beta = zeta/(2 nu_D(gamma -> 0))`: the gas's cooling rate over the heavy intruder's
/// collision rate (docs/kinetic_theory.md §8.5),
/// `(1 + M)(1 - alpha^2)/(2 sqrt 2 (1 + alpha0) (sigma12/sigma)^(d-1))`. For `M -> infinity` at
/// fixed `beta < 1` the intruder keeps a finite `gamma -> (1 + alpha0)/(2 (1 - beta))`; for
/// `beta > 1` its mean square velocity stays a finite fraction `beta^2 - 1` of the gas's, so
/// `gamma ~ (beta^2 - 1) M` grows without bound (the breakdown of equipartition that Santos &
/// Dufty call critical; their definitions could not be read, so this is the Maxwellian
/// version derived in §8.5). Dimensionless.
pub fn heavy_intruder_beta(intruder: &Intruder, dim: Dim) -> f64 {
    (1.0 + intruder.mass_ratio) * (1.0 - intruder.alpha) * (1.0 + intruder.alpha)
        / (2.0 * SQRT_2 * (1.0 + intruder.alpha0) * intruder.cross_section_ratio(dim))
}

/// The heavy intruder's limit `gamma -> (1 + alpha0)/(2 (1 - beta))` for `beta < 1`
/// ([`heavy_intruder_beta`]); `None` for `beta >= 1`. Dimensionless.
pub fn heavy_intruder_temperature_ratio(alpha0: f64, beta: f64) -> Option<f64> {
    (beta < 1.0).then(|| (1.0 + alpha0) / (2.0 * (1.0 - beta)))
}

/// The gas the intruder moves in, for [`converged`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GasModel {
    /// A Maxwellian gas cooling at `(1 - alpha^2)/d` (the closed forms' gas).
    Maxwellian,
    /// The gas's HCS in the first Sonine approximation: `a2 = c*/2` (E 12), `zeta*` (E 14).
    FirstSonine,
    /// A Maxwellian gas cooling at `zeta*` of (E 14): the prescribed-bath DSMC's
    /// `bath = "maxwellian"` (Haff's law with (E 14) whatever the bath's shape).
    PrescribedMaxwellian,
    /// The gas's own HCS as `haff theory --converged` takes it for self-diffusion
    /// (`converged_sonine_hcs_bath`): `phi_M [1 + a2 S2 + a3 S3]` with the cumulants of
    /// [`crate::sonine::CumulantApproximation::Linear`] (its default), cooling at that
    /// distribution's exact rate (docs/kinetic_theory.md §8.10): the theory of the gas
    /// engine's tracer limit (`bath = "hcs"`).
    SonineHcs,
    /// A gas `phi_M [1 + a2 S2 + a3 S3]` with given cumulants (e.g. those a gas-engine run
    /// measured), cooling at that distribution's exact rate.
    SonineShape {
        /// `a2` (docs/kinetic_theory.md §1).
        a2: f64,
        /// `a3`.
        a3: f64,
    },
}

/// The converged Boltzmann–Lorentz solution for an intruder ([`converged`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergedIntruder {
    /// `T0/T` of the intruder's stationary state (its Sonine expansion of `tracer_terms`).
    pub temperature_ratio: f64,
    /// The intruder's kurtosis `a2` relative to its own temperature.
    pub tracer_a2: f64,
    /// `T_ref/T`, the temperature the velocity unit was built on.
    pub reference_temperature_ratio: f64,
    /// `D0*(K) = D0/D0_ref` for `K = 1..=terms`.
    pub sequence: Vec<f64>,
    /// `D0*(K_max)`.
    pub d0_star: f64,
    /// `max |D0*(K) - D0*(K_max)|` over the three `K` before `K_max`: the truncation estimate.
    pub spread_last_terms: f64,
    /// The trial weight's tail rate (`None`: Maxwellian weight).
    pub weight_tail: Option<f64>,
}

/// The intruder's temperature ratio and `D0*` from the linearised Boltzmann–Lorentz equation
/// solved in a Galerkin basis on the intruder's own thermal scale (docs/kinetic_theory.md
/// §8.7): the stationary intruder distribution with `tracer_terms` Sonine terms, the current
/// with `terms` functions (`K = 1..=terms`), weight as the self-diffusion solver's converged
/// form (Gaussian-exponential with the intruder's tail rate, Maxwellian near elastic). The
/// velocity unit is built on `reference_temperature_ratio` (`None`: the Maxwellian
/// [`temperature_ratio`]).
pub fn converged(
    intruder: &Intruder,
    dim: Dim,
    gas: GasModel,
    terms: usize,
    tracer_terms: usize,
    reference_temperature_ratio: Option<f64>,
) -> Result<ConvergedIntruder, ConvergedError> {
    galerkin(
        intruder,
        dim,
        gas,
        terms,
        tracer_terms,
        reference_temperature_ratio,
        true,
    )
}

/// `D0*` and `T0/T` in the second Sonine approximation as this work defines it
/// (docs/kinetic_theory.md §8.11): the Galerkin solution of §8.7 with the standard (Maxwellian)
/// weight and two Sonine polynomials for the current (`K = 2`), the intruder's stationary
/// distribution with its own `a2` (three Sonine terms: `S_0`, `S_1`, `S_2`), in the gas `gas`.
/// Its `K = 1` element with a Maxwellian intruder is [`d0_first_sonine`]. Not the expression of
/// Garzó & Montanero, Phys. Rev. E 69, 021301 (2004), which could not be read for this work.
/// Returns `(T0/T, D0*)`, dimensionless.
pub fn second_sonine(
    intruder: &Intruder,
    dim: Dim,
    gas: GasModel,
) -> Result<(f64, f64), ConvergedError> {
    let c = galerkin(intruder, dim, gas, 2, 3, None, false)?;
    Ok((c.temperature_ratio, c.d0_star))
}

/// [`converged`] with the converged weight (`converged_weight`) or the standard one.
fn galerkin(
    intruder: &Intruder,
    dim: Dim,
    gas: GasModel,
    terms: usize,
    tracer_terms: usize,
    reference_temperature_ratio: Option<f64>,
    converged_weight: bool,
) -> Result<ConvergedIntruder, ConvergedError> {
    use crate::lorentz::{
        tail_rate, CoolingRate, IsotropicDistribution, LorentzProblem, Weight,
        CONVERGED_TAIL_FACTOR,
    };
    let reference = match reference_temperature_ratio {
        Some(r) => r,
        None => temperature_ratio(intruder, dim)?,
    };
    let (distribution, cooling, zeta) = match gas {
        GasModel::Maxwellian => {
            let z = gas_cooling_rate(intruder.alpha, dim);
            (
                IsotropicDistribution::maxwellian(dim),
                CoolingRate::Value(z),
                z,
            )
        }
        GasModel::PrescribedMaxwellian => (
            IsotropicDistribution::maxwellian(dim),
            CoolingRate::FirstSonine,
            crate::hcs::zeta_star(intruder.alpha, dim),
        ),
        GasModel::FirstSonine => (
            IsotropicDistribution::sonine(dim, &[crate::hcs::a2(intruder.alpha, dim)])?,
            CoolingRate::FirstSonine,
            crate::hcs::zeta_star(intruder.alpha, dim),
        ),
        GasModel::SonineHcs | GasModel::SonineShape { .. } => {
            let shape = match gas {
                GasModel::SonineShape { a2, a3 } => crate::sonine::SonineShape { a2, a3 },
                _ => crate::sonine::hcs_cumulants(
                    crate::sonine::CumulantApproximation::Linear,
                    intruder.alpha,
                    dim,
                )?,
            };
            let z = crate::sonine::cooling_rate_sonine(intruder.alpha, dim, shape.a2, shape.a3);
            (
                IsotropicDistribution::sonine(dim, &[shape.a2, shape.a3])?,
                CoolingRate::Value(z),
                z,
            )
        }
    };
    let mut problem = LorentzProblem::intruder(
        dim,
        intruder.alpha,
        distribution,
        cooling,
        (
            intruder.alpha0,
            intruder.momentum_transfer(),
            intruder.cross_section_ratio(dim),
        ),
        intruder.mass_ratio,
        reference,
        tracer_terms,
    )?;
    let rate_factor = intruder.cross_section_ratio(dim) * (reference / intruder.mass_ratio).sqrt();
    let tail = CONVERGED_TAIL_FACTOR * tail_rate(dim, zeta) * rate_factor;
    let weight_tail = (converged_weight && tail <= 1e3).then_some(tail);
    if let Some(tail) = weight_tail {
        problem.weight = Weight::GaussianExponential {
            tail: tail.max(0.5),
        };
    }
    let moments = problem.tracer_moments()?;
    // D/D0 of the gas to D0* = D0/D0_ref: D0 of the gas is (d/2) (T/m)/nu0.
    let to_star = 0.5 * dim.as_f64() / d0_reference(intruder, dim);
    let sequence: Vec<f64> = problem
        .d_star_sequence(terms)?
        .into_iter()
        .map(|d| d * to_star)
        .collect();
    let d0_star = sequence[terms - 1];
    let spread_last_terms = sequence[terms.saturating_sub(4)..terms - 1]
        .iter()
        .map(|v| (v - d0_star).abs())
        .fold(0.0, f64::max);
    Ok(ConvergedIntruder {
        temperature_ratio: reference * moments.temperature_ratio,
        tracer_a2: moments.a2,
        reference_temperature_ratio: reference,
        sequence,
        d0_star,
        spread_last_terms,
        weight_tail,
    })
}

/// Errors of [`converged`]: the parameters or the solver.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConvergedError {
    /// The intruder's parameters.
    #[error(transparent)]
    Intruder(#[from] IntruderError),
    /// The Boltzmann–Lorentz solver.
    #[error(transparent)]
    Solver(#[from] crate::lorentz::LorentzError),
    /// The HCS cumulants of the gas.
    #[error(transparent)]
    Cumulants(#[from] crate::sonine::SonineError),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::d_star_gaussian_bath;

    #[test]
    fn equal_particles_are_self_diffusion() {
        for dim in [Dim::Two, Dim::Three] {
            for alpha in [0.0, 0.3, 0.7, 1.0] {
                let p = Intruder::same_as_gas(alpha).unwrap();
                let gamma = temperature_ratio(&p, dim).unwrap();
                assert!((gamma - 1.0).abs() < 1e-12, "{gamma}");
                let d = d0_star_first_sonine(&p, dim).unwrap().unwrap();
                assert!((d / d_star_gaussian_bath(alpha) - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(Intruder::new(0.0, 1.0, 0.9, 0.9).is_err());
        assert!(Intruder::new(1.0, f64::NAN, 0.9, 0.9).is_err());
        assert!(Intruder::new(1.0, 1.0, 1.1, 0.9).is_err());
        let e = Intruder::new(2.0, 1.0, 0.9, -0.1).unwrap_err();
        assert_eq!(e.to_string(), "alpha0 = -0.1: allowed range is [0, 1]");
    }
}
