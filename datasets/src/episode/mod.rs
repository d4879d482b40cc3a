//! One episode as one MCAP file: [`EpisodeWriter`] and [`read_episode`].
//!
//! Channels (see SCHEMA.md): `/step` (`dexlfd.v1.Step`, one per env step including the reset),
//! `/viz/tf` (`foxglove.FrameTransforms`), `/viz/keypoints` (`foxglove.PosesInFrame`),
//! `/viz/achieved_goal` and `/viz/desired_goal` (`foxglove.PoseInFrame`), `/log`
//! (`foxglove.Log`), `/robot_description` (ROS 2 `std_msgs/msg/String`, the URDF). A metadata
//! record `episode` and attachments (`robot.urdf`, `env_config.json`) complete the file.
//! `log_time = t0 + step * dt`. The file is written as `*.mcap.partial` and renamed by
//! [`EpisodeWriter::finish`], so a killed writer never leaves a file that looks finished.

mod arrays;
mod reader;
mod record;
mod wire;
mod writer;

pub use arrays::*;
pub use reader::*;
pub use record::*;
pub use wire::*;
pub use writer::*;
