//! The offline part of the teleop loop: filter -> retarget, frame by frame.

use dexlfd_retarget::filter::{Filter, FilterConfig};
use dexlfd_retarget::{HandKeypoints, RetargetError, RetargetResult, Retargeter};

use crate::keypoints::HandFrame;

/// Keypoint filter followed by the retargeter.
pub struct RetargetPipeline {
    pub filter: Filter,
    pub retargeter: Retargeter,
    flat: Vec<f64>,
}

impl RetargetPipeline {
    pub fn new(retargeter: Retargeter, filter: FilterConfig) -> Self {
        RetargetPipeline {
            filter: Filter::new(filter),
            retargeter,
            flat: Vec::with_capacity(63),
        }
    }

    /// Filters the frame's keypoints (source frame, by timestamp) and retargets them; a frame
    /// without a hand follows the retargeter's invalid-frame policy and resets the filter.
    pub fn process(&mut self, frame: &HandFrame) -> Result<RetargetResult, RetargetError> {
        let Some(hand) = &frame.hand else {
            self.filter.reset();
            return self.retargeter.on_missing();
        };
        if hand.validate().is_err() {
            // Non-finite or out-of-range keypoints are a lost frame: kept out of the filter,
            // whose state they would poison for every frame after, and handed to the
            // retargeter's invalid-frame policy (hold the last pose, or an error).
            self.filter.reset();
            return self.retargeter.retarget(hand);
        }
        self.flat.clear();
        self.flat.extend(hand.to_flat());
        self.filter.apply(frame.t_secs, &mut self.flat);
        let filtered = HandKeypoints::from_flat(&self.flat, hand.handedness)?;
        self.retargeter.retarget(&filtered)
    }
}
