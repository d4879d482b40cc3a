//! `dexlfd robot`: the Shadow hand model.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use dexlfd_robot::shadow;
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_sim::robot_check::check_kinematics;
use serde::Serialize;

#[derive(Debug, Args)]
pub struct RobotArgs {
    #[command(subcommand)]
    command: RobotCommand,
    /// Top-level MJCF to convert (default: the Shadow hand in the venv's gymnasium-robotics).
    #[arg(long, global = true)]
    mjcf: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum RobotCommand {
    /// Joints (limits, coupling), links and fingertips of the generated model.
    Info {
        /// Print JSON: {joints: [{name, lower, upper, coupled_to}], actuated, links, fingertips, urdf, hash}.
        #[arg(long)]
        json: bool,
    },
    /// Compares our forward kinematics with PyBullet (same URDF) and MuJoCo (original MJCF).
    Check {
        /// Random joint configurations to compare.
        #[arg(long, default_value_t = 50)]
        samples: usize,
        /// Seed of the configurations.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Largest accepted position error, metres.
        #[arg(long, default_value_t = 1e-5)]
        tolerance: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Serialize)]
struct JointInfo {
    name: String,
    lower: f64,
    upper: f64,
    coupled_to: Option<String>,
}

#[derive(Serialize)]
struct RobotInfo {
    joints: Vec<JointInfo>,
    actuated: usize,
    links: Vec<String>,
    fingertips: Vec<String>,
    urdf: PathBuf,
    hash: String,
    generated: bool,
}

pub fn run(args: RobotArgs) -> anyhow::Result<()> {
    let source = ModelSource {
        mjcf: args.mjcf,
        data_dir: None,
    };
    let hand = shadow_model(&source)?;
    match args.command {
        RobotCommand::Info { json } => {
            let m = &hand.model;
            let joints: Vec<JointInfo> = m
                .dof_joints()
                .into_iter()
                .map(|j| {
                    let joint = &m.joints[j];
                    let (lower, upper) = joint
                        .limits
                        .map(|l| (l.lower, l.upper))
                        .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                    JointInfo {
                        name: joint.name.clone(),
                        lower,
                        upper,
                        coupled_to: joint.mimic.as_ref().map(|mm| mm.leader.clone()),
                    }
                })
                .collect();
            let info = RobotInfo {
                actuated: m.actuated_joints().len(),
                joints,
                links: m.links.iter().map(|l| l.name.clone()).collect(),
                fingertips: shadow::FINGERTIPS.iter().map(|s| s.to_string()).collect(),
                urdf: hand.urdf.clone(),
                hash: hand.hash.clone(),
                generated: hand.generated,
            };
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                println!(
                    "Shadow hand: {} joints ({} actuated), {} links",
                    info.joints.len(),
                    info.actuated,
                    info.links.len()
                );
                println!(
                    "URDF  {} ({})",
                    info.urdf.display(),
                    if info.generated {
                        "generated now"
                    } else {
                        "cached"
                    }
                );
                println!("from  {}", hand.mjcf.display());
                println!("{:<6} {:>8} {:>8}  coupled to", "joint", "lower", "upper");
                for j in &info.joints {
                    println!(
                        "{:<6} {:>8.3} {:>8.3}  {}",
                        j.name,
                        j.lower,
                        j.upper,
                        j.coupled_to.as_deref().unwrap_or("-")
                    );
                }
                println!("fingertips: {}", info.fingertips.join(", "));
            }
        }
        RobotCommand::Check {
            samples,
            seed,
            tolerance,
            json,
        } => {
            let c = check_kinematics(&hand, samples, seed)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&c)?);
            } else {
                println!("{} random configurations (seed {}):", c.samples, c.seed);
                println!(
                    "  vs PyBullet (URDF link frames): max position error {:.2e} m (at {}), max rotation error {:.2e} rad",
                    c.pybullet_max_position_error_m, c.pybullet_worst_link, c.pybullet_max_rotation_error_rad
                );
                println!(
                    "  vs MuJoCo (original MJCF):      max fingertip error {:.2e} m, max body error {:.2e} m / {:.2e} rad",
                    c.mujoco_max_fingertip_error_m, c.mujoco_max_body_error_m, c.mujoco_max_body_rotation_error_rad
                );
            }
            let worst = c
                .pybullet_max_position_error_m
                .max(c.mujoco_max_fingertip_error_m)
                .max(c.mujoco_max_body_error_m);
            if worst > tolerance {
                anyhow::bail!(
                    "forward kinematics disagree by {worst:.2e} m (tolerance {tolerance:.0e} m)"
                );
            }
        }
    }
    Ok(())
}
