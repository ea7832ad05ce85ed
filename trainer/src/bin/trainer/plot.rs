//! `trainer plot`: learning curves of one or more runs as a PNG.

use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PlotCmd {
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Default: curves.png in the first run.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Moving-average window in iterations.
    #[arg(long, default_value_t = 25)]
    window: usize,
}

impl PlotCmd {
    pub fn run(self) -> Result<()> {
        let Self { runs, out, window } = self;

        let curves = runs
            .iter()
            .map(|r| trainer::ars::plot::read_run(r))
            .collect::<Result<Vec<_>, _>>()?;
        let out = out.unwrap_or_else(|| runs[0].join("curves.png"));
        trainer::ars::plot::plot(&curves, &out, window)?;
        println!("wrote {}", out.display());
        Ok(())
    }
}
