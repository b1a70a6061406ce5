//! The antislip command-line tool: runs scenarios with the simulator,
//! writes MCAP logs that Foxglove plots, compares controllers, checks
//! scenario files, prints adhesion curves and draws the paper's figures.
//! The binary is `antislip`; see the README for every subcommand.
#![forbid(unsafe_code)]

pub mod cli;
pub mod commands;
pub mod distribution;
pub mod ecu;
pub mod envelope;
pub mod fmu;
pub mod hil;
pub mod inspect;
pub mod list;
pub mod log;
pub mod logfile;
pub mod outcome;
pub mod plot;
pub mod report;
pub mod results;
pub mod safety;
pub mod suite;
pub mod summary;
pub mod sweep;
pub mod table;

use std::io::Write;
use std::process::ExitCode;

use cli::{Cli, Command};

/// Runs the parsed command line.
///
/// # Errors
/// Anything that stops the command; `main` prints the chain and exits
/// with its [`safety::Coded`] status, else 1 (see [`safety::EXIT_CODES`]).
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(args) => commands::run(&args),
        Command::Compare(args) => commands::compare(&args),
        Command::Check(args) => commands::check(&args),
        Command::Curve(args) => commands::curve(&args),
        // A signal quits at once, removing the hidden `.part` files of the
        // outputs written through `log::PendingFile` (exit 128 + signal).
        Command::Plot(args) => {
            safety::handle_signals(None);
            plot::plot(&args)
        }
        Command::Inspect(args) => {
            safety::handle_signals(None);
            inspect::inspect(&args)
        }
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Summarise(args) => sweep::summarise(&args),
        Command::Suite(args) => suite::suite(&args),
        Command::List(args) => list::list(&args),
        Command::Ecu(args) => ecu::ecu(&args),
        Command::Hil(args) => hil::hil(&args),
        Command::Fmu(args) => fmu::fmu(&args),
    }
}

/// Writes `text` to stdout. Unlike `print!`, a closed pipe is an error
/// returned to the caller rather than a panic.
///
/// # Errors
/// When stdout cannot be written.
pub fn emit(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}
