//! Retargeting speed and quality on recorded keypoints (`dexlfd bench retarget`): time per
//! frame, the tip-vector error, the solver's iterations and how its solves ended, for the
//! vector and the DexPilot objectives at the default scale.

use std::time::Instant;

use serde::Serialize;

use crate::solver::Termination;
use crate::{HandKeypoints, Method, RetargetConfig, RetargetError, Retargeter};
use dexlfd_robot::RobotModel;

/// One objective's measurement.
#[derive(Debug, Clone, Serialize)]
pub struct RetargetSpeed {
    pub method: String,
    pub frames: usize,
    pub median_us: f64,
    pub p95_us: f64,
    pub tip_vector_error_mm: f64,
    pub mean_iterations: f64,
    /// How the solves ended: a convergence test met, no step accepted, the iteration cap.
    pub converged_fraction: f64,
    pub stalled_fraction: f64,
    pub capped_fraction: f64,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// Retargets `hands` in order, `repeat` passes (each starting cold; the timings pool all
/// passes, the errors and solver counts are the first pass's), with each objective.
pub fn retarget_speed(
    model: &RobotModel,
    hands: &[HandKeypoints],
    repeat: usize,
) -> Result<Vec<RetargetSpeed>, RetargetError> {
    let mut results = Vec::new();
    for method in [Method::Vector, Method::DexPilot] {
        // The default hand-to-robot scale, as `record` uses it.
        let config = RetargetConfig {
            method,
            ..Default::default()
        };
        let mut r = Retargeter::new(model, config)?;
        let mut times_us = Vec::with_capacity(hands.len() * repeat);
        let mut err_sum = 0.0;
        let mut iters = 0usize;
        let mut ends = [0usize; 3];
        for pass in 0..repeat.max(1) {
            r.reset();
            for h in hands {
                let t0 = Instant::now();
                let out = r.retarget(h)?;
                times_us.push(t0.elapsed().as_secs_f64() * 1e6);
                if pass == 0 {
                    let scale = r.config().scale;
                    err_sum += r.tip_vector_error(h, &out.joints, scale)?;
                    iters += out.iterations;
                    ends[match out.termination {
                        Termination::Converged => 0,
                        Termination::Stalled => 1,
                        Termination::IterationCap => 2,
                    }] += 1;
                }
            }
        }
        times_us.sort_by(f64::total_cmp);
        let n = hands.len().max(1) as f64;
        results.push(RetargetSpeed {
            method: method.to_string(),
            frames: hands.len(),
            median_us: percentile(&times_us, 0.5),
            p95_us: percentile(&times_us, 0.95),
            tip_vector_error_mm: err_sum / n * 1e3,
            mean_iterations: iters as f64 / n,
            converged_fraction: ends[0] as f64 / n,
            stalled_fraction: ends[1] as f64 / n,
            capped_fraction: ends[2] as f64 / n,
        });
    }
    Ok(results)
}
