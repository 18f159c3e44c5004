//! `ridesim inspect` (not implemented yet).

use clap::Args;

/// Arguments of `ridesim inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {}

/// Runs the command.
pub fn run(_args: InspectArgs) -> anyhow::Result<()> {
    anyhow::bail!("`ridesim inspect` is not implemented yet")
}
