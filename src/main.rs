//! `dexlfd`: record human hand motion as Shadow-hand demonstrations, train and compare
//! learning-from-demonstration methods on them, and inspect everything in rerun.

mod cmd;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cmd::Cli::parse();
    match cmd::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
