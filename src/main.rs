//! The `rheograsp` binary: parse the arguments, dispatch to the subcommand
//! (`cli`), report an error with its cause chain and a non-zero exit code.

mod bench;
mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    if !cli::keeps_running_on_closed_pipe(&args) {
        restore_default_sigpipe();
    }
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        // A closed pipe (e.g. `rheograsp materials | head`) is not an error.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Rust ignores SIGPIPE, so `println!` into a closed pipe (`rheograsp
/// materials | head -3`) panics. The batch subcommands print like any Unix
/// filter and end quietly instead, by the default action of SIGPIPE; every
/// output file is written atomically before anything is printed, so no
/// output is left half written. The node keeps Rust's default (it must not
/// die when a peer closes a socket).
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting the disposition of SIGPIPE to its default before any
    // thread is started; no handler is involved.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
