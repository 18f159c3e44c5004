//! `ridesim compare`: the main job. Builds the study (tire sets × roads × speeds × seeds) from
//! the flags, runs it with the library (common random numbers, parallel, progress bar) and has
//! the library write the report folder atomically (built beside the target, swapped in at the
//! end; only an empty folder or an earlier ridesim report is ever replaced).

use super::common::{SimOptions, parse_seed, refuse_duplicate_speeds, refuse_duplicates};
use crate::Interrupted;
use crate::progress::Progress;
use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use ridesim_road::Iso8608Class;
use ridesim_sim::output::{AtomicFile, StagedDir};
use ridesim_sim::report::{ReportOptions, shell_join, write_report_with};
use ridesim_sim::shard::{parse_shard, shard_from_env, with_option};
use ridesim_sim::{
    CancelToken, RoadSource, SimError, Study, StudyOptions, StudyRoad, select_models,
};
use std::path::PathBuf;

/// Arguments of `ridesim compare`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct CompareArgs {
    /// `merge`: the report of a sweep from its shard files.
    #[command(subcommand)]
    pub action: Option<CompareAction>,
    /// Paper scenarios to compare (default all 12).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub scenarios: Vec<i64>,
    /// Extra custom tire sets FRONT,REAR (repeatable; built-in names or tire JSON files).
    #[arg(long)]
    pub tires: Vec<String>,
    /// Vehicle JSON file (default: the paper's vehicle).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// ISO 8608 classes (default A,B,C,D,E).
    #[arg(long, value_delimiter = ',')]
    pub classes: Vec<String>,
    /// Road files to use instead of (or besides, with --classes) the class presets: generator
    /// specs (.json) or profiles (.csv, .crg; driven once, whatever the seeds).
    #[arg(long)]
    pub road: Vec<PathBuf>,
    /// Speeds, km/h (default 50,80,110).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub speeds_kmh: Vec<f64>,
    /// Road realisation seeds (default 1,2,3); they replace the seed of road files too.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub seeds: Vec<String>,
    /// Drive length per run on the class roads, m.
    #[arg(long, default_value_t = 2000.0, allow_negative_numbers = true)]
    pub length_m: f64,
    /// Model forms to run side by side on the same roads: built-in ladder rungs (paper,
    /// paper-no-tire-damping, realistic-damping, footprint, realistic; see `ridesim preset
    /// models`) or rung JSON files [default: all five built in].
    #[arg(long, value_delimiter = ',')]
    pub models: Vec<String>,
    /// Solver options (`--no-tire-damping` turns the tire damping off in every model form).
    #[command(flatten)]
    pub sim: SimOptions,
    /// Output folder [default: ridesim-report]; with --shard the shard file [default:
    /// ridesim-shard-K-of-N.json].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing report in the output folder (with --shard: an existing shard file).
    #[arg(long)]
    pub force: bool,
    /// Run only shard K of N (0-based, 0 ≤ K < N) of the sweep and write a shard file for
    /// `ridesim compare merge`; `auto`: K and N from SLURM_ARRAY_TASK_ID and
    /// SLURM_ARRAY_TASK_COUNT (Slurm job array), else JOB_COMPLETION_INDEX and
    /// RIDESIM_SHARD_COUNT (Kubernetes Indexed Job).
    #[arg(long, value_name = "K/N|auto")]
    pub shard: Option<String>,
    /// Run on one thread (results are identical; for checking and profiling).
    #[arg(long)]
    pub serial: bool,
    /// Also record one MCAP file per run into `OUT/mcap/` (large: use with small sweeps).
    #[arg(long)]
    pub mcap: bool,
}

/// Subcommands of `ridesim compare`.
#[derive(Subcommand, Debug)]
pub enum CompareAction {
    /// Merge the shard files of a sweep (from `ridesim compare ... --shard K/N`) into the report
    /// a single `ridesim compare` of the whole sweep writes (no simulation).
    Merge(MergeArgs),
}

/// Arguments of `ridesim compare merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard files, in any order, or folders holding them (their *.json files).
    #[arg(required = true, value_name = "SHARD")]
    pub shards: Vec<PathBuf>,
    /// Output folder of the report.
    #[arg(long, required = true)]
    pub out: PathBuf,
    /// Replace an existing report in the output folder.
    #[arg(long)]
    pub force: bool,
}

/// The study the flags describe.
pub fn study(args: &CompareArgs) -> Result<Study> {
    let cases =
        super::envelope::cases_from_flags(&args.scenarios, &args.tires, args.vehicle.as_deref())?;
    let mut roads = Vec::new();
    let classes: Vec<String> = if args.classes.is_empty() && args.road.is_empty() {
        ["A", "B", "C", "D", "E"].map(String::from).to_vec()
    } else {
        args.classes.clone()
    };
    for c in &classes {
        let class = c
            .trim()
            .parse::<Iso8608Class>()
            .map_err(|e| anyhow::anyhow!("--classes: {e}"))?;
        if roads
            .iter()
            .any(|r: &StudyRoad| r.label == StudyRoad::class(class).label)
        {
            bail!(
                "--classes: class {} is given twice (each item may appear once)",
                class.letter()
            );
        }
        roads.push(StudyRoad::class(class));
    }
    for p in &args.road {
        let source = RoadSource::from_file(p, None)?;
        let stem = p
            .file_stem()
            .map_or("road".into(), |s| s.to_string_lossy().into_owned());
        // Labels key the aggregates: keep them unique (two files may share a name).
        let mut label = stem.clone();
        let mut k = 2;
        while roads.iter().any(|r: &StudyRoad| r.label == label) {
            label = format!("{stem}-{k}");
            k += 1;
        }
        roads.push(StudyRoad { label, source });
    }
    let seeds = if args.seeds.is_empty() {
        vec![1, 2, 3]
    } else {
        let parse = |s: &String| parse_seed("--seeds: seed", s);
        let seeds: Vec<u64> = args.seeds.iter().map(parse).collect::<Result<_>>()?;
        refuse_duplicates("--seeds", &seeds, |s| *s, |s| format!("seed {s}"))?;
        seeds
    };
    refuse_duplicate_speeds("--speeds-kmh", &args.speeds_kmh)?;
    let mut models = select_models(&args.models)?;
    refuse_duplicates(
        "--models",
        &models,
        |m| m.name.clone(),
        |m| format!("model {}", m.name),
    )?;
    if args.sim.no_tire_damping {
        for m in &mut models {
            m.tire_damping = false;
        }
    }
    let study = Study {
        models,
        cases,
        roads,
        speeds_kmh: if args.speeds_kmh.is_empty() {
            vec![50.0, 80.0, 110.0]
        } else {
            args.speeds_kmh.clone()
        },
        seeds,
        length_m: args.length_m,
        settings: args.sim.settings(),
    };
    if args.shard.is_some() {
        study.check_sweep()?;
    } else {
        study.check()?;
    }
    Ok(study)
}

/// Refuses an output path that is one of the sweep's input files (vehicle, tires, roads,
/// models), before any work.
fn check_output_against_inputs(args: &CompareArgs, out: &std::path::Path) -> Result<()> {
    let inputs = super::common::input_files(
        args.vehicle.as_deref(),
        &args.tires,
        &args.road,
        &args.models,
    );
    super::common::check_outputs(&[out], &inputs)
}

/// The report is not written: the run was interrupted.
fn interrupted(staged: StagedDir) -> anyhow::Error {
    drop(staged);
    crate::out::eprint("ridesim: compare interrupted; no report written");
    Interrupted.into()
}

/// Runs the command.
pub fn run(args: CompareArgs, cancel: &CancelToken) -> Result<()> {
    if let Some(CompareAction::Merge(m)) = &args.action {
        return merge(m, cancel);
    }
    if let Some(shard) = &args.shard {
        return run_shard(&args, shard, cancel);
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("ridesim-report"));
    if crate::out::is_stdout(&out) {
        bail!(
            "--out -: the report is a folder (report.md, summary.json, plots), not a stream; give a folder name (name it ./- to mean a folder called -)"
        );
    }
    let study = study(&args)?;
    check_output_against_inputs(&args, &out)?;
    let staged = StagedDir::create(&out, args.force, Some(cancel))?;
    let mcap_dir = staged.path().join("mcap");
    if args.mcap {
        std::fs::create_dir_all(&mcap_dir)?;
    }
    let bar = Progress::runs(study.run_count() as u64);
    let on_run = |_: usize, _: usize| bar.inc(1);
    let result = study.run(&StudyOptions {
        serial: args.serial,
        record_dir: args.mcap.then_some(mcap_dir.as_path()),
        cancel: Some(cancel),
        on_run: Some(&on_run),
    });
    bar.finish_and_clear();
    let sweep = match result {
        Err(SimError::Cancelled) => return Err(interrupted(staged)),
        r => r?,
    };
    let envelope = match study.envelope(Some(cancel)) {
        Err(SimError::Cancelled) => return Err(interrupted(staged)),
        r => r?,
    };
    let report = ReportOptions {
        command_line: Some(shell_join(
            std::env::args_os().map(|a| a.to_string_lossy().into_owned()),
        )),
        merged_shards: None,
    };
    write_report_with(staged.path(), &study, &sweep, envelope.as_ref(), &report)?;
    if cancel.is_cancelled() {
        return Err(interrupted(staged));
    }
    let out = staged.target().to_path_buf();
    staged.install()?;
    if sweep.runs.is_empty() {
        bail!("the study had no runs");
    }
    crate::out::status(format!(
        "ridesim: {} runs in {:.1} s on {} thread(s); report in {}",
        sweep.runs.len(),
        sweep.elapsed_s,
        sweep.threads,
        out.display()
    ));
    Ok(())
}

/// `ridesim compare ... --shard K/N|auto`: one shard of the sweep into one shard file.
fn run_shard(args: &CompareArgs, shard: &str, cancel: &CancelToken) -> Result<()> {
    let (k, n) = if shard == "auto" {
        shard_from_env(|name| std::env::var(name).ok())?
    } else {
        parse_shard(shard)?
    };
    if args.mcap {
        bail!(
            "--mcap with --shard: a shard writes one shard file, not recordings; record the runs you need with `ridesim compare --mcap` on a small sweep or `ridesim drive --mcap`"
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("ridesim-shard-{k}-of-{n}.json")));
    if crate::out::is_stdout(&out) {
        bail!(
            "--out - with --shard: a shard is written to a file that merge reads; give a file name"
        );
    }
    let study = study(args)?;
    check_output_against_inputs(args, &out)?;
    // Refused before any work if it exists (without --force) or cannot be written.
    let mut file = AtomicFile::create(&out, args.force, Some(cancel))?;
    let plan = study.shard_plan(n)?;
    let bar = Progress::runs(plan.runs[k].len() as u64);
    let on_run = |_: usize, _: usize| bar.inc(1);
    let argv: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let result = ridesim_sim::shard::run_shard(
        &study,
        &plan,
        k,
        &argv,
        &StudyOptions {
            serial: args.serial,
            record_dir: None,
            cancel: Some(cancel),
            on_run: Some(&on_run),
        },
    );
    bar.finish_and_clear();
    let shard_file = match result {
        Err(SimError::Cancelled) => {
            drop(file);
            crate::out::eprint("ridesim: compare interrupted; no shard file written");
            return Err(Interrupted.into());
        }
        r => r?,
    };
    std::io::Write::write_all(&mut file, &shard_file.to_json()?)
        .map_err(|e| anyhow::anyhow!("cannot write output file {}: {e}", out.display()))?;
    file.commit()?;
    crate::out::status(format!(
        "ridesim: shard {k} of {n}: {} of {} runs and {} of {} envelope cells in {:.1} s on {} thread(s); shard file {}",
        shard_file.runs.len(),
        shard_file.total_runs,
        shard_file.envelope_cells.len(),
        shard_file.total_cells,
        shard_file.elapsed_s + shard_file.envelope_elapsed_s,
        shard_file.threads,
        out.display()
    ));
    Ok(())
}

/// `ridesim compare merge SHARD... --out DIR`: the report of the whole sweep from its shards.
fn merge(args: &MergeArgs, cancel: &CancelToken) -> Result<()> {
    if crate::out::is_stdout(&args.out) {
        bail!(
            "--out -: the report is a folder (report.md, summary.json, plots), not a stream; give a folder name (name it ./- to mean a folder called -)"
        );
    }
    ridesim_sim::output::ensure_not_input(&args.out, &args.shards)?;
    ridesim_sim::output::check_replaceable(&args.out, args.force)?;
    let paths: Vec<&std::path::Path> = args.shards.iter().map(PathBuf::as_path).collect();
    let merged = ridesim_sim::shard::merge_files(&paths)?;
    let staged = StagedDir::create(&args.out, args.force, Some(cancel))?;
    let command = with_option(&merged.args, "--out", &args.out.to_string_lossy());
    let report = ReportOptions {
        command_line: Some(shell_join(&command)),
        merged_shards: Some(merged.shard_count),
    };
    write_report_with(
        staged.path(),
        &merged.study,
        &merged.result,
        merged.envelope.as_ref(),
        &report,
    )?;
    if cancel.is_cancelled() {
        return Err(interrupted(staged));
    }
    let out = staged.target().to_path_buf();
    staged.install()?;
    crate::out::status(format!(
        "ridesim: merged {} shard(s) of {}: {} runs; report in {}",
        args.shards.len(),
        merged.shard_count,
        merged.result.runs.len(),
        out.display()
    ));
    Ok(())
}
