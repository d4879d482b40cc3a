//! # dexlfd-teleop
//!
//! The front of dexlfd: a person's hand motion becomes Shadow-hand episodes.
//!
//! - [`source`]: hand sources yielding timestamped [`keypoints::HandFrame`]s — video through
//!   MediaPipe, the Leap Motion service ([`lmc`]), keypoint logs and `.npz` arrays;
//! - [`pipeline`]: keypoint filter -> retargeter;
//! - [`session`]: the teleop loop (source -> filter -> retarget -> env at the control rate ->
//!   episode recorder), episode boundaries, tracking-loss policy and hindsight goals;
//! - [`synthetic`]: the project's own hand video with ground-truth joint angles, and Leap
//!   Motion frames made from known poses.

pub mod keypoints;
pub mod lmc;
pub mod pipeline;
pub mod recording;
pub mod session;
pub mod source;
pub mod synth_dataset;
pub mod synthetic;
