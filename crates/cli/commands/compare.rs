//! `ridesim compare` (not implemented yet).

use clap::Args;

/// Arguments of `ridesim compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {}

/// Runs the command.
pub fn run(_args: CompareArgs) -> anyhow::Result<()> {
    anyhow::bail!("`ridesim compare` is not implemented yet")
}
