//! `flexslew run` (to be written).

#[derive(clap::Args)]
pub struct Args {
    /// Robot file (TOML); default: the embedded Sandia arm.
    #[arg(long)]
    pub robot: Option<std::path::PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`run` is not implemented yet")
}
