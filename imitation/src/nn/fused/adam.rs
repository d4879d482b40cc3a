//! Adam over a network's one buffer, and a trained network with its optimiser state.
use super::*;

/// Adam, betas 0.9 and 0.999, with baselines' and PyTorch's epsilon 1e-8 (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
    /// Steps taken.
    pub time: i32,
    pub moment_1: Vec<f32>,
    pub moment_2: Vec<f32>,
}

impl Adam {
    /// Fresh moments for `n` parameters; betas 0.9/0.999, epsilon 1e-8.
    pub fn new(n: usize) -> Adam {
        Adam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
            time: 0,
            moment_1: vec![0.0; n],
            moment_2: vec![0.0; n],
        }
    }

    /// One step of `params` down `grads` with learning rate `lr`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f64) {
        assert_eq!(
            params.len(),
            self.moment_1.len(),
            "Adam state of the wrong size"
        );
        assert_eq!(grads.len(), params.len());
        let k = self.constants(lr);
        adam_step(params, grads, &mut self.moment_1, &mut self.moment_2, k);
    }

    /// Counts a step and returns its constants for [`adam_step`]:
    /// `[b1, b2, 1 - b1, 1 - b2, c, eps sqrt(1 - b2^t), lr]`.
    fn constants(&mut self, lr: f64) -> [f32; 7] {
        self.time += 1;
        let (b1, b2) = (self.beta_1, self.beta_2);
        let bc2 = (1.0 - b2.powi(self.time)).sqrt();
        let c = bc2 / (1.0 - b1.powi(self.time));
        [b1, b2, 1.0 - b1, 1.0 - b2, c, self.epsilon * bc2, lr as f32]
    }

    /// The state as bytes: `DXADAM01`, the step count, the length, then both moments
    /// (little-endian f32).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(24 + 8 * self.moment_1.len());
        b.extend_from_slice(b"DXADAM01");
        b.extend_from_slice(&self.time.to_le_bytes());
        b.extend_from_slice(&(self.moment_1.len() as u64).to_le_bytes());
        for x in self.moment_1.iter().chain(&self.moment_2) {
            b.extend_from_slice(&x.to_le_bytes());
        }
        b
    }

    /// The state written by [`Adam::to_bytes`], for a network of `n` parameters.
    pub fn from_bytes(b: &[u8], n: usize) -> Result<Adam, String> {
        if b.len() < 20 || &b[..8] != b"DXADAM01" {
            return Err("not an Adam state of the fused engine".into());
        }
        let time = i32::from_le_bytes(b[8..12].try_into().unwrap());
        let len = u64::from_le_bytes(b[12..20].try_into().unwrap()) as usize;
        if len != n || b.len() != 20 + 8 * len {
            return Err(format!(
                "Adam state for {len} parameters ({} bytes), the network has {n}",
                b.len()
            ));
        }
        let f = |i: usize| f32::from_le_bytes(b[20 + 4 * i..24 + 4 * i].try_into().unwrap());
        Ok(Adam {
            time,
            moment_1: (0..len).map(f).collect(),
            moment_2: (len..2 * len).map(f).collect(),
            ..Adam::new(0)
        })
    }
}

/// A network with its Adam state and gradient buffer.
#[derive(Debug, Clone)]
pub struct Trained {
    pub net: Net,
    pub adam: Adam,
    pub grads: Vec<f32>,
}

impl Trained {
    pub fn new(net: Net) -> Trained {
        let n = net.params.len();
        Trained {
            net,
            adam: Adam::new(n),
            grads: vec![0.0; n],
        }
    }

    /// Clears the gradient buffer before a backward pass.
    pub fn zero_grads(&mut self) {
        self.grads.fill(0.0);
    }

    /// An Adam step on the accumulated gradients.
    pub fn step(&mut self, lr: f64) {
        self.adam.step(&mut self.net.params, &self.grads, lr);
    }
}
