//! A variational Bayesian Gaussian mixture with full covariances and a Dirichlet-distribution
//! weight prior, fitted by variational EM: the density model of the thesis's chapter 3 (GDP's
//! goal-pair density, MEP's trajectory density, PL-CGS's model of goal pairs of intermediate
//! difficulty). The thesis used scikit-learn's `BayesianGaussianMixture` with
//! `weight_concentration_prior_type="dirichlet_distribution"`; this one takes that model's
//! defaults and conventions so that the two give the same log-likelihoods on the same data
//! (`tests/gmm_sklearn.rs` checks it):
//!
//! - priors: weight concentration `1 / K`, mean precision 1, mean prior the data's mean,
//!   degrees of freedom `d`, covariance prior the data's covariance (`ddof = 1`);
//! - `reg_covar = 1e-6` added to each component's covariance, convergence when the lower bound
//!   changes by less than `tol = 1e-3` between iterations, at most 100 iterations;
//! - initial responsibilities from k-means (k-means++ seeding, then Lloyd's iterations);
//! - [`BayesGmm::score_samples`] is the expected log-likelihood under the variational
//!   posterior (Bishop, *Pattern Recognition and Machine Learning*, section 10.2), which is what
//!   scikit-learn's `score_samples` returns for this model.
//!
//! Data are row-major `n x d` slices of `f64`.

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

/// Why a mixture could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GmmError {
    #[error("a mixture of {k} components needs at least {k} points, got {n}")]
    TooFewPoints { n: usize, k: usize },
    #[error("the data must be n x {dim} values (got {len} values)")]
    Shape { len: usize, dim: usize },
    #[error("the data contain a value that is not finite (row {row})")]
    NotFinite { row: usize },
    #[error("component {component}'s covariance is not positive definite (reg_covar too small for these data)")]
    NotPositiveDefinite { component: usize },
}

/// Fit settings (scikit-learn's defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GmmConfig {
    pub components: usize,
    pub max_iter: usize,
    pub tol: f64,
    pub reg_covar: f64,
    /// `None`: `1 / components`.
    pub weight_concentration_prior: Option<f64>,
    pub mean_precision_prior: f64,
    /// `None`: the data's dimension.
    pub degrees_of_freedom_prior: Option<f64>,
}

impl Default for GmmConfig {
    fn default() -> Self {
        GmmConfig {
            components: 3,
            max_iter: 100,
            tol: 1e-3,
            reg_covar: 1e-6,
            weight_concentration_prior: None,
            mean_precision_prior: 1.0,
            degrees_of_freedom_prior: None,
        }
    }
}

/// The fitted variational posterior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BayesGmm {
    pub dim: usize,
    pub components: usize,
    /// Dirichlet posterior concentrations (K).
    pub weight_concentration: Vec<f64>,
    /// Posterior precision scale of each mean (K).
    pub mean_precision: Vec<f64>,
    /// K x d.
    pub means: Vec<f64>,
    /// Wishart degrees of freedom (K).
    pub degrees_of_freedom: Vec<f64>,
    /// K x d x d, row-major: the upper-triangular `U` with `U U^T` the inverse of the
    /// component's scaled covariance (scikit-learn's `precisions_cholesky_`).
    pub precision_cholesky: Vec<f64>,
    pub converged: bool,
    pub iterations: usize,
    pub lower_bound: f64,
}

/// Priors computed from the data.
struct Priors {
    weight: f64,
    mean_precision: f64,
    mean: Vec<f64>,
    dof: f64,
    /// d x d.
    covariance: Vec<f64>,
}

impl BayesGmm {
    /// Fits `cfg.components` components to `x` (`n x dim`), k-means initialised with `rng`.
    pub fn fit(
        x: &[f64],
        dim: usize,
        cfg: &GmmConfig,
        rng: &mut dyn RngCore,
    ) -> Result<BayesGmm, GmmError> {
        let n = check(x, dim, cfg.components)?;
        let labels = kmeans(x, n, dim, cfg.components, rng);
        let mut resp = vec![0.0; n * cfg.components];
        for (i, &l) in labels.iter().enumerate() {
            resp[i * cfg.components + l] = 1.0;
        }
        Self::fit_from_responsibilities(x, dim, cfg, &resp)
    }

    /// Fits from given initial responsibilities (`n x K`, rows summing to 1).
    pub fn fit_from_responsibilities(
        x: &[f64],
        dim: usize,
        cfg: &GmmConfig,
        resp: &[f64],
    ) -> Result<BayesGmm, GmmError> {
        let n = check(x, dim, cfg.components)?;
        let k = cfg.components;
        assert_eq!(resp.len(), n * k, "responsibilities must be n x K");
        let priors = priors(x, n, dim, cfg);
        let mut m = BayesGmm {
            dim,
            components: k,
            weight_concentration: vec![0.0; k],
            mean_precision: vec![0.0; k],
            means: vec![0.0; k * dim],
            degrees_of_freedom: vec![0.0; k],
            precision_cholesky: vec![0.0; k * dim * dim],
            converged: false,
            iterations: 0,
            lower_bound: f64::NEG_INFINITY,
        };
        m.m_step(x, n, resp, cfg, &priors)?;
        let mut log_resp = vec![0.0; n * k];
        for it in 1..=cfg.max_iter {
            let previous = m.lower_bound;
            m.weighted_log_prob(x, &mut log_resp);
            for row in log_resp.chunks_exact_mut(k) {
                let norm = log_sum_exp(row);
                row.iter_mut().for_each(|v| *v -= norm);
            }
            let r: Vec<f64> = log_resp.iter().map(|v| v.exp()).collect();
            m.m_step(x, n, &r, cfg, &priors)?;
            m.lower_bound = m.bound(&log_resp);
            m.iterations = it;
            if (m.lower_bound - previous).abs() < cfg.tol {
                m.converged = true;
                break;
            }
        }
        Ok(m)
    }

    /// Log-likelihood of each row of `x` (`n x dim`) under the fitted model.
    pub fn score_samples(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len() / self.dim.max(1);
        let mut w = vec![0.0; n * self.components];
        self.weighted_log_prob(x, &mut w);
        w.chunks_exact(self.components).map(log_sum_exp).collect()
    }

    /// Log-likelihood of one point.
    pub fn score(&self, point: &[f64]) -> f64 {
        self.score_samples(point)[0]
    }

    /// Expected log weights under the Dirichlet posterior.
    fn log_weights(&self) -> Vec<f64> {
        let total = digamma(self.weight_concentration.iter().sum());
        self.weight_concentration
            .iter()
            .map(|&a| digamma(a) - total)
            .collect()
    }

    /// `out[i, k]`: E[log pi_k] + E[log N(x_i | mu_k, Lambda_k)].
    fn weighted_log_prob(&self, x: &[f64], out: &mut [f64]) {
        let (d, k) = (self.dim, self.components);
        let df = d as f64;
        let lw = self.log_weights();
        let (mut y, mut diff) = (vec![0.0; d], vec![0.0; d]);
        for c in 0..k {
            let u = &self.precision_cholesky[c * d * d..(c + 1) * d * d];
            let mu = &self.means[c * d..(c + 1) * d];
            let dof = self.degrees_of_freedom[c];
            let log_det: f64 = (0..d).map(|j| u[j * d + j].ln()).sum();
            let log_lambda = df * std::f64::consts::LN_2
                + (0..d).map(|j| digamma(0.5 * (dof - j as f64))).sum::<f64>();
            let constant = -0.5 * df * (2.0 * std::f64::consts::PI).ln() + log_det
                - 0.5 * df * dof.ln()
                + 0.5 * (log_lambda - df / self.mean_precision[c])
                + lw[c];
            for (i, row) in x.chunks_exact(d).enumerate() {
                // y = (x - mu)^T U, U upper triangular: row l of U adds to y[l..], in
                // contiguous passes.
                for ((t, &v), &m) in diff.iter_mut().zip(row).zip(mu) {
                    *t = v - m;
                }
                y.iter_mut().for_each(|v| *v = 0.0);
                for l in 0..d {
                    let a = diff[l];
                    for (yj, &ulj) in y[l..].iter_mut().zip(&u[l * d + l..(l + 1) * d]) {
                        *yj += a * ulj;
                    }
                }
                let q: f64 = y.iter().map(|v| v * v).sum();
                out[i * k + c] = constant - 0.5 * q;
            }
        }
    }

    /// Posterior parameters from responsibilities `r` (`n x K`).
    fn m_step(
        &mut self,
        x: &[f64],
        n: usize,
        r: &[f64],
        cfg: &GmmConfig,
        p: &Priors,
    ) -> Result<(), GmmError> {
        let (d, k) = (self.dim, self.components);
        let eps = 10.0 * f64::EPSILON;
        for c in 0..k {
            let nk: f64 = (0..n).map(|i| r[i * k + c]).sum::<f64>() + eps;
            let mut xk = vec![0.0; d];
            for i in 0..n {
                let w = r[i * k + c];
                for j in 0..d {
                    xk[j] += w * x[i * d + j];
                }
            }
            xk.iter_mut().for_each(|v| *v /= nk);
            // nk * S_k (weighted scatter about xk), plus reg_covar * nk on the diagonal.
            let mut scatter = vec![0.0; d * d];
            let mut diff = vec![0.0; d];
            for i in 0..n {
                let w = r[i * k + c];
                if w == 0.0 {
                    continue;
                }
                for j in 0..d {
                    diff[j] = x[i * d + j] - xk[j];
                }
                for a in 0..d {
                    let wa = w * diff[a];
                    let row = &mut scatter[a * d + a..(a + 1) * d];
                    for (s, &db) in row.iter_mut().zip(&diff[a..]) {
                        *s += wa * db;
                    }
                }
            }
            self.weight_concentration[c] = p.weight + nk;
            self.mean_precision[c] = p.mean_precision + nk;
            let beta = self.mean_precision[c];
            for ((m, &m0), &x) in self.means[c * d..(c + 1) * d]
                .iter_mut()
                .zip(&p.mean)
                .zip(&xk)
            {
                *m = (p.mean_precision * m0 + nk * x) / beta;
            }
            let dof = p.dof + nk;
            self.degrees_of_freedom[c] = dof;
            let shrink = nk * p.mean_precision / self.mean_precision[c];
            let mut cov = vec![0.0; d * d];
            for a in 0..d {
                for b in a..d {
                    let s = scatter[a * d + b] + if a == b { nk * cfg.reg_covar } else { 0.0 };
                    let v = p.covariance[a * d + b]
                        + s
                        + shrink * (xk[a] - p.mean[a]) * (xk[b] - p.mean[b]);
                    cov[a * d + b] = v / dof;
                    cov[b * d + a] = v / dof;
                }
            }
            let u = precision_cholesky(&cov, d)
                .ok_or(GmmError::NotPositiveDefinite { component: c })?;
            self.precision_cholesky[c * d * d..(c + 1) * d * d].copy_from_slice(&u);
        }
        Ok(())
    }

    /// The variational lower bound (up to a constant), as scikit-learn computes it.
    fn bound(&self, log_resp: &[f64]) -> f64 {
        let (d, k) = (self.dim, self.components);
        let df = d as f64;
        let entropy: f64 = log_resp.iter().map(|&l| l.exp() * l).sum();
        let mut log_wishart = 0.0;
        for c in 0..k {
            let u = &self.precision_cholesky[c * d * d..(c + 1) * d * d];
            let dof = self.degrees_of_freedom[c];
            let log_det = (0..d).map(|j| u[j * d + j].ln()).sum::<f64>() - 0.5 * df * dof.ln();
            log_wishart -= dof * log_det
                + dof * df * 0.5 * std::f64::consts::LN_2
                + (0..d)
                    .map(|j| ln_gamma(0.5 * (dof - j as f64)))
                    .sum::<f64>();
        }
        let alpha_sum: f64 = self.weight_concentration.iter().sum();
        let log_norm_weight = ln_gamma(alpha_sum)
            - self
                .weight_concentration
                .iter()
                .map(|&a| ln_gamma(a))
                .sum::<f64>();
        -entropy
            - log_wishart
            - log_norm_weight
            - 0.5 * df * self.mean_precision.iter().map(|v| v.ln()).sum::<f64>()
    }
}

fn check(x: &[f64], dim: usize, k: usize) -> Result<usize, GmmError> {
    if dim == 0 || !x.len().is_multiple_of(dim) {
        return Err(GmmError::Shape { len: x.len(), dim });
    }
    let n = x.len() / dim;
    if n < k.max(2) {
        return Err(GmmError::TooFewPoints { n, k: k.max(2) });
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(GmmError::NotFinite { row: i / dim });
    }
    Ok(n)
}

fn priors(x: &[f64], n: usize, d: usize, cfg: &GmmConfig) -> Priors {
    let mut mean = vec![0.0; d];
    for row in x.chunks_exact(d) {
        for j in 0..d {
            mean[j] += row[j];
        }
    }
    mean.iter_mut().for_each(|v| *v /= n as f64);
    let mut covariance = vec![0.0; d * d];
    for row in x.chunks_exact(d) {
        for a in 0..d {
            for b in 0..d {
                covariance[a * d + b] += (row[a] - mean[a]) * (row[b] - mean[b]);
            }
        }
    }
    covariance.iter_mut().for_each(|v| *v /= (n - 1) as f64);
    Priors {
        weight: cfg
            .weight_concentration_prior
            .unwrap_or(1.0 / cfg.components as f64),
        mean_precision: cfg.mean_precision_prior,
        mean,
        dof: cfg.degrees_of_freedom_prior.unwrap_or(d as f64),
        covariance,
    }
}

/// `U` upper triangular with `U U^T = cov^-1`: `U = L^-T` for the lower Cholesky factor `L`.
fn precision_cholesky(cov: &[f64], d: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = cov[i * d + j];
            for m in 0..j {
                s -= l[i * d + m] * l[j * d + m];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    // inv = L^-1 (lower), by forward substitution column by column.
    let mut inv = vec![0.0; d * d];
    for c in 0..d {
        for i in c..d {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for m in c..i {
                s -= l[i * d + m] * inv[m * d + c];
            }
            inv[i * d + c] = s / l[i * d + i];
        }
    }
    // U = inv^T.
    let mut u = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..d {
            u[i * d + j] = inv[j * d + i];
        }
    }
    Some(u)
}

/// k-means labels: k-means++ seeding, then Lloyd's iterations until no label changes (at
/// most 300).
fn kmeans(x: &[f64], n: usize, d: usize, k: usize, rng: &mut dyn RngCore) -> Vec<usize> {
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>();
    let row = |i: usize| &x[i * d..(i + 1) * d];
    let mut centers: Vec<f64> = row(rng.random_range(0..n)).to_vec();
    let mut nearest: Vec<f64> = (0..n).map(|i| dist2(row(i), &centers[..d])).collect();
    while centers.len() < k * d {
        let total: f64 = nearest.iter().sum();
        let pick = if total > 0.0 {
            let mut u = rng.random::<f64>() * total;
            let mut pick = n - 1;
            for (i, &w) in nearest.iter().enumerate() {
                if u < w {
                    pick = i;
                    break;
                }
                u -= w;
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        let c = row(pick).to_vec();
        for (i, v) in nearest.iter_mut().enumerate() {
            *v = v.min(dist2(row(i), &c));
        }
        centers.extend(c);
    }
    let mut labels = vec![usize::MAX; n];
    for _ in 0..300 {
        let mut changed = false;
        for (i, label) in labels.iter_mut().enumerate() {
            let best = (0..k)
                .min_by(|&a, &b| {
                    dist2(row(i), &centers[a * d..(a + 1) * d])
                        .total_cmp(&dist2(row(i), &centers[b * d..(b + 1) * d]))
                })
                .unwrap_or(0);
            if *label != best {
                *label = best;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        let mut sums = vec![0.0; k * d];
        let mut counts = vec![0usize; k];
        for (i, &l) in labels.iter().enumerate() {
            counts[l] += 1;
            for j in 0..d {
                sums[l * d + j] += x[i * d + j];
            }
        }
        for c in 0..k {
            if counts[c] > 0 {
                for j in 0..d {
                    centers[c * d + j] = sums[c * d + j] / counts[c] as f64;
                }
            }
        }
    }
    labels
}

fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// The digamma function: the recurrence up to x >= 10, then the asymptotic series (error
/// below 1e-13).
pub fn digamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < 10.0 {
        r -= 1.0 / x;
        x += 1.0;
    }
    let f = 1.0 / (x * x);
    r + x.ln()
        - 0.5 / x
        - f * (1.0 / 12.0 - f * (1.0 / 120.0 - f * (1.0 / 252.0 - f * (1.0 / 240.0 - f / 132.0))))
}

/// The log-gamma function for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    libm::lgamma(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn special_functions_match_known_values() {
        // digamma(1) = -Euler-Mascheroni, digamma(0.5) = -gamma - 2 ln 2.
        let euler = 0.577_215_664_901_532_9;
        assert!((digamma(1.0) + euler).abs() < 1e-12);
        assert!((digamma(0.5) + euler + 2.0 * std::f64::consts::LN_2).abs() < 1e-12);
        assert!((digamma(10.0) - 2.251_752_589_066_721).abs() < 1e-12);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn precision_cholesky_inverts_the_covariance() {
        let cov = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let u = precision_cholesky(&cov, 3).unwrap();
        // (U U^T) cov = I.
        for i in 0..3 {
            for j in 0..3 {
                let mut s = 0.0;
                for m in 0..3 {
                    let p: f64 = (0..3).map(|l| u[i * 3 + l] * u[m * 3 + l]).sum();
                    s += p * cov[m * 3 + j];
                }
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(precision_cholesky(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }

    #[test]
    fn dense_clusters_score_higher_than_the_gaps_between_them() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut x = Vec::new();
        for c in [[0.0, 0.0], [5.0, 5.0], [0.0, 5.0]] {
            for _ in 0..200 {
                x.push(c[0] + rng.random::<f64>() - 0.5);
                x.push(c[1] + rng.random::<f64>() - 0.5);
            }
        }
        let m = BayesGmm::fit(&x, 2, &GmmConfig::default(), &mut rng).unwrap();
        assert!(m.converged, "{} iterations", m.iterations);
        let s = m.score_samples(&[0.0, 0.0, 5.0, 5.0, 2.5, 2.5]);
        assert!(s[0] > s[2] + 5.0 && s[1] > s[2] + 5.0, "{s:?}");
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let cfg = GmmConfig::default();
        assert_eq!(
            BayesGmm::fit(&[0.0, 1.0], 2, &cfg, &mut rng),
            Err(GmmError::TooFewPoints { n: 1, k: 3 })
        );
        assert_eq!(
            BayesGmm::fit(&[0.0; 7], 2, &cfg, &mut rng),
            Err(GmmError::Shape { len: 7, dim: 2 })
        );
        let mut x = vec![0.5; 20];
        x[9] = f64::NAN;
        assert_eq!(
            BayesGmm::fit(&x, 2, &cfg, &mut rng),
            Err(GmmError::NotFinite { row: 4 })
        );
    }
}
