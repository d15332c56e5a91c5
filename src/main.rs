//! The `mlp2rtl` command: parses the command line and calls the library.

mod cli;

use clap::Parser;

/// A compile builds and drops many small datapaths (every option of every layer is priced by
/// building it); mimalloc serves those allocations faster than the system allocator.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// A closed pipe ends the program quietly, as it does other command-line tools
/// (`mlp2rtl check model.json | head -1`): writing to it raises SIGPIPE, whose default action
/// ends the process, instead of an error that `println!` turns into a panic.
#[cfg(unix)]
fn quiet_on_closed_pipe() {
    // SAFETY: sets the disposition of one signal to its default, at start-up, before any
    // thread exists; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn quiet_on_closed_pipe() {}

fn main() {
    quiet_on_closed_pipe();
    mlp2rtl::interrupt::install();
    let args = cli::Cli::parse();
    if let Err(e) = cli::run(args) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
