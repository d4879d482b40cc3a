//! Running mean/std normaliser of observations and goals (OpenAI baselines' defaults:
//! `eps = 0.01` on the std, outputs clipped to `[-5, 5]`).

use serde::{Deserialize, Serialize};

/// Per-dimension running statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    pub dim: usize,
    pub eps: f64,
    pub clip: f64,
    sum: Vec<f64>,
    sumsq: Vec<f64>,
    count: f64,
    mean: Vec<f64>,
    std: Vec<f64>,
}

impl Normalizer {
    pub fn new(dim: usize, eps: f64, clip: f64) -> Self {
        Normalizer {
            dim,
            eps,
            clip,
            sum: vec![0.0; dim],
            sumsq: vec![0.0; dim],
            count: 0.0,
            mean: vec![0.0; dim],
            std: vec![1.0; dim],
        }
    }

    /// Adds rows (`n x dim`, row-major) to the statistics and recomputes mean and std.
    pub fn update(&mut self, rows: &[f64]) {
        for r in rows.chunks_exact(self.dim) {
            for (i, v) in r.iter().enumerate() {
                self.sum[i] += v;
                self.sumsq[i] += v * v;
            }
            self.count += 1.0;
        }
        if self.count > 0.0 {
            for i in 0..self.dim {
                self.mean[i] = self.sum[i] / self.count;
                let var = (self.sumsq[i] / self.count - self.mean[i] * self.mean[i])
                    .max(self.eps * self.eps);
                self.std[i] = var.sqrt();
            }
        }
    }

    /// `clip((x - mean) / std)` for each row, appended to `out` as f32.
    pub fn normalize_into(&self, rows: &[f64], out: &mut Vec<f32>) {
        for r in rows.chunks_exact(self.dim) {
            for (i, v) in r.iter().enumerate() {
                out.push((((v - self.mean[i]) / self.std[i]).clamp(-self.clip, self.clip)) as f32);
            }
        }
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    pub fn std(&self) -> &[f64] {
        &self.std
    }

    pub fn count(&self) -> f64 {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_normalisation_and_clipping() {
        let mut n = Normalizer::new(2, 0.01, 5.0);
        n.update(&[1.0, 10.0, 3.0, 10.0]);
        assert_eq!(n.mean(), &[2.0, 10.0]);
        assert!((n.std()[0] - 1.0).abs() < 1e-12);
        assert_eq!(n.std()[1], 0.01, "constant dimension: std floored at eps");
        let mut out = Vec::new();
        n.normalize_into(&[4.0, 10.5], &mut out);
        assert_eq!(
            out,
            vec![2.0, 5.0],
            "(4-2)/1 = 2; (10.5-10)/0.01 = 50 clipped to 5"
        );
    }
}
