//! `dexlfd doctor`: is the embedded Python environment complete?

use anyhow::Context as _;
use clap::Args;
use dexlfd_python as python;

/// Modules every part of dexlfd imports, by import name.
const MODULES: &[&str] = &[
    "numpy",
    "pybullet",
    "mujoco",
    "gymnasium",
    "gymnasium_robotics",
    "cv2",
    "mediapipe",
    "mcap",
    "rerun",
];

#[derive(Debug, Args)]
pub struct DoctorArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: DoctorArgs) -> anyhow::Result<()> {
    let info = python::runtime().context("starting the embedded Python interpreter")?;
    let packages = python::check_packages(MODULES)?;
    let dists = python::installed_distributions()?;
    // mediapipe pulls opencv-contrib-python, which needs libGL/X11; the headless build must
    // be the one installed (see python/requirements.txt).
    let gui_opencv: Vec<&String> = dists
        .iter()
        .filter(|d| d.starts_with("opencv") && !d.contains("headless"))
        .collect();
    if args.json {
        let v = serde_json::json!({
            "venv": info.venv,
            "python": info.version,
            "prefix": info.prefix,
            "packages": packages,
            "non_headless_opencv": gui_opencv,
            "huge_pages": crate::huge_pages::active(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("venv    {}", info.venv.display());
        println!(
            "python  {}",
            info.version.lines().next().unwrap_or_default()
        );
        for p in &packages {
            println!("  {:<20} {:<12} {}", p.module, p.version, p.file);
        }
        if crate::huge_pages::active() {
            let tunable = crate::huge_pages::TUNABLE;
            println!("huge pages  on ({tunable}; DEXLFD_HUGE_PAGES=0 turns them off)");
        } else {
            println!("huge pages  off");
        }
    }
    if !gui_opencv.is_empty() {
        anyhow::bail!(
            "{} installed besides opencv-python-headless: it overwrites cv2/ and needs libGL; run `make setup`",
            gui_opencv.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
        );
    }
    Ok(())
}
