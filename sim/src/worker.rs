//! Environment worker processes: `--workers N` steps N environments in N processes (each with
//! its own Python interpreter), batched to the caller.
//!
//! Protocol: one JSON object per line on the worker's stdin (requests) and stdout (replies):
//! `{"make": {"task": .., "config": ..}}` -> the spec; `{"reset": seed}` -> an `Obs`;
//! `{"step": [action]}` -> a `Step`; `{"step_targets": [24 targets]}` -> a `Step` (Shadow tasks);
//! replies are `{"ok": ..}` or `{"err": "message"}`. Floats round-trip exactly
//! (serde_json `float_roundtrip`), so a worker's episodes equal in-process ones.
//!
//! A worker polls its stdin for a moment after each reply before it blocks (`SpinStdin`), so
//! that the core it steps on does not go idle between two steps of a collection.
//!
//! A worker that exits or stops answering (`timeout`) is reported with its exit status and the
//! end of its stderr, and restarted (its environment re-made) so the pool can go on after the
//! caller has decided what to do with the failed step; nothing ever waits forever.

#![allow(unsafe_code)] // the env worker's pipe and signal calls (libc); each block has its SAFETY note

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::env::{EnvSpec, GoalEnv, Obs, SimError, Step};
use crate::registry::make;
use crate::shadow::ShadowEnv;

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Request {
    Make {
        task: String,
        config: serde_json::Value,
    },
    Reset(u64),
    Step(Vec<f64>),
    StepTargets(Vec<f64>),
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Reply {
    Ok(serde_json::Value),
    Err(String),
}

/// How long a worker polls its stdin for the next request before it blocks.
const SPIN: Duration = Duration::from_micros(400);

/// Stdin (a pipe) read without blocking for up to [`SPIN`] after each reply, then blocking:
/// the caller's next request usually comes within a few hundred microseconds, and a FetchPush
/// step that followed a short sleep ran up to about 40% slower here than one that followed
/// another step (BENCHMARKS.md). While it polls it yields its core
/// to any other runnable thread.
#[cfg(unix)]
struct SpinStdin;

#[cfg(unix)]
impl SpinStdin {
    /// Polls only when stdin is a pipe (as `WorkerPool` starts workers): a terminal's file
    /// description is shared with the shell, which must not be left non-blocking. Otherwise
    /// the reads block as plain stdin's do.
    fn new() -> SpinStdin {
        const FD: i32 = libc::STDIN_FILENO;
        // SAFETY: fstat and fcntl on our own stdin descriptor; only its status flags change.
        unsafe {
            let mut st: libc::stat = std::mem::zeroed();
            if libc::fstat(FD, &mut st) == 0 && st.st_mode & libc::S_IFMT == libc::S_IFIFO {
                let flags = libc::fcntl(FD, libc::F_GETFL);
                if flags >= 0 {
                    libc::fcntl(FD, libc::F_SETFL, flags | libc::O_NONBLOCK);
                }
            }
        }
        SpinStdin
    }
}

#[cfg(unix)]
impl std::io::Read for SpinStdin {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let deadline = std::time::Instant::now() + SPIN;
        loop {
            // SAFETY: reads into `buf`, at most its length.
            let n = unsafe { libc::read(libc::STDIN_FILENO, buf.as_mut_ptr().cast(), buf.len()) };
            if n >= 0 {
                return Ok(n as usize);
            }
            let e = std::io::Error::last_os_error();
            match e.kind() {
                std::io::ErrorKind::Interrupted => continue,
                std::io::ErrorKind::WouldBlock if std::time::Instant::now() < deadline => {
                    std::thread::yield_now();
                }
                std::io::ErrorKind::WouldBlock => {
                    let mut p = libc::pollfd {
                        fd: libc::STDIN_FILENO,
                        events: libc::POLLIN,
                        revents: 0,
                    };
                    // SAFETY: one valid pollfd; waits until stdin is readable or closed.
                    unsafe { libc::poll(&mut p, 1, -1) };
                }
                _ => return Err(e),
            }
        }
    }
}

/// Runs the worker loop on stdin/stdout until stdin closes; returns the exit code.
pub fn serve_stdio() -> i32 {
    #[cfg(unix)]
    let stdin = BufReader::new(SpinStdin::new());
    #[cfg(not(unix))]
    let stdin = std::io::stdin().lock();
    let mut stdout = std::io::stdout().lock();
    let mut env: Option<Box<dyn GoalEnv>> = None;
    let mut shadow: Option<ShadowEnv> = None;
    for line in stdin.lines() {
        let Ok(line) = line else { return 1 };
        let reply = match serde_json::from_str::<Request>(&line) {
            Err(e) => Reply::Err(format!("bad request: {e}")),
            Ok(req) => handle(req, &mut env, &mut shadow),
        };
        let text = serde_json::to_string(&reply).unwrap_or_else(|e| format!("{{\"err\":\"{e}\"}}"));
        if writeln!(stdout, "{text}")
            .and_then(|_| stdout.flush())
            .is_err()
        {
            return 1;
        }
    }
    0
}

fn to_value<T: Serialize>(v: Result<T, SimError>) -> Reply {
    match v {
        Ok(v) => Reply::Ok(serde_json::to_value(v).unwrap_or(serde_json::Value::Null)),
        Err(e) => Reply::Err(e.to_string()),
    }
}

fn handle(
    req: Request,
    env: &mut Option<Box<dyn GoalEnv>>,
    shadow: &mut Option<ShadowEnv>,
) -> Reply {
    // Shadow tasks are kept concretely so joint-target steps are available.
    let current = || -> Result<(), SimError> {
        Err(SimError::Worker {
            worker: 0,
            task: "?".into(),
            message: "no environment made yet".into(),
        })
    };
    match req {
        Request::Make { task, config } => {
            *env = None;
            *shadow = None;
            if let Some(t) = crate::registry::shadow_task(&task) {
                let cfg = if config.is_null() {
                    Ok(Default::default())
                } else {
                    serde_json::from_value(config).map_err(|e| SimError::Config {
                        task: task.clone(),
                        field: "config".into(),
                        message: e.to_string(),
                    })
                };
                return to_value(cfg.and_then(|c| ShadowEnv::new(t, c)).map(|e| {
                    let spec = e.spec().clone();
                    *shadow = Some(e);
                    spec
                }));
            }
            to_value(make(&task, &config).map(|e| {
                let spec = e.spec().clone();
                *env = Some(e);
                spec
            }))
        }
        Request::Reset(seed) => match (env.as_mut(), shadow.as_mut()) {
            (Some(e), _) => to_value(e.reset(seed)),
            (_, Some(s)) => to_value(s.reset(seed)),
            _ => to_value(current()),
        },
        Request::Step(a) => match (env.as_mut(), shadow.as_mut()) {
            (Some(e), _) => to_value(e.step(&a)),
            (_, Some(s)) => to_value(s.step(&a)),
            _ => to_value(current()),
        },
        Request::StepTargets(t) => match shadow.as_mut() {
            Some(s) => to_value(s.step_joint_targets(&t).map(|(step, _)| step)),
            None => Reply::Err("joint-target steps need a Shadow hand task".into()),
        },
    }
}

/// How to start a worker process.
#[derive(Debug, Clone)]
pub struct WorkerCommand {
    pub program: PathBuf,
    pub args: Vec<String>,
}

impl WorkerCommand {
    /// `$DEXLFD_ENV_WORKER`; else a `dexlfd-env-worker` beside (or one directory above) the
    /// running executable; else the running executable itself if it is `dexlfd`
    /// (`dexlfd env worker`).
    pub fn locate() -> Result<Self, SimError> {
        if let Some(p) = std::env::var_os("DEXLFD_ENV_WORKER") {
            return Ok(WorkerCommand {
                program: PathBuf::from(p),
                args: vec![],
            });
        }
        let err = |m: String| SimError::Worker {
            worker: 0,
            task: "-".into(),
            message: m,
        };
        let exe = std::env::current_exe()
            .map_err(|e| err(format!("cannot find the running executable: {e}")))?;
        let dir = exe.parent().map(PathBuf::from).unwrap_or_default();
        for d in [dir.clone(), dir.join("..")] {
            let c = d.join("dexlfd-env-worker");
            if c.is_file() {
                return Ok(WorkerCommand {
                    program: c,
                    args: vec![],
                });
            }
        }
        if exe.file_stem().and_then(|s| s.to_str()) == Some("dexlfd") {
            return Ok(WorkerCommand {
                program: exe,
                args: vec!["env".into(), "worker".into()],
            });
        }
        Err(err(format!(
            "no dexlfd-env-worker next to {} (build the workspace, or set DEXLFD_ENV_WORKER)",
            exe.display()
        )))
    }
}

struct Worker {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
    stderr: Arc<Mutex<String>>,
}

impl Worker {
    fn spawn(cmd: &WorkerCommand) -> std::io::Result<Self> {
        let mut child = Command::new(&cmd.program)
            .args(&cmd.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        let stdin = child
            .stdin
            .take()
            .ok_or_else(|| std::io::Error::other("no stdin"))?;
        let stdout = child
            .stdout
            .take()
            .ok_or_else(|| std::io::Error::other("no stdout"))?;
        let stderr_pipe = child
            .stderr
            .take()
            .ok_or_else(|| std::io::Error::other("no stderr"))?;
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(l) = line else { break };
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let tail = Arc::clone(&stderr);
        std::thread::spawn(move || {
            for line in BufReader::new(stderr_pipe).lines() {
                let Ok(l) = line else { break };
                if let Ok(mut t) = tail.lock() {
                    t.push_str(&l);
                    t.push('\n');
                    if t.len() > 4000 {
                        let cut = t.len() - 4000;
                        t.drain(..cut);
                    }
                }
            }
        });
        Ok(Worker {
            child,
            stdin,
            lines,
            stderr,
        })
    }

    fn send(&mut self, req: &Request) -> std::io::Result<()> {
        let text = serde_json::to_string(req).map_err(std::io::Error::other)?;
        writeln!(self.stdin, "{text}")?;
        self.stdin.flush()
    }

    fn describe_failure(&mut self, what: &str) -> String {
        std::thread::sleep(Duration::from_millis(50));
        let status = match self.child.try_wait() {
            Ok(Some(s)) => format!("exited ({s})"),
            Ok(None) => "is still running".into(),
            Err(e) => format!("state unknown ({e})"),
        };
        let tail = self
            .stderr
            .lock()
            .map(|t| t.trim().to_string())
            .unwrap_or_default();
        let tail = if tail.is_empty() {
            String::new()
        } else {
            format!("; its stderr ends with:\n{tail}")
        };
        format!("{what}: the worker process {status}{tail}")
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct Failure {
    error: SimError,
    lost: bool,
}

/// N environments of one task in N worker processes.
pub struct WorkerPool {
    cmd: WorkerCommand,
    task: String,
    config: serde_json::Value,
    spec: EnvSpec,
    workers: Vec<Worker>,
    /// How long a reply may take before the worker is declared hung.
    pub timeout: Duration,
    /// Workers restarted after a failure, so far.
    pub restarts: usize,
}

impl WorkerPool {
    /// Starts `n` workers and makes the task in each.
    pub fn spawn(
        cmd: WorkerCommand,
        task: &str,
        config: &serde_json::Value,
        n: usize,
    ) -> Result<Self, SimError> {
        let mut pool = WorkerPool {
            cmd,
            task: task.into(),
            config: config.clone(),
            spec: EnvSpec {
                name: task.into(),
                observation_dim: 0,
                action_dim: 0,
                goal_dim: 0,
                horizon: 0,
                dt_secs: 0.0,
                goal_distance: crate::env::GoalDistance::Euclidean,
                success_threshold: 0.0,
                goal_width: 0.0,
                max_action: 1.0,
            },
            workers: Vec::new(),
            timeout: Duration::from_secs(120),
            restarts: 0,
        };
        for i in 0..n.max(1) {
            let w = pool.start(i)?;
            pool.workers.push(w);
        }
        // All workers answer make in parallel; collect their specs.
        for i in 0..pool.workers.len() {
            let v = pool.receive(i, "make")?;
            pool.spec =
                serde_json::from_value(v).map_err(|e| pool.err(i, format!("bad spec: {e}")))?;
        }
        Ok(pool)
    }

    fn err(&self, worker: usize, message: String) -> SimError {
        SimError::Worker {
            worker,
            task: self.task.clone(),
            message,
        }
    }

    fn start(&self, i: usize) -> Result<Worker, SimError> {
        let mut w = Worker::spawn(&self.cmd).map_err(|e| {
            self.err(
                i,
                format!("cannot start {}: {e}", self.cmd.program.display()),
            )
        })?;
        w.send(&Request::Make {
            task: self.task.clone(),
            config: self.config.clone(),
        })
        .map_err(|e| self.err(i, format!("cannot talk to the worker: {e}")))?;
        Ok(w)
    }

    fn receive(&mut self, i: usize, what: &str) -> Result<serde_json::Value, SimError> {
        self.receive_or_lost(i, what).map_err(|f| f.error)
    }

    /// A reply, or why there is none; `lost` when the worker itself failed (it must be
    /// restarted), not its environment.
    fn receive_or_lost(&mut self, i: usize, what: &str) -> Result<serde_json::Value, Failure> {
        let got = self.workers[i].lines.recv_timeout(self.timeout);
        let lost = |pool: &Self, m: String| Failure {
            error: pool.err(i, m),
            lost: true,
        };
        let line = match got {
            Ok(l) => l,
            Err(RecvTimeoutError::Timeout) => {
                let m = format!("no answer to {what} within {:?}", self.timeout);
                let _ = self.workers[i].child.kill();
                let m = self.workers[i].describe_failure(&m);
                return Err(lost(self, m));
            }
            Err(RecvTimeoutError::Disconnected) => {
                let m = self.workers[i].describe_failure(&format!("connection lost during {what}"));
                return Err(lost(self, m));
            }
        };
        match serde_json::from_str::<Reply>(&line) {
            Ok(Reply::Ok(v)) => Ok(v),
            Ok(Reply::Err(m)) => Err(Failure {
                error: self.err(i, m),
                lost: false,
            }),
            Err(e) => Err(lost(self, format!("unreadable reply ({e}): {line}"))),
        }
    }

    /// Replaces worker `i` by a fresh one (after a crash or a hang).
    pub fn restart(&mut self, i: usize) -> Result<(), SimError> {
        let w = self.start(i)?;
        self.workers[i] = w;
        self.receive(i, "make")?;
        self.restarts += 1;
        Ok(())
    }

    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    pub fn len(&self) -> usize {
        self.workers.len()
    }

    pub fn is_empty(&self) -> bool {
        self.workers.is_empty()
    }

    /// Process ids of the workers (for monitoring and tests).
    pub fn pids(&self) -> Vec<u32> {
        self.workers.iter().map(|w| w.child.id()).collect()
    }

    /// Sends one request per worker, then collects the replies. A failed worker is restarted
    /// and the first failure is returned (after every reply was collected).
    fn round<T: serde::de::DeserializeOwned>(
        &mut self,
        what: &str,
        reqs: Vec<Request>,
    ) -> Result<Vec<T>, SimError> {
        let mut first_err = None;
        let mut sent = vec![false; reqs.len()];
        for (i, r) in reqs.iter().enumerate() {
            match self.workers[i].send(r) {
                Ok(()) => sent[i] = true,
                Err(e) => {
                    let m = self.workers[i].describe_failure(&format!("cannot send {what} ({e})"));
                    first_err.get_or_insert(self.err(i, m));
                }
            }
        }
        let mut out = Vec::with_capacity(reqs.len());
        let mut failed = Vec::new();
        for (i, was_sent) in sent.iter().enumerate() {
            if !was_sent {
                failed.push(i);
                continue;
            }
            let reply = self.receive_or_lost(i, what).and_then(|v| {
                serde_json::from_value::<T>(v).map_err(|e| Failure {
                    error: self.err(i, format!("bad {what} reply: {e}")),
                    lost: true,
                })
            });
            match reply {
                Ok(v) => out.push(v),
                Err(f) => {
                    // An env error (a bad action) leaves the worker usable; a lost worker is replaced.
                    if f.lost {
                        failed.push(i);
                    }
                    first_err.get_or_insert(f.error);
                }
            }
        }
        for i in failed {
            if let Err(e) = self.restart(i) {
                first_err.get_or_insert(e);
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }

    /// Resets every worker's env; `seeds[i]` goes to worker `i`.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<Vec<Obs>, SimError> {
        self.check_len(seeds.len())?;
        self.round("reset", seeds.iter().map(|&s| Request::Reset(s)).collect())
    }

    /// Steps every worker's env with its action.
    pub fn step(&mut self, actions: &[Vec<f64>]) -> Result<Vec<Step>, SimError> {
        self.check_len(actions.len())?;
        // Checked here: NaN does not survive JSON, and the message should be the env's.
        for a in actions {
            self.spec.check_action(a)?;
        }
        self.round(
            "step",
            actions.iter().map(|a| Request::Step(a.clone())).collect(),
        )
    }

    /// Steps every worker's Shadow env with 24 joint targets.
    pub fn step_joint_targets(&mut self, targets: &[Vec<f64>]) -> Result<Vec<Step>, SimError> {
        self.check_len(targets.len())?;
        self.round(
            "step_targets",
            targets
                .iter()
                .map(|t| Request::StepTargets(t.clone()))
                .collect(),
        )
    }

    fn check_len(&self, n: usize) -> Result<(), SimError> {
        if n != self.workers.len() {
            return Err(self.err(
                0,
                format!("{n} requests for {} workers", self.workers.len()),
            ));
        }
        Ok(())
    }
}
