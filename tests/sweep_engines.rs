//! `dexlfd sweep` on the cluster engines: Ray (a head the test starts on 127.0.0.1, and the
//! local instance the sweep starts itself) and the Slurm job-array script. Each gives the
//! same runs as the local pool: the same metrics per seed, the same skipping and resuming.

#![allow(unsafe_code)] // libc calls on child processes; each block has its SAFETY note

mod common;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{assert_same_metrics, dexlfd_in, ok};

/// Long enough per epoch (about half a second) for the test to stop a sweep between epochs.
const SMALL: &str =
    "cycles = 60\nepisodes_per_cycle = 2\nbatches_per_cycle = 3\ntest_episodes = 3\n\
                     [ddpg]\nhidden = [8]\nbatch_size = 16\n";
const RUNS: [&str; 4] = ["her-s0", "her-s1", "her+gdp-s0", "her+gdp-s1"];

/// Two methods x two seeds, two epochs of point-reach, into `out`.
fn write_sweep(dir: &Path, name: &str, out: &str, extra: &str) {
    std::fs::write(dir.join("small.toml"), SMALL).unwrap();
    std::fs::write(
        dir.join(name),
        format!(
            "out = \"{out}\"\ntasks = [\"point-reach\"]\nmethods = [\"her\", \"her+gdp\"]\n\
             seeds = [0, 1]\nepochs = 2\ntrain_config = \"small.toml\"\nstage_epochs = 1\n{extra}"
        ),
    )
    .unwrap();
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn epochs_of(run: &Path) -> usize {
    std::fs::read_to_string(run.join("metrics.csv"))
        .map(|t| {
            t.lines()
                .filter(|l| !l.trim().is_empty())
                .count()
                .saturating_sub(1)
        })
        .unwrap_or(0)
}

fn checkout() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A Ray head on 127.0.0.1 (`ray start --head --block` from `.venv-ray`), stopped on drop.
/// Ray 2.61 requires token authentication by default, so the head gets a token of its own
/// (`RAY_AUTH_TOKEN_PATH`, a file in the test's directory), which every driver connecting to
/// it must be given too, as on a real cluster.
struct RayHead {
    child: Child,
    address: String,
    token: PathBuf,
}

impl RayHead {
    fn start(dir: &Path) -> RayHead {
        let ray = checkout().join(".venv-ray/bin/ray");
        assert!(
            ray.exists(),
            "{} is missing: `make ray` installs the pinned Ray (make test does)",
            ray.display()
        );
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let address = format!("127.0.0.1:{port}");
        let token = dir.join("ray-auth-token");
        std::fs::write(&token, random_hex(32)).unwrap();
        let child = Command::new(&ray)
            .args(["start", "--head", "--block", "--node-ip-address=127.0.0.1"])
            .arg(format!("--port={port}"))
            .args([
                "--num-cpus=2",
                "--include-dashboard=false",
                "--disable-usage-stats",
            ])
            .env("RAY_USAGE_STATS_ENABLED", "0")
            .env("RAY_AUTH_TOKEN_PATH", &token)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("ray start runs");
        let start = Instant::now();
        loop {
            let up = Command::new(&ray)
                .args(["status", "--address", &address])
                .env("RAY_AUTH_TOKEN_PATH", &token)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
            if up {
                break;
            }
            assert!(
                start.elapsed() < Duration::from_secs(90),
                "the Ray head did not come up"
            );
            std::thread::sleep(Duration::from_millis(500));
        }
        RayHead {
            child,
            address,
            token,
        }
    }

    /// `dexlfd sweep ARGS` in `dir` as a driver of this head (with its token).
    fn sweep(&self, dir: &Path, args: &[&str]) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_dexlfd"));
        c.args(args)
            .current_dir(dir)
            .env("DEXLFD_DATA_DIR", dir)
            .env("RAY_AUTH_TOKEN_PATH", &self.token);
        c
    }
}

/// `bytes` random bytes as hex (from the standard library's randomly keyed hasher).
fn random_hex(bytes: usize) -> String {
    use std::hash::{BuildHasher, Hasher};
    let mut out = String::new();
    while out.len() < 2 * bytes {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_usize(out.len());
        out.push_str(&format!("{:016x}", h.finish()));
    }
    out.truncate(2 * bytes);
    out
}

impl Drop for RayHead {
    fn drop(&mut self) {
        // SIGTERM: `ray start --block` stops the processes it started.
        // SAFETY: signalling our own child.
        unsafe {
            libc::kill(self.child.id() as i32, libc::SIGTERM);
        }
        let _ = self.child.wait();
    }
}

/// Processes whose command line mentions `needle` and `train` (trainers left behind).
fn trainers_mentioning(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(raw) = std::fs::read(entry.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&raw).replace('\0', " ");
            if cmd.contains(needle) && cmd.contains(" train ") {
                found.push(cmd);
            }
        }
    }
    found
}

#[test]
fn ray_sweep_equals_the_local_pool_resumes_after_ctrl_c_and_reports_a_failed_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_sweep(dir, "local.toml", "local", "");
    write_sweep(dir, "ray.toml", "ray", "");
    ok(dexlfd_in(
        dir,
        &["sweep", "--config", "local.toml", "--parallel", "2"],
    ));

    let head = RayHead::start(dir);
    // Stopped (SIGINT, as Ctrl-C sends) once a run has finished its first epoch.
    let ray_sweep = [
        "sweep",
        "--config",
        "ray.toml",
        "--engine",
        "ray",
        "--address",
        &head.address,
    ];
    let sweep = head
        .sweep(dir, &ray_sweep)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let runs = dir.join("ray/point-reach");
    let start = Instant::now();
    while !RUNS.iter().any(|r| epochs_of(&runs.join(r)) >= 1) {
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "no run finished an epoch on Ray"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // SAFETY: signalling our own child.
    unsafe {
        libc::kill(sweep.id() as i32, libc::SIGINT);
    }
    let stopped = sweep.wait_with_output().unwrap();
    let err = stderr(&stopped);
    assert!(
        !stopped.status.success(),
        "a cancelled sweep is not a success: {err}"
    );
    assert!(
        err.contains("connected to 127.0.0.1:") && err.contains("cancelled: "),
        "{err}"
    );
    assert!(
        err.contains("running the sweep again resumes them"),
        "{err}"
    );
    let needle = runs.display().to_string();
    let left = trainers_mentioning(&needle);
    assert!(
        left.is_empty(),
        "trainers outlived the cancelled sweep: {left:?}"
    );
    let finished = RUNS
        .iter()
        .filter(|r| epochs_of(&runs.join(r)) == 2)
        .count();
    assert!(
        finished < 4,
        "the sweep was stopped before every run finished"
    );

    // Again: the finished runs are skipped, the others resumed or started.
    let again = ok(head.sweep(dir, &ray_sweep).output().unwrap());
    let err = stderr(&again);
    assert!(
        err.contains(&format!(
            "4 runs, {finished} finished (skipped), {} to run, on Ray",
            4 - finished
        )),
        "{err}"
    );
    for r in RUNS {
        assert_same_metrics(&runs.join(r), &dir.join("local/point-reach").join(r));
    }
    assert!(runs.join("compare/comparison.json").is_file());
    drop(head);

    // The default engine starts its own local instance; a run that fails is named with the
    // end of its log, and the others finish.
    std::fs::create_dir_all(dir.join("no-demos")).unwrap();
    std::fs::write(
        dir.join("fail.toml"),
        "out = \"fail\"\ntasks = [\"point-reach\"]\nmethods = [\"her\", \"ddpgfd\"]\nseeds = [0]\n\
         epochs = 1\ntrain_config = \"small.toml\"\n[demos]\nbroken = \"no-demos\"\n",
    )
    .unwrap();
    let o = dexlfd_in(dir, &["sweep", "--config", "fail.toml", "--engine", "ray"]);
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("a local Ray instance on 127.0.0.1"), "{err}");
    assert!(err.contains("1 runs failed"), "{err}");
    assert!(
        err.contains("fail/point-reach/ddpgfd-s0 (exit status 1 on node")
            && err.contains("the end of its train.log")
            && err.contains("no-demos: not a dexlfd dataset"),
        "the failed run, why, and its log's tail: {err}"
    );
    assert_eq!(epochs_of(&dir.join("fail/point-reach/her-s0")), 1);
}

#[test]
fn slurm_array_script_runs_the_list_lines_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_sweep(dir, "local.toml", "local", "");
    write_sweep(
        dir,
        "slurm.toml",
        "sl",
        "[resources]\ncpus = 2\nmemory_mb = 512\ntime = \"00:10:00\"\n",
    );
    ok(dexlfd_in(
        dir,
        &["sweep", "--config", "local.toml", "--parallel", "2"],
    ));
    common::fails_with(
        dexlfd_in(
            dir,
            &["sweep", "--config", "slurm.toml", "--engine", "slurm"],
        ),
        "--emit FILE",
    );
    common::fails_with(
        dexlfd_in(
            dir,
            &[
                "sweep",
                "--config",
                "slurm.toml",
                "--address",
                "127.0.0.1:1",
            ],
        ),
        "--address belongs to --engine ray",
    );
    ok(dexlfd_in(
        dir,
        &[
            "sweep",
            "--config",
            "slurm.toml",
            "--engine",
            "slurm",
            "--emit",
            "sweep.sbatch",
        ],
    ));
    let script = std::fs::read_to_string(dir.join("sweep.sbatch")).unwrap();
    for directive in [
        "#SBATCH --array=0-3\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --mem=512M\n",
        "#SBATCH --time=00:10:00\n",
    ] {
        assert!(script.contains(directive), "{directive}: {script}");
    }
    let list = ok(dexlfd_in(
        dir,
        &["sweep", "--config", "slurm.toml", "--list"],
    ));
    let list = String::from_utf8_lossy(&list.stdout).to_string();
    let lines: Vec<&str> = list.lines().collect();
    assert_eq!(lines.len(), 4);
    // Array index i runs line i of --list, verbatim.
    for (i, line) in lines.iter().enumerate() {
        let arm = script
            .lines()
            .find(|l| l.starts_with(&format!("{i}) run ")))
            .unwrap_or_else(|| panic!("no arm {i}: {script}"));
        assert!(arm.ends_with(&format!(" {line} ;;")), "{arm}\n{line}");
    }

    // Each array index run as Slurm would run it (bash, with SLURM_ARRAY_TASK_ID).
    let index = |i: usize| {
        Command::new("bash")
            .arg("sweep.sbatch")
            .current_dir(dir)
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("DEXLFD_DATA_DIR", dir)
            .output()
            .unwrap()
    };
    for i in 0..4 {
        let o = index(i);
        assert!(o.status.success(), "index {i}: {}", stderr(&o));
    }
    let runs = dir.join("sl/point-reach");
    for r in RUNS {
        assert_same_metrics(&runs.join(r), &dir.join("local/point-reach").join(r));
    }
    // A requeued index resumes its run (already finished: nothing to add) instead of failing.
    let o = index(0);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(epochs_of(&runs.join("her-s0")), 2);
    assert!(!index(9).status.success(), "an index without a run fails");
    ok(dexlfd_in(
        dir,
        &["sweep", "--config", "slurm.toml", "--compare-only"],
    ));
    assert!(runs.join("compare/comparison.json").is_file());
}
