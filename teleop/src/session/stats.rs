//! What a session reports: per-phase timing and the session's counts.
use std::path::Path;

/// Wall time by part of the loop, seconds.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Waiting for the source (for video: decoding plus MediaPipe).
    pub source: f64,
    /// Of `source`, what the tracker itself reported (decode + detection).
    pub tracker: f64,
    pub retarget: f64,
    /// `env.reset` and `env.step` (physics through the embedded interpreter).
    pub env: f64,
    /// Building records and writing episode files.
    pub record: f64,
    pub total: f64,
}

impl Timing {
    /// Everything but the tracker and the physics, as a fraction of the total.
    pub fn overhead_fraction(&self) -> f64 {
        ((self.total - self.tracker - self.env) / self.total.max(1e-12)).max(0.0)
    }
}

/// What a session did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SessionStats {
    pub frames: usize,
    pub frames_with_hand: usize,
    /// Frames whose keypoints the retargeter refused (e.g. not finite) and held over.
    pub frames_invalid: usize,
    /// Source seconds covered (last frame time - first).
    pub source_secs: f64,
    pub episodes_started: usize,
    /// Episodes that ran to their horizon.
    pub episodes_complete: usize,
    pub successes: usize,
    pub written: usize,
    pub tracking_lost: usize,
    pub block_dropped: usize,
    pub incomplete: usize,
    /// Of `incomplete`, the episodes the operator discarded.
    pub discarded: usize,
    pub control_steps: usize,
    /// Control steps run on held targets, while the hand was lost.
    pub held_steps: usize,
    pub notices: Vec<String>,
    /// Frames whose hand was a left hand (mirrored onto the right Shadow hand).
    pub frames_left_hand: usize,
    pub timing: Timing,
    /// Scale from calibration, if calibrated.
    pub calibrated_scale: Option<f64>,
}

impl SessionStats {
    pub fn detection_rate(&self) -> f64 {
        self.frames_with_hand as f64 / self.frames.max(1) as f64
    }

    /// What a session of source `what` into the dataset `out` did, and where its time went,
    /// as the lines `dexlfd record` and `dexlfd teleop` print.
    pub fn summary(&self, what: &str, out: &Path) -> String {
        let t = &self.timing;
        let mut s = format!(
            "{what}: {} frames ({:.1} s), hand in {:.1}%; {} episodes ({} complete, {} successful, {} tracking lost, {} block dropped, {} incomplete{}) -> {} written to {}\n",
            self.frames,
            self.source_secs,
            100.0 * self.detection_rate(),
            self.episodes_started,
            self.episodes_complete,
            self.successes,
            self.tracking_lost,
            self.block_dropped,
            self.incomplete,
            if self.discarded > 0 {
                format!(", {} of them discarded", self.discarded)
            } else {
                String::new()
            },
            self.written,
            out.display()
        );
        s += &format!(
            "{:.1} frames/s, {:.2}x real time; tracker {:.1} s, physics {:.1} s, retarget {:.2} s, recording {:.2} s of {:.1} s (loop overhead {:.1}%)",
            self.frames as f64 / t.total.max(1e-9),
            self.source_secs / t.total.max(1e-9),
            t.tracker,
            t.env,
            t.retarget,
            t.record,
            t.total,
            100.0 * t.overhead_fraction()
        );
        if let Some(scale) = self.calibrated_scale {
            s += &format!("\ncalibrated scale {scale:.3}");
        }
        for n in &self.notices {
            s += &format!("\nnote: {n}");
        }
        s
    }
}
