//! Offline retargeting (`dexlfd retarget`): a keypoint file through the filter and the
//! retargeter onto the installed Shadow hand, written as joint targets (.csv or .npz).

use std::path::{Path, PathBuf};

use dexlfd_retarget::filter::FilterConfig;
use dexlfd_retarget::retargeter::InvalidFramePolicy;
use dexlfd_retarget::{RetargetConfig, RetargetError, RetargetResult, Retargeter};
use dexlfd_robot::shadow;

use crate::keypoints::{read_keypoints, HandednessRule, KeypointFileError};
use crate::pipeline::RetargetPipeline;

/// Errors of offline retargeting.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    #[error("--out {}: expected a .csv or .npz file name", .0.display())]
    OutKind(PathBuf),
    #[error(transparent)]
    Keypoints(#[from] KeypointFileError),
    #[error("{}: no frame has a detected hand ({frames} frames)", path.display())]
    NoHand { path: PathBuf, frames: usize },
    #[error(transparent)]
    Robot(#[from] dexlfd_sim::robot::RobotError),
    #[error(transparent)]
    Retarget(#[from] RetargetError),
    #[error("frame at t = {t:.3} s: {source}")]
    Frame {
        t: f64,
        #[source]
        source: RetargetError,
    },
    #[error("writing {}: {message}", path.display())]
    Write { path: PathBuf, message: String },
}

/// What to retarget and how.
#[derive(Debug, Clone)]
pub struct OfflineSettings {
    pub handedness: HandednessRule,
    /// Retargeter settings; missing hands are always held over (`HoldLast`).
    pub retarget: RetargetConfig,
    pub filter: FilterConfig,
    /// Calibrate the scale (and the wrist reference) on the first N frames with a hand.
    pub calibrate: Option<usize>,
}

/// What [`retarget_file`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineSummary {
    pub frames: usize,
    /// Rows written (frames from the first one with a hand on).
    pub rows: usize,
    /// Rows held over a missing or invalid hand.
    pub held: usize,
    /// Frames before the first hand, not written.
    pub skipped: usize,
    pub mean_iterations: f64,
    pub unconverged: usize,
    /// The calibrated scale and the frames it used, with `calibrate`.
    pub calibration: Option<(f64, usize)>,
}

/// Retargets `keypoints` into `out` (.csv or .npz: time, detected, held, converged,
/// iterations, loss and the 24 joints; the .npz also the 20 actions and the joint names).
/// `on_frame` is called after each frame.
pub fn retarget_file(
    keypoints: &Path,
    out: &Path,
    s: &OfflineSettings,
    on_frame: &mut dyn FnMut(usize, usize),
) -> Result<OfflineSummary, OfflineError> {
    let csv = match out.extension().and_then(|e| e.to_str()) {
        Some("csv") => true,
        Some("npz") => false,
        _ => return Err(OfflineError::OutKind(out.to_path_buf())),
    };
    let frames = read_keypoints(keypoints, s.handedness)?;
    if frames.iter().all(|f| f.hand.is_none()) {
        return Err(OfflineError::NoHand {
            path: keypoints.to_path_buf(),
            frames: frames.len(),
        });
    }
    let hand = dexlfd_sim::robot::shadow_model(&dexlfd_sim::robot::ModelSource::default())?;
    let config = RetargetConfig {
        invalid_frames: InvalidFramePolicy::HoldLast,
        ..s.retarget.clone()
    };
    let mut retargeter = Retargeter::new(&hand.model, config)?;
    let mut calibration = None;
    if let Some(n) = s.calibrate {
        let cal_frames: Vec<_> = frames
            .iter()
            .filter_map(|f| f.hand.clone())
            .take(n)
            .collect();
        let cal = retargeter.calibrate(&cal_frames)?;
        calibration = Some((cal.scale, cal.frames));
    }
    let mut pipeline = RetargetPipeline::new(retargeter, s.filter);
    let mut rows: Vec<(f64, bool, RetargetResult)> = Vec::with_capacity(frames.len());
    let mut skipped = 0;
    for (i, f) in frames.iter().enumerate() {
        match pipeline.process(f) {
            Ok(r) => rows.push((f.t_secs, f.hand.is_some(), r)),
            Err(_) if f.hand.is_none() => skipped += 1,
            Err(source) => {
                return Err(OfflineError::Frame {
                    t: f.t_secs,
                    source,
                })
            }
        }
        on_frame(i + 1, frames.len());
    }
    if csv {
        write_csv(out, &rows)?;
    } else {
        write_npz(out, &rows)?;
    }
    Ok(OfflineSummary {
        frames: frames.len(),
        rows: rows.len(),
        held: rows.iter().filter(|r| r.2.held).count(),
        skipped,
        mean_iterations: rows.iter().map(|r| r.2.iterations as f64).sum::<f64>()
            / rows.len().max(1) as f64,
        unconverged: rows.iter().filter(|r| !r.2.converged).count(),
        calibration,
    })
}

fn write_err(path: &Path) -> impl Fn(String) -> OfflineError + '_ {
    move |message| OfflineError::Write {
        path: path.to_path_buf(),
        message,
    }
}

fn write_csv(path: &Path, rows: &[(f64, bool, RetargetResult)]) -> Result<(), OfflineError> {
    use std::io::Write as _;
    let e = |x: std::io::Error| write_err(path)(x.to_string());
    let file = std::fs::File::create(path).map_err(e)?;
    let mut w = std::io::BufWriter::new(file);
    write!(w, "t_secs,detected,held,converged,iterations,loss").map_err(e)?;
    for n in shadow::JOINT_NAMES {
        write!(w, ",{n}").map_err(e)?;
    }
    writeln!(w).map_err(e)?;
    for (t, detected, r) in rows {
        write!(
            w,
            "{t},{},{},{},{},{:e}",
            *detected as u8, r.held as u8, r.converged as u8, r.iterations, r.loss
        )
        .map_err(e)?;
        for q in &r.joints {
            write!(w, ",{q}").map_err(e)?;
        }
        writeln!(w).map_err(e)?;
    }
    w.flush().map_err(e)
}

fn write_npz(path: &Path, rows: &[(f64, bool, RetargetResult)]) -> Result<(), OfflineError> {
    use npyz::WriterBuilder as _;
    let ctx = |x: std::io::Error| write_err(path)(x.to_string());
    let mut npz = crate::npz::NpzWriter::create(path).map_err(ctx)?;
    let n = rows.len() as u64;
    let mut put = |name: &str, shape: &[u64], data: Vec<f64>| -> Result<(), OfflineError> {
        let mut w = npz
            .array::<f64>(name)
            .map_err(ctx)?
            .default_dtype()
            .shape(shape)
            .begin_nd()
            .map_err(ctx)?;
        w.extend(data).map_err(ctx)?;
        w.finish().map_err(ctx)?;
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
        .array::<String>("joint_names")
        .map_err(ctx)?
        .dtype(npyz::DType::Plain(
            "<U4".parse().map_err(|x| write_err(path)(format!("{x}")))?,
        ))
        .shape(&[24])
        .begin_nd()
        .map_err(ctx)?;
    w.extend(names).map_err(ctx)?;
    w.finish().map_err(ctx)?;
    npz.finish().map_err(ctx)
}
