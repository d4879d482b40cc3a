//! `dexlfd train`: a learning run, created or resumed (the work itself is in
//! `dexlfd_imitation::experiment::train`).

use std::path::PathBuf;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_imitation::experiment::train::{self as exp, Continue};
use dexlfd_imitation::trainer::run_dir::{self, RunConfig};
use dexlfd_imitation::TrainConfig;

use super::Bar;

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Task (see `dexlfd env list`), e.g. point-push, shadow-block-rotate-xyz, gym:FetchPush-v4.
    #[arg(long, required_unless_present = "resume")]
    task: Option<String>,
    /// her, ddpgfd, goal-gail, goal-sgail, or pses (thesis chapter 3: the --variants trained
    /// side by side, the output switching to the best every --window epochs). A spec like
    /// her+gdp or her+pl-cgs-gmm also sets the goal sampler and curriculum.
    #[arg(long, default_value = "her")]
    method: String,
    /// How update batches are relabelled: future (HER), gdp or mep (thesis chapter 3).
    #[arg(long)]
    goal_sampler: Option<String>,
    /// Which goal pairs start training episodes: none, pl-cgs-gmm or pl-cgs-mlp.
    #[arg(long)]
    curriculum: Option<String>,
    /// With --method pses: the variants' goal samplers, comma-separated (default
    /// future,gdp,mep; her is future).
    #[arg(long, value_delimiter = ',')]
    variants: Option<Vec<String>>,
    /// With --method pses: epochs per selection window (default 2).
    #[arg(long)]
    window: Option<usize>,
    /// Demonstration dataset (required by ddpgfd, goal-gail, goal-sgail).
    #[arg(long)]
    demos: Option<PathBuf>,
    #[arg(long)]
    seed: Option<u64>,
    /// Epochs in total (with --resume: extend the run to this many).
    #[arg(long)]
    epochs: Option<usize>,
    /// TOML with fields of the training configuration (cycles, episodes_per_cycle, ...,
    /// [ddpg], [ddpgfd], [goal_gail], [goal_sgail]; see imitation/README.md); flags given on
    /// the command line win.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Task configuration as JSON (fields of the task's config).
    #[arg(long)]
    task_config: Option<String>,
    /// Environment worker processes (0: one environment in this process; default: 0, or the
    /// run's own setting with --resume).
    #[arg(long)]
    workers: Option<usize>,
    /// Run directory (default runs/<task>-<method>-s<seed>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// The name `dexlfd compare` groups this run under (default: the method's name).
    #[arg(long)]
    label: Option<String>,
    /// Keep every epoch's policy (`policies/epoch-NNN.json`), e.g. for operators of several
    /// skills (`dexlfd record --source operator:RUN/policies/epoch-005.json`).
    #[arg(long)]
    keep_policies: bool,
}

pub fn train(a: TrainArgs) -> anyhow::Result<()> {
    let opts = Continue {
        epochs: if a.resume { a.epochs } else { None },
        workers: a.workers,
    };
    let (dir, out) = if a.resume {
        let dir = a
            .out
            .clone()
            .context("--resume needs --out RUN (the run to continue)")?;
        let cfg = run_dir::read_config(&dir)?;
        if let Some(t) = &a.task {
            if *t != cfg.task {
                bail!("{} is a run on '{}', not '{t}'", dir.display(), cfg.task);
            }
        }
        let out = exp::train(&dir, &opts, &mut Bar::new())?;
        (dir, out)
    } else {
        let task = a.task.clone().context("--task is required")?;
        let mut train = match &a.config {
            Some(p) => run_dir::parse_train_config(p)?,
            None => TrainConfig::default(),
        };
        train.apply_spec(&a.method).map_err(anyhow::Error::msg)?;
        if let Some(s) = &a.goal_sampler {
            train.goal_sampler = s.clone();
        }
        if let Some(c) = &a.curriculum {
            train.curriculum = c.clone();
        }
        if let Some(v) = &a.variants {
            train.pses.variants = v.clone();
        }
        if let Some(w) = a.window {
            train.pses.window = w;
        }
        if (a.variants.is_some() || a.window.is_some()) && !train.is_pses() {
            bail!("--variants and --window belong to --method pses");
        }
        let needs_demos = train.needs_demos().map_err(anyhow::Error::msg)?;
        if let Some(s) = a.seed {
            train.seed = s;
        }
        if let Some(n) = a.epochs {
            train.epochs = n;
        }
        train.keep_policies |= a.keep_policies;
        if a.demos.is_some() && !needs_demos {
            eprintln!(
                "note: --method {} does not use demonstrations; --demos is ignored",
                train.method
            );
        }
        let dir = a
            .out
            .clone()
            .unwrap_or_else(|| exp::default_dir(&task, &train.label(), train.seed));
        let cfg = RunConfig {
            task,
            task_config: a.task_config.clone().unwrap_or_default(),
            demos: a.demos.clone(),
            workers: a.workers.unwrap_or(0),
            label: a.label.clone(),
            train,
        };
        let out = exp::start(&dir, cfg, &opts, &mut Bar::new())?;
        (dir, out)
    };
    match (&out.last, out.trained_now) {
        (_, 0) => eprintln!(
            "{}: already trained {} of {} epochs (pass --epochs N to extend)",
            dir.display(),
            out.epochs_done,
            out.epochs
        ),
        (Some(m), _) => println!(
            "{}: test success {:.2} after {} epochs ({} env steps, {} updates, {:.1} s); metrics.csv, curve.png, curve.svg, policy.json",
            dir.display(),
            m.test_success,
            m.epoch,
            m.env_steps,
            m.updates,
            m.wall_secs
        ),
        (None, _) => {}
    }
    Ok(())
}
