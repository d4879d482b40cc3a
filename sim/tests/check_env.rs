//! Every registered task passes `check_env`, the step-protocol conformance check: the point
//! tasks, the PyBullet Shadow tasks and the Gymnasium-Robotics adapter (FetchReach).

use dexlfd_sim::{check_env, make, TASKS};

fn check(task: &str, episodes: usize) {
    let mut env = make(task, &serde_json::Value::Null).unwrap();
    let r = check_env(env.as_mut(), episodes).unwrap();
    assert!(r.ok(), "{task}: failed {:?} ({:?})", r.failed(), r.checks);
    assert!(r.checks.len() >= 11, "{task}: {:?}", r.checks);
}

#[test]
fn every_registered_task_passes_the_conformance_check() {
    for task in TASKS.iter().filter(|t| !t.starts_with("gym:")) {
        check(task, 2);
    }
}

#[test]
fn the_gym_adapter_passes_the_conformance_check() {
    check("gym:FetchReach-v4", 1);
}

/// An environment that steps without a reset and past its horizon fails those checks.
#[test]
fn a_lax_environment_fails_the_protocol_checks() {
    use dexlfd_sim::{EnvSpec, GoalEnv, Obs, SimError, Step, StepInfo};
    struct Lax {
        spec: EnvSpec,
        t: usize,
    }
    impl GoalEnv for Lax {
        fn spec(&self) -> &EnvSpec {
            &self.spec
        }
        fn reset(&mut self, _seed: u64) -> Result<Obs, SimError> {
            self.t = 0;
            Ok(Obs {
                observation: vec![0.0; 4],
                achieved_goal: vec![0.0; 2],
                desired_goal: vec![1.0; 2],
            })
        }
        fn step(&mut self, action: &[f64]) -> Result<Step, SimError> {
            self.spec.check_action(action)?;
            self.t += 1;
            let obs = Obs {
                observation: vec![0.0; 4],
                achieved_goal: vec![0.0; 2],
                desired_goal: vec![1.0; 2],
            };
            Ok(Step {
                reward: self
                    .spec
                    .compute_reward(&obs.achieved_goal, &obs.desired_goal),
                obs,
                info: StepInfo {
                    is_success: false,
                    truncated: self.t == self.spec.horizon,
                    ..Default::default()
                },
            })
        }
    }
    let spec = make("point-reach", &serde_json::Value::Null)
        .unwrap()
        .spec()
        .clone();
    let mut lax = Lax { spec, t: 0 };
    let r = check_env(&mut lax, 1).unwrap();
    assert_eq!(
        r.failed(),
        vec![
            "step_before_reset_is_an_error",
            "step_after_horizon_is_an_error"
        ]
    );
    assert_eq!(
        r.relabel_success_exploring, 1.0,
        "an achieved goal that never moves is reached from every step"
    );
}

/// Hindsight relabelling has successes to learn from on the Shadow block task under the
/// thesis's exploration noise, as on Gymnasium-Robotics' MuJoCo block task; with the earlier
/// position gain (0.1) the block was flung off the hand and almost none were left.
#[test]
fn exploration_leaves_hindsight_successes_on_the_block_task_as_in_mujoco() {
    let relabel = |task: &str, config: serde_json::Value| {
        let mut env = make(task, &config).unwrap();
        check_env(env.as_mut(), 2)
            .unwrap()
            .relabel_success_exploring
    };
    let mujoco = relabel("gym:HandManipulateBlockRotateZ-v1", serde_json::Value::Null);
    let ours = relabel("shadow-block-rotate-z", serde_json::Value::Null);
    let stiff = relabel(
        "shadow-block-rotate-z",
        serde_json::json!({"position_gain": 0.1}),
    );
    assert!(mujoco > 0.15, "MuJoCo reference {mujoco}");
    assert!(ours > 0.15, "ours {ours} (MuJoCo {mujoco})");
    assert!(stiff < 0.05, "position gain 0.1: {stiff} (ours {ours})");
}
