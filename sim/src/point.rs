//! Tiny pure-Rust goal environments for fast, exact tests of the learning code.
//!
//! - `point-reach`: a point in the square `[-1, 1]^2` moves by `step_size * action` per step;
//!   the goal is a point in the square. Observation: position and last action (4); achieved
//!   goal: position (2).
//! - `point-push`: the point pushes a puck: when the point moves into the puck, the puck is
//!   moved to keep their centres `contact_distance` apart, so it slides away along the line of
//!   contact. Goal: where the puck should be. Observation: point, puck, puck - point, last
//!   action (8); achieved goal: puck position (2).
//!
//! Both: sparse reward `-1`/`0` with a Euclidean success threshold, fixed horizon, seeded
//! resets (ChaCha8). The knobs in [`PointConfig`] set the difficulty.

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::env::{
    clip_action, EnvSpec, EpisodeClock, GoalDistance, GoalEnv, Image, Obs, SimError, Step,
};

/// Settings of the point tasks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointConfig {
    /// Steps per episode.
    pub horizon: usize,
    /// Distance moved per step at full action.
    pub step_size: f64,
    /// Success when the achieved goal is closer than this to the goal.
    pub threshold: f64,
    /// Goals are sampled in `[-goal_range, goal_range]^2`.
    pub goal_range: f64,
    /// point-push: the puck starts this far (at most) from the origin.
    pub puck_range: f64,
    /// point-push: centre distance at which the point touches the puck.
    pub contact_distance: f64,
    /// point-push: once touched, the puck sticks to the point and moves with it (a magnetic
    /// gripper): an easier, two-stage task (reach the puck, carry it to the goal).
    pub grip: bool,
}

impl Default for PointConfig {
    fn default() -> Self {
        PointConfig {
            horizon: 50,
            step_size: 0.1,
            threshold: 0.05,
            goal_range: 0.8,
            puck_range: 0.4,
            contact_distance: 0.1,
            grip: false,
        }
    }
}

/// Which point task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointTask {
    Reach,
    Push,
}

/// `point-reach` and `point-push`.
#[derive(Debug, Clone)]
pub struct PointEnv {
    task: PointTask,
    cfg: PointConfig,
    spec: EnvSpec,
    agent: [f64; 2],
    puck: [f64; 2],
    goal: [f64; 2],
    last_action: [f64; 2],
    gripped: bool,
    clock: EpisodeClock,
}

impl PointEnv {
    pub fn new(task: PointTask, cfg: PointConfig) -> Result<Self, SimError> {
        let name = match task {
            PointTask::Reach => "point-reach",
            PointTask::Push => "point-push",
        };
        let bad = |field: &str, message: &str| SimError::Config {
            task: name.into(),
            field: field.into(),
            message: message.into(),
        };
        if cfg.horizon == 0 {
            return Err(bad("horizon", "must be at least 1"));
        }
        if !(cfg.step_size > 0.0
            && cfg.threshold > 0.0
            && cfg.goal_range > 0.0
            && cfg.goal_range <= 1.0)
        {
            return Err(bad(
                "step_size/threshold/goal_range",
                "must be positive (goal_range at most 1)",
            ));
        }
        // Resets sample goals at least `threshold` away from the start: keep that possible.
        if cfg.threshold >= cfg.goal_range {
            return Err(bad(
                "threshold",
                "must be below goal_range (a reset needs a goal farther than threshold)",
            ));
        }
        if task == PointTask::Push
            && !(cfg.contact_distance > 0.0
                && cfg.puck_range * std::f64::consts::SQRT_2 > 1.5 * cfg.contact_distance)
        {
            return Err(bad(
                "puck_range/contact_distance",
                "the puck must be able to start 1.5 x contact_distance from the point",
            ));
        }
        let spec = EnvSpec {
            name: name.into(),
            observation_dim: if task == PointTask::Reach { 4 } else { 8 },
            action_dim: 2,
            goal_dim: 2,
            horizon: cfg.horizon,
            dt_secs: 0.04,
            goal_distance: GoalDistance::Euclidean,
            success_threshold: cfg.threshold,
            max_action: 1.0,
            goal_width: 2.0 * cfg.goal_range,
        };
        Ok(PointEnv {
            task,
            cfg,
            spec,
            agent: [0.0; 2],
            puck: [0.0; 2],
            goal: [0.0; 2],
            last_action: [0.0; 2],
            gripped: false,
            clock: EpisodeClock::default(),
        })
    }

    /// The puck (point-push) or the point (point-reach), the desired goal, and the point.
    pub fn state(&self) -> ([f64; 2], [f64; 2], [f64; 2]) {
        (self.achieved(), self.goal, self.agent)
    }

    /// The task configuration.
    pub fn config(&self) -> &PointConfig {
        &self.cfg
    }

    fn achieved(&self) -> [f64; 2] {
        match self.task {
            PointTask::Reach => self.agent,
            PointTask::Push => self.puck,
        }
    }

    fn obs(&self) -> Obs {
        let mut o = vec![self.agent[0], self.agent[1]];
        if self.task == PointTask::Push {
            o.extend([
                self.puck[0],
                self.puck[1],
                self.puck[0] - self.agent[0],
                self.puck[1] - self.agent[1],
            ]);
        }
        o.extend(self.last_action);
        Obs {
            observation: o,
            achieved_goal: self.achieved().to_vec(),
            desired_goal: self.goal.to_vec(),
        }
    }
}

impl GoalEnv for PointEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// A top view of the arena `[-1, 1]^2` (x to the right, y up): the goal as a red ring of
    /// the success threshold's radius, the puck as a blue disc of the contact distance's
    /// radius (point-push), the point as a black dot.
    fn render(&mut self, width: usize, height: usize) -> Result<Image, SimError> {
        if width == 0 || height == 0 {
            return Err(SimError::Config {
                task: self.spec.name.clone(),
                field: "render size".into(),
                message: format!("{width} x {height} has no pixels"),
            });
        }
        let mut img = Image {
            width,
            height,
            rgb: vec![255; width * height * 3],
        };
        // Square pixels, a margin of 5% around the arena.
        let side = width.min(height) as f64 / 2.1;
        let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
        let px = |p: [f64; 2]| (cx + p[0] * side, cy - p[1] * side);
        let disc = |img: &mut Image, p: [f64; 2], r: f64, inner: f64, rgb: [u8; 3]| {
            let (x0, y0) = px(p);
            let (r, inner) = (r * side, inner * side);
            let xs =
                ((x0 - r).floor().max(0.0) as usize)..((x0 + r).ceil().min(width as f64) as usize);
            let ys =
                ((y0 - r).floor().max(0.0) as usize)..((y0 + r).ceil().min(height as f64) as usize);
            for y in ys {
                for x in xs.clone() {
                    let d = ((x as f64 + 0.5 - x0).powi(2) + (y as f64 + 0.5 - y0).powi(2)).sqrt();
                    if d <= r && d >= inner {
                        let i = 3 * (y * width + x);
                        img.rgb[i..i + 3].copy_from_slice(&rgb);
                    }
                }
            }
        };
        // The arena's border.
        let (ax0, ay0) = px([-1.0, 1.0]);
        let (ax1, ay1) = px([1.0, -1.0]);
        for y in (ay0.max(0.0) as usize)..(ay1.min(height as f64 - 1.0) as usize + 1) {
            for x in (ax0.max(0.0) as usize)..(ax1.min(width as f64 - 1.0) as usize + 1) {
                let edge = x == ax0 as usize
                    || x == ax1 as usize
                    || y == ay0 as usize
                    || y == ay1 as usize;
                let i = 3 * (y * width + x);
                let c = if edge { 120 } else { 235 };
                img.rgb[i..i + 3].copy_from_slice(&[c, c, c]);
            }
        }
        let ring = (1.5 / side).max(0.01);
        let t = self.cfg.threshold;
        disc(
            &mut img,
            self.goal,
            t.max(ring),
            (t - ring).max(0.0),
            [220, 40, 40],
        );
        if self.task == PointTask::Push {
            disc(
                &mut img,
                self.puck,
                self.cfg.contact_distance / 2.0,
                0.0,
                [40, 90, 220],
            );
        }
        disc(&mut img, self.agent, 0.03, 0.0, [20, 20, 20]);
        Ok(img)
    }

    fn reset(&mut self, seed: u64) -> Result<Obs, SimError> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let r = self.cfg.goal_range;
        self.agent = [0.0; 2];
        self.last_action = [0.0; 2];
        self.gripped = false;
        self.clock.start();
        match self.task {
            PointTask::Reach => loop {
                self.goal = [rng.random_range(-r..r), rng.random_range(-r..r)];
                if dist(self.goal, self.agent) >= self.cfg.threshold {
                    break;
                }
            },
            PointTask::Push => {
                let pr = self.cfg.puck_range;
                loop {
                    self.puck = [rng.random_range(-pr..pr), rng.random_range(-pr..pr)];
                    self.goal = [rng.random_range(-r..r), rng.random_range(-r..r)];
                    if dist(self.puck, self.agent) > 1.5 * self.cfg.contact_distance
                        && dist(self.goal, self.puck) >= self.cfg.threshold
                    {
                        break;
                    }
                }
            }
        }
        Ok(self.obs())
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, SimError> {
        self.clock.guard_action(&self.spec, action)?;
        let a = clip_action(action, 1.0);
        let s = self.cfg.step_size;
        let new_agent = [
            (self.agent[0] + s * a[0]).clamp(-1.0, 1.0),
            (self.agent[1] + s * a[1]).clamp(-1.0, 1.0),
        ];
        if self.task == PointTask::Push && self.cfg.grip {
            if self.gripped {
                let (dx, dy) = (new_agent[0] - self.agent[0], new_agent[1] - self.agent[1]);
                self.puck = [
                    (self.puck[0] + dx).clamp(-1.0, 1.0),
                    (self.puck[1] + dy).clamp(-1.0, 1.0),
                ];
            } else if dist(self.puck, new_agent) < self.cfg.contact_distance {
                // Touched at the end of this move: the puck attaches where it is and moves
                // with the point from the next step on.
                self.gripped = true;
            }
            self.agent = new_agent;
        } else if self.task == PointTask::Push {
            // Sweep the move in small pieces so a fast point cannot jump over the puck.
            let pieces = 4;
            let mut p = self.agent;
            for k in 1..=pieces {
                let f = k as f64 / pieces as f64;
                p = [
                    self.agent[0] + f * (new_agent[0] - self.agent[0]),
                    self.agent[1] + f * (new_agent[1] - self.agent[1]),
                ];
                let d = dist(self.puck, p);
                if d < self.cfg.contact_distance {
                    let dir = if d > 1e-12 {
                        [(self.puck[0] - p[0]) / d, (self.puck[1] - p[1]) / d]
                    } else {
                        [a[0], a[1]]
                    };
                    let c = self.cfg.contact_distance;
                    self.puck = [
                        (p[0] + c * dir[0]).clamp(-1.0, 1.0),
                        (p[1] + c * dir[1]).clamp(-1.0, 1.0),
                    ];
                }
            }
            self.agent = p;
        } else {
            self.agent = new_agent;
        }
        self.last_action = [a[0], a[1]];
        Ok(self.clock.finish(&self.spec, self.obs(), false))
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
