//! Env worker processes: same episodes as in-process envs, crash and hang handling.

#![allow(unsafe_code)] // signals to worker processes (libc); each block has its SAFETY note

use std::time::Duration;

use dexlfd_sim::worker::{WorkerCommand, WorkerPool};
use dexlfd_sim::*;

fn cmd() -> WorkerCommand {
    WorkerCommand {
        program: env!("CARGO_BIN_EXE_dexlfd-env-worker").into(),
        args: vec![],
    }
}

fn actions(k: usize, n: usize, dim: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|w| {
            (0..dim)
                .map(|d| ((k * 7 + w * 3 + d) as f64 * 0.37).sin())
                .collect()
        })
        .collect()
}

fn same_as_in_process(task: &str, steps: usize) {
    let mut pool = WorkerPool::spawn(cmd(), task, &serde_json::Value::Null, 2).unwrap();
    let mut local: Vec<Box<dyn GoalEnv>> = (0..2)
        .map(|_| make(task, &serde_json::Value::Null).unwrap())
        .collect();
    let seeds = [21, 22];
    let obs = pool.reset(&seeds).unwrap();
    for (i, o) in obs.iter().enumerate() {
        assert_eq!(
            *o,
            local[i].reset(seeds[i]).unwrap(),
            "{task}: reset of worker {i}"
        );
    }
    let dim = pool.spec().action_dim;
    for k in 0..steps {
        let a = actions(k, 2, dim);
        let got = pool.step(&a).unwrap();
        for i in 0..2 {
            assert_eq!(
                got[i],
                local[i].step(&a[i]).unwrap(),
                "{task}: step {k} of worker {i}"
            );
        }
    }
}

#[test]
fn workers_give_the_same_episodes_as_in_process_envs() {
    same_as_in_process("point-push", 30);
    same_as_in_process("shadow-block-rotate-z", 10);
}

#[test]
fn a_killed_worker_is_reported_and_restarted() {
    let mut pool = WorkerPool::spawn(cmd(), "point-reach", &serde_json::Value::Null, 2).unwrap();
    pool.reset(&[1, 2]).unwrap();
    let before = pool.pids();
    // SAFETY: kill(2) takes plain integers and touches no memory of this process.
    unsafe { libc::kill(before[0] as i32, libc::SIGKILL) };
    std::thread::sleep(Duration::from_millis(50));
    let e = pool.step(&actions(0, 2, 2)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::Worker { worker: 0, .. }), "{msg}");
    assert!(msg.contains("exited"), "{msg}");
    assert_eq!(pool.restarts, 1);
    assert_ne!(pool.pids()[0], before[0], "a new process");
    assert_eq!(pool.pids()[1], before[1], "the other worker kept");
    // The pool goes on after a reset.
    pool.reset(&[3, 4]).unwrap();
    pool.step(&actions(1, 2, 2)).unwrap();
}

#[test]
fn a_hung_worker_times_out_instead_of_hanging() {
    let mut pool = WorkerPool::spawn(cmd(), "point-reach", &serde_json::Value::Null, 2).unwrap();
    pool.reset(&[1, 2]).unwrap();
    pool.timeout = Duration::from_millis(500);
    let pid = pool.pids()[1];
    // SAFETY: kill(2) takes plain integers and touches no memory of this process.
    unsafe { libc::kill(pid as i32, libc::SIGSTOP) };
    let t0 = std::time::Instant::now();
    let e = pool.step(&actions(0, 2, 2)).unwrap_err().to_string();
    assert!(t0.elapsed() < Duration::from_secs(30));
    assert!(e.contains("no answer to step"), "{e}");
    assert_eq!(pool.restarts, 1);
    pool.reset(&[5, 6]).unwrap();
}

#[test]
fn env_errors_come_back_without_a_restart() {
    let mut pool = WorkerPool::spawn(cmd(), "point-reach", &serde_json::Value::Null, 1).unwrap();
    pool.reset(&[1]).unwrap();
    let e = pool.step(&[vec![0.0, f64::NAN]]).unwrap_err().to_string();
    assert!(e.contains("action[1] is not finite"), "{e}");
    let e = pool.step(&[vec![0.0]]).unwrap_err().to_string();
    assert!(e.contains("expected an action of 2 numbers, got 1"), "{e}");
    assert_eq!(pool.restarts, 0);
    let bad = WorkerPool::spawn(cmd(), "no-such-task", &serde_json::Value::Null, 1)
        .err()
        .unwrap()
        .to_string();
    assert!(bad.contains("unknown task"), "{bad}");
}

/// A worker polls its stdin for a moment after each reply, then blocks: it answers a request
/// that comes at once, one that comes after it went back to blocking, and one written in two
/// parts, and it exits when its stdin closes (the pool dropped), leaving no process behind.
#[test]
fn a_worker_answers_early_late_and_split_requests_and_exits_when_its_input_closes() {
    use std::io::{BufRead, BufReader, Write};
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_dexlfd-env-worker"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut ask = |parts: &[&str], pause: Duration| -> String {
        for (i, p) in parts.iter().enumerate() {
            if i > 0 {
                std::thread::sleep(pause);
            }
            stdin.write_all(p.as_bytes()).unwrap();
            stdin.flush().unwrap();
        }
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        line
    };
    let made = ask(
        &["{\"make\": {\"task\": \"point-reach\", \"config\": null}}\n"],
        Duration::ZERO,
    );
    assert!(made.starts_with("{\"ok\""), "{made}");
    let first = ask(&["{\"reset\": 3}\n"], Duration::ZERO);
    assert!(first.starts_with("{\"ok\""), "{first}");
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(ask(&["{\"reset\": 3}\n"], Duration::ZERO), first);
    assert_eq!(
        ask(&["{\"res", "et\": 3}\n"], Duration::from_millis(20)),
        first
    );
    drop(stdin);
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "the worker did not exit after its stdin closed"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(status.success(), "{status}");
}

/// With stdin not a pipe (a file here; a terminal by hand), the worker reads as plain stdin
/// does, without changing the descriptor's flags: it answers every request and exits at the
/// end of the input.
#[test]
fn a_worker_reads_requests_from_a_file_and_leaves_its_flags() {
    use std::process::{Command, Stdio};
    let tmp = tempfile::tempdir().unwrap();
    let requests = tmp.path().join("requests.jsonl");
    std::fs::write(
        &requests,
        "{\"make\": {\"task\": \"point-reach\", \"config\": null}}\n{\"reset\": 3}\n",
    )
    .unwrap();
    let input = std::fs::File::open(&requests).unwrap();
    // The same open file description as the worker's stdin: its flags are the worker's.
    let shared = input.try_clone().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dexlfd-env-worker"))
        .stdin(input)
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", out.status);
    // SAFETY: fcntl(F_GETFL) only reads the flags of a descriptor `shared` keeps open.
    let flags = unsafe { libc::fcntl(std::os::fd::AsRawFd::as_raw_fd(&shared), libc::F_GETFL) };
    assert_eq!(
        flags & libc::O_NONBLOCK,
        0,
        "the worker made its stdin non-blocking"
    );
    let replies = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = replies.lines().collect();
    assert_eq!(lines.len(), 2, "{replies}");
    assert!(lines.iter().all(|l| l.starts_with("{\"ok\"")), "{replies}");
}
