//! `ridesim completions SHELL` (clap_complete) and `ridesim man` (clap_mangen): the shell
//! completion scripts and the man pages, generated from the same clap definition as the
//! parser, so they never drift from the flags.

use anyhow::{Context, Result, bail};
use clap::{Args, CommandFactory};
use clap_complete::Shell;
use ridesim_sim::output::write_file;
use std::path::PathBuf;

/// Arguments of `ridesim completions`.
#[derive(Args, Debug)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, powershell or elvish.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Arguments of `ridesim man`.
#[derive(Args, Debug)]
pub struct ManArgs {
    /// Write `ridesim.1` and one page per subcommand (`ridesim-drive.1`,
    /// `ridesim-road-generate.1`, ...) into this folder (created if missing) instead of printing
    /// `ridesim.1` to stdout.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace existing pages in the --out folder.
    #[arg(long, requires = "out")]
    pub force: bool,
}

/// Prints the completion script of `args.shell` to stdout.
///
/// # Errors
/// Stdout cannot be written.
pub fn completions(args: CompletionsArgs) -> Result<()> {
    let mut cmd = crate::Cli::command();
    let mut buf = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "ridesim", &mut buf);
    crate::out::print_data(&buf)
}

/// The roff text of one command's man page.
fn render(cmd: &clap::Command) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    clap_mangen::Man::new(cmd.clone())
        .render(&mut buf)
        .context("cannot render the man page")?;
    Ok(buf)
}

/// Every page: (file name, roff) for the command and, recursively, its subcommands, each named
/// `ridesim-<sub>[-<subsub>]`.
fn pages(cmd: &clap::Command, name: &str, out: &mut Vec<(String, Vec<u8>)>) -> Result<()> {
    let named = cmd
        .clone()
        .name(name.to_string())
        .bin_name(name.replace('-', " "))
        .version(env!("CARGO_PKG_VERSION"));
    out.push((format!("{name}.1"), render(&named)?));
    for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
        pages(sub, &format!("{name}-{}", sub.get_name()), out)?;
    }
    Ok(())
}

/// Prints `ridesim.1` to stdout, or writes every page into `--out DIR`.
///
/// # Errors
/// Stdout or a page cannot be written; an existing page without `--force`.
pub fn man(args: ManArgs) -> Result<()> {
    let mut cmd = crate::Cli::command();
    cmd.build();
    let Some(dir) = args.out else {
        return crate::out::print_data(&render(&cmd)?);
    };
    if crate::out::is_stdout(&dir) {
        bail!(
            "--out -: the pages go into a folder; without --out, `ridesim man` prints ridesim.1 to standard output"
        );
    }
    let mut all = Vec::new();
    pages(&cmd, "ridesim", &mut all)?;
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create the folder {}", dir.display()))?;
    for (name, roff) in &all {
        write_file(&dir.join(name), roff, args.force, None)?;
    }
    crate::out::status(format!(
        "ridesim: wrote {} man pages into {}",
        all.len(),
        dir.display()
    ));
    Ok(())
}
