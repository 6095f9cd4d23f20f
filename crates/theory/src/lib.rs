//! Kinetic theory of self-diffusion in a freely cooling granular gas of
//! smooth inelastic hard disks (`d = 2`) or spheres (`d = 3`), following
//! J. J. Brey, M. J. Ruiz-Montero, D. Cubero and R. García-Rojo,
//! "Self-diffusion in freely evolving granular gases", Phys. Fluids 12, 876 (2000).
//!
//! Pure formulas, no I/O, no allocation. Equation numbers `(E n)` refer to
//! that paper. Units: `k_B = 1` (temperature is an energy) and otherwise any
//! consistent set; callers of this workspace use `sigma = m = T(0) = 1`.
//! Domain: restitution coefficient `alpha` in `[0, 1]`, validated upstream.
//!
//! - [`dim`]: the spatial dimension and every dimension-dependent constant.
//! - [`hcs`]: the homogeneous cooling state (Sonine coefficient, cooling
//!   rate, Haff's law, reduced time and length).
//! - [`diffusion`]: the self-diffusion coefficient and its observable predictions.
//! - [`sonine`]: closed forms past the first Sonine approximation (second and modified
//!   Sonine `D*`, exact collision moments and cooling rate, HCS cumulants `a2`, `a3`).
//! - [`dense`]: dense elastic hard spheres in a periodic box: the Enskog shear viscosity, the
//!   Yeh–Hummer finite-size shift of D, the slowest shear mode's relaxation time.
//! - [`lorentz`]: numerical Boltzmann–Lorentz solver (converged `D*` by Galerkin quadrature).
//! - [`rough`]: rough particles (tangential restitution): the two temperatures, their cooling
//!   rates and HCS ratio (Maxwellian), first-Sonine `D*`.
//! - [`intruder`]: an intruder of another mass, size and restitution: its temperature ratio and
//!   diffusion coefficient (Maxwellian, first Sonine), the Lorentz-gas and heavy-intruder limits.

#![deny(missing_docs)]

pub mod dense;
pub mod diffusion;
pub mod dim;
pub mod hcs;
pub mod intruder;
pub mod lorentz;
pub mod rough;
pub mod sonine;

pub use dense::{
    dilute_shear_viscosity_spheres, enskog_shear_viscosity_spheres, slowest_shear_mode_time,
    yeh_hummer_shift, YEH_HUMMER_XI,
};
pub use diffusion::{
    d0, d0_enskog, d_star, d_star_elastic_form, d_star_first_sonine, d_star_gaussian_bath,
    diffusion_coefficient, msd_real, msd_reduced, msd_slope, nu_d, reduced_slope_normalisation,
    reduced_wave_number, sine_decay_rate, DStarForm,
    CHAPMAN_ENSKOG_SELF_DIFFUSION_CONVERGED_SPHERES,
    CHAPMAN_ENSKOG_SELF_DIFFUSION_SECOND_APPROX_SPHERES,
};
pub use dim::{Dim, TheoryError};
pub use hcs::{
    a2, binary_collisions, c_star, collisions_per_particle, nu0, reduced_length_factor,
    sonine_factor, sqrt_temperature_integral, zeta_star, HaffCooling,
};
pub use intruder::{Intruder, IntruderError};
pub use lorentz::{IsotropicDistribution, LorentzError, LorentzProblem};
pub use sonine::{
    collision_moments, collision_moments_gas, cooling_rate_sonine, d_star_modified_sonine,
    d_star_modified_sonine_two_terms, d_star_second_sonine, galerkin_elements, hcs_cumulants,
    hcs_moment_residuals, modified_sonine_elements, second_sonine_elements,
    tracer_cooling_rate_sonine, CumulantApproximation, GalerkinElements, SonineError, SonineShape,
    SonineWeight,
};
