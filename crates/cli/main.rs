//! `ridesim`: the command-line interface. A thin layer that parses arguments (clap), loads
//! inputs, calls the library crates and writes results. Every error is printed as one line on
//! stderr and exits with code 2; results go to stdout or files.

mod commands;
mod inputs;
mod io;
mod plot;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Time-domain road-excitation simulator for vehicle ride and road holding.
#[derive(Parser, Debug)]
#[command(name = "ridesim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Natural frequencies, damping and mode shapes of the 7-DOF model (the paper's analysis).
    Modes(commands::modes::ModesArgs),
    /// Generate and analyse ISO 8608 road profiles.
    Road(commands::road::RoadArgs),
    /// Drive one car over one road and report wheel loads, travel and comfort.
    Drive(commands::drive::DriveArgs),
    /// Compare tire sets across road classes, speeds and road realisations (the main job).
    Compare(commands::compare::CompareArgs),
    /// Print and check an MCAP file written by `ridesim drive --mcap`.
    Inspect(commands::inspect::InspectArgs),
    /// Print a built-in preset (vehicle, tires, scenarios) as JSON, to copy and edit.
    Preset(commands::preset::PresetArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Modes(a) => commands::modes::run(a),
        Command::Road(a) => commands::road::run(a),
        Command::Drive(a) => commands::drive::run(a),
        Command::Compare(a) => commands::compare::run(a),
        Command::Inspect(a) => commands::inspect::run(a),
        Command::Preset(a) => commands::preset::run(a),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // One line: anyhow's `{:#}` joins the context chain with ": ".
            let msg = format!("{err:#}").replace('\n', " ");
            eprintln!("ridesim: error: {msg}");
            ExitCode::from(2)
        }
    }
}
