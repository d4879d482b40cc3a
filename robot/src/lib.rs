//! # dexlfd-robot
//!
//! The robot, in pure Rust: a robot description (a kinematic tree in index arenas,
//! [`model`]), loaders for MJCF ([`mjcf`]) and URDF ([`urdf`], which also writes it), forward
//! kinematics and analytic Jacobians with joint coupling ([`kinematics`]), the Shadow hand's
//! canonical names, coupling and fingertips ([`shadow`]), and the generated Shadow hand URDF
//! cache ([`cache`]). Retargeting (`dexlfd-retarget`), the simulators (`dexlfd-sim`) and the
//! viewer build on it; no IO but model loading and the cache.
//!
//! ```no_run
//! use dexlfd_robot::{shadow, Kinematics};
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

pub mod cache;
pub mod error;
pub mod geometry;
pub mod kinematics;
pub mod mjcf;
pub mod model;
pub mod shadow;
pub mod urdf;
mod xml;

pub use cache::{ModelPaths, ShadowModel};
pub use error::{KinematicsError, ModelError};
pub use kinematics::{Coupling, Kinematics};
pub use model::{
    Geometry, Inertial, Joint, JointKind, JointLimits, Link, Mimic, RobotModel, Shape,
};
