//! # dexlfd-retarget
//!
//! The robot side of dexlfd, in pure Rust: a robot description (a kinematic tree in index
//! arenas), loaders for MJCF and URDF, forward kinematics and analytic Jacobians, and the
//! Shadow hand's canonical layout. Retargeting optimisers and filters build on these.
//!
//! ```no_run
//! use dexlfd_retarget::{shadow, Kinematics};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let venv = std::path::Path::new(".venv");
//! let mjcf = shadow::mjcf_in_venv(venv).expect("run `make setup` first");
//! let hand = shadow::load_shadow_mjcf(&mjcf)?.model;
//! let kin = Kinematics::new(&hand);
//! let poses = kin.forward(&vec![0.0; kin.dof_count()])?;
//! let tip = kin.link_id("fftip")?;
//! println!("index fingertip in the hand-mount frame: {}", poses[tip].translation.vector);
//! # Ok(()) }
//! ```

pub mod bench;
pub mod error;
pub mod filter;
pub mod geometry;
pub mod hand;
pub mod kinematics;
pub mod mjcf;
pub mod model;
mod objective;
pub mod retargeter;
pub mod shadow;
pub mod solver;
pub mod urdf;
mod xml;

pub use error::{KinematicsError, ModelError};
pub use hand::{HandKeypoints, Handedness};
pub use kinematics::{Coupling, Kinematics};
pub use model::{
    Geometry, Inertial, Joint, JointKind, JointLimits, Link, Mimic, RobotModel, Shape,
};
pub use retargeter::{Method, RetargetConfig, RetargetError, RetargetResult, Retargeter};
