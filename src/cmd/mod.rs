//! One module per subcommand.

mod doctor;
mod robot;

use clap::{Parser, Subcommand};

/// Dexterous-hand teleoperation and learning from demonstration.
#[derive(Debug, Parser)]
#[command(name = "dexlfd", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The Shadow hand robot model: joints, links, generated URDF, kinematics checks.
    Robot(robot::RobotArgs),
    /// Checks the Python environment dexlfd embeds (venv, packages, versions).
    Doctor(doctor::DoctorArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Robot(a) => robot::run(a),
        Command::Doctor(a) => doctor::run(a),
    }
}
