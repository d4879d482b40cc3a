//! # dexlfd-retarget
//!
//! Hand retargeting in pure Rust, on the robot of `dexlfd-robot`: 21 human hand keypoints
//! (MediaPipe order, metres) become 24 Shadow joint targets within the joint limits
//! ([`retargeter`]; vector, DexPilot and position objectives solved by projected
//! Levenberg–Marquardt in [`solver`]), with keypoint and joint filters ([`filter`]), the human
//! hand's frames and the Leap Motion conversion ([`hand`]), and the retargeting benchmark
//! ([`bench`]).
//!
//! ```no_run
//! use dexlfd_retarget::{HandKeypoints, Handedness, RetargetConfig, Retargeter};
//! use dexlfd_robot::shadow;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mjcf = shadow::mjcf_in_venv(std::path::Path::new(".venv")).expect("make setup");
//! let hand = shadow::load_shadow_mjcf(&mjcf)?.model;
//! let mut r = Retargeter::new(&hand, RetargetConfig::default())?;
//! let keypoints = HandKeypoints { points: [nalgebra::Vector3::zeros(); 21], handedness: Handedness::Right };
//! match r.retarget(&keypoints) {
//!     Ok(out) => println!("joints {:?}, action {:?}", out.joints, out.action),
//!     Err(e) => eprintln!("{e}"), // an all-zero hand is degenerate: a clear error, no NaN
//! }
//! # Ok(()) }
//! ```

pub mod bench;
pub mod filter;
pub mod hand;
mod objective;
pub mod retargeter;
pub mod solver;

pub use hand::{HandKeypoints, Handedness};
pub use retargeter::{Method, RetargetConfig, RetargetError, RetargetResult, Retargeter};
