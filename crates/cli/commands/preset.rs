//! `ridesim preset`: prints a built-in preset as JSON so users can copy and edit it.

use clap::{Args, ValueEnum};
use ridesim_model::{PAPER_SCENARIOS_JSON, PAPER_TIRES_JSON, PAPER_VEHICLE_JSON};

/// Which preset to print.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Preset {
    /// The paper's vehicle (Table 1) with scenario 1's tires.
    Vehicle,
    /// The paper's eight tires.
    Tires,
    /// The paper's 12 tire scenarios.
    Scenarios,
    /// The model ladder: the built-in model forms (rungs) of `compare --models`.
    Models,
}

/// Arguments of `ridesim preset`.
#[derive(Args, Debug)]
pub struct PresetArgs {
    /// The preset to print.
    #[arg(value_enum)]
    pub which: Preset,
}

/// Prints the preset's JSON to stdout.
pub fn run(args: PresetArgs) -> anyhow::Result<()> {
    let text = match args.which {
        Preset::Vehicle => PAPER_VEHICLE_JSON,
        Preset::Tires => PAPER_TIRES_JSON,
        Preset::Scenarios => PAPER_SCENARIOS_JSON,
        Preset::Models => ridesim_sim::ladder::MODELS_JSON,
    };
    crate::out::print_data(text.as_bytes())
}
