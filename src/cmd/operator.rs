//! `--source operator:POLICY` of `dexlfd record`: a trained run's policy as a goal-directed
//! operator, with the imperfections of `OperatorOptions` (`dexlfd_teleop::operator`).

use std::path::PathBuf;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_teleop::operator::{OperatorCamera, OperatorPolicy, OperatorSettings, OperatorSource};

use super::session_options::{tracker_config, SessionOptions};

/// The goal-directed operator's imperfections (`--source operator:POLICY`), recorded in each
/// episode's metadata.
#[derive(Debug, Args, Clone)]
pub struct OperatorOptions {
    /// Control steps between the state the operator acts on and the step it decides for,
    /// beyond the pipeline's own one (4 + 1 = 200 ms at the block tasks' 40 ms step).
    #[arg(long, default_value_t = 4)]
    pub(super) reaction_delay_steps: usize,
    /// Standard deviation of the Gaussian noise on the operator's normalised actions.
    #[arg(long, default_value_t = 0.05)]
    pub(super) motor_noise: f64,
    /// Seed of the operator's noise (default: --seed).
    #[arg(long)]
    pub(super) operator_seed: Option<u64>,
    /// How the operator's hand is seen: `mediapipe` (rendered as the synthetic hand camera
    /// and tracked, as a webcam sees a person) or `perfect` (the pose's own keypoints, to
    /// measure what the tracking costs).
    #[arg(long, default_value = "mediapipe")]
    pub(super) operator_camera: OperatorCamera,
}

/// A trained run's policy as the operator's decisions.
struct RunPolicy {
    agent: dexlfd_imitation::agent::Agent,
    path: PathBuf,
    epoch: Option<usize>,
}

impl OperatorPolicy for RunPolicy {
    fn act(&mut self, observation: &[f64], desired_goal: &[f64]) -> Vec<f64> {
        self.agent.act(observation, desired_goal)
    }
    fn describe(&self) -> String {
        self.path.display().to_string()
    }
    fn epoch(&self) -> Option<usize> {
        self.epoch
    }
}

/// The operator of `--source operator:POLICY`.
pub(super) fn operator_source(
    spec: &str,
    a: &OperatorOptions,
    o: &SessionOptions,
) -> anyhow::Result<OperatorSource> {
    let Some(path) = spec.strip_prefix("operator:") else {
        bail!(
            "--source {spec}: record takes --source operator:POLICY (a run directory or a policy \
             file); for a video, a Leap Motion log or keypoints use --video, --lmc-log or --keypoints"
        );
    };
    if o.hindsight_goals {
        bail!(
            "--source operator: records goal-directed episodes; --hindsight-goals does not apply"
        );
    }
    if o.episodes.is_none() {
        bail!("--source operator: never ends on its own; say how many episodes with --episodes N");
    }
    let path = PathBuf::from(path);
    let dexlfd_imitation::trainer::run_dir::LoadedPolicy { agent, spec, epoch } =
        dexlfd_imitation::trainer::run_dir::load_policy_file(&path)
            .with_context(|| format!("--source operator:{}", path.display()))?;
    if spec.name != o.task {
        bail!(
            "--source operator:{}: the policy was trained on {}, not on --task {}",
            path.display(),
            spec.name,
            o.task
        );
    }
    if !(a.motor_noise >= 0.0 && a.motor_noise.is_finite()) {
        bail!("--motor-noise must be 0 or positive, not {}", a.motor_noise);
    }
    let tracker = tracker_config(o);
    let settings = OperatorSettings {
        reaction_delay_steps: a.reaction_delay_steps,
        motor_noise: a.motor_noise,
        seed: a.operator_seed.unwrap_or(o.seed),
        tracker,
        handedness: o.retarget.handedness,
        camera: a.operator_camera,
        ..OperatorSettings::new(spec.dt_secs)
    };
    Ok(OperatorSource::for_installed_hand(
        Box::new(RunPolicy { agent, path, epoch }),
        settings,
    )?)
}
