//! `dexlfd dataset export --format lerobot`: a dexlfd dataset as a LeRobot dataset (LeRobot's
//! current format, v3.0: parquet frames, `meta/` with info, stats, tasks and episodes), written
//! by LeRobot's own `LeRobotDataset.create` / `add_frame` / `save_episode` in `.venv-lerobot`
//! (`make lerobot`; LeRobot pins numpy 2 and torch, which `.venv` cannot hold beside MediaPipe).
//!
//! The episodes are handed over as raw float64 files with a JSON manifest; the writer script
//! (`python/dexlfd_py/lerobot_export.py`) runs as a child process on that venv's interpreter.
//! One frame per transition t: `observation.state` (observation t), `observation.achieved_goal`
//! and `observation.desired_goal` (the goal in force), `action`, `next.reward`, `next.success`,
//! the joint targets where the episode has them, and for datasets recorded from a hand video
//! that is still at its recorded path (and has its recorded sha256) the video frame each step
//! was retargeted from, as the video feature `observation.images.hand`. Teleop recordings also
//! give the tracked hand (`observation.hand_keypoints`, 21 x 3 numbers in metres, NaN where no
//! hand was found, and `observation.hand_detected`), and datasets recorded with `--render` the
//! environment's camera frame of each observation (`observation.images.camera`). An array that
//! only some episodes have (a merged dataset) is NaN (or false) in the others. The viewer's
//! scene poses (`/viz/tf`) stay in the MCAP files: LeRobot has no feature for them.

use std::io::Write as _;
use std::path::Path;
use std::process::Command;

use anyhow::{bail, Context as _};
use dexlfd_datasets::DatasetReader;

use dexlfd_imitation::experiment::Progress;

const SCRIPT: &str = include_str!("../../python/dexlfd_py/lerobot_export.py");

fn write_f64(path: &Path, data: &[f64]) -> anyhow::Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?,
    );
    for x in data {
        f.write_all(&x.to_le_bytes())?;
    }
    f.flush()?;
    Ok(())
}

/// `repo_id` defaults to `dexlfd/<out folder name>`.
pub fn export(
    dir: &Path,
    out: &Path,
    repo_id: Option<String>,
    progress: &mut dyn Progress,
) -> anyhow::Result<()> {
    let repo_id = repo_id.unwrap_or_else(|| {
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "dataset".into());
        format!("dexlfd/{name}")
    });
    let repo_id = repo_id.as_str();
    let venv = dexlfd_python::side_venv("DEXLFD_LEROBOT_VENV", ".venv-lerobot")?;
    let python = venv.join("bin/python");
    if !python.is_file() {
        bail!(
            "LeRobot's virtual environment {} is missing: run `make lerobot` (or set DEXLFD_LEROBOT_VENV)",
            venv.display()
        );
    }
    if out.exists() {
        bail!(
            "{} exists: LeRobot writes a new dataset folder",
            out.display()
        );
    }
    let reader = DatasetReader::open(dir).with_context(|| format!("dataset {}", dir.display()))?;
    if reader.is_empty() {
        bail!("dataset {} has no episodes to export", dir.display());
    }
    let index = reader.index();
    let stage = tempfile::Builder::new()
        .prefix(".dexlfd-lerobot-")
        .tempdir_in(
            out.parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new(".")),
        )
        .context("a staging folder beside --out")?;
    progress.start(reader.len() as u64, 0, "episodes");
    let mut episodes = Vec::new();
    for i in 0..reader.len() {
        let (ep, viz) = reader.episode_with_viz(i)?;
        let a = ep.to_arrays()?;
        let t = a.len();
        let steps = &ep.steps[1..];
        let mut arrays = serde_json::Map::new();
        let mut put = |name: &str, data: Vec<f64>, width: usize| -> anyhow::Result<()> {
            let file = format!("{i:06}-{name}.f64");
            write_f64(&stage.path().join(&file), &data)?;
            arrays.insert(
                name.into(),
                serde_json::json!({"file": file, "shape": [t, width]}),
            );
            Ok(())
        };
        put(
            "observation.state",
            a.observations[..t * a.obs_dim].to_vec(),
            a.obs_dim,
        )?;
        put(
            "observation.achieved_goal",
            a.achieved_goals[..t * a.goal_dim].to_vec(),
            a.goal_dim,
        )?;
        put(
            "observation.desired_goal",
            a.desired_goals.clone(),
            a.goal_dim,
        )?;
        put("action", a.actions.clone(), a.action_dim)?;
        put("next.reward", a.rewards.clone(), 1)?;
        put(
            "next.success",
            steps.iter().map(|s| s.success as u8 as f64).collect(),
            1,
        )?;
        let jt: Vec<&Vec<f32>> = ep.steps[..t].iter().map(|s| &s.joint_targets).collect();
        if jt.iter().all(|r| r.len() == 24) {
            put(
                "observation.joint_targets",
                jt.iter()
                    .flat_map(|r| r.iter().map(|&x| f64::from(x)))
                    .collect(),
                24,
            )?;
        }
        if ep.steps[..t].iter().any(|s| s.human_keypoints.is_some()) {
            fn tracked(s: &dexlfd_datasets::StepRecord) -> Option<&Vec<f32>> {
                s.human_keypoints.as_ref().filter(|k| k.len() == 63)
            }
            put(
                "observation.hand_keypoints",
                ep.steps[..t]
                    .iter()
                    .flat_map(|s| match tracked(s) {
                        Some(k) => k.iter().map(|&x| f64::from(x)).collect::<Vec<_>>(),
                        None => vec![f64::NAN; 63],
                    })
                    .collect(),
                63,
            )?;
            put(
                "observation.hand_detected",
                ep.steps[..t]
                    .iter()
                    .map(|s| tracked(s).is_some() as u8 as f64)
                    .collect(),
                1,
            )?;
        }
        // The camera frame of each observation (`--render`), as the recorded JPEG/PNG bytes.
        let camera = match viz[..t.min(viz.len())]
            .iter()
            .map(|f| f.image.as_ref())
            .collect::<Option<Vec<_>>>()
        {
            Some(images) if images.len() == t => {
                let file = format!("{i:06}-camera.bin");
                let bytes: Vec<u8> = images
                    .iter()
                    .flat_map(|im| im.data.iter().copied())
                    .collect();
                std::fs::write(stage.path().join(&file), bytes)
                    .with_context(|| format!("writing {file}"))?;
                serde_json::json!({
                    "file": file,
                    "sizes": images.iter().map(|im| im.data.len()).collect::<Vec<_>>(),
                })
            }
            _ => serde_json::Value::Null,
        };
        // The hand video of a teleop recording: step k used the video's latest frame at
        // `start_t_secs + k dt` (the session's sample-and-hold).
        let video = match (
            ep.meta.source_kind.as_str(),
            ep.meta.source_path.strip_prefix("video:"),
            ep.meta
                .extra
                .get("start_t_secs")
                .and_then(|v| v.parse::<f64>().ok()),
        ) {
            ("video", Some(path), Some(t0)) => serde_json::json!({
                "path": path,
                "sha256": ep.meta.source_hash,
                "times": ep.steps[..t].iter().map(|s| t0 + s.sim_time).collect::<Vec<_>>(),
            }),
            _ => serde_json::Value::Null,
        };
        episodes.push(serde_json::json!({
            "steps": t,
            "arrays": arrays,
            "seed": ep.meta.seed,
            "source_kind": ep.meta.source_kind,
            "video": video,
            "camera": camera,
        }));
        progress.inc();
    }
    progress.finish();
    let fps = if index.dt_secs > 0.0 {
        1.0 / index.dt_secs
    } else {
        25.0
    };
    let manifest = serde_json::json!({
        "repo_id": repo_id,
        "task": index.task,
        "fps": fps,
        "source": dir.to_string_lossy(),
        "episodes": episodes,
    });
    std::fs::write(
        stage.path().join("manifest.json"),
        serde_json::to_vec(&manifest)?,
    )?;
    let script = stage.path().join("lerobot_export.py");
    std::fs::write(&script, SCRIPT)?;
    let status = Command::new(&python)
        .arg(&script)
        .arg(stage.path())
        .arg(out)
        .status()
        .with_context(|| format!("running {}", python.display()))?;
    if !status.success() {
        bail!(
            "LeRobot's writer failed ({status}); nothing is left at {}",
            out.display()
        );
    }
    println!(
        "{} episodes -> LeRobot dataset {repo_id} in {} (LeRobotDataset(\"{repo_id}\", root=\"{}\"))",
        reader.len(),
        out.display(),
        out.display()
    );
    Ok(())
}
