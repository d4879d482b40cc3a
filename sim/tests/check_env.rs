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
}
