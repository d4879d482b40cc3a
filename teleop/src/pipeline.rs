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
        self.flat.clear();
        self.flat.extend(hand.to_flat());
        self.filter.apply(frame.t_secs, &mut self.flat);
        let filtered = HandKeypoints::from_flat(&self.flat, hand.handedness)?;
        self.retargeter.retarget(&filtered)
    }
}
