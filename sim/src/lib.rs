//! # dexlfd-sim
//!
//! Goal-conditioned environments for dexlfd and what they stand on: the embedded Python
//! runtime ([`python`], the project's only Python boundary), the Shadow hand robot model
//! generated from the installed gymnasium-robotics MJCF and cached as URDF ([`robot`]),
//! and checks of our kinematics against PyBullet and MuJoCo ([`robot_check`]).
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let hand = dexlfd_sim::robot::shadow_model(&Default::default())?;
//! println!("URDF at {} ({} links)", hand.urdf.display(), hand.model.links.len());
//! let check = dexlfd_sim::robot_check::check_kinematics(&hand, 10, 0)?;
//! assert!(check.pybullet_max_position_error_m < 1e-6);
//! # Ok(()) }
//! ```

pub mod paths;
pub mod python;
pub mod robot;
pub mod robot_check;
