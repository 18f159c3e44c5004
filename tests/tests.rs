//! ridesim's one integration-test binary. Each module groups one area; CLI tests run the real
//! binary through `CARGO_BIN_EXE_ridesim`.

// Helpers: run the binary, temporary folders.
mod util;
// Validation of the 7-DOF model against closed forms and published numbers (`val_*`).
mod model_validation;
// `ridesim modes` end to end.
mod cli_modes;
// `ridesim drive`: contract, time vs frequency domain, lift-off, convergence.
mod cli_drive;
// `ridesim compare`: report, consistency with drive, CRN, serial = parallel.
mod cli_compare;
// ridesim-road end to end: four wheel inputs on generated roads, the shipped roads/ files.
mod road;
// `ridesim road generate` / `ridesim road analyze` end to end.
mod cli_road;
// `ridesim drive --mcap` and `ridesim inspect` end to end (MCAP recorder).
mod cli_mcap;
// `ridesim drive --live`: a WebSocket client subscribes and decodes the drive.
mod cli_live;
// Drives over any road: road files at every speed, CSV/OpenCRG profiles, time series.
mod cli_any_road;
// Road events: shipped event roads, generate/analyze/drive, event metrics (issue 11).
mod cli_events;
// `drive --psd` and `modes --frf`: spectra and transfer functions (issue 14).
mod cli_spectra;
// Nonlinear suspension end to end: bump stops over a pothole and on class D (issue 11).
mod cli_suspension;
// `ridesim compare --shard K/N` and `compare merge`: shards merge into the single report (issue 13).
mod cli_shard;
// `ridesim envelope`: safe speeds per tire set and road class, their threshold property.
mod cli_envelope;
// The model ladder: footprint, realistic damping, CRN across rungs, robustness report.
mod ladder;
// Hostile road files and flags end to end: exit 2, one line, nothing written (issue 12).
mod hostile_road;
// `ridesim inspect` on hostile input: truncated, junk, huge lengths, sparse files, pipes.
mod hostile_mcap;
// Hostile input: bad numbers, duplicates, unsafe outputs, signals, closed stdout (issue 12).
mod hostile_cli;
// Seeded mutation fuzz of vehicle, tire and model-rung JSON (no panic, physical results).
mod json_mutations;
// Command-line conventions: --quiet, --threads, `-` for stdout, --format json, completions,
// man pages, exit codes (issue 14).
mod cli_conventions;
// Hostile input, round two, for outputs: locks, shard results, report.md escaping (issue 27).
mod hostile_outputs;
