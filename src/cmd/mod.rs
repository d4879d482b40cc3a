//! One module per subcommand.

mod bench;
mod bench_args;
mod bench_console;
mod bench_ops;
mod compare;
mod dataset;
mod dataset_args;
mod dataset_ops;
mod demos;
mod doctor;
mod env;
mod env_output;
mod expert;
mod fixtures;
mod operator;
mod record;
mod retarget;
mod robot;
mod rollout;
mod session;
mod session_options;
mod sweep;
mod teleop;
mod teleop_console;
mod train;
mod view;

use clap::{Parser, Subcommand};

/// Dexterous-hand teleoperation and learning from demonstration.
#[derive(Debug, Parser)]
#[command(name = "dexlfd", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The Shadow hand robot model: joints, links, generated URDF, kinematics checks.
    Robot(robot::RobotArgs),
    /// Checks the Python environment dexlfd embeds (venv, packages, versions).
    Doctor(doctor::DoctorArgs),
    /// Retargets a keypoint file (.npz or .jsonl) to Shadow hand joint targets (.csv or .npz).
    Retarget(retarget::RetargetArgs),
    /// Benchmarks on real data: `dexlfd bench retarget`, `dexlfd bench mcap`.
    Bench(bench::BenchArgs),
    /// MCAP demo datasets: info, validate [--repair], stats, merge, filter, synth.
    Dataset(dataset::DatasetArgs),
    /// Environments: check, render, list.
    Env(env::EnvArgs),
    /// Trains DDPG+HER, DDPGfD+HER, Goal-GAIL or Goal-SGAIL on a task (a run directory with
    /// config.toml, metrics.csv, curve.png/.svg, checkpoints, policy.json).
    Train(train::TrainArgs),
    /// Records a trained policy's successful episodes (optionally noisy) as a demo dataset.
    Rollout(rollout::RolloutArgs),
    /// Records a run's policy acting on its test episodes (successful or not, marked) as a
    /// dataset, for `dexlfd view` next to the run's curves.
    Eval(rollout::EvalArgs),
    /// Records scripted demonstrations (point-push, FetchPush; optimal or sub-optimal) as a demo
    /// dataset.
    Expert(expert::ExpertArgs),
    /// Compares runs by method: learning curves over seeds and stage-improvement t-tests
    /// against a baseline (thesis protocol).
    Compare(compare::CompareArgs),
    /// Runs tasks x methods x seeds x demo sets from a sweep file (a local process pool, Ray,
    /// or a Slurm job array; resumable, finished runs are skipped), then compares them.
    Sweep(sweep::SweepArgs),
    /// Records a hand (video through MediaPipe, a Leap Motion frame log, or a keypoint log)
    /// driving the Shadow hand in a task, and keeps the successful episodes as a dataset.
    Record(record::RecordArgs),
    /// Live teleoperation from the Leap Motion service or a webcam, recorded as a dataset.
    Teleop(teleop::TeleopArgs),
    /// Renders the synthetic hand video (the Shadow hand at known joint angles) with its
    /// ground truth: a test input that needs no camera.
    HandVideo(fixtures::HandVideoArgs),
    /// Leap Motion frame logs: serve one on 127.0.0.1 as the service would, or synthesise one.
    Lmc(fixtures::LmcArgs),
    /// An episode, dataset or run as a rerun recording: --save FILE.rrd, --spawn, --web,
    /// --screenshot PNG (headless).
    View(view::ViewArgs),
    /// Demonstration datasets side by side: goal-distance histograms and mean returns
    /// (thesis Fig. 4.6).
    Demos(demos::DemosArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Robot(a) => robot::run(a),
        Command::Doctor(a) => doctor::run(a),
        Command::Retarget(a) => retarget::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Dataset(a) => dataset::run(a),
        Command::Env(a) => env::run(a),
        Command::Train(a) => train::train(a),
        Command::Rollout(a) => rollout::rollout(a),
        Command::Eval(a) => rollout::eval(a),
        Command::Expert(a) => expert::expert(a),
        Command::Compare(a) => compare::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Demos(a) => demos::run(a),
        Command::Record(a) => record::record(a),
        Command::View(a) => view::run(a),
        Command::Teleop(a) => teleop::teleop(a),
        Command::HandVideo(a) => fixtures::hand_video(a),
        Command::Lmc(a) => fixtures::lmc(a),
    }
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub fn progress(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>12} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// The experiment layer's progress as a bar on stderr; lines go above it (or to stderr when
/// the bar is hidden, as it is when stderr is not a terminal).
pub struct Bar(Option<indicatif::ProgressBar>);

impl Bar {
    pub fn new() -> Self {
        Bar(None)
    }
}

impl dexlfd_imitation::experiment::Progress for Bar {
    fn start(&mut self, total: u64, done: u64, what: &str) {
        let b = progress(total, what);
        b.set_position(done);
        self.0 = Some(b);
    }

    fn inc(&mut self) {
        if let Some(b) = &self.0 {
            b.inc(1);
        }
    }

    fn line(&mut self, text: &str) {
        match &self.0 {
            Some(b) if !b.is_hidden() => b.println(text),
            _ => eprintln!("{text}"),
        }
    }

    fn status(&mut self, text: &str) {
        if let Some(b) = &self.0 {
            b.set_message(text.to_string());
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.0.take() {
            b.finish_and_clear();
        }
    }
}
