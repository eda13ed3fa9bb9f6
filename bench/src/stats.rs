//! 95% confidence intervals from per-episode results, closed-form (no resampling, so a report
//! is a pure function of its results):
//!
//! - proportions (Success, Success@1m): the Wilson score interval;
//! - means (SPL, SoftSPL, steps) and paired differences of such measures between two variants
//!   over the same episodes: Student's t interval, mean ± t(0.975, n − 1) · s / √n, with s the
//!   sample standard deviation (n − 1 in the denominator);
//! - paired differences of binary outcomes (Success of two variants on the same episodes):
//!   Newcombe's hybrid score interval for the difference of paired proportions (Newcombe 1998,
//!   method 10, from the two Wilson intervals and the phi correlation of the 2×2 table), and the
//!   exact McNemar test (a two-sided binomial test on the discordant pairs). A t interval on
//!   0/1 differences collapses to a point when every pair differs the same way.
//!
//! The t quantile is found by bisection on the t distribution's CDF, written with the
//! regularised incomplete beta function (Lentz's continued fraction).

use serde::{Deserialize, Serialize};

/// The standard normal quantile at 0.975.
pub const Z_975: f64 = 1.959_963_984_540_054;

/// A point estimate with its 95% interval. In JSON an estimate without samples has no value
/// (`"value": null`, `n` 0), not a 0 that reads as a measured one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    /// Lower and upper bound; `None` when there are too few samples for an interval.
    pub ci95: Option<[f64; 2]>,
    /// Samples it was computed from.
    pub n: usize,
}

/// [`Estimate`] as JSON.
#[derive(Serialize, Deserialize)]
struct EstimateJson {
    value: Option<f64>,
    ci95: Option<[f64; 2]>,
    n: usize,
}

impl Serialize for Estimate {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        EstimateJson {
            value: (self.n > 0).then_some(self.value),
            ci95: self.ci95,
            n: self.n,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Estimate {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let e = EstimateJson::deserialize(d)?;
        Ok(Estimate {
            value: e.value.unwrap_or(0.0),
            ci95: e.ci95,
            n: e.n,
        })
    }
}

impl Estimate {
    /// `0.500 [0.237, 0.763]`, or `—` without samples.
    pub fn fmt(&self, decimals: usize) -> String {
        if self.n == 0 {
            return "—".into();
        }
        match self.ci95 {
            Some([lo, hi]) => format!("{:.d$} [{:.d$}, {:.d$}]", self.value, lo, hi, d = decimals),
            None => format!("{:.d$}", self.value, d = decimals),
        }
    }
}

/// Wilson score interval of `successes` out of `n` at 95%; the value is successes / n.
pub fn wilson(successes: usize, n: usize) -> Estimate {
    if n == 0 {
        return Estimate {
            value: 0.0,
            ci95: None,
            n,
        };
    }
    let (k, nf, z) = (successes as f64, n as f64, Z_975);
    let p = k / nf;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * nf)) / (1.0 + z2 / nf);
    let half = z / (1.0 + z2 / nf) * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    Estimate {
        value: p,
        ci95: Some([(centre - half).max(0.0), (centre + half).min(1.0)]),
        n,
    }
}

/// Mean with Student's t interval at 95% (no interval for fewer than 2 samples).
pub fn mean_t(samples: &[f64]) -> Estimate {
    let n = samples.len();
    if n == 0 {
        return Estimate {
            value: 0.0,
            ci95: None,
            n,
        };
    }
    let mean = samples.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Estimate {
            value: mean,
            ci95: None,
            n,
        };
    }
    let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = t_quantile_975(n - 1) * (var / n as f64).sqrt();
    Estimate {
        value: mean,
        ci95: Some([mean - half, mean + half]),
        n,
    }
}

/// A paired 2×2 table of binary outcomes: `both`, `only_first`, `only_second`, `neither`
/// succeeded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PairedTable {
    pub both: usize,
    pub only_first: usize,
    pub only_second: usize,
    pub neither: usize,
}

impl PairedTable {
    /// Counts pairs of outcomes (a success is a value > 0.5).
    pub fn of(pairs: &[(f64, f64)]) -> PairedTable {
        let mut t = PairedTable::default();
        for &(x, y) in pairs {
            match (x > 0.5, y > 0.5) {
                (true, true) => t.both += 1,
                (true, false) => t.only_first += 1,
                (false, true) => t.only_second += 1,
                (false, false) => t.neither += 1,
            }
        }
        t
    }

    pub fn n(&self) -> usize {
        self.both + self.only_first + self.only_second + self.neither
    }
}

/// Newcombe's (1998, method 10) 95% interval for p_first − p_second of paired proportions; no
/// interval without pairs.
pub fn newcombe_paired(t: &PairedTable) -> Estimate {
    let n = t.n();
    if n == 0 {
        return Estimate {
            value: 0.0,
            ci95: None,
            n,
        };
    }
    let (a, b, c, d) = (
        t.both as f64,
        t.only_first as f64,
        t.only_second as f64,
        t.neither as f64,
    );
    let nf = n as f64;
    let (p1, p2) = ((a + b) / nf, (a + c) / nf);
    let w1 = wilson(t.both + t.only_first, n).ci95.unwrap_or([p1, p1]);
    let w2 = wilson(t.both + t.only_second, n).ci95.unwrap_or([p2, p2]);
    let margins = (a + b) * (c + d) * (a + c) * (b + d);
    let phi = if margins > 0.0 {
        (a * d - b * c) / margins.sqrt()
    } else {
        0.0
    };
    let (dl1, du1) = (p1 - w1[0], w1[1] - p1);
    let (dl2, du2) = (p2 - w2[0], w2[1] - p2);
    let delta = (dl1 * dl1 - 2.0 * phi * dl1 * du2 + du2 * du2)
        .max(0.0)
        .sqrt();
    let epsilon = (du1 * du1 - 2.0 * phi * du1 * dl2 + dl2 * dl2)
        .max(0.0)
        .sqrt();
    let diff = p1 - p2;
    Estimate {
        value: diff,
        ci95: Some([(diff - delta).max(-1.0), (diff + epsilon).min(1.0)]),
        n,
    }
}

/// Newcombe's (1998, method 10) 95% interval for p1 − p2 of two independent proportions
/// (k1 of n1, k2 of n2): for figures whose pairing is unknown, such as a paper's; no interval
/// when either sample is empty.
pub fn newcombe_unpaired(k1: usize, n1: usize, k2: usize, n2: usize) -> Estimate {
    if n1 == 0 || n2 == 0 {
        return Estimate {
            value: 0.0,
            ci95: None,
            n: n1.min(n2),
        };
    }
    let (a, b) = (wilson(k1, n1), wilson(k2, n2));
    let ([l1, u1], [l2, u2]) = (a.ci95.unwrap_or([0.0; 2]), b.ci95.unwrap_or([0.0; 2]));
    let (p1, p2) = (a.value, b.value);
    let diff = p1 - p2;
    let lower = diff - ((p1 - l1).powi(2) + (u2 - p2).powi(2)).sqrt();
    let upper = diff + ((u1 - p1).powi(2) + (p2 - l2).powi(2)).sqrt();
    Estimate {
        value: diff,
        ci95: Some([lower.max(-1.0), upper.min(1.0)]),
        n: n1.min(n2),
    }
}

/// The exact McNemar test's two-sided p-value: the binomial(b + c, 1/2) probability of a split
/// of the discordant pairs at least as uneven as the one seen (1 without discordant pairs).
pub fn mcnemar_exact(t: &PairedTable) -> f64 {
    let m = t.only_first + t.only_second;
    let k = t.only_first.min(t.only_second);
    if m == 0 {
        return 1.0;
    }
    // ln C(m, i) − m ln 2, summed in linear space.
    let ln_choose = |i: usize| {
        ln_gamma(m as f64 + 1.0) - ln_gamma(i as f64 + 1.0) - ln_gamma((m - i) as f64 + 1.0)
    };
    let tail: f64 = (0..=k)
        .map(|i| (ln_choose(i) - m as f64 * std::f64::consts::LN_2).exp())
        .sum();
    (2.0 * tail).min(1.0)
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom (df ≥ 1).
pub fn t_quantile_975(df: usize) -> f64 {
    t_quantile(0.975, df as f64)
}

/// The `p` quantile (0.5 < p < 1) of Student's t with `df` > 0 degrees of freedom.
pub fn t_quantile(p: f64, df: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while t_cdf(hi, df) < p {
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-13 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// CDF of Student's t with `df` degrees of freedom at `t`.
pub fn t_cdf(t: f64, df: f64) -> f64 {
    let x = df / (df + t * t);
    let tail = 0.5 * incomplete_beta(0.5 * df, 0.5, x);
    if t >= 0.0 { 1.0 - tail } else { tail }
}

/// Regularised incomplete beta I_x(a, b).
pub fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// Continued fraction of the incomplete beta (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let floor = |v: f64| if v.abs() < TINY { TINY } else { v };
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 / floor(1.0 - qab * x / qap);
    let mut h = d;
    // One Lentz step with coefficient `aa`: the factor it multiplies h by.
    let step = |aa: f64, c: &mut f64, d: &mut f64| {
        *d = 1.0 / floor(1.0 + aa * *d);
        *c = floor(1.0 + aa / *c);
        *d * *c
    };
    for m in 1..500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        h *= step(m * (b - m) * x / ((qam + m2) * (a + m2)), &mut c, &mut d);
        let del = step(
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
            &mut c,
            &mut d,
        );
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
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
        // Reflection.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
#[expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]
mod tests {
    /// Issue 39: an empty variant's estimates read as none, not as a measured 0.
    #[test]
    fn an_estimate_without_samples_has_no_value_in_json() {
        use super::*;
        let empty = serde_json::to_value(wilson(0, 0)).unwrap();
        assert_eq!(
            empty,
            serde_json::json!({"value": null, "ci95": null, "n": 0})
        );
        let some = wilson(1, 2);
        let json = serde_json::to_value(some).unwrap();
        assert_eq!(json["value"], 0.5);
        assert_eq!(serde_json::from_value::<Estimate>(json).unwrap(), some);
        assert_eq!(
            serde_json::from_value::<Estimate>(empty).unwrap(),
            wilson(0, 0)
        );
        assert_eq!(mean_t(&[]).fmt(3), "—");
    }

    #[test]
    fn unpaired_newcombe_matches_the_published_example() {
        // Newcombe (1998), Table II, example (a): 56/70 vs 48/80 → 0.2 [0.0524, 0.3339].
        let e = newcombe_unpaired(56, 70, 48, 80);
        let [lo, hi] = e.ci95.unwrap();
        assert!((e.value - 0.2).abs() < 1e-12);
        assert!(
            (lo - 0.0524).abs() < 5e-4 && (hi - 0.3339).abs() < 5e-4,
            "{lo} {hi}"
        );
        // The paper's EVE vs EE at 100 episodes each cannot exclude 0.
        let [lo, _] = newcombe_unpaired(67, 100, 59, 100).ci95.unwrap();
        assert!(lo < 0.0);
        assert!(newcombe_unpaired(1, 0, 1, 1).ci95.is_none());
    }

    use super::*;

    #[test]
    fn paired_proportions_get_newcombes_interval_and_the_exact_mcnemar_p() {
        // Issue 14: shortest path vs random on 12 smoke episodes, all discordant one way. A t
        // interval on the 0/1 differences read 1.000 [1.000, 1.000].
        let t = PairedTable::of(&[(1.0, 0.0); 12]);
        assert_eq!(t.only_first, 12);
        let e = newcombe_paired(&t);
        let [lo, hi] = e.ci95.expect("interval");
        assert!((e.value - 1.0).abs() < 1e-12);
        // Worked by hand: Wilson(12/12) = [0.7575, 1], Wilson(0/12) = [0, 0.2425], phi = 0:
        // lower = 1 − √(0.2425² + 0.2425²) = 0.6570.
        assert!((lo - 0.6570).abs() < 5e-4, "{lo}");
        assert_eq!(hi, 1.0);
        // p = 2 · 0.5¹² = 1/2048.
        assert!((mcnemar_exact(&t) - 2.0 / 4096.0).abs() < 1e-12);

        // Swapping the variants negates the interval.
        let s = PairedTable {
            both: 20,
            only_first: 9,
            only_second: 3,
            neither: 18,
        };
        let r = PairedTable {
            only_first: 3,
            only_second: 9,
            ..s
        };
        let (a, b) = (newcombe_paired(&s), newcombe_paired(&r));
        let ([a0, a1], [b0, b1]) = (a.ci95.unwrap(), b.ci95.unwrap());
        assert!((a.value - 0.12).abs() < 1e-12 && (a.value + b.value).abs() < 1e-12);
        assert!((a0 + b1).abs() < 1e-9 && (a1 + b0).abs() < 1e-9);
        assert!(a0 < a.value && a.value < a1);
        // 3 of 12 discordant pairs the other way: 2 · P(X ≤ 3), X ~ B(12, 1/2) = 2 · 299/4096.
        assert!((mcnemar_exact(&s) - 2.0 * 299.0 / 4096.0).abs() < 1e-9);
        assert_eq!(mcnemar_exact(&PairedTable::default()), 1.0);
        // Equal outcomes everywhere: a zero difference whose interval straddles 0.
        let e = newcombe_paired(&PairedTable {
            both: 5,
            neither: 5,
            ..PairedTable::default()
        });
        let [lo, hi] = e.ci95.unwrap();
        assert!(e.value == 0.0 && lo <= 0.0 && hi >= 0.0, "{lo} {hi}");
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn t_quantiles_match_the_printed_tables() {
        // Two-sided 95% critical values of Student's t.
        for (df, want) in [
            (1, 12.706_204_736),
            (2, 4.302_652_730),
            (5, 2.570_581_836),
            (10, 2.228_138_852),
            (30, 2.042_272_456),
            (100, 1.983_971_519),
            (1000, 1.962_339_081),
        ] {
            let got = t_quantile_975(df);
            assert!(close(got, want, 1e-6), "df {df}: {got} vs {want}");
        }
    }

    #[test]
    fn t_cdf_is_symmetric_and_half_at_zero() {
        assert!(close(t_cdf(0.0, 7.0), 0.5, 1e-12));
        assert!(close(t_cdf(1.3, 7.0) + t_cdf(-1.3, 7.0), 1.0, 1e-12));
        // df = 1 is the Cauchy distribution: CDF(1) = 3/4.
        assert!(close(t_cdf(1.0, 1.0), 0.75, 1e-10));
    }

    #[test]
    fn ln_gamma_matches_factorials() {
        assert!(close(ln_gamma(1.0), 0.0, 1e-12));
        assert!(close(ln_gamma(5.0), 24f64.ln(), 1e-12));
        assert!(close(
            ln_gamma(0.5),
            std::f64::consts::PI.sqrt().ln(),
            1e-12
        ));
    }

    #[test]
    fn wilson_matches_known_intervals() {
        // 5 of 10: [0.2366, 0.7634]; 0 of 10: [0, 0.2775]; 10 of 10: [0.7225, 1].
        let e = wilson(5, 10);
        let [lo, hi] = e.ci95.unwrap();
        assert!(close(e.value, 0.5, 1e-12));
        assert!(
            close(lo, 0.236_593, 1e-5) && close(hi, 0.763_407, 1e-5),
            "{lo} {hi}"
        );
        let [lo, hi] = wilson(0, 10).ci95.unwrap();
        assert!(close(lo, 0.0, 1e-12) && close(hi, 0.277_535, 1e-5), "{hi}");
        let [lo, hi] = wilson(10, 10).ci95.unwrap();
        assert!(close(lo, 0.722_465, 1e-5) && close(hi, 1.0, 1e-12), "{lo}");
        // 81 of 263 (Wilson's own worked example style): about [0.2553, 0.3662].
        let [lo, hi] = wilson(81, 263).ci95.unwrap();
        assert!(
            close(lo, 0.255_3, 1e-3) && close(hi, 0.366_2, 1e-3),
            "{lo} {hi}"
        );
        assert_eq!(wilson(0, 0).ci95, None);
    }

    #[test]
    fn t_interval_matches_a_hand_computation() {
        // 1..=5: mean 3, s = sqrt(2.5), half = 2.776445 * sqrt(2.5 / 5) = 1.963243.
        let e = mean_t(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let [lo, hi] = e.ci95.unwrap();
        assert!(close(e.value, 3.0, 1e-12));
        assert!(close(hi - 3.0, 1.963_243, 1e-5) && close(3.0 - lo, 1.963_243, 1e-5));
        assert_eq!(mean_t(&[2.0]).ci95, None);
        assert_eq!(mean_t(&[]).n, 0);
        // Constant samples: a zero-width interval (up to rounding of the mean).
        let [lo, hi] = mean_t(&[0.4; 6]).ci95.unwrap();
        assert!(close(lo, 0.4, 1e-12) && close(hi, 0.4, 1e-12), "{lo} {hi}");
    }

    #[test]
    fn estimates_format_with_their_interval() {
        assert_eq!(wilson(5, 10).fmt(2), "0.50 [0.24, 0.76]");
        assert_eq!(mean_t(&[]).fmt(2), "—");
    }
}
