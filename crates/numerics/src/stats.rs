//! Small statistics toolkit: means and standard errors, least-squares lines, and the special
//! functions behind the significance tests (chi-squared and Student-t distributions, the normal
//! quantile).
//!
//! References: W. H. Press et al., *Numerical Recipes*, 3rd ed. (2007), §6.1 (log-gamma,
//! Lanczos), §6.2 (incomplete gamma), §6.4 (incomplete beta), §14.2 (Student t), §15.2 (straight
//! line fits); M. J. Wichura, "Algorithm AS 241: The percentage points of the normal
//! distribution", Appl. Statist. 37, 477 (1988) (normal quantile). Everything here is
//! dimensionless unless a caller's units pass through (means carry the units of their data).

/// Mean of `values` (units of the values); `NaN` for an empty slice.
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// Mean and standard error of the mean, `s / sqrt(n)` with the sample standard deviation `s`
/// (`n - 1` in its denominator). The error is `NaN` for fewer than two values.
pub fn mean_and_std_error(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    let m = mean(values);
    if n < 2 {
        return (m, f64::NAN);
    }
    let var = values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    (m, (var / n as f64).sqrt())
}

/// Standard error `s / sqrt(n)` of the mean (as [`mean_and_std_error`]); `None` for fewer than
/// two values, where no spread exists to estimate it from.
pub fn std_error(values: &[f64]) -> Option<f64> {
    (values.len() >= 2).then(|| mean_and_std_error(values).1)
}

/// Jackknife standard error of an estimator from its leave-one-out values `theta_i`
/// (Efron & Tibshirani, *An Introduction to the Bootstrap* (1993), Eq. 11.5):
/// `sqrt((n-1)/n sum (theta_i - mean)^2)`. `NaN` for fewer than two values.
pub fn jackknife_std_error(leave_one_out: &[f64]) -> f64 {
    let n = leave_one_out.len();
    if n < 2 {
        return f64::NAN;
    }
    let m = mean(leave_one_out);
    let ss: f64 = leave_one_out.iter().map(|v| (v - m).powi(2)).sum();
    ((n as f64 - 1.0) / n as f64 * ss).sqrt()
}

/// Inverse-variance weighted mean `sum(y/s^2)/sum(1/s^2)` and its formal error
/// `1/sqrt(sum 1/s^2)`. Non-finite or non-positive errors get zero weight; if no value has
/// a usable error, the plain mean with a `NaN` error is returned.
pub fn weighted_mean(values: &[f64], errors: &[f64]) -> (f64, f64) {
    let (mut sw, mut swy) = (0.0, 0.0);
    for (&y, &s) in values.iter().zip(errors) {
        if s.is_finite() && s > 0.0 {
            let w = 1.0 / (s * s);
            sw += w;
            swy += w * y;
        }
    }
    if sw > 0.0 {
        (swy / sw, 1.0 / sw.sqrt())
    } else {
        (mean(values), f64::NAN)
    }
}

/// A fitted straight line `y = intercept + slope x` with its formal errors and fit quality.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    /// Slope (units of y / units of x).
    pub slope: f64,
    /// Intercept (units of y).
    pub intercept: f64,
    /// Formal standard error of the slope from the weights (Numerical Recipes Eq. 15.2.9);
    /// for an unweighted fit, scaled by the residual variance.
    pub slope_std_error: f64,
    /// Formal standard error of the intercept, same convention.
    pub intercept_std_error: f64,
    /// Weighted residual sum of squares `sum ((y - line)/s)^2` (for an unweighted fit: the plain
    /// residual sum of squares).
    pub chi2: f64,
    /// Degrees of freedom, `n - 2`.
    pub dof: usize,
    /// Weighted coefficient of determination `1 - chi2 / sum w (y - ybar_w)^2`.
    pub r_squared: f64,
}

/// Weighted least-squares straight line through `(x, y)` with errors `s` on `y`
/// (Numerical Recipes §15.2). `None` with fewer than two points or no spread in `x`.
pub fn fit_line_weighted(x: &[f64], y: &[f64], s: &[f64]) -> Option<LineFit> {
    let n = x.len();
    if n < 2 || y.len() != n || s.len() != n {
        return None;
    }
    let w: Vec<f64> = s.iter().map(|&e| 1.0 / (e * e)).collect();
    if w.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return None;
    }
    let sw: f64 = w.iter().sum();
    let mx = x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let my = y.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (dx, dy) = (x[i] - mx, y[i] - my);
        sxx += w[i] * dx * dx;
        sxy += w[i] * dx * dy;
        syy += w[i] * dy * dy;
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let chi2: f64 = (0..n)
        .map(|i| w[i] * (y[i] - intercept - slope * x[i]).powi(2))
        .sum();
    Some(LineFit {
        slope,
        intercept,
        slope_std_error: (1.0 / sxx).sqrt(),
        intercept_std_error: (1.0 / sw + mx * mx / sxx).sqrt(),
        chi2,
        dof: n - 2,
        r_squared: if syy > 0.0 { 1.0 - chi2 / syy } else { 1.0 },
    })
}

/// Unweighted least-squares straight line; the formal errors are scaled by the residual
/// variance `chi2 / (n - 2)` (Numerical Recipes Eq. 15.2.21). `None` as for
/// [`fit_line_weighted`].
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let ones = vec![1.0; x.len()];
    let mut fit = fit_line_weighted(x, y, &ones)?;
    if fit.dof > 0 {
        let scale = (fit.chi2 / fit.dof as f64).sqrt();
        fit.slope_std_error *= scale;
        fit.intercept_std_error *= scale;
    } else {
        fit.slope_std_error = f64::NAN;
        fit.intercept_std_error = f64::NAN;
    }
    Some(fit)
}

/// Least-squares slope of a line through the origin, `y = b x`: `b = sum(x y)/sum(x^2)`.
/// `NaN` if all `x` vanish.
pub fn slope_through_origin(x: &[f64], y: &[f64]) -> f64 {
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

/// `ln Gamma(x)` for `x > 0`, Lanczos approximation (g = 7, 9 terms; relative error < 1e-15),
/// Numerical Recipes §6.1.
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1-x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma function `Q(a, x) = Gamma(a, x)/Gamma(a)`, `a > 0`,
/// `x >= 0` (series for `x < a + 1`, continued fraction otherwise; Numerical Recipes §6.2).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    if !x.is_finite() {
        return 0.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        // P(a, x) by its series.
        let mut ap = a;
        let mut sum = 1.0 / a;
        let mut del = sum;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        // Q(a, x) by its continued fraction (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// Survival function of the chi-squared distribution with `dof` degrees of freedom,
/// `P(X >= chi2) = Q(dof/2, chi2/2)`. The p-value of a chi-squared test.
pub fn chi2_sf(chi2: f64, dof: usize) -> f64 {
    if dof == 0 {
        return f64::NAN;
    }
    gamma_q(0.5 * dof as f64, 0.5 * chi2.max(0.0))
}

/// Continued fraction of the incomplete beta function (Numerical Recipes §6.4, `betacf`).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..10_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = 1.0 + aa / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta function `I_x(a, b)`, `a, b > 0`, `0 <= x <= 1`
/// (Numerical Recipes §6.4).
pub fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// Upper tail `P(T >= t)` of Student's t distribution with `nu` degrees of freedom, for
/// `t >= 0`: `I_{nu/(nu+t^2)}(nu/2, 1/2) / 2` (Numerical Recipes Eq. 6.14.11).
fn student_t_upper_tail(t: f64, nu: f64) -> f64 {
    0.5 * beta_inc(0.5 * nu, 0.5, nu / (nu + t * t))
}

/// The normal quantile `Phi^-1(p)`, `0 < p < 1` (Wichura's AS 241, PPND16, relative
/// accuracy about 1e-16). `-inf`/`+inf` at `p = 0`/`1`.
#[allow(clippy::excessive_precision)] // AS 241's coefficients as published.
pub fn normal_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q
            * (((((((2509.0809287301227 * r + 33430.575583588128) * r + 67265.7709270087) * r
                + 45921.95393154987)
                * r
                + 13731.693765509461)
                * r
                + 1971.5909503065513)
                * r
                + 133.14166789178438)
                * r
                + 3.3871328727963665)
            / (((((((5226.495278852545 * r + 28729.085735721943) * r + 39307.89580009271) * r
                + 21213.794301586597)
                * r
                + 5394.196021424751)
                * r
                + 687.1870074920579)
                * r
                + 42.31333070160091)
                * r
                + 1.0);
    }
    let mut r = if q < 0.0 { p } else { 1.0 - p };
    r = (-r.ln()).sqrt();
    let value = if r <= 5.0 {
        let r = r - 1.6;
        (((((((7.745450142783414e-4 * r + 0.022723844989269184) * r + 0.2417807251774506) * r
            + 1.2704582524523684)
            * r
            + 3.6478483247632045)
            * r
            + 5.769497221460691)
            * r
            + 4.630337846156546)
            * r
            + 1.4234371107496835)
            / (((((((1.0507500716444169e-9 * r + 5.475938084995345e-4) * r
                + 0.015198666563616457)
                * r
                + 0.14810397642748008)
                * r
                + 0.6897673349851)
                * r
                + 1.6763848301838038)
                * r
                + 2.053191626637759)
                * r
                + 1.0)
    } else {
        let r = r - 5.0;
        (((((((2.0103343992922881e-7 * r + 2.7115555687434876e-5) * r + 1.2426609473880784e-3)
            * r
            + 0.026532189526576124)
            * r
            + 0.2965605718285049)
            * r
            + 1.7848265399172913)
            * r
            + 5.463784911164114)
            * r
            + 6.657904643501103)
            / (((((((2.0442631033899397e-15 * r + 1.421511758316446e-7) * r
                + 1.8463183175100548e-5)
                * r
                + 7.868691311456133e-4)
                * r
                + 0.014875361290850615)
                * r
                + 0.1369298809227358)
                * r
                + 0.599832206555888)
                * r
                + 1.0)
    };
    if q < 0.0 {
        -value
    } else {
        value
    }
}

/// Two-sided normal tail probability `P(|Z| >= z) = erfc(z/sqrt 2) = Q(1/2, z^2/2)`.
pub fn normal_two_sided_p(z: f64) -> f64 {
    gamma_q(0.5, 0.5 * z * z)
}

/// Maps a Student-t variate with `nu` degrees of freedom to the standard normal variate of the
/// same tail probability, `z = Phi^-1(F_t(t))` (the probability integral transform). Used to
/// turn `(y - mu)/s` with an estimated `s` into a term of a chi-squared sum that does not
/// over-count outliers of the estimated errors. `nu = inf` is the identity.
pub fn t_to_z(t: f64, nu: f64) -> f64 {
    if !nu.is_finite() || t == 0.0 || !t.is_finite() {
        return t;
    }
    let tail = student_t_upper_tail(t.abs(), nu);
    let z = -normal_quantile(tail);
    if t < 0.0 {
        -z
    } else {
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_and_chi2_known_values() {
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        // chi2 with 1 dof: P(X >= 3.841459) = 0.05; with 10 dof P(X >= 18.307038) = 0.05.
        assert!((chi2_sf(3.841_459, 1) - 0.05).abs() < 1e-6);
        assert!((chi2_sf(18.307_038, 10) - 0.05).abs() < 1e-6);
        // 2 dof: exp(-x/2).
        assert!((chi2_sf(3.0, 2) - (-1.5f64).exp()).abs() < 1e-14);
        assert!((normal_two_sided_p(1.959_964) - 0.05).abs() < 1e-6);
    }

    #[test]
    fn normal_quantile_and_t_transform() {
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-12);
        assert!((normal_quantile(1e-10) + 6.361_340_902_404_056).abs() < 1e-9);
        assert_eq!(normal_quantile(0.5), 0.0);
        // t with 1 dof (Cauchy): P(T >= 1) = 1/4, so z = Phi^-1(3/4) = 0.6744897.
        assert!((t_to_z(1.0, 1.0) - 0.674_489_750_196_081_7).abs() < 1e-9);
        assert!((t_to_z(-1.0, 1.0) + 0.674_489_750_196_081_7).abs() < 1e-9);
        // Large nu: nearly the identity.
        assert!((t_to_z(2.0, 1e6) - 2.0).abs() < 1e-4);
        // t(10 dof) = 2.228139 is the 97.5% point.
        assert!((t_to_z(2.228_139, 10.0) - 1.959_964).abs() < 1e-5);
    }

    #[test]
    fn line_fits() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 3.0, 5.0, 7.0];
        let f = fit_line(&x, &y).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-14 && (f.intercept - 1.0).abs() < 1e-14);
        assert!((f.r_squared - 1.0).abs() < 1e-14);
        assert!((slope_through_origin(&[1.0, 2.0], &[2.0, 4.0]) - 2.0).abs() < 1e-15);
        let (m, e) = weighted_mean(&[1.0, 3.0], &[1.0, 1.0]);
        assert!((m - 2.0).abs() < 1e-15 && (e - 0.5f64.sqrt()).abs() < 1e-15);
        let (m, e) = mean_and_std_error(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-15 && (e - (1.0f64 / 3.0).sqrt()).abs() < 1e-15);
        // Jackknife of the mean equals the standard error of the mean.
        let v = [1.0, 4.0, 2.0, 8.0];
        let loo: Vec<f64> = (0..4)
            .map(|i| (v.iter().sum::<f64>() - v[i]) / 3.0)
            .collect();
        assert!((jackknife_std_error(&loo) - mean_and_std_error(&v).1).abs() < 1e-14);
    }

    #[test]
    fn standard_error_of_the_mean() {
        // s^2 = 5/3 for 1..4, so s.e. = sqrt(5/3 / 4).
        let (m, e) = mean_and_std_error(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((e - (5.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-15);
        assert!(mean_and_std_error(&[1.0]).1.is_nan());
        assert_eq!(std_error(&[1.0]), None);
        assert_eq!(std_error(&[1.0, 2.0, 3.0, 4.0]), Some(e));
        assert!(mean(&[]).is_nan());
    }

    /// The unweighted fit's slope is the ordinary least-squares slope `Sxy/Sxx`.
    #[test]
    fn unweighted_slope_is_ordinary_least_squares() {
        let x = [0.0, 1.0, 2.0, 5.0];
        let y: Vec<f64> = x.iter().map(|v| 3.0 * v - 2.0).collect();
        assert!((fit_line(&x, &y).unwrap().slope - 3.0).abs() < 1e-14);
        let y = [0.1, 0.9, 2.3, 2.9];
        let (mx, my) = (mean(&x[..]), mean(&y));
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
        assert!((fit_line(&x, &y).unwrap().slope - sxy / sxx).abs() < 1e-14);
        assert!(fit_line(&[1.0, 1.0], &[0.0, 2.0]).is_none());
    }
}
