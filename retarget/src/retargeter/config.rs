//! How a retargeter is set up: the method, the wrist, invalid frames, DexPilot's terms and
//! the hand scale.
use crate::solver::SolverConfig;
use serde::{Deserialize, Serialize};

/// Which objective to solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Vector,
    DexPilot,
    Position,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "vector" => Ok(Method::Vector),
            "dexpilot" => Ok(Method::DexPilot),
            "position" => Ok(Method::Position),
            _ => Err(format!(
                "unknown retargeting method '{s}' (vector, dexpilot, position)"
            )),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Vector => "vector",
            Method::DexPilot => "dexpilot",
            Method::Position => "position",
        })
    }
}

/// How the wrist joints (WRJ2, WRJ1) are set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WristMode {
    /// Held at neutral (0, clamped into the limits).
    Neutral,
    /// From the palm orientation relative to the calibration frame; neutral until calibrated.
    FromOrientation,
}

impl std::str::FromStr for WristMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "neutral" => Ok(WristMode::Neutral),
            "from-orientation" => Ok(WristMode::FromOrientation),
            other => Err(format!(
                "unknown wrist mode '{other}' (neutral, from-orientation)"
            )),
        }
    }
}

/// What to do with a frame whose keypoints are missing, non-finite or degenerate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InvalidFramePolicy {
    /// Return the error.
    Error,
    /// Return the last good solution (marked `held`); an error if there is none yet.
    HoldLast,
}

/// DexPilot's pinch handling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DexPilotConfig {
    /// A thumb-finger pair starts pinching below this human distance, metres.
    pub project_dist_m: f64,
    /// ... and stops above this one (hysteresis), metres.
    pub escape_dist_m: f64,
    /// Robot thumb-finger distance targeted while pinching, metres.
    pub eta1_m: f64,
    /// Robot distance kept between two fingers that both pinch the thumb, metres.
    pub eta2_m: f64,
    /// Weight of a pinching pair.
    pub pinch_weight: f64,
    /// Weight of the separation between two pinching fingers.
    pub separate_weight: f64,
    /// Weight of the palm -> fingertip vectors relative to the fingertip-pair vectors.
    pub palm_weight: f64,
}

impl Default for DexPilotConfig {
    fn default() -> Self {
        // Values of the DexPilot paper (eta1 = 1e-4 m, eta2 = 0.03 m, weights 200 / 400);
        // switching distances 0.03 / 0.05 m. The palm -> fingertip weight 4 is ours: on the
        // shared MediaPipe recording it lowers the tip-vector error from 20.5 mm (weight 1)
        // to 18.0 mm (see BENCHMARKS.md).
        DexPilotConfig {
            project_dist_m: 0.03,
            escape_dist_m: 0.05,
            eta1_m: 1e-4,
            eta2_m: 0.03,
            pinch_weight: 200.0,
            separate_weight: 400.0,
            palm_weight: 4.0,
        }
    }
}

/// The default human -> robot length scale: the scaling dex-retargeting uses for the Shadow
/// hand, and the one of the reference measurements in `../shared/data/README.md`.
pub const DEFAULT_SCALE: f64 = 1.2;

/// Retargeter settings; every field has a documented default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RetargetConfig {
    /// Objective.
    pub method: Method,
    /// Human -> robot length scale `s` (robot = s * human); calibration can estimate it.
    pub scale: f64,
    /// Weight of the middle-joint vectors relative to the fingertip vectors (vector method).
    pub middle_joint_weight: f64,
    /// Where the human wrist sits in the palm frame (position method), metres.
    pub wrist_offset_m: [f64; 3],
    /// Solver settings (Huber threshold, regulariser toward the previous solution, ...).
    pub solver: SolverConfig,
    /// DexPilot pinch settings.
    pub dexpilot: DexPilotConfig,
    /// Wrist joints.
    pub wrist: WristMode,
    /// Missing, non-finite or degenerate keypoints.
    pub invalid_frames: InvalidFramePolicy,
    /// Start points tried when there is no previous solution (the first is the neutral pose,
    /// the others spread through the joint ranges); the lowest cost wins.
    pub cold_start_seeds: usize,
}

impl Default for RetargetConfig {
    fn default() -> Self {
        RetargetConfig {
            method: Method::Vector,
            scale: DEFAULT_SCALE,
            middle_joint_weight: 0.5,
            wrist_offset_m: [0.0; 3],
            solver: SolverConfig::default(),
            dexpilot: DexPilotConfig::default(),
            wrist: WristMode::Neutral,
            invalid_frames: InvalidFramePolicy::Error,
            cold_start_seeds: 5,
        }
    }
}
