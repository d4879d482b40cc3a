//! `dexlfd bench`: benchmarks that need real data or the whole stack.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use dexlfd_imitation::experiment::speed::SpeedRun;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    command: BenchCommand,
    /// Run from a debug build anyway (to check that the benchmarks run, as the tests do); its
    /// numbers are not measurements.
    #[arg(long, global = true)]
    debug_build: bool,
}

/// The profile this binary was built with.
pub fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug (dev/test profile: debug assertions on; not a measurement)"
    } else {
        "release"
    }
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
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
struct TrainBenchArgs {
    #[arg(long, default_value = "gym:FetchPush-v4")]
    task: String,
    /// Cycles of the end-to-end measurement (each: 2 episodes, then 40 updates).
    #[arg(long, default_value_t = 10)]
    cycles: usize,
    /// Updates of the updates/s measurement (after the end-to-end part filled the buffer).
    #[arg(long, default_value_t = 400)]
    updates: usize,
    /// Hidden layers of actor and critic, comma-separated.
    #[arg(long, default_value = "256,256,256", value_delimiter = ',')]
    hidden: Vec<usize>,
    /// Transitions per update (the thesis's: 5120, 20 workers x 256).
    #[arg(long, default_value_t = 256)]
    batch: usize,
    /// Threads of the fused engine's forward and backward passes, each split by rows (1:
    /// one trainer per core, as the studies run; 2 with `--batch 5120` is the
    /// thesis-scale update on both cores).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// The task's configuration as JSON, as `dexlfd train --task-config` takes it; e.g.
    /// '{"stock_joint_reads": true}' steps a gym task as gymnasium-robotics ships it.
    #[arg(long)]
    task_config: Option<String>,
    /// JSON: {task, task_config, engine, hidden, batch_size, replay_k, updates, threads,
    /// updates_per_sec, env_steps, end_to_end_steps_per_sec, update_share,
    /// matmul_256_gflops, gflop_per_update, update_gflops, ceiling_updates_per_sec}.
    #[arg(long)]
    json: bool,
}

/// The shared real-hand video, relative to the project root.
pub const SHARED_VIDEO: &str = "../shared/data/human_hand_video.mp4";

/// The shared real-hand recording, relative to the project root.
pub const SHARED_KEYPOINTS: &str = "../shared/data/human_hand_video.mediapipe.npz";

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    if cfg!(debug_assertions) && !args.debug_build {
        anyhow::bail!(
            "this dexlfd is a debug build: dexlfd bench reports speeds from release builds only \
             (`make bench`, or `cargo build --release` and target/release/dexlfd bench ...); \
             pass --debug-build to check that the benchmarks run"
        );
    }
    eprintln!("dexlfd bench: {} build", build_profile());
    match args.command {
        BenchCommand::Record {
            seconds,
            video,
            json,
        } => {
            let mut videos = Vec::new();
            let shared = PathBuf::from(SHARED_VIDEO);
            if shared.is_file() {
                videos.push(shared);
            } else {
                eprintln!("skipping the real video: {SHARED_VIDEO} not found (run from the project root with ../shared beside it)");
            }
            videos.extend(video);
            let rows = dexlfd_teleop::bench::record_speed(seconds, &videos)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                for r in &rows {
                    println!(
                        "{}: {} frames ({:.1} s of video) in {:.1} s = {:.2}x real time, {:.1} frames/s; hand in {:.1}%, {} episodes ({} written); MediaPipe+decode {:.1} ms/frame, physics {:.1} s; loop overhead {:.1}%",
                        r.video, r.frames, r.video_secs, r.wall_secs, r.real_time_factor, r.frames_per_sec,
                        100.0 * r.detection_rate, r.episodes, r.written, r.tracker_ms_per_frame,
                        r.physics_secs, r.overhead_pct
                    );
                }
                println!("targets (DESIGN.md): >= 1.2x real time on one core; loop overhead <= 5%");
            }
            Ok(())
        }
        BenchCommand::Train(a) => {
            let task_config = dexlfd_imitation::experiment::train::task_config_value(
                a.task_config.as_deref().unwrap_or(""),
            )?;
            let b = dexlfd_imitation::experiment::speed::train_speed(&SpeedRun {
                task: a.task,
                task_config,
                cycles: a.cycles,
                updates: a.updates,
                hidden: a.hidden,
                batch: a.batch,
                threads: a.threads,
            })?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "{} (DDPG + HER, {:?} networks, batch {}, k = {}, fused engine, {} thread{})",
                    b.task,
                    b.hidden,
                    b.batch_size,
                    b.replay_k,
                    b.threads,
                    if b.threads == 1 { "" } else { "s" }
                );
                println!(
                    "  gradient updates:  {:>8.1} /s ({} updates; {:.2} GFLOP each, {:.0} GFLOP/s)",
                    b.updates_per_sec, b.updates, b.gflop_per_update, b.update_gflops
                );
                println!(
                    "  end to end:        {:>8.1} env steps/s ({} steps, 40 updates per 2 episodes; updates {:.0}% of the time)",
                    b.end_to_end_steps_per_sec,
                    b.env_steps,
                    100.0 * b.update_share
                );
                println!(
                    "  backend matmul:    {:>8.1} GFLOP/s (256 x 256 x 256, f32): ceiling {:.0} updates/s",
                    b.matmul_256_gflops, b.ceiling_updates_per_sec
                );
            }
            Ok(())
        }
        BenchCommand::Env { task, steps, json } => {
            let b = dexlfd_sim::bench::env_speed(&task, steps)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!("{} ({} zero-action steps per measurement)", b.task, b.steps);
                println!(
                    "  dexlfd, in process:     {:>8.0} steps/s",
                    b.dexlfd_steps_per_sec
                );
                if let (Some(p), Some(o)) = (b.python_loop_steps_per_sec, b.overhead_pct) {
                    println!(
                        "  plain Python loop:      {:>8.0} steps/s  (dexlfd overhead {:+.1}%)",
                        p, o
                    );
                }
                if let Some(p) = b.stock_python_loop_steps_per_sec {
                    println!(
                        "  stock env, Python loop: {:>8.0} steps/s  (gymnasium-robotics' own joint reads)",
                        p
                    );
                }
                println!(
                    "  1 worker process:       {:>8.0} steps/s",
                    b.workers_1_steps_per_sec
                );
                println!(
                    "  2 worker processes:     {:>8.0} steps/s  ({:.2}x)",
                    b.workers_2_steps_per_sec, b.speedup_2_workers
                );
            }
            Ok(())
        }
        BenchCommand::View {
            dataset,
            episode,
            steps,
            rounds,
            json,
        } => {
            let tmp = tempfile::tempdir()?;
            let dir = match dataset {
                Some(d) => d,
                None => {
                    let d = tmp.path().join("synthetic");
                    dexlfd_teleop::synth_dataset::write(&d, 1, steps, 0, 0, &mut || {})?;
                    d
                }
            };
            let b = dexlfd_viewer::bench::bench_view(&dir, episode, rounds, tmp.path())?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "{} ({} steps): episode -> .rrd {:.2} s (median of {}); live view {:.2} ms a step on average (median {:.2}, p95 {:.2}), {:.1}% of a 30 Hz step; the 3D scene in {:.0}% of the steps, {:.2} ms each (median)",
                    dir.display(),
                    b.steps,
                    b.episode_to_rrd_secs,
                    b.episode_to_rrd_rounds.len(),
                    b.live_step_ms_mean,
                    b.live_step_ms_median,
                    b.live_step_ms_p95,
                    100.0 * b.live_share_of_30hz,
                    100.0 * b.live_scene_share,
                    b.live_scene_ms_median
                );
            }
            Ok(())
        }
        BenchCommand::Retarget {
            keypoints,
            repeat,
            json,
        } => {
            let path = match keypoints {
                Some(p) => p,
                None => {
                    let p = PathBuf::from(SHARED_KEYPOINTS);
                    if !p.is_file() {
                        eprintln!("skipping the retargeting benchmark: {SHARED_KEYPOINTS} not found (run from the project root with ../shared beside it, or pass --keypoints)");
                        if json {
                            println!("[]");
                        }
                        return Ok(());
                    }
                    p
                }
            };
            let (hands, results) = dexlfd_teleop::bench::retarget_speed_on(&path, repeat)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&results)?);
            } else {
                println!(
                    "{} ({} frames with a hand, {} passes)",
                    path.display(),
                    hands,
                    repeat
                );
                println!(
                    "{:<9} {:>10} {:>10} {:>14} {:>8} {:>10} {:>8} {:>8}",
                    "method",
                    "median us",
                    "p95 us",
                    "tip err (mm)",
                    "iters",
                    "converged",
                    "stalled",
                    "capped"
                );
                for b in &results {
                    println!(
                        "{:<9} {:>10.1} {:>10.1} {:>14.2} {:>8.1} {:>9.1}% {:>7.1}% {:>7.1}%",
                        b.method,
                        b.median_us,
                        b.p95_us,
                        b.tip_vector_error_mm,
                        b.mean_iterations,
                        100.0 * b.converged_fraction,
                        100.0 * b.stalled_fraction,
                        100.0 * b.capped_fraction
                    );
                }
                println!("reference (dex-retargeting 0.5.0, same data, ../shared/data/README.md): vector 4.7 ms / 16.6 mm, DexPilot 9.4 ms / 15.3 mm");
            }
            Ok(())
        }
    }
}
