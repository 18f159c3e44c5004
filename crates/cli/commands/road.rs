//! `ridesim road` (not implemented yet).

use clap::Args;

/// Arguments of `ridesim road`.
#[derive(Args, Debug)]
pub struct RoadArgs {}

/// Runs the command.
pub fn run(_args: RoadArgs) -> anyhow::Result<()> {
    anyhow::bail!("`ridesim road` is not implemented yet")
}
