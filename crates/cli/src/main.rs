//! `antislip`: see the crate README.

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Usage errors: clap prints them and exits 2.
    let cli = antislip_cli::cli::Cli::parse();
    match antislip_cli::run(cli) {
        Ok(code) => code,
        Err(e) => {
            // A closed stdout (`antislip … | head`) is not an error worth a message.
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::FAILURE;
            }
            let _ = writeln!(
                std::io::stderr(),
                "error: {}",
                antislip_cli::safety::readable(&format!("{e:#}"))
            );
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::StorageFull)
            }) {
                let _ = writeln!(
                    std::io::stderr(),
                    "(no space left on the device: free some space, or write elsewhere)"
                );
            }
            ExitCode::from(antislip_cli::safety::code_of(&e))
        }
    }
}
