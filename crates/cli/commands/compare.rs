//! `ridesim compare`: the main job. Builds the study (tire sets × roads × speeds × seeds) from
//! the flags, runs it with the library (common random numbers, parallel, progress bar) and has
//! the library write the report folder atomically (built beside the target, swapped in at the
//! end; only an empty folder or an earlier ridesim report is ever replaced).

use super::common::{SimOptions, parse_seed, refuse_duplicate_speeds, refuse_duplicates};
use crate::Interrupted;
use crate::progress::Progress;
use anyhow::{Result, bail};
use clap::Args;
use ridesim_road::Iso8608Class;
use ridesim_sim::output::StagedDir;
use ridesim_sim::report::{ReportOptions, shell_join, write_report_with};
use ridesim_sim::{
    CancelToken, RoadSource, SimError, Study, StudyOptions, StudyRoad, select_models,
};
use std::path::PathBuf;

/// Arguments of `ridesim compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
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
    /// Output folder.
    #[arg(long, default_value = "ridesim-report")]
    pub out: PathBuf,
    /// Replace an existing report in the output folder.
    #[arg(long)]
    pub force: bool,
    /// Run on one thread (results are identical; for checking and profiling).
    #[arg(long)]
    pub serial: bool,
    /// Also record one MCAP file per run into `OUT/mcap/` (large: use with small sweeps).
    #[arg(long)]
    pub mcap: bool,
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
    study.check()?;
    Ok(study)
}

/// The report is not written: the run was interrupted.
fn interrupted(staged: StagedDir) -> anyhow::Error {
    drop(staged);
    crate::out::eprint("ridesim: compare interrupted; no report written");
    Interrupted.into()
}

/// Runs the command.
pub fn run(args: CompareArgs, cancel: &CancelToken) -> Result<()> {
    if crate::out::is_stdout(&args.out) {
        bail!(
            "--out -: the report is a folder (report.md, summary.json, plots), not a stream; give a folder name (name it ./- to mean a folder called -)"
        );
    }
    let study = study(&args)?;
    let inputs = super::common::input_files(
        args.vehicle.as_deref(),
        &args.tires,
        &args.road,
        &args.models,
    );
    super::common::check_outputs(&[args.out.as_path()], &inputs)?;
    let staged = StagedDir::create(&args.out, args.force, Some(cancel))?;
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
