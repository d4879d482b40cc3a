//! Comparing methods by the thesis's protocol (Kuang 2023, Tables 3.1 and 4.1-4.3;
//! `../shared/ALGORITHMS.md`, "Comparing methods").
//!
//! Curves: test success per epoch, mean and std (or median and inter-quartile range) over
//! seeds. Stage improvement: `success(method) - success(baseline)` per epoch for each seed the
//! two share, averaged over a stage of K epochs (10; 5 for short tasks); across seeds the mean,
//! the sample std and the two-sided p-value of a one-sample t-test of H0: mean = 0 on the
//! per-seed stage means (`p_value_seeds`, also `p_value`), and the same test on all the
//! stage's epoch x seed improvements pooled (`p_value_pooled`: K x seeds values, so smaller
//! p-values for the same effect). A stage is significant when its mean is positive and the
//! seeds test gives p < 0.05. The thesis's tables (4.1-4.3) list per-seed stage means and a
//! p-value "of a one-sample t-test"; the seeds test gives back 12 of their 56 p-values (those
//! near 0 and a few more), and in most of the others the published value is smaller, as the
//! pooled test would give: REPRODUCTION.md, "Which t-test". Only complete stages of the epochs every
//! compared run has are used; what does not match (seeds, epochs) is reported, not averaged.

use serde::Serialize;

/// One run's curve: its seed and a value per epoch (epoch 1 first).
#[derive(Debug, Clone, PartialEq)]
pub struct SeedCurve {
    pub seed: u64,
    pub values: Vec<f64>,
}

/// One stage's statistics across seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stage {
    /// 1-based.
    pub stage: usize,
    /// Epochs `first..=last` (1-based).
    pub first_epoch: usize,
    pub last_epoch: usize,
    pub mean: f64,
    pub std: f64,
    /// The seeds test (= `p_value_seeds`); `None` with fewer than 2 seeds, or when every seed
    /// gives the same improvement.
    pub p_value: Option<f64>,
    pub p_value_seeds: Option<f64>,
    /// The test on the stage's epoch x seed improvements pooled; `None` with fewer than 2
    /// values or no spread.
    pub p_value_pooled: Option<f64>,
    pub significant: bool,
    /// The smallest mean improvement these seeds could detect ([`detectable_effect`]: the
    /// seeds test at 5%, power 80%, with this stage's seed std); `None` below 2 seeds or
    /// with no spread.
    pub detectable: Option<f64>,
}

/// A method against the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Seeds used (those the method and the baseline share).
    pub seeds: Vec<u64>,
    pub stages: Vec<Stage>,
    /// Mismatches found (seeds only one side has, runs cut short), in words.
    pub warnings: Vec<String>,
}

/// Mean and sample standard deviation (ddof 1; 0 for a single value).
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, var.sqrt())
}

/// Two-sided p-value of a one-sample t-test of H0: mean = 0; `None` with fewer than 2
/// values or zero spread.
pub fn one_sample_t_test(x: &[f64]) -> Option<f64> {
    let (mean, std) = mean_std(x);
    if x.len() < 2 || std <= 0.0 || !std.is_finite() {
        return None;
    }
    let t = mean / (std / (x.len() as f64).sqrt());
    Some(student_t_two_sided(t, (x.len() - 1) as f64))
}

/// The `q` quantile (`q` in (0.5, 1)) of Student's t with `df` degrees of freedom, by
/// bisection on [`student_t_two_sided`] (`P(T > t) = (1 - q)` is `P(|T| >= t) = 2 (1 - q)`).
pub fn t_quantile(q: f64, df: f64) -> f64 {
    let target = 2.0 * (1.0 - q);
    let (mut lo, mut hi) = (0.0_f64, 1e4_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_two_sided(mid, df) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The smallest true mean a one-sample t-test on `n` values of standard deviation `std`
/// detects at two-sided level `alpha` with probability `power`:
/// `(t_{1 - alpha/2, n-1} + t_{power, n-1}) std / sqrt(n)` (the usual t approximation of the
/// noncentral power). `None` for `n < 2` or a spread that is not positive.
pub fn detectable_effect(std: f64, n: usize, alpha: f64, power: f64) -> Option<f64> {
    if n < 2 || !(std > 0.0 && std.is_finite()) {
        return None;
    }
    let df = (n - 1) as f64;
    Some((t_quantile(1.0 - alpha / 2.0, df) + t_quantile(power, df)) * std / (n as f64).sqrt())
}

/// `P(|T| >= |t|)` for Student's t with `df` degrees of freedom:
/// `I_{df / (df + t^2)}(df / 2, 1 / 2)`.
pub fn student_t_two_sided(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    regularized_incomplete_beta(df / (df + t * t), df / 2.0, 0.5)
}

/// `ln Gamma(x)` for `x > 0` (Lanczos approximation, g = 7, 9 terms; ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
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
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised incomplete beta function `I_x(a, b)`, by its continued fraction
/// (modified Lentz), using the symmetry `I_x(a, b) = 1 - I_{1-x}(b, a)` where that converges
/// faster.
pub fn regularized_incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - regularized_incomplete_beta(1.0 - x, b, a);
    }
    let tiny = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut f = d;
    for m in 1..10_000 {
        let m = m as f64;
        // Even step.
        let num = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        d = 1.0 + num * d;
        d = if d.abs() < tiny { 1.0 / tiny } else { 1.0 / d };
        c = 1.0 + num / c;
        if c.abs() < tiny {
            c = tiny;
        }
        f *= d * c;
        // Odd step.
        let num = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
        d = 1.0 + num * d;
        d = if d.abs() < tiny { 1.0 / tiny } else { 1.0 / d };
        c = 1.0 + num / c;
        if c.abs() < tiny {
            c = tiny;
        }
        let delta = d * c;
        f *= delta;
        if (delta - 1.0).abs() < 1e-15 {
            break;
        }
    }
    ln_front.exp() * f / a
}

/// Stage improvements of `method` over `baseline`, paired by seed, stages of `stage_epochs`.
pub fn compare(method: &[SeedCurve], baseline: &[SeedCurve], stage_epochs: usize) -> Comparison {
    let mut warnings = Vec::new();
    let mut pairs: Vec<(&SeedCurve, &SeedCurve)> = Vec::new();
    for m in method {
        match baseline.iter().find(|b| b.seed == m.seed) {
            Some(b) => pairs.push((m, b)),
            None => warnings.push(format!("seed {} has no baseline run: left out", m.seed)),
        }
    }
    for b in baseline {
        if !method.iter().any(|m| m.seed == b.seed) {
            warnings.push(format!(
                "baseline seed {} has no run of this method: left out",
                b.seed
            ));
        }
    }
    pairs.sort_by_key(|p| p.0.seed);
    if pairs.len() < 2 {
        warnings.push(format!(
            "{} seed(s) shared with the baseline: means only, no t-test (run 2 or more seeds)",
            pairs.len()
        ));
    }
    let epochs = pairs
        .iter()
        .map(|(m, b)| m.values.len().min(b.values.len()))
        .min()
        .unwrap_or(0);
    let longest = pairs
        .iter()
        .map(|(m, b)| m.values.len().max(b.values.len()))
        .max()
        .unwrap_or(0);
    if longest > epochs {
        warnings.push(format!(
            "runs have between {epochs} and {longest} epochs: compared over the first {epochs}"
        ));
    }
    let k = stage_epochs.max(1);
    let n_stages = epochs / k;
    if epochs % k != 0 && n_stages > 0 {
        warnings.push(format!(
            "epochs {}-{epochs} do not fill a stage of {k}: not in the table",
            n_stages * k + 1
        ));
    }
    let stages = (0..n_stages)
        .map(|s| {
            let range = s * k..(s + 1) * k;
            let per_epoch: Vec<Vec<f64>> = pairs
                .iter()
                .map(|(m, b)| range.clone().map(|e| m.values[e] - b.values[e]).collect())
                .collect();
            let per_seed: Vec<f64> = per_epoch
                .iter()
                .map(|v| v.iter().sum::<f64>() / k as f64)
                .collect();
            let (mean, std) = mean_std(&per_seed);
            let p_value = one_sample_t_test(&per_seed);
            let pooled: Vec<f64> = per_epoch.concat();
            Stage {
                stage: s + 1,
                first_epoch: range.start + 1,
                last_epoch: range.end,
                mean,
                std,
                p_value,
                p_value_seeds: p_value,
                p_value_pooled: one_sample_t_test(&pooled),
                significant: mean > 0.0 && p_value.is_some_and(|p| p < 0.05),
                detectable: detectable_effect(std, per_seed.len(), 0.05, 0.8),
            }
        })
        .collect();
    Comparison {
        seeds: pairs.iter().map(|p| p.0.seed).collect(),
        stages,
        warnings,
    }
}

/// How curves are summarised across seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Band {
    /// Mean with mean ± std.
    MeanStd,
    /// Median with the 25th-75th percentiles.
    MedianIqr,
}

/// Per epoch (over the epochs all curves have): (centre, low, high) across seeds.
pub fn band(curves: &[SeedCurve], kind: Band) -> Vec<(f64, f64, f64)> {
    let epochs = curves.iter().map(|c| c.values.len()).min().unwrap_or(0);
    (0..epochs)
        .map(|e| {
            let mut v: Vec<f64> = curves.iter().map(|c| c.values[e]).collect();
            match kind {
                Band::MeanStd => {
                    let (m, s) = mean_std(&v);
                    (m, m - s, m + s)
                }
                Band::MedianIqr => {
                    v.sort_by(f64::total_cmp);
                    (quantile(&v, 0.5), quantile(&v, 0.25), quantile(&v, 0.75))
                }
            }
        })
        .collect()
}

/// Linear-interpolation quantile of sorted values (numpy's default rule).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_and_detectable_effects_match_known_values() {
        // scipy.stats.t.ppf: 0.975 at df 4 -> 2.7764451, df 2 -> 4.3026527; 0.8 at df 4 ->
        // 0.9409646.
        assert!((t_quantile(0.975, 4.0) - 2.7764451).abs() < 1e-6);
        assert!((t_quantile(0.975, 2.0) - 4.3026527).abs() < 1e-6);
        assert!((t_quantile(0.8, 4.0) - 0.9409646).abs() < 1e-6);
        // 5 seeds of std 0.1: (2.776 + 0.941) * 0.1 / sqrt(5) = 0.1662.
        let d = detectable_effect(0.1, 5, 0.05, 0.8).unwrap();
        assert!((d - 0.16623).abs() < 1e-4, "{d}");
        assert_eq!(detectable_effect(0.0, 5, 0.05, 0.8), None);
        assert_eq!(detectable_effect(0.1, 1, 0.05, 0.8), None);
    }

    #[test]
    fn t_distribution_matches_known_values() {
        // Textbook critical values: P(|T| > 2.776) = 0.05 for 4 df; 12.706 for 1 df.
        assert!((student_t_two_sided(2.776445, 4.0) - 0.05).abs() < 1e-5);
        assert!((student_t_two_sided(12.7062, 1.0) - 0.05).abs() < 1e-5);
        assert!((student_t_two_sided(0.0, 7.0) - 1.0).abs() < 1e-12);
        // df -> infinity approaches the normal: 1.959964 -> 0.05.
        assert!((student_t_two_sided(1.959964, 1e7) - 0.05).abs() < 1e-5);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }

    #[test]
    fn stages_pair_seeds_and_report_mismatches() {
        let c = |seed, values: Vec<f64>| SeedCurve { seed, values };
        let base = vec![c(0, vec![0.0; 7]), c(1, vec![0.0; 7]), c(9, vec![0.0; 7])];
        let m = vec![
            c(0, vec![0.1, 0.1, 0.3, 0.3, 0.5, 0.5, 0.7]),
            c(1, vec![0.2; 6]),
        ];
        let r = compare(&m, &base, 2);
        assert_eq!(r.seeds, vec![0, 1]);
        assert_eq!(r.stages.len(), 3);
        assert!((r.stages[0].mean - 0.15).abs() < 1e-12);
        assert_eq!((r.stages[2].first_epoch, r.stages[2].last_epoch), (5, 6));
        assert_eq!(r.warnings.len(), 2, "{:?}", r.warnings);
        assert!(r.warnings[0].contains("baseline seed 9"));
        assert!(r.warnings[1].contains("first 6"));
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.25), 1.75);
    }
}
