//! # dexlfd-sim
//!
//! Goal-conditioned environments for dexlfd and what they stand on:
//! - [`mod@env`]: the [`GoalEnv`] trait, [`EnvSpec`] with the pure `compute_reward` HER relies on;
//! - [`point`]: `point-reach` and `point-push`, tiny pure-Rust tasks for exact tests;
//! - [`shadow`]: the PyBullet Shadow hand tasks (`shadow-block-rotate-{z,parallel,xyz}`,
//!   `shadow-reach`) with joint-target control for teleop;
//! - [`gym`]: `gym:<id>` Gymnasium-Robotics tasks (MuJoCo);
//! - [`worker`]: environments in worker processes (`--workers N`);
//! - [`robot`], [`robot_check`]: the installed Shadow hand model (the URDF cache of
//!   `dexlfd-robot`, fed from gymnasium-robotics' MJCF) and checks of our kinematics against
//!   PyBullet and MuJoCo.
//!
//! Python (PyBullet, MuJoCo, Gymnasium) runs in the embedded interpreter of `dexlfd-python`.
//!
//! ```no_run
//! use dexlfd_sim::{make, GoalEnv};
//! # fn main() -> Result<(), dexlfd_sim::SimError> {
//! let mut env = make("point-reach", &serde_json::Value::Null)?;
//! let obs = env.reset(7)?;
//! let step = env.step(&[1.0, 0.0])?;
//! assert_eq!(step.reward, env.compute_reward(&step.obs.achieved_goal, &obs.desired_goal));
//! # Ok(()) }
//! ```

pub mod bench;
pub mod check;
pub mod env;
pub mod explore;
pub mod gym;
pub mod point;
pub mod registry;
pub mod robot;
pub mod robot_check;
pub mod shadow;
pub mod teleop_env;
pub mod worker;

pub use check::{check_env, EnvReport};
pub use env::{
    EnvSpec, EpisodeClock, GoalDistance, GoalEnv, Image, LinkPose, Obs, SceneModel, SimError, Step,
    StepInfo, CAMERA_SIZE,
};
pub use explore::explore;
pub use registry::{make, TASKS};
pub use teleop_env::TeleopEnv;
