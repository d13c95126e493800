//! `trusurf`: the command line. Thin: it parses arguments, calls the
//! libraries and prints what they return.

/// Prints a line on stdout; a closed pipe (`trusurf info M | head`) ends
/// the program quietly instead of panicking.
macro_rules! out {
    ($($t:tt)*) => {
        $crate::print_line(format_args!($($t)*))
    };
}

mod allocator;
mod commands;
mod files;
mod slicing;

/// Writes one line to stdout (see [`out!`]).
pub(crate) fn print_line(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = writeln!(o, "{args}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("trusurf: error: cannot write to stdout: {e}");
        std::process::exit(1);
    }
}

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    allocator::keep_the_heap();
    let cli = commands::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trusurf: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
