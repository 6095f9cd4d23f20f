//! The speed histogram of the scaled speed `c = |v - u| / v0`, `v0 = sqrt(2 T / m)`, with the
//! exact power sums `sum c^2`, `sum c^4`, `sum c^6` kept beside the bins, so that the Sonine
//! coefficients `a2`, `a3` of the distribution are not biased by the binning. One type for every
//! engine (MD, DSMC with a prescribed bath, the DSMC gas engine): the observable
//! `[output.speed_histogram]` has one meaning and one file layout.
//!
//! Definitions (docs/kinetic_theory.md §1; van Noije & Ernst, Granular Matter 1, 57 (1998),
//! Eqs. (11)–(12)); `d` the dimension, moments `<c^k>` over all values counted:
//! - `a2 = d <c^4> / ((d+2) <c^2>^2) - 1`,
//! - `a3 = 1 + 3 a2 - d^2 <c^6> / ((d+2)(d+4) <c^2>^3)`,
//!
//! both scale-invariant (unchanged if every `c` is multiplied by one factor) and zero for a
//! Maxwellian. With `c` scaled by the gas's own temperature of the same sample, `<c^2> = d/2`
//! in every sample and these reduce to `4 <c^4>/(d(d+2)) - 1` and
//! `1 + 3 a2 - 8 <c^6>/(d(d+2)(d+4))`. Dimensionless throughout.

use crate::stats::gamma_q;

/// Exact power sums of the counted values: `n` values, `sum c^2`, `sum c^4`, `sum c^6`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PowerSums {
    /// Number of values (particles x samples).
    pub n: f64,
    /// `sum c^2`.
    pub c2: f64,
    /// `sum c^4`.
    pub c4: f64,
    /// `sum c^6`.
    pub c6: f64,
}

impl PowerSums {
    /// Adds another set of sums.
    pub fn add(&mut self, o: &PowerSums) {
        self.n += o.n;
        self.c2 += o.c2;
        self.c4 += o.c4;
        self.c6 += o.c6;
    }

    /// `a2 = d <c^4> / ((d+2) <c^2>^2) - 1` (module docs); `NaN` without values.
    pub fn a2(&self, d: usize) -> f64 {
        a2_from_moments(d, self.c2 / self.n, self.c4 / self.n)
    }

    /// `a3 = 1 + 3 a2 - d^2 <c^6> / ((d+2)(d+4) <c^2>^3)` (module docs); `NaN` without values.
    pub fn a3(&self, d: usize) -> f64 {
        a3_from_moments(d, self.c2 / self.n, self.c4 / self.n, self.c6 / self.n)
    }

    /// The four numbers in file order `[n, sum c^2, sum c^4, sum c^6]`.
    pub fn to_array(&self) -> [f64; 4] {
        [self.n, self.c2, self.c4, self.c6]
    }

    /// From the file order `[n, sum c^2, sum c^4, sum c^6]`.
    pub fn from_array(a: [f64; 4]) -> Self {
        PowerSums {
            n: a[0],
            c2: a[1],
            c4: a[2],
            c6: a[3],
        }
    }
}

/// `a2 = d m4 / ((d+2) m2^2) - 1` from the moments `m2 = <c^2>`, `m4 = <c^4>` (module docs).
pub fn a2_from_moments(d: usize, m2: f64, m4: f64) -> f64 {
    let d = d as f64;
    d * m4 / ((d + 2.0) * m2 * m2) - 1.0
}

/// `a3 = 1 + 3 a2 - d^2 m6 / ((d+2)(d+4) m2^3)` from `m2`, `m4`, `m6` (module docs).
pub fn a3_from_moments(d: usize, m2: f64, m4: f64, m6: f64) -> f64 {
    let a2 = a2_from_moments(d, m2, m4);
    let d = d as f64;
    1.0 + 3.0 * a2 - d * d * m6 / ((d + 2.0) * (d + 4.0) * m2 * m2 * m2)
}

/// A histogram of `c` on `bins` equal bins over `[0, c_max)`, an overflow count of
/// `c >= c_max`, and the exact [`PowerSums`] of every value (binned or not).
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedHistogram {
    c_max: f64,
    inv_width: f64,
    /// Counts per bin.
    pub counts: Vec<u64>,
    /// Values with `c >= c_max` (or not finite).
    pub overflow: u64,
    /// Exact power sums of every value counted.
    pub sums: PowerSums,
    /// Samples (sampling ticks) accumulated.
    pub samples: u64,
}

impl SpeedHistogram {
    /// An empty histogram of `bins >= 1` bins on `[0, c_max)`, `c_max > 0` (callers validate).
    pub fn new(bins: usize, c_max: f64) -> Self {
        let bins = bins.max(1);
        SpeedHistogram {
            c_max,
            inv_width: bins as f64 / c_max,
            counts: vec![0; bins],
            overflow: 0,
            sums: PowerSums::default(),
            samples: 0,
        }
    }

    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.counts.len()
    }

    /// Upper edge of the binned range.
    pub fn c_max(&self) -> f64 {
        self.c_max
    }

    /// Counts one value `c >= 0`.
    #[inline]
    pub fn add(&mut self, c: f64) {
        let c2 = c * c;
        let c4 = c2 * c2;
        self.sums.n += 1.0;
        self.sums.c2 += c2;
        self.sums.c4 += c4;
        self.sums.c6 += c4 * c2;
        let x = c * self.inv_width;
        if x < self.counts.len() as f64 {
            self.counts[x as usize] += 1;
        } else {
            self.overflow += 1;
        }
    }

    /// Counts one sample's values (their power sums summed over the sample first, then added,
    /// so that round-off does not grow with the number of samples), and the sample.
    pub fn add_sample(&mut self, values: impl IntoIterator<Item = f64>) {
        let total = std::mem::take(&mut self.sums);
        for c in values {
            self.add(c);
        }
        let sample = std::mem::replace(&mut self.sums, total);
        self.sums.add(&sample);
        self.samples += 1;
    }

    /// Adds another histogram of the same binning (counts, overflow, sums, samples).
    pub fn merge(&mut self, o: &SpeedHistogram) {
        for (a, b) in self.counts.iter_mut().zip(&o.counts) {
            *a += b;
        }
        self.overflow += o.overflow;
        self.sums.add(&o.sums);
        self.samples += o.samples;
    }

    /// The `bins + 1` bin edges `b c_max / bins`.
    pub fn edges(&self) -> Vec<f64> {
        edges(self.bins(), self.c_max)
    }

    /// The counts as `f64` (exact below 2^53), for the file.
    pub fn counts_f64(&self) -> Vec<f64> {
        self.counts.iter().map(|&c| c as f64).collect()
    }
}

/// The `bins + 1` edges `b c_max / bins`, `b = 0..=bins`.
pub fn edges(bins: usize, c_max: f64) -> Vec<f64> {
    (0..=bins).map(|b| b as f64 * c_max / bins as f64).collect()
}

/// Power sums of a histogram with every value put at its bin's centre, and the largest
/// possible difference of each binned moment `<c^k>` (k = 2, 4, 6) from the exact one:
/// a value in `[lo, hi)` differs from the centre's `c^k` by at most
/// `hi^k - ((lo+hi)/2)^k <= k hi^(k-1) w/2` (mean-value theorem, `w = hi - lo`), so
/// `|<c^k>_binned - <c^k>| <= sum_b n_b k hi_b^(k-1) w/2 / n`. `None` if values overflowed
/// (their place is unknown).
pub fn binned_moments(
    edges: &[f64],
    counts: &[f64],
    overflow: f64,
) -> Option<([f64; 3], [f64; 3])> {
    if overflow > 0.0 || edges.len() != counts.len() + 1 {
        return None;
    }
    let (mut n, mut m, mut bound) = (0.0, [0.0; 3], [0.0; 3]);
    for (e, &k) in edges.windows(2).zip(counts) {
        let (lo, hi) = (e[0], e[1]);
        let mid = 0.5 * (lo + hi);
        n += k;
        for (j, p) in [2, 4, 6].into_iter().enumerate() {
            m[j] += k * mid.powi(p);
            bound[j] += k * f64::from(p) * hi.powi(p - 1) * 0.5 * (hi - lo);
        }
    }
    if n <= 0.0 {
        return None;
    }
    Some((m.map(|x| x / n), bound.map(|x| x / n)))
}

/// Probability that `|c|` of a Maxwellian (`f ~ exp(-c^2)` in `d` dimensions) lies in each
/// bin `[edges[b], edges[b+1])`: `c^2` is Gamma(d/2, 1) distributed, so
/// `P(c < x) = 1 - Q(d/2, x^2)` with the regularised upper incomplete gamma `Q` (Numerical
/// Recipes §6.2). The last entry is the probability beyond the last edge.
pub fn maxwellian_bin_probabilities(d: usize, edges: &[f64]) -> Vec<f64> {
    let a = d as f64 / 2.0;
    let q: Vec<f64> = edges.iter().map(|&x| gamma_q(a, x * x)).collect();
    let mut p: Vec<f64> = q.windows(2).map(|w| w[0] - w[1]).collect();
    p.push(*q.last().unwrap_or(&1.0));
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_a_two_speed_set_are_exact() {
        // c = 1 and 3 in equal numbers: <c^2> = 5, <c^4> = 41, <c^6> = 365.
        let mut h = SpeedHistogram::new(40, 4.0);
        h.add_sample([1.0, 3.0, 1.0, 3.0]);
        let d = 3;
        let a2 = 3.0 * 41.0 / (5.0 * 25.0) - 1.0;
        assert!((h.sums.a2(d) - a2).abs() < 1e-14);
        let a3 = 1.0 + 3.0 * a2 - 9.0 * 365.0 / (5.0 * 7.0 * 125.0);
        assert!((h.sums.a3(d) - a3).abs() < 1e-14);
        // Scale invariance: every c doubled leaves both unchanged.
        let mut h2 = SpeedHistogram::new(40, 8.0);
        h2.add_sample([2.0, 6.0, 2.0, 6.0]);
        assert!((h2.sums.a2(d) - a2).abs() < 1e-14);
        assert!((h2.sums.a3(d) - a3).abs() < 1e-14);
        assert_eq!(h.counts[10], 2);
        assert_eq!(h.counts[30], 2);
        assert_eq!(h.samples, 1);
    }

    #[test]
    fn values_at_or_beyond_c_max_overflow() {
        let mut h = SpeedHistogram::new(10, 1.0);
        h.add_sample([0.0, 0.999_999, 1.0, 5.0, f64::NAN]);
        assert_eq!(h.counts[0], 1);
        assert_eq!(h.counts[9], 1);
        assert_eq!(h.overflow, 3);
        assert_eq!(h.sums.n, 5.0);
    }

    #[test]
    fn maxwellian_bin_probabilities_sum_to_one_and_match_the_closed_form() {
        // d = 2: P(c < x) = 1 - exp(-x^2) exactly.
        let e = edges(60, 3.0);
        let p = maxwellian_bin_probabilities(2, &e);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for (b, w) in e.windows(2).enumerate() {
            let exact = (-w[0] * w[0]).exp() - (-w[1] * w[1]).exp();
            assert!((p[b] - exact).abs() < 1e-12, "bin {b}");
        }
        let p3 = maxwellian_bin_probabilities(3, &e);
        assert!((p3.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn binned_moments_lie_within_their_bound() {
        let mut h = SpeedHistogram::new(50, 5.0);
        h.add_sample((0..1000).map(|i| 4.9 * (i as f64 / 1000.0).sqrt()));
        let (m, bound) = binned_moments(&h.edges(), &h.counts_f64(), 0.0).expect("no overflow");
        let exact = [h.sums.c2, h.sums.c4, h.sums.c6].map(|s| s / h.sums.n);
        for j in 0..3 {
            assert!(
                (m[j] - exact[j]).abs() <= bound[j],
                "{j}: {m:?} {exact:?} {bound:?}"
            );
        }
    }
}
