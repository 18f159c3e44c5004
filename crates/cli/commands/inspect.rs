//! `ridesim inspect FILE.mcap`: prints the channels, message counts, time range, metadata and
//! attachments of an MCAP file and the result of its checks (a small `mcap doctor`: magic, CRCs,
//! indexes, statistics, schemas, log times, message timestamps, finite values, the `/tf` frame
//! tree). The checking is [`ridesim_record::check_file`]; this module only renders its
//! [`FileCheck`]. Exit code 0 if every check passes, 2 otherwise. `-` reads the file from
//! standard input (a pipe: held in memory, at most [`FileCheck::MAX_STREAM_BYTES`]).

use anyhow::{Result, anyhow, bail};
use clap::{Args, ValueEnum};
use ridesim_record::{CHECKS, FileCheck, check_file};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `ridesim inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The MCAP file (e.g. written by `ridesim drive --mcap`), or `-` for standard input (a pipe
    /// is read into memory, at most 1 GiB).
    pub file: PathBuf,
    /// Also list every key of the metadata records (the JSON always holds them).
    #[arg(long)]
    pub metadata: bool,
    /// Output format on stdout.
    #[arg(long, value_enum, default_value_t = InspectFormat::Table)]
    pub format: InspectFormat,
}

/// Output format of `ridesim inspect`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum InspectFormat {
    /// The readable report.
    Table,
    /// One JSON object: `file`, `ok`, `checks` (what was checked) and every field of the
    /// check (`size_bytes`, `channels`, `metadata`, `errors`, `warnings`, ...).
    Json,
}

/// The JSON report of `ridesim inspect --format json`.
fn json(path: &Path, c: &FileCheck) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(c)?;
    if let Some(o) = v.as_object_mut() {
        o.insert("file".into(), path.display().to_string().into());
        o.insert("ok".into(), c.is_ok().into());
        o.insert("checks".into(), CHECKS.to_vec().into());
    }
    Ok(v)
}

fn fmt_s(ns: u64) -> String {
    format!("{}.{:09} s", ns / 1_000_000_000, ns % 1_000_000_000)
}

/// The report printed by `ridesim inspect`.
fn render(path: &Path, c: &FileCheck, all_metadata: bool) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "file: {} ({} bytes)", path.display(), c.size_bytes);
    if let Some(h) = &c.header {
        let _ = writeln!(
            out,
            "header: profile {:?}, library {:?}",
            h.profile, h.library
        );
    }
    let compressions: Vec<&str> = c.compressions.iter().map(String::as_str).collect();
    let _ = writeln!(
        out,
        "messages: {} in {} chunks ({}), {} message index records",
        c.message_count,
        c.chunk_count,
        compressions.join(", "),
        c.message_index_records
    );
    if let Some(r) = c.time_range {
        let _ = writeln!(
            out,
            "time range: {} .. {} (duration {})",
            fmt_s(r.start_ns),
            fmt_s(r.end_ns),
            fmt_s(r.duration_ns())
        );
    }
    let _ = writeln!(out, "channels:");
    // The schema column as wide as its longest name (at least 26, the table of earlier files).
    let width = c
        .channels
        .iter()
        .filter_map(|ch| ch.schema_name.as_deref().map(str::len))
        .fold(26, usize::max);
    let _ = writeln!(
        out,
        "  {:>3}  {:<12} {:<width$} {:<6} {:>9} {:>10}",
        "id", "topic", "schema", "enc", "messages", "rate"
    );
    for ch in &c.channels {
        let rate = ch.rate_hz().map_or("-".into(), |hz| format!("{hz:.1} Hz"));
        let _ = writeln!(
            out,
            "  {:>3}  {:<12} {:<width$} {:<6} {:>9} {:>10}",
            ch.id,
            ch.topic,
            ch.schema_name.as_deref().unwrap_or("(none)"),
            ch.message_encoding,
            ch.message_count,
            rate
        );
    }
    let _ = writeln!(out, "metadata:");
    for m in &c.metadata {
        let _ = writeln!(out, "  {} ({} keys)", m.name, m.metadata.len());
        if all_metadata {
            for (k, v) in &m.metadata {
                let _ = writeln!(out, "    {k} = {v}");
            }
        }
    }
    let _ = writeln!(out, "attachments:");
    for a in &c.attachments {
        let _ = writeln!(
            out,
            "  {} ({}, {} bytes)",
            a.name, a.media_type, a.size_bytes
        );
    }
    if !c.frames.is_empty() {
        let edges: Vec<String> = c
            .frames
            .iter()
            .map(|e| format!("{}->{}", e.parent, e.child))
            .collect();
        let _ = writeln!(out, "frames: {}", edges.join(", "));
    }
    let _ = writeln!(out, "checks:");
    for check in CHECKS {
        let _ = writeln!(out, "  - {check}");
    }
    for w in &c.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    for e in &c.errors {
        let _ = writeln!(out, "error: {e}");
    }
    let _ = writeln!(
        out,
        "result: {} ({} errors, {} warnings)",
        if c.is_ok() { "OK" } else { "FAILED" },
        c.errors.len(),
        c.warnings.len()
    );
    out
}

/// Runs the command.
pub fn run(args: InspectArgs) -> Result<()> {
    let path = &args.file;
    // One line: the error's message already includes its cause (`{:#}` would repeat it).
    let check = if path.as_os_str() == "-" {
        FileCheck::check_stream(std::io::stdin().lock())
            .map_err(|e| anyhow!("cannot read MCAP data from standard input: {e}"))?
    } else {
        check_file(path).map_err(|e| anyhow!("{e}"))?
    };
    match args.format {
        InspectFormat::Table => crate::out::print(render(path, &check, args.metadata))?,
        InspectFormat::Json => crate::out::print_data(
            format!("{}\n", serde_json::to_string_pretty(&json(path, &check)?)?).as_bytes(),
        )?,
    }
    if !check.is_ok() {
        bail!(
            "{}: {} check(s) failed, first: {}",
            path.display(),
            check.errors.len(),
            check.errors[0]
        );
    }
    Ok(())
}
