//! `ridesim`: the command-line interface. A thin layer that parses arguments (clap), calls the
//! `ridesim-sim` library and renders its results (tables on stdout, files). Every error is
//! printed as one line on stderr with exit code 2; an interrupted run (Ctrl-C) exits with 130.

mod commands;
mod progress;

use clap::{Parser, Subcommand};
use ridesim_sim::{CancelToken, SimError};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU32, Ordering};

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
    Drive(Box<commands::drive::DriveArgs>),
    /// Compare tire sets across road classes, speeds and road realisations (the main job).
    Compare(commands::compare::CompareArgs),
    /// Highest safe speed per tire set and road class (lift-off probability below a threshold).
    Envelope(commands::envelope::EnvelopeArgs),
    /// Print and check an MCAP file written by `ridesim drive --mcap`.
    Inspect(commands::inspect::InspectArgs),
    /// Print a built-in preset (vehicle, tires, scenarios) as JSON, to copy and edit.
    Preset(commands::preset::PresetArgs),
}

/// The run was interrupted (its message is already printed): exit code 130.
#[derive(Debug)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted")
    }
}

impl std::error::Error for Interrupted {}

fn run(cli: Cli, cancel: &CancelToken) -> anyhow::Result<()> {
    match cli.command {
        Command::Modes(a) => commands::modes::run(a),
        Command::Road(a) => commands::road::run(a),
        Command::Drive(a) => commands::drive::run(*a, cancel),
        Command::Compare(a) => commands::compare::run(a, cancel),
        Command::Envelope(a) => commands::envelope::run(a, cancel),
        Command::Inspect(a) => commands::inspect::run(a),
        Command::Preset(a) => commands::preset::run(a),
    }
}

/// Ctrl-C: the first press cancels the work (drives stop and finish their files, studies stop
/// and remove their unfinished report); the second removes every temporary file and exits 130.
fn install_ctrlc(cancel: &CancelToken) {
    static PRESSES: AtomicU32 = AtomicU32::new(0);
    let token = cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if PRESSES.fetch_add(1, Ordering::SeqCst) == 0 {
            token.cancel();
            eprintln!(
                "\nridesim: interrupted, finishing what was simulated (Ctrl-C again to abort)"
            );
        } else {
            token.remove_temporaries();
            eprintln!("\nridesim: aborted; no output written");
            std::process::exit(130);
        }
    });
}

/// `text` with every whole-word occurrence of `word` replaced by `with`.
fn replace_word(text: &str, word: &str, with: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    while let Some(i) = rest.find(word) {
        let before = rest[..i].chars().next_back();
        let after = rest[i + word.len()..].chars().next();
        out.push_str(&rest[..i]);
        if before.is_some_and(is_word) || after.is_some_and(is_word) {
            out.push_str(word);
        } else {
            out.push_str(with);
        }
        rest = &rest[i + word.len()..];
    }
    out.push_str(rest);
    out
}

/// The one-line message of an error; the library's option names (`dt_s`) become the flags
/// that set them (`--dt-s`).
fn message(err: &anyhow::Error) -> String {
    // The chain joined by ": ", skipping a cause whose text the message already holds (a
    // library error that prints its source would otherwise show it twice).
    let mut msg = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if !msg.contains(&text) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&text);
        }
    }
    let mut msg = msg.replace('\n', " ");
    for cause in err.chain() {
        if let Some(SimError::Invalid { option, .. }) = cause.downcast_ref::<SimError>() {
            let flag = format!("--{}", option.replace('_', "-"));
            msg = replace_word(&msg, option, &flag);
        }
    }
    msg
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let cancel = CancelToken::new();
    install_ctrlc(&cancel);
    match run(cli, &cancel) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) if err.downcast_ref::<Interrupted>().is_some() => ExitCode::from(130),
        Err(err) => {
            eprintln!("ridesim: error: {}", message(&err));
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn option_names_become_flags_as_whole_words() {
        let e = anyhow::Error::new(SimError::invalid(
            "dt_s",
            "= 0.5 s advances 10 m, more than dx_m = 0.05 m: use dt_s <= 0.0025 s",
        ));
        assert_eq!(
            message(&e),
            "--dt-s = 0.5 s advances 10 m, more than dx_m = 0.05 m: use --dt-s <= 0.0025 s"
        );
        assert_eq!(replace_word("dt_sx dt_s", "dt_s", "X"), "dt_sx X");
    }
}
