//! `dexlfd bench view` and `dexlfd bench retarget` (`super::bench` dispatches).

use std::path::PathBuf;

use super::bench_args::SHARED_KEYPOINTS;

pub(super) fn view(
    dataset: Option<PathBuf>,
    episode: usize,
    steps: u32,
    rounds: usize,
    json: bool,
) -> anyhow::Result<()> {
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

pub(super) fn retarget(
    keypoints: Option<PathBuf>,
    repeat: usize,
    json: bool,
) -> anyhow::Result<()> {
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
