//! `trusurf`: the command line. Thin: it parses arguments, calls the
//! libraries and prints what they return.

mod commands;
mod files;
mod slicing;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = commands::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trusurf: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
