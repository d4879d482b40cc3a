//! # dexlfd-teleop
//!
//! The front of dexlfd: hand sources that yield [`keypoints::HandFrame`]s (keypoint files
//! now; video through MediaPipe and the Leap Motion service next), and later the teleop loop
//! and the demo recorder.

pub mod keypoints;
pub mod pipeline;
