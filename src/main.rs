//! `dexlfd`: record human hand motion as Shadow-hand demonstrations, train and compare
//! learning-from-demonstration methods on them, and inspect everything in rerun.

mod cmd;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cmd::Cli::parse();
    // Only the commands that train (and `bench`, which measures training, and `doctor`,
    // which reports what a training command gets) pay for the re-run; `--help` and the
    // rest start once.
    if matches!(
        cli.command,
        cmd::Command::Train(_) | cmd::Command::Bench(_) | cmd::Command::Doctor(_)
    ) {
        huge_pages::enable();
    }
    match cmd::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Transparent huge pages for the heap (glibc's `glibc.malloc.hugetlb=1` tunable), for the
/// commands that train.
///
/// glibc reads its tunables once, at process start, from `GLIBC_TUNABLES`, so the process runs
/// itself again (the same pid, arguments and environment) with the tunable added when it is not
/// set. With it, malloc asks the kernel for 2 MiB pages (`madvise`), which this machine's kernel
/// gives only on request: a DDPG update touches several MB of weights, Adam moments and replay
/// episodes, and with 4 KiB pages ran 5% slower (170 against 179 updates/s, 6 of 6
/// alternating pairs; BENCHMARKS.md). Nothing changes but speed.
/// `DEXLFD_HUGE_PAGES=0` turns it off (the re-run has it at 1); it is also off where the kernel
/// has transparent huge pages off, and a failed re-run goes on without it.
mod huge_pages {
    /// The glibc tunable, `name=value` as `GLIBC_TUNABLES` lists it.
    pub const TUNABLE: &str = "glibc.malloc.hugetlb=1";

    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    pub fn enable() {
        use std::os::unix::process::CommandExt;
        let name = TUNABLE.split('=').next().unwrap_or(TUNABLE);
        let tunables = std::env::var("GLIBC_TUNABLES").unwrap_or_default();
        // DEXLFD_HUGE_PAGES set: turned off (0), or this is the re-run (1), which also keeps a
        // loader that drops GLIBC_TUNABLES (setuid) from running it again and again.
        if tunables.contains(name) || std::env::var_os("DEXLFD_HUGE_PAGES").is_some() {
            return;
        }
        let thp = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled");
        if !thp.is_ok_and(|m| !m.contains("[never]")) {
            return;
        }
        let value = if tunables.is_empty() {
            TUNABLE.to_string()
        } else {
            format!("{tunables}:{TUNABLE}")
        };
        let mut args = std::env::args_os();
        let arg0 = args.next().unwrap_or_default();
        // `exec` returns only when it failed; then this process goes on as it is.
        let _ = std::process::Command::new("/proc/self/exe")
            .arg0(arg0)
            .args(args)
            .env("GLIBC_TUNABLES", value)
            .env("DEXLFD_HUGE_PAGES", "1")
            .exec();
    }

    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    pub fn enable() {}

    /// Whether this process runs with the tunable (`dexlfd doctor` reports it).
    pub fn active() -> bool {
        cfg!(all(target_os = "linux", target_env = "gnu"))
            && std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t.split(':').any(|x| x == TUNABLE))
    }
}
