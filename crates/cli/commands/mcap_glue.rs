//! Glue between `ridesim drive` and the MCAP recorder (owned by the recorder work; see issue 5).
//! Contract used by `drive.rs`:
//!
//! - `RecordArgs`: clap args flattened into `DriveArgs` (`--mcap FILE`, `--record-rate-hz`,
//!   `--scene-rate-hz`, `--force`).
//! - `start(&RecordArgs, &DriveContext) -> anyhow::Result<Option<McapObserver>>`: `None` when no
//!   `--mcap` was given; validates the path/rates before the drive starts.
//! - `McapObserver: ridesim_solver::Observer`.
//! - `finish(McapObserver, &BTreeMap<String, String>) -> anyhow::Result<()>`: writes the summary
//!   metadata, finishes the file and renames it into place.

use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Recording options of `ridesim drive`.
#[derive(Args, Debug, Clone, Default)]
pub struct RecordArgs {
    /// Record the drive to this MCAP file (for Foxglove).
    #[arg(long)]
    pub mcap: Option<PathBuf>,
}

/// What the recorder needs to know about a drive.
pub struct DriveContext<'a> {
    /// The assembled model (geometry, static loads).
    pub model: &'a ridesim_model::Model,
    /// The vehicle parameters (attached as JSON).
    pub vehicle: &'a ridesim_model::VehicleParams,
    /// The road specification as JSON (attached).
    pub road_json: String,
    /// Road profile sample spacing, m; sample i is at s = i · dx from the profile start.
    pub road_dx_m: f64,
    /// Left track heights, m.
    pub road_left_m: &'a [f64],
    /// Right track heights, m.
    pub road_right_m: &'a [f64],
    /// Profile distance under the rear axle at step 0, m (front axle is a wheelbase ahead).
    pub rear_axle_start_m: f64,
    /// Drive speed, m/s.
    pub speed_m_per_s: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Number of steps after step 0.
    pub steps: u64,
    /// Run settings (metadata record `settings`).
    pub settings: BTreeMap<String, String>,
}

/// Placeholder observer until the recorder exists.
pub struct McapObserver;

impl ridesim_solver::Observer for McapObserver {
    fn observe(
        &mut self,
        _sample: &ridesim_solver::StepSample,
    ) -> Result<ridesim_solver::Flow, ridesim_solver::ObserverError> {
        Ok(ridesim_solver::Flow::Continue)
    }
}

/// Starts a recording if `--mcap` was given.
pub fn start(args: &RecordArgs, _ctx: &DriveContext) -> anyhow::Result<Option<McapObserver>> {
    if args.mcap.is_some() {
        anyhow::bail!("--mcap is not implemented yet");
    }
    Ok(None)
}

/// Finishes a recording.
pub fn finish(_obs: McapObserver, _summary: &BTreeMap<String, String>) -> anyhow::Result<()> {
    Ok(())
}
