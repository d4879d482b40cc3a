//! Smoothing filters for keypoint or joint streams, per channel and timestamp-aware.
//!
//! - [`LowPass`]: a first-order low-pass with a fixed cutoff.
//! - [`OneEuro`]: the One-Euro filter of Casiez, Roussel and Vogel (CHI 2012): a low-pass whose
//!   cutoff rises with the (low-passed) speed, `fc = min_cutoff + beta |dx/dt|`, so it removes
//!   jitter when the hand is still and adds little lag when it moves.
//!
//! Both smooth with `alpha = 1 / (1 + tau / dt)`, `tau = 1 / (2 pi fc)`. A sample whose time
//! does not advance returns the previous output.

use serde::{Deserialize, Serialize};

fn alpha(cutoff_hz: f64, dt_secs: f64) -> f64 {
    let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz.max(1e-9));
    1.0 / (1.0 + tau / dt_secs)
}

/// One-Euro settings. Defaults are for keypoints in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OneEuroConfig {
    /// Cutoff at rest, Hz.
    pub min_cutoff_hz: f64,
    /// Cutoff increase per unit of speed (Hz per m/s for keypoints).
    pub beta: f64,
    /// Cutoff of the speed estimate, Hz.
    pub d_cutoff_hz: f64,
}

impl Default for OneEuroConfig {
    fn default() -> Self {
        OneEuroConfig {
            min_cutoff_hz: 1.5,
            beta: 20.0,
            d_cutoff_hz: 1.0,
        }
    }
}

/// Filter choice, as configured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FilterConfig {
    None,
    LowPass { cutoff_hz: f64 },
    OneEuro(OneEuroConfig),
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig::OneEuro(OneEuroConfig::default())
    }
}

/// The filters by name, with their default settings: `one-euro`, `low-pass` (3 Hz), `none`.
impl std::str::FromStr for FilterConfig {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "one-euro" => Ok(FilterConfig::OneEuro(OneEuroConfig::default())),
            "low-pass" => Ok(FilterConfig::LowPass { cutoff_hz: 3.0 }),
            "none" => Ok(FilterConfig::None),
            other => Err(format!(
                "unknown filter '{other}' (one-euro, low-pass, none)"
            )),
        }
    }
}

/// A first-order low-pass filter.
#[derive(Debug, Clone)]
pub struct LowPass {
    pub cutoff_hz: f64,
    state: Option<(f64, Vec<f64>)>,
}

impl LowPass {
    pub fn new(cutoff_hz: f64) -> Self {
        LowPass {
            cutoff_hz,
            state: None,
        }
    }

    /// Filters `x` (in place) taken at `t_secs`.
    pub fn apply(&mut self, t_secs: f64, x: &mut [f64]) {
        match &mut self.state {
            Some((t_prev, y)) if y.len() == x.len() => {
                let dt = t_secs - *t_prev;
                if dt <= 0.0 {
                    x.copy_from_slice(y);
                    return;
                }
                let a = alpha(self.cutoff_hz, dt);
                for (yi, xi) in y.iter_mut().zip(x.iter_mut()) {
                    *yi += a * (*xi - *yi);
                    *xi = *yi;
                }
                *t_prev = t_secs;
            }
            _ => self.state = Some((t_secs, x.to_vec())),
        }
    }

    pub fn reset(&mut self) {
        self.state = None;
    }
}

/// The One-Euro filter.
#[derive(Debug, Clone)]
pub struct OneEuro {
    pub config: OneEuroConfig,
    state: Option<(f64, Vec<f64>, Vec<f64>)>,
}

impl OneEuro {
    pub fn new(config: OneEuroConfig) -> Self {
        OneEuro {
            config,
            state: None,
        }
    }

    /// Filters `x` (in place) taken at `t_secs`.
    pub fn apply(&mut self, t_secs: f64, x: &mut [f64]) {
        let c = self.config;
        match &mut self.state {
            Some((t_prev, y, dy)) if y.len() == x.len() => {
                let dt = t_secs - *t_prev;
                if dt <= 0.0 {
                    x.copy_from_slice(y);
                    return;
                }
                let ad = alpha(c.d_cutoff_hz, dt);
                for ((xi, yi), dyi) in x.iter_mut().zip(y.iter_mut()).zip(dy.iter_mut()) {
                    let speed = (*xi - *yi) / dt;
                    *dyi += ad * (speed - *dyi);
                    let a = alpha(c.min_cutoff_hz + c.beta * dyi.abs(), dt);
                    *yi += a * (*xi - *yi);
                    *xi = *yi;
                }
                *t_prev = t_secs;
            }
            _ => self.state = Some((t_secs, x.to_vec(), vec![0.0; x.len()])),
        }
    }

    pub fn reset(&mut self) {
        self.state = None;
    }
}

/// A configured filter.
#[derive(Debug, Clone)]
pub enum Filter {
    None,
    LowPass(LowPass),
    OneEuro(OneEuro),
}

impl Filter {
    pub fn new(config: FilterConfig) -> Self {
        match config {
            FilterConfig::None => Filter::None,
            FilterConfig::LowPass { cutoff_hz } => Filter::LowPass(LowPass::new(cutoff_hz)),
            FilterConfig::OneEuro(c) => Filter::OneEuro(OneEuro::new(c)),
        }
    }

    pub fn apply(&mut self, t_secs: f64, x: &mut [f64]) {
        match self {
            Filter::None => {}
            Filter::LowPass(f) => f.apply(t_secs, x),
            Filter::OneEuro(f) => f.apply(t_secs, x),
        }
    }

    pub fn reset(&mut self) {
        match self {
            Filter::None => {}
            Filter::LowPass(f) => f.reset(),
            Filter::OneEuro(f) => f.reset(),
        }
    }
}

/// Jitter and lag of a filter on two synthetic signals sampled at `rate_hz`:
/// a constant plus Gaussian noise of `noise_m` (jitter = output std / input std) and a
/// ramp of `speed_m_per_s` (lag = steady-state delay behind the ramp).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FilterQuality {
    pub jitter_ratio: f64,
    pub ramp_lag_secs: f64,
}

/// Measures [`FilterQuality`] for a filter configuration (deterministic noise, seed 0).
pub fn measure(
    config: FilterConfig,
    rate_hz: f64,
    noise_m: f64,
    speed_m_per_s: f64,
) -> FilterQuality {
    let dt = 1.0 / rate_hz;
    let n = (rate_hz * 20.0) as usize;
    // A small deterministic normal generator (Box–Muller on a 64-bit LCG).
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut f = Filter::new(config);
    let (mut sum_in, mut sum_out, mut sq_in, mut sq_out, mut count) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (u1, u2) = (uniform(), uniform());
        let noise = noise_m * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
        let mut x = [noise];
        f.apply(i as f64 * dt, &mut x);
        if i > n / 4 {
            sum_in += noise;
            sq_in += noise * noise;
            sum_out += x[0];
            sq_out += x[0] * x[0];
            count += 1.0;
        }
    }
    let std = |s: f64, q: f64| (q / count - (s / count).powi(2)).max(0.0).sqrt();
    let jitter_ratio = std(sum_out, sq_out) / std(sum_in, sq_in).max(1e-300);
    let mut f = Filter::new(config);
    let mut lag = 0.0;
    for i in 0..n {
        let t = i as f64 * dt;
        let mut x = [speed_m_per_s * t];
        f.apply(t, &mut x);
        lag = (speed_m_per_s * t - x[0]) / speed_m_per_s;
    }
    FilterQuality {
        jitter_ratio,
        ramp_lag_secs: lag,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_pass_converges_to_a_constant_and_holds_on_repeated_time() {
        let mut f = LowPass::new(2.0);
        let mut x = [0.0];
        f.apply(0.0, &mut x);
        for i in 1..200 {
            x = [1.0];
            f.apply(i as f64 / 30.0, &mut x);
        }
        assert!((x[0] - 1.0).abs() < 1e-6);
        let mut y = [5.0];
        f.apply(199.0 / 30.0, &mut y);
        assert_eq!(y[0], x[0], "no time step: previous output");
    }

    #[test]
    fn one_euro_reduces_jitter_with_less_lag_than_a_low_pass_of_the_same_rest_cutoff() {
        let oe = measure(
            FilterConfig::OneEuro(OneEuroConfig::default()),
            30.0,
            0.005,
            0.2,
        );
        let lp = measure(FilterConfig::LowPass { cutoff_hz: 1.5 }, 30.0, 0.005, 0.2);
        let none = measure(FilterConfig::None, 30.0, 0.005, 0.2);
        assert!((none.jitter_ratio - 1.0).abs() < 1e-12 && none.ramp_lag_secs.abs() < 1e-12);
        assert!(oe.jitter_ratio < 0.6, "one-euro jitter {oe:?}");
        assert!(
            lp.jitter_ratio < oe.jitter_ratio,
            "the plain low-pass smooths more at rest"
        );
        assert!(
            oe.ramp_lag_secs < 0.5 * lp.ramp_lag_secs,
            "one-euro {oe:?} vs low-pass {lp:?}"
        );
        // First-order low-pass on a ramp lags by tau = 1 / (2 pi fc) (discretely, tau - dt + ...).
        let tau = 1.0 / (2.0 * std::f64::consts::PI * 1.5);
        assert!((lp.ramp_lag_secs - tau).abs() < 0.04, "{lp:?} vs tau {tau}");
    }
}
