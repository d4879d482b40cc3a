//! `dexlfd retarget`: keypoint file -> Shadow hand joint targets, offline.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_retarget::filter::{FilterConfig, OneEuroConfig};
use dexlfd_retarget::retargeter::{InvalidFramePolicy, WristMode};
use dexlfd_retarget::{shadow, Method, RetargetConfig, RetargetResult, Retargeter};
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_teleop::keypoints::{read_keypoints, HandednessRule};
use dexlfd_teleop::pipeline::RetargetPipeline;

use super::progress;

/// Shared retargeting options (also used by `dexlfd bench retarget`).
#[derive(Debug, Args, Clone)]
pub struct RetargetOptions {
    /// Objective: vector, dexpilot or position.
    #[arg(long, default_value = "vector")]
    pub method: Method,
    /// Human -> robot length scale (ignored with --calibrate).
    #[arg(long, default_value_t = 1.2)]
    pub scale: f64,
    /// How tracker handedness labels map to the true hand: flip (MediaPipe on ordinary,
    /// unmirrored video), as-labeled, right, left.
    #[arg(long, default_value = "flip")]
    pub handedness: HandednessRule,
}

#[derive(Debug, Args)]
pub struct RetargetArgs {
    /// Keypoints: a MediaPipe-style .npz (world_landmarks, detected, handedness, fps) or a
    /// dexlfd keypoint log (.jsonl).
    #[arg(long)]
    keypoints: PathBuf,
    /// Output joint targets: .csv or .npz.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    options: RetargetOptions,
    /// Keypoint filter: one-euro, low-pass or none.
    #[arg(long, default_value = "one-euro")]
    filter: String,
    /// Calibrate scale and wrist reference on the first N frames with a hand (open, flat hand).
    #[arg(long)]
    calibrate: Option<usize>,
    /// Wrist joints: neutral, or from-orientation (relative to the calibration frames).
    #[arg(long, default_value = "neutral")]
    wrist: String,
}

pub fn filter_config(name: &str) -> anyhow::Result<FilterConfig> {
    Ok(match name {
        "one-euro" => FilterConfig::OneEuro(OneEuroConfig::default()),
        "low-pass" => FilterConfig::LowPass { cutoff_hz: 3.0 },
        "none" => FilterConfig::None,
        other => bail!("unknown filter '{other}' (one-euro, low-pass, none)"),
    })
}

pub fn run(args: RetargetArgs) -> anyhow::Result<()> {
    let out_kind = match args.out.extension().and_then(|e| e.to_str()) {
        Some("csv") => "csv",
        Some("npz") => "npz",
        _ => bail!(
            "--out {}: expected a .csv or .npz file name",
            args.out.display()
        ),
    };
    let frames = read_keypoints(&args.keypoints, args.options.handedness)?;
    if frames.iter().all(|f| f.hand.is_none()) {
        bail!(
            "{}: no frame has a detected hand ({} frames)",
            args.keypoints.display(),
            frames.len()
        );
    }
    let hand = shadow_model(&ModelSource::default())?;
    let wrist = match args.wrist.as_str() {
        "neutral" => WristMode::Neutral,
        "from-orientation" => WristMode::FromOrientation,
        other => bail!("unknown wrist mode '{other}' (neutral, from-orientation)"),
    };
    let config = RetargetConfig {
        method: args.options.method,
        scale: args.options.scale,
        wrist,
        invalid_frames: InvalidFramePolicy::HoldLast,
        ..Default::default()
    };
    let mut retargeter = Retargeter::new(&hand.model, config)?;
    if let Some(n) = args.calibrate {
        let cal_frames: Vec<_> = frames
            .iter()
            .filter_map(|f| f.hand.clone())
            .take(n)
            .collect();
        let cal = retargeter.calibrate(&cal_frames)?;
        eprintln!(
            "calibrated on {} frames: scale {:.3}",
            cal.frames, cal.scale
        );
    }
    let mut pipeline = RetargetPipeline::new(retargeter, filter_config(&args.filter)?);
    let bar = progress(frames.len() as u64, "retargeting");
    let mut rows: Vec<(f64, bool, RetargetResult)> = Vec::with_capacity(frames.len());
    let mut skipped = 0;
    for f in &frames {
        match pipeline.process(f) {
            Ok(r) => rows.push((f.t_secs, f.hand.is_some(), r)),
            Err(_) if f.hand.is_none() => skipped += 1,
            Err(e) => {
                bar.abandon();
                return Err(e).with_context(|| format!("frame at t = {:.3} s", f.t_secs));
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    match out_kind {
        "csv" => write_csv(&args.out, &rows)?,
        _ => write_npz(&args.out, &rows)?,
    }
    let held = rows.iter().filter(|r| r.2.held).count();
    let unconverged = rows.iter().filter(|r| !r.2.converged).count();
    let mean_iter =
        rows.iter().map(|r| r.2.iterations as f64).sum::<f64>() / rows.len().max(1) as f64;
    println!(
        "{} frames -> {} rows in {} ({} held over missing hands, {} before the first hand skipped); {:.1} solver iterations per frame, {} not converged",
        frames.len(),
        rows.len(),
        args.out.display(),
        held,
        skipped,
        mean_iter,
        unconverged
    );
    Ok(())
}

fn write_csv(path: &Path, rows: &[(f64, bool, RetargetResult)]) -> anyhow::Result<()> {
    use std::io::Write as _;
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    write!(w, "t_secs,detected,held,converged,iterations,loss")?;
    for n in shadow::JOINT_NAMES {
        write!(w, ",{n}")?;
    }
    writeln!(w)?;
    for (t, detected, r) in rows {
        write!(
            w,
            "{t},{},{},{},{},{:e}",
            *detected as u8, r.held as u8, r.converged as u8, r.iterations, r.loss
        )?;
        for q in &r.joints {
            write!(w, ",{q}")?;
        }
        writeln!(w)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn write_npz(path: &Path, rows: &[(f64, bool, RetargetResult)]) -> anyhow::Result<()> {
    use npyz::WriterBuilder as _;
    let ctx = || format!("writing {}", path.display());
    let mut npz = npyz::npz::NpzWriter::create(path).with_context(ctx)?;
    let opts =
        || zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let n = rows.len() as u64;
    let mut put = |name: &str, shape: &[u64], data: Vec<f64>| -> anyhow::Result<()> {
        let mut w = npz
            .array::<f64>(name, opts())
            .with_context(ctx)?
            .default_dtype()
            .shape(shape)
            .begin_nd()
            .with_context(ctx)?;
        w.extend(data).with_context(ctx)?;
        w.finish().with_context(ctx)?;
        Ok(())
    };
    put("t_secs", &[n], rows.iter().map(|r| r.0).collect())?;
    put(
        "joints",
        &[n, 24],
        rows.iter().flat_map(|r| r.2.joints.clone()).collect(),
    )?;
    put(
        "action",
        &[n, 20],
        rows.iter().flat_map(|r| r.2.action.clone()).collect(),
    )?;
    put("loss", &[n], rows.iter().map(|r| r.2.loss).collect())?;
    put(
        "held",
        &[n],
        rows.iter().map(|r| r.2.held as u8 as f64).collect(),
    )?;
    put(
        "converged",
        &[n],
        rows.iter().map(|r| r.2.converged as u8 as f64).collect(),
    )?;
    let names: Vec<String> = shadow::JOINT_NAMES.iter().map(|s| s.to_string()).collect();
    let mut w = npz
        .array::<String>("joint_names", opts())
        .with_context(ctx)?
        .dtype(npyz::DType::Plain(
            "<U4".parse().map_err(|e| anyhow::anyhow!("{e}"))?,
        ))
        .shape(&[24])
        .begin_nd()
        .with_context(ctx)?;
    w.extend(names).with_context(ctx)?;
    w.finish().with_context(ctx)?;
    Ok(())
}
