//! `flexslew robot export-default | check FILE` (to be written).

#[derive(clap::Subcommand)]
pub enum Command {
    /// Print the embedded default robot's file.
    ExportDefault,
}

pub fn run(_c: Command) -> anyhow::Result<()> {
    anyhow::bail!("`robot` is not implemented yet")
}
