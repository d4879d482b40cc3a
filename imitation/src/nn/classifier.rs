//! A binary classifier on the fused engine: an MLP with one logit output, trained with Adam
//! on the binary cross-entropy `mean softplus(-D(pos)) + mean softplus(D(neg))` (positives
//! labelled 1, negatives 0), optionally with the WGAN-GP gradient penalty
//! `lambda mean (||grad_x D(x_hat)|| - 1)^2` at interpolates `x_hat = u pos + (1 - u) neg`.
//!
//! Goal-GAIL's discriminator (thesis eq. 4.3: expert rows positive, agent rows negative) and
//! PL-CGS's MLP over goal pairs (section 3.3: pairs of intermediate difficulty positive) are
//! both this classifier.

use std::path::Path;

use crate::nn::fused::{add_gradient_penalty, sigmoid, softplus, Adam, Cache, Net, Trained};
use crate::nn::nets::LayerParams;

/// What one step measured, before the step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClassifierStep {
    /// Cross-entropy plus the penalty term.
    pub loss: f64,
    /// The penalty term, lambda times its mean.
    pub penalty: f64,
    /// Share of positive rows with a positive logit.
    pub pos_acc: f64,
    /// Share of negative rows with a negative logit.
    pub neg_acc: f64,
}

/// The classifier (module docs): the network, its Adam state and its buffers.
pub struct Classifier {
    net: Trained,
    lr: f64,
    cache: Cache,
    /// The forward pass at the penalty's interpolates, and the penalty's chain.
    gp_cache: Cache,
    gp_scratch: Vec<Vec<f32>>,
    grad: Vec<f32>,
}

impl Classifier {
    /// A classifier with these initial parameters (one output) and learning rate.
    pub fn new(params: &[LayerParams], lr: f64) -> Classifier {
        Classifier {
            net: Trained::new(Net::from_layers(params)),
            lr,
            cache: Cache::default(),
            gp_cache: Cache::default(),
            gp_scratch: Vec::new(),
            grad: Vec::new(),
        }
    }

    /// Input columns.
    pub fn d_in(&self) -> usize {
        self.net.net.d_in()
    }

    pub fn params(&self) -> Vec<LayerParams> {
        self.net.net.layers()
    }

    /// Replaces the parameters (the Adam state stays).
    pub fn set_params(&mut self, params: &[LayerParams]) {
        self.net.net = Net::from_layers(params);
    }

    /// Logits of rows of inputs (no gradient).
    pub fn logits(&self, x: &[f32]) -> Vec<f32> {
        let rows = x.len() / self.d_in();
        let mut cache = Cache::default();
        self.net.net.forward(x, rows, &mut cache);
        cache.output_of(&self.net.net).to_vec()
    }

    /// The probability that one row is positive.
    pub fn prob(&self, x: &[f32]) -> f64 {
        1.0 / (1.0 + (-(self.logits(x)[0] as f64)).exp())
    }

    /// One Adam step on rows of positives and negatives; with `penalty = Some((lambda, u))`
    /// also the gradient penalty at the interpolates of the first `u.len()` rows of each side
    /// (`u` the interpolation weights).
    pub fn step(
        &mut self,
        pos: &[f32],
        neg: &[f32],
        penalty: Option<(f64, &[f32])>,
    ) -> ClassifierStep {
        let s = self.loss_and_gradient(pos, neg, penalty);
        self.net.step(self.lr);
        s
    }

    /// The gradient of the last [`Self::loss_and_gradient`] (or [`Self::step`]), in the
    /// parameter layout `[W_1, b_1, W_2, b_2, ...]` (`W_l` row-major `[d_in, d_out]`).
    pub fn gradient(&self) -> &[f32] {
        &self.net.grads
    }

    /// [`Self::step`]'s loss and gradient, without the step.
    pub fn loss_and_gradient(
        &mut self,
        pos: &[f32],
        neg: &[f32],
        penalty: Option<(f64, &[f32])>,
    ) -> ClassifierStep {
        let d_in = self.d_in();
        let (np, nn) = (pos.len() / d_in, neg.len() / d_in);
        let share = |v: &[f32], positive: bool| {
            let right = v.iter().filter(|&&x| (x > 0.0) == positive).count();
            right as f64 / v.len().max(1) as f64
        };
        let Classifier {
            net,
            cache,
            gp_cache,
            gp_scratch,
            grad,
            ..
        } = self;
        net.zero_grads();
        let mut value = 0.0f64;
        let mut accs = [0.0; 2];
        for (x, n, positive) in [(pos, np, true), (neg, nn, false)] {
            net.net.forward(x, n, cache);
            let d = cache.output_of(&net.net);
            accs[!positive as usize] = share(d, positive);
            // softplus(-d) for positive rows, softplus(d) for negative rows, each a mean.
            let sign = if positive { -1.0f32 } else { 1.0 };
            grad.clear();
            let mut sum = 0.0f32;
            for &v in d {
                sum += softplus(sign * v);
                grad.push(sign * sigmoid(sign * v) / n as f32);
            }
            value += (sum / n.max(1) as f32) as f64;
            net.net.backward(cache, grad, Some(&mut net.grads), None);
        }
        let mut pen = 0.0;
        if let Some((lambda, u)) = penalty.filter(|(l, u)| *l > 0.0 && !u.is_empty()) {
            let rows = u.len();
            let x_hat: Vec<f32> = (0..rows)
                .flat_map(|r| {
                    let (e, a) = (
                        &pos[r * d_in..(r + 1) * d_in],
                        &neg[r * d_in..(r + 1) * d_in],
                    );
                    let w = u[r];
                    e.iter().zip(a).map(move |(&e, &a)| e * w + a * (1.0 - w))
                })
                .collect();
            net.net.forward(&x_hat, rows, gp_cache);
            pen = add_gradient_penalty(&net.net, gp_cache, lambda, &mut net.grads, gp_scratch);
            value += pen;
        }
        ClassifierStep {
            loss: value,
            penalty: pen,
            pos_acc: accs[0],
            neg_acc: accs[1],
        }
    }

    /// Writes the Adam state to `path`.
    pub fn save_optimizer(&self, path: &Path) -> Result<(), String> {
        std::fs::write(path, self.net.adam.to_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Reads what [`Self::save_optimizer`] wrote.
    pub fn load_optimizer(&mut self, path: &Path) -> Result<(), String> {
        std::fs::read(path)
            .map_err(|e| e.to_string())
            .and_then(|b| Adam::from_bytes(&b, self.net.net.params.len()))
            .map(|a| self.net.adam = a)
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}
