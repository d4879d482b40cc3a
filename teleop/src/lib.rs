//! # dexlfd-teleop
//!
//! The front of dexlfd: a person's hand motion becomes Shadow-hand episodes.
//!
//! - [`source`]: hand sources yielding timestamped [`keypoints::HandFrame`]s — video through
//!   MediaPipe, the Leap Motion service ([`lmc`]), keypoint logs and `.npz` arrays;
//! - [`tracking`]: MediaPipe Hands on video files and cameras, and the synthetic hand video
//!   rendered with PyBullet (through the embedded runtime of `dexlfd-python`);
//! - [`pipeline`]: keypoint filter -> retargeter; [`offline`]: a keypoint file retargeted
//!   into joint targets (.csv, .npz);
//! - [`session`]: the teleop loop (source -> filter -> retarget -> env at the control rate ->
//!   episode recorder), episode boundaries, tracking-loss policy and hindsight goals;
//! - [`operator`]: a goal-directed operator (a policy that watches the simulation) shown to
//!   MediaPipe as a rendered hand, a closed-loop hand source;
//! - [`recording`]: a recording assembled in one place (task, retargeting, filter, session
//!   rules, dataset), which `dexlfd record`, `dexlfd teleop` and `dexlfd bench record` call;
//! - [`synthetic`]: the project's own hand video with ground-truth joint angles, and Leap
//!   Motion frames made from known poses (written by [`synthetic::write_hand_video`] and
//!   [`synthetic::write_lmc_log`]); [`synth_dataset`]: synthetic datasets;
//! - [`console`]: the operator console, live goal-directed teleoperation from a browser page
//!   (its camera over a WebSocket, or any other source), and headless Chromium to drive it;
//! - [`bench`]: recording and retargeting speeds on the installed Shadow hand.

pub mod bench;
pub mod console;
pub mod keypoints;
pub mod lmc;
pub mod npz;
pub mod offline;
pub mod operator;
pub mod pipeline;
pub mod recording;
pub mod session;
pub mod source;
pub mod synth_dataset;
pub mod synthetic;
pub mod tracking;
