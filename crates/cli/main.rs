//! `ridesim`: the command-line interface. A thin layer that parses arguments (clap), calls the
//! `ridesim-sim` library and renders its results (tables on stdout through [`out`], files).
//!
//! Exit codes (docs/reliability.md): 0 success; 1 a runtime failure of the environment (disk
//! full, file too large, I/O error, stdout full); 2 bad input (every error is one line on
//! stderr, clap's included); 128 + n after signal n (130 for SIGINT, 143 SIGTERM, 129 SIGHUP);
//! 141 when stdout's reader has gone (broken pipe, quietly).

mod commands;
mod out;
mod progress;

use clap::{Parser, Subcommand};
use ridesim_sim::{CancelToken, SimError};
use std::process::ExitCode;
use std::sync::atomic::{AtomicI32, AtomicU32, Ordering};

/// Time-domain road-excitation simulator for vehicle ride and road holding.
///
/// Conventions (docs/cli.md): data on stdout, status and errors on stderr; `-` as an output
/// file is stdout; exit 0 success, 1 runtime failure, 2 bad input, 130 interrupted (Ctrl-C).
#[derive(Parser, Debug)]
#[command(name = "ridesim", version, about)]
struct Cli {
    /// No progress bars and no status lines on stderr (errors are still printed).
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Worker threads of the parallel pool (compare, envelope): 0 or absent = all cores (or
    /// RAYON_NUM_THREADS).
    #[arg(
        long,
        global = true,
        value_name = "N",
        value_parser = parse_threads,
        allow_negative_numbers = true
    )]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

/// The most worker threads `--threads` accepts.
const MAX_THREADS: usize = 1024;

/// Parses `--threads N`: a whole number 0..=[`MAX_THREADS`].
fn parse_threads(text: &str) -> Result<usize, String> {
    let n: usize = text.trim().parse().map_err(|_| {
        format!("expected a whole number of threads 0..={MAX_THREADS} (0 = all cores)")
    })?;
    if n > MAX_THREADS {
        return Err(format!(
            "at most {MAX_THREADS} threads (0 = all cores), got {n} threads"
        ));
    }
    Ok(n)
}

/// Sizes the global rayon pool that studies and envelopes run on: `n` threads, or rayon's
/// default (all cores, or `RAYON_NUM_THREADS`) for 0 or absent.
fn set_threads(n: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = n.filter(|&n| n > 0) {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| anyhow::anyhow!("cannot start {n} worker threads (--threads): {e}"))?;
    }
    Ok(())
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
    /// Print a shell completion script (bash, zsh, fish, powershell, elvish) to stdout.
    Completions(commands::docs::CompletionsArgs),
    /// Print the man page (roff) to stdout, or write one page per command into a folder.
    Man(commands::docs::ManArgs),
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
        Command::Completions(a) => commands::docs::completions(a),
        Command::Man(a) => commands::docs::man(a),
    }
}

impl Command {
    /// Whether the command watches the cancel token (stops and finishes or removes its outputs
    /// on the first signal); the others are aborted at once.
    fn cancellable(&self) -> bool {
        matches!(
            self,
            Command::Drive(_) | Command::Compare(_) | Command::Envelope(_)
        )
    }
}

/// The first signal received (0: none).
static FIRST_SIGNAL: AtomicI32 = AtomicI32::new(0);

fn signal_name(sig: i32) -> &'static str {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    match sig {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        SIGHUP => "SIGHUP",
        _ => "signal",
    }
}

/// The exit code after signal `sig`: 128 + its number (130 for SIGINT).
fn signal_exit_code(sig: i32) -> u8 {
    u8::try_from(128 + sig).unwrap_or(130)
}

/// Signals, in one place. SIGINT, SIGTERM and SIGHUP: the first cancels the work of a
/// cancellable command (drives stop and finish their files with what was simulated, studies
/// stop and remove their unfinished report) and aborts any other; a second removes every
/// registered temporary file and folder ([`ridesim_sim::remove_all_temporaries`]) and exits at
/// once. Exit code 128 + the first signal's number. SIGXFSZ (the file size limit): caught so
/// that the write fails with EFBIG, an ordinary write error (the output is not written, exit 1),
/// instead of killing the process and leaving its temporary file. SIGPIPE stays ignored (Rust's
/// default): a closed stdout is the EPIPE error that [`out`] handles.
fn install_signals(cancel: &CancelToken, cancellable: bool) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
    let _ = signal_hook::flag::register(SIGXFSZ, std::sync::Arc::default());
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    static RECEIVED: AtomicU32 = AtomicU32::new(0);
    let token = cancel.clone();
    std::thread::spawn(move || {
        for sig in signals.forever() {
            let n = RECEIVED.fetch_add(1, Ordering::SeqCst);
            if n == 0 {
                FIRST_SIGNAL.store(sig, Ordering::SeqCst);
            }
            let first = FIRST_SIGNAL.load(Ordering::SeqCst);
            if n == 0 && cancellable {
                token.cancel();
                out::eprint(format!(
                    "\nridesim: interrupted ({}), finishing what was simulated (send it again to abort)",
                    signal_name(sig)
                ));
            } else {
                let removed = ridesim_sim::remove_all_temporaries();
                out::eprint(format!(
                    "\nridesim: aborted ({}); {removed} unfinished temporary file(s) removed",
                    signal_name(sig)
                ));
                std::process::exit(i32::from(signal_exit_code(first)));
            }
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
    let mut msg = ridesim_sim::output::one_line(&msg);
    // The library's refusal to replace an output is front-end neutral: say how to ask here.
    if err.chain().any(|c| {
        c.downcast_ref::<SimError>()
            .is_some_and(SimError::refuses_replacing)
            || matches!(
                c.downcast_ref::<ridesim_record::RecordError>(),
                Some(ridesim_record::RecordError::Exists { .. })
            )
    }) {
        msg.push_str(" (use --force to replace it)");
    }
    for cause in err.chain() {
        if let Some(SimError::Invalid { option, .. }) = cause.downcast_ref::<SimError>() {
            let flag = format!("--{}", option.replace('_', "-"));
            msg = replace_word(&msg, option, &flag);
        }
    }
    msg
}

/// Whether an I/O error is a failure of the environment (exit 1) rather than bad input: the
/// system refused or failed the operation (permission denied, read-only file system, disk full,
/// file too large, quota, EIO). A missing input file or folder stays bad input (exit 2), as do
/// ridesim's own refusals of an output path (a folder, a device, an existing file without
/// `--force`). An error wrapping another (a compression stream's) is looked into.
fn is_runtime_failure(e: &std::io::Error) -> bool {
    use std::io::ErrorKind as K;
    matches!(
        e.kind(),
        K::StorageFull
            | K::FileTooLarge
            | K::QuotaExceeded
            | K::WriteZero
            | K::PermissionDenied
            | K::ReadOnlyFilesystem
    ) || e.raw_os_error() == Some(5)
        || e.get_ref()
            .and_then(|inner| inner.downcast_ref::<std::io::Error>())
            .is_some_and(is_runtime_failure)
}

/// Whether the error is stdout's reader going away while data streamed to it (`--timeseries -`
/// into `head`): an I/O error of kind broken pipe anywhere in the chain.
fn broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
            || matches!(c.downcast_ref::<SimError>(),
                Some(SimError::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The exit code of an error: 1 for a runtime failure (disk full, file too large, I/O error)
/// anywhere in its chain, 2 otherwise (bad input).
fn exit_code(err: &anyhow::Error) -> u8 {
    fn walk(mut e: Option<&(dyn std::error::Error + 'static)>) -> bool {
        while let Some(c) = e {
            if c.downcast_ref::<std::io::Error>()
                .is_some_and(is_runtime_failure)
            {
                return true;
            }
            // The MCAP writer's error is not a `source` of RecordError::Mcap: look inside.
            if let Some(ridesim_record::RecordError::Mcap(m)) =
                c.downcast_ref::<ridesim_record::RecordError>()
                && walk(Some(m))
            {
                return true;
            }
            if let Some(SimError::Record(ridesim_record::RecordError::Mcap(m))) =
                c.downcast_ref::<SimError>()
                && walk(Some(m))
            {
                return true;
            }
            e = c.source();
        }
        false
    }
    if err.chain().any(|c| walk(Some(c))) {
        1
    } else {
        2
    }
}

/// The program name and subcommand of a clap usage line (`ridesim drive`).
fn usage_command(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue};
    if let Some(ContextValue::StyledStr(u)) = e.get(ContextKind::Usage) {
        let u = u.to_string();
        let words: Vec<&str> = u
            .trim_start_matches("Usage:")
            .split_whitespace()
            .take_while(|w| !w.starts_with(['[', '<', '-']))
            .collect();
        if !words.is_empty() {
            return words.join(" ");
        }
    }
    "ridesim".into()
}

/// clap's error as one line on stderr, exit 2; `--help` and `--version` print as usual, exit 0.
fn clap_exit(e: &clap::Error) -> ExitCode {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand | ErrorKind::MissingSubcommand => {
            out::eprint(format!(
                "ridesim: error: a subcommand is required (see `{} --help`)",
                usage_command(e)
            ));
            return ExitCode::from(2);
        }
        _ => {}
    }
    // The error's first paragraph on one line (clap lists missing arguments below it).
    let text = e.render().to_string();
    let first: Vec<&str> = text
        .lines()
        .map(str::trim)
        .skip_while(|l| l.is_empty())
        .take_while(|l| !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("tip:"))
        .collect();
    let first = if first.is_empty() {
        "invalid arguments".to_string()
    } else {
        first.join(" ")
    };
    let mut line = format!(
        "ridesim: error: {}",
        first.strip_prefix("error: ").unwrap_or(&first)
    );
    if let Some(ContextValue::String(s)) = e.get(ContextKind::SuggestedArg) {
        line.push_str(&format!(" (did you mean `{s}`?)"));
    }
    line.push_str(&format!(" (see `{} --help`)", usage_command(e)));
    out::eprint(line);
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_exit(&e),
    };
    out::set_quiet(cli.quiet);
    let cancel = CancelToken::new();
    install_signals(&cancel, cli.command.cancellable());
    let result = set_threads(cli.threads).and_then(|()| run(cli, &cancel));
    let signal = FIRST_SIGNAL.load(Ordering::SeqCst);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) if err.downcast_ref::<Interrupted>().is_some() => {
            ExitCode::from(signal_exit_code(if signal == 0 { 2 } else { signal }))
        }
        Err(err) if err.downcast_ref::<out::StdoutClosed>().is_some() || broken_pipe(&err) => {
            ExitCode::from(141)
        }
        Err(err) => {
            out::eprint(format!("ridesim: error: {}", message(&err)));
            ExitCode::from(exit_code(&err))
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
        let huge = anyhow::Error::new(SimError::invalid(
            "speed_kmh",
            format!("must be <= 1000 km/h, got {} km/h", 1e308),
        ));
        assert_eq!(
            message(&huge),
            "--speed-kmh must be <= 1000 km/h, got 1e308 km/h"
        );
    }

    #[test]
    fn a_refused_replacement_names_force() {
        let e = anyhow::Error::new(SimError::Exists("output file a.csv already exists".into()))
            .context("writing the table");
        assert_eq!(
            message(&e),
            "writing the table: output file a.csv already exists (use --force to replace it)"
        );
        let e = anyhow::Error::new(SimError::from(ridesim_record::RecordError::Exists {
            path: "d.mcap".into(),
        }));
        assert_eq!(
            message(&e),
            "MCAP file d.mcap already exists (use --force to replace it)"
        );
    }
}
