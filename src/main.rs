use std::process::ExitCode;

use clap::Parser;

// The binary's allocator (the library leaves the choice to its users): the solver and the
// clearance constraint make many small short-lived vectors; with mimalloc the README's main
// job ran 4 % faster and the solver's own work 6 % (interleaved pairs, results bit for bit).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    // Output piped into a reader that stops early (`kedopt modes ... | head`) ends the
    // process quietly, as other Unix tools do, instead of a panic on the broken pipe; every
    // file a run writes is written by then or flushed evaluation by evaluation.
    #[cfg(unix)]
    // SAFETY: restoring the default action of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = kedopt::cli::Cli::parse();
    match kedopt::cli::dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
