//! Multilayer perceptrons on burn (Flex CPU backend, autodiff), and their parameters as plain
//! vectors for checkpoints and reference checks.

use burn::module::Param;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::TensorData;
use serde::{Deserialize, Serialize};

/// The device every network of a trainer lives on: Flex (pure-Rust CPU, one thread) with
/// autodiff.
pub fn device() -> Device {
    Device::flex().autodiff()
}

/// A row-major `[rows, cols]` f32 tensor on `device`.
pub fn tensor2(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

/// The values of a tensor, row-major.
pub fn values(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

/// The value of a one-element tensor (a loss), without gradient.
pub fn scalar(t: &Tensor<1>) -> f64 {
    values(t.clone().detach().reshape([1, 1]))[0] as f64
}

/// Gives `param` the stored id (0: keep its fresh one), so that optimiser state saved against
/// that id applies to it again.
fn with_id<const D: usize>(mut param: Param<Tensor<D>>, id: u64) -> Param<Tensor<D>> {
    if id != 0 {
        param.id = burn::module::ParamId::from(id);
    }
    param
}

/// ReLU hidden layers, linear output.
#[derive(Module, Debug)]
pub struct Mlp {
    pub layers: Vec<Linear>,
}

/// One layer's parameters: weight `[d_in, d_out]` row-major, bias `[d_out]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerParams {
    pub d_in: usize,
    pub d_out: usize,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    /// burn parameter ids (0 = none), kept so that optimiser state reattaches on resume.
    #[serde(default)]
    pub weight_id: u64,
    #[serde(default)]
    pub bias_id: u64,
}

impl Mlp {
    /// Layers of the given sizes (`[input, hidden..., output]`), burn's default initialisation.
    pub fn new(sizes: &[usize], device: &Device) -> Self {
        Mlp {
            layers: sizes
                .windows(2)
                .map(|w| LinearConfig::new(w[0], w[1]).init(device))
                .collect(),
        }
    }

    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i + 1 < n {
                x = burn::tensor::activation::relu(x);
            }
        }
        x
    }

    /// The gradient of the network's single output with respect to its inputs, one row per
    /// input row, as a differentiable function of the weights: for ReLU hidden layers it is
    /// `W_1 diag(m_1) W_2 diag(m_2) ... w_L` with the ReLU masks `m_l` of the forward pass at
    /// `x` held constant (they are piecewise constant in the weights), so no second-order
    /// autodiff is needed to penalise it. `x` itself is treated as a constant.
    pub fn input_gradient(&self, x: Tensor<2>) -> Tensor<2> {
        let n = self.layers.len();
        let mut masks = Vec::with_capacity(n.saturating_sub(1));
        let mut h = x.detach();
        for l in &self.layers[..n - 1] {
            h = l.forward(h).detach();
            masks.push(h.clone().greater_elem(0.0).float());
            h = burn::tensor::activation::relu(h);
        }
        let rows = h.dims()[0];
        let device = h.device();
        // d out / d h_{L-1} = w_L^T for every row, then back through each mask and weight.
        let mut g = Tensor::<2>::ones([rows, 1], &device)
            .matmul(self.layers[n - 1].weight.val().transpose());
        for (l, m) in self.layers[..n - 1].iter().zip(&masks).rev() {
            g = (g * m.clone()).matmul(l.weight.val().transpose());
        }
        g
    }

    /// `polyak * self + (1 - polyak) * online`, layer by layer (target networks).
    pub fn polyak(&self, online: &Mlp, polyak: f64) -> Mlp {
        let mix = |t: Tensor<2>, o: Tensor<2>| (t * polyak + o * (1.0 - polyak)).detach();
        let mix1 = |t: Tensor<1>, o: Tensor<1>| (t * polyak + o * (1.0 - polyak)).detach();
        Mlp {
            layers: self
                .layers
                .iter()
                .zip(&online.layers)
                .map(|(t, o)| Linear {
                    weight: Param::from_tensor(mix(t.weight.val(), o.weight.val())),
                    bias: t
                        .bias
                        .as_ref()
                        .zip(o.bias.as_ref())
                        .map(|(tb, ob)| Param::from_tensor(mix1(tb.val(), ob.val()))),
                })
                .collect(),
        }
    }

    /// A detached copy (for target networks).
    pub fn copy(&self) -> Mlp {
        self.polyak(self, 1.0)
    }

    /// The parameters as plain vectors.
    pub fn params(&self) -> Vec<LayerParams> {
        self.layers
            .iter()
            .map(|l| {
                let [d_in, d_out] = l.weight.val().dims();
                LayerParams {
                    d_in,
                    d_out,
                    weight_id: l.weight.id.val(),
                    bias_id: l.bias.as_ref().map(|b| b.id.val()).unwrap_or(0),
                    weight: values(l.weight.val()),
                    bias: l
                        .bias
                        .as_ref()
                        .map(|b| b.val().into_data().try_to_vec::<f32>().unwrap_or_default())
                        .unwrap_or_else(|| vec![0.0; d_out]),
                }
            })
            .collect()
    }

    /// A network with exactly these parameters.
    pub fn from_params(params: &[LayerParams], device: &Device) -> Mlp {
        Mlp {
            layers: params
                .iter()
                .map(|p| Linear {
                    weight: with_id(
                        Param::from_tensor(tensor2(p.weight.clone(), p.d_in, p.d_out, device)),
                        p.weight_id,
                    ),
                    bias: Some(with_id(
                        Param::from_tensor(Tensor::from_data(
                            TensorData::new(p.bias.clone(), [p.d_out]),
                            device,
                        )),
                        p.bias_id,
                    )),
                })
                .collect(),
        }
    }
}

/// Adam with baselines' and PyTorch's epsilon (1e-8; burn's default is 1e-5), betas 0.9/0.999.
pub fn adam() -> burn::optim::ModuleOptimizer {
    burn::optim::AdamConfig::new().with_epsilon(1e-8).init()
}

/// Throughput of the backend's matrix product on `n x n` by `n x n` f32 matrices, in
/// GFLOP/s (median of 5 rounds): the ceiling that network updates run against.
pub fn matmul_gflops(n: usize) -> f64 {
    let device = Device::flex();
    let dist = burn::tensor::Distribution::Uniform(-1.0, 1.0);
    let a = Tensor::<2>::random([n, n], dist, &device);
    let b = Tensor::<2>::random([n, n], dist, &device);
    let reps = (2e9 / (2.0 * (n * n * n) as f64)).ceil().max(1.0) as usize;
    let mut rates: Vec<f64> = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            for _ in 0..reps {
                let _ = a.clone().matmul(b.clone()).into_data();
            }
            2.0 * (n * n * n * reps) as f64 / t.elapsed().as_secs_f64() / 1e9
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates[2]
}
