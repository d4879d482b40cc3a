//! `dexlfd bench`: benchmarks that need real data or the whole stack.

use std::path::PathBuf;

use clap::Args;

use super::bench_args::{BenchCommand, SHARED_VIDEO};
use super::bench_ops;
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
        } => bench_ops::view(dataset, episode, steps, rounds, json),
        BenchCommand::Console {
            video,
            frames,
            episodes,
            viewer,
            json,
        } => super::bench_console::run(
            &video.unwrap_or_else(|| PathBuf::from(SHARED_VIDEO)),
            frames,
            episodes,
            viewer,
            json,
        ),
        BenchCommand::Retarget {
            keypoints,
            repeat,
            json,
        } => bench_ops::retarget(keypoints, repeat, json),
    }
}
