//! The subcommands of `dexlfd dataset` and their options (`super::dataset` runs them).

use std::path::PathBuf;

use clap::Subcommand;

/// The formats `dexlfd dataset export|import` write and read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Format {
    /// Minari (arrow storage).
    Minari,
    /// LeRobot (v3.0: parquet, meta/), export only.
    Lerobot,
}

#[derive(Debug, Subcommand)]
pub(super) enum DatasetCommand {
    /// What dataset.json says: task, episodes, success rate, mean return.
    Info {
        dir: PathBuf,
        /// JSON: {task, episodes, success_rate, mean_return, total_steps, schema_version, robot_hash, sources}.
        #[arg(long)]
        json: bool,
    },
    /// Reads every episode and checks it against dataset.json; exits non-zero if anything is wrong.
    Validate {
        dir: PathBuf,
        /// Fix what a crash leaves: move partial and unreadable files to quarantine/, index
        /// finished episodes that dataset.json misses, drop entries without files.
        #[arg(long)]
        repair: bool,
        /// JSON: {episodes, finished, partial, valid, problems[, repair]}.
        #[arg(long)]
        json: bool,
    },
    /// Success rate, returns, lengths and the goal-distance histogram d(g_init, g_o).
    Stats {
        dir: PathBuf,
        #[arg(long, default_value_t = 10)]
        bins: usize,
        /// Also draw the goal-distance and return histograms into this PNG.
        #[arg(long)]
        png: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Copies the episodes of several datasets (same task and dimensions) into a new one.
    Merge {
        /// The new dataset.
        #[arg(long)]
        out: PathBuf,
        inputs: Vec<PathBuf>,
    },
    /// Copies the episodes that pass the filters into a new dataset.
    Filter {
        input: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Only successful episodes.
        #[arg(long, conflicts_with = "failed")]
        success: bool,
        /// Only failed episodes.
        #[arg(long)]
        failed: bool,
        #[arg(long)]
        min_return: Option<f64>,
        #[arg(long)]
        max_return: Option<f64>,
        /// Only episodes of this source kind (video, lmc, keypoints, policy, scripted, synthetic).
        #[arg(long)]
        source: Option<String>,
    },
    /// Writes synthetic Shadow-hand episodes (random smooth joint motion, the block-rotate
    /// layout): for trying the tools, benchmarks and tests.
    Synth {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 5)]
        episodes: usize,
        /// Env steps per episode.
        #[arg(long, default_value_t = 99)]
        steps: u32,
        /// Sleep between steps (to simulate a live recording).
        #[arg(long, default_value_t = 0)]
        step_delay_ms: u64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Writes the dataset in another format: `minari` (a Minari dataset, arrow storage, under
    /// the --out folder as Minari's datasets folder; load it with `MINARI_DATASETS_PATH=OUT`
    /// and `minari.load_dataset(ID)`), or `lerobot` (a LeRobot v3.0 dataset in the new folder
    /// --out, written by LeRobot in `.venv-lerobot` (`make lerobot`); load it with
    /// `LeRobotDataset(ID, root=OUT)`; ID defaults to `dexlfd/<out folder name>`).
    Export {
        dir: PathBuf,
        #[arg(long)]
        format: Format,
        /// Minari: the datasets folder to write into; LeRobot: the new dataset's folder.
        #[arg(long)]
        out: PathBuf,
        /// The dataset id: Minari `namespace/name-vN` (default `dexlfd/<dataset folder name>-v0`),
        /// LeRobot `user/name` (default `dexlfd/<out folder name>`).
        #[arg(long)]
        id: Option<String>,
    },
    /// Reads a dataset of another format into a new dexlfd dataset: `minari` (the episodes'
    /// goal-env observations and actions; rewards and successes are the task's own).
    Import {
        /// The dataset id in the source format.
        id: String,
        #[arg(long)]
        format: Format,
        /// The source's datasets folder (Minari: `MINARI_DATASETS_PATH`).
        #[arg(long)]
        root: PathBuf,
        /// The dexlfd task the episodes are of; default: from the source's environment
        /// (`dexlfd/...` Gymnasium ids).
        #[arg(long)]
        task: Option<String>,
        /// The task's configuration (JSON), as the episodes were made with it.
        #[arg(long)]
        task_config: Option<String>,
        /// The new dataset.
        #[arg(long)]
        out: PathBuf,
    },
}
