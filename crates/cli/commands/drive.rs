//! `ridesim drive` (not implemented yet).

use clap::Args;

/// Arguments of `ridesim drive`.
#[derive(Args, Debug)]
pub struct DriveArgs {}

/// Runs the command.
pub fn run(_args: DriveArgs) -> anyhow::Result<()> {
    anyhow::bail!("`ridesim drive` is not implemented yet")
}
