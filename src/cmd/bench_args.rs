//! The benchmarks of `dexlfd bench` and their options (`super::bench` runs them).

use std::path::PathBuf;

use clap::{Args, Subcommand};

#[derive(Debug, Subcommand)]
pub(super) enum BenchCommand {
    /// Env steps/s: through dexlfd vs a plain Python loop over the same scene, and 2 worker
    /// processes vs 1.
    Env {
        #[arg(long, default_value = "shadow-block-rotate-xyz")]
        task: String,
        /// Steps per measurement.
        #[arg(long, default_value_t = 400)]
        steps: usize,
        /// JSON: {task, steps, dexlfd_steps_per_sec, python_loop_steps_per_sec, overhead_pct,
        /// stock_python_loop_steps_per_sec, workers_1_steps_per_sec, workers_2_steps_per_sec,
        /// speedup_2_workers}.
        #[arg(long)]
        json: bool,
    },
    /// DDPG + HER training speed: gradient updates/s and end-to-end env steps/s (the
    /// Stable-Baselines3 comparison of BENCHMARKS.md; its side is `make bench-sb3`).
    Train(TrainBenchArgs),
    /// Teleop replay, video -> MediaPipe -> retarget -> PyBullet -> dataset: video seconds per
    /// wall second and the loop's own share of the time beyond MediaPipe and physics, on the
    /// synthetic hand video and (when present) ../shared/data/human_hand_video.mp4.
    Record {
        /// Seconds of synthetic video.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Another video to measure too.
        #[arg(long)]
        video: Option<PathBuf>,
        /// JSON: a list of {video, frames, video_secs, wall_secs, real_time_factor,
        /// frames_per_sec, detection_rate, episodes, written, tracker_ms_per_frame,
        /// physics_secs, overhead_pct}.
        #[arg(long)]
        json: bool,
    },
    /// The operator console's loop latency (page camera -> tracked -> sim step -> HUD back in
    /// the page, p50/p95) in headless Chromium with a video as its camera, beside the offline
    /// `record` of the same frames (its cost per frame) in the same run.
    Console {
        /// The camera's video; default ../shared/data/human_hand_video.mp4.
        #[arg(long)]
        video: Option<PathBuf>,
        /// Frames of it played (looped) as the camera, at 640 x 360.
        #[arg(long, default_value_t = 150)]
        frames: usize,
        #[arg(long, default_value_t = 3)]
        episodes: usize,
        /// With the embedded rerun web viewer (software WebGL without a GPU, on the same cores).
        #[arg(long)]
        viewer: bool,
        /// JSON: {frames, offline_ms_per_frame, offline_tracker_ms_per_frame, control_step_ms,
        /// console_frames, console_frames_per_sec, latency: {tracked, stepped, whole_loop}}.
        #[arg(long)]
        json: bool,
    },
    /// Retargeting time per frame and tip-vector error on recorded keypoints.
    Retarget {
        /// Keypoints (.npz or .jsonl); default ../shared/data/human_hand_video.mediapipe.npz.
        #[arg(long)]
        keypoints: Option<PathBuf>,
        /// Passes over the frames (timings pool all passes; each pass starts cold).
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Print JSON: a list of {method, frames, median_us, p95_us, tip_vector_error_mm,
        /// mean_iterations, converged_fraction, stalled_fraction, capped_fraction}.
        #[arg(long)]
        json: bool,
    },
    /// rerun logging: an episode to .rrd, and the live view's cost per step (of a 30 Hz
    /// control step), on a dataset's episode (default: a synthetic Shadow-hand episode).
    View {
        /// A dataset; default: one synthetic episode of --steps steps, written to a temporary
        /// directory.
        #[arg(long)]
        dataset: Option<PathBuf>,
        #[arg(long, default_value_t = 0)]
        episode: usize,
        /// Steps of the synthetic episode.
        #[arg(long, default_value_t = 300)]
        steps: u32,
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// JSON: {steps, episode_to_rrd_secs, episode_to_rrd_rounds, live_step_ms_median,
        /// live_step_ms_p95, live_share_of_30hz, live_step_ms_mean, live_scene_share,
        /// live_scene_ms_median}.
        #[arg(long)]
        json: bool,
    },
}

/// `dexlfd bench train`.
#[derive(Debug, Args)]
pub(super) struct TrainBenchArgs {
    #[arg(long, default_value = "gym:FetchPush-v4")]
    pub(super) task: String,
    /// Cycles of the end-to-end measurement (each: 2 episodes, then 40 updates).
    #[arg(long, default_value_t = 10)]
    pub(super) cycles: usize,
    /// Updates of the updates/s measurement (after the end-to-end part filled the buffer).
    #[arg(long, default_value_t = 400)]
    pub(super) updates: usize,
    /// Hidden layers of actor and critic, comma-separated.
    #[arg(long, default_value = "256,256,256", value_delimiter = ',')]
    pub(super) hidden: Vec<usize>,
    /// Transitions per update (the thesis's: 5120, 20 workers x 256).
    #[arg(long, default_value_t = 256)]
    pub(super) batch: usize,
    /// Threads of the fused engine's forward and backward passes, each split by rows (1:
    /// one trainer per core, as the studies run; 2 with `--batch 5120` is the
    /// thesis-scale update on both cores).
    #[arg(long, default_value_t = 1)]
    pub(super) threads: usize,
    /// The task's configuration as JSON, as `dexlfd train --task-config` takes it; e.g.
    /// '{"stock_joint_reads": true}' steps a gym task as gymnasium-robotics ships it.
    #[arg(long)]
    pub(super) task_config: Option<String>,
    /// JSON: {task, task_config, engine, hidden, batch_size, replay_k, updates, threads,
    /// updates_per_sec, env_steps, end_to_end_steps_per_sec, update_share,
    /// matmul_256_gflops, gflop_per_update, update_gflops, ceiling_updates_per_sec}.
    #[arg(long)]
    pub(super) json: bool,
}

/// The shared real-hand video, relative to the project root.
pub const SHARED_VIDEO: &str = "../shared/data/human_hand_video.mp4";

/// The shared real-hand recording, relative to the project root.
pub const SHARED_KEYPOINTS: &str = "../shared/data/human_hand_video.mediapipe.npz";
