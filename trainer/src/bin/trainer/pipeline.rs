//! `trainer pipeline`: the whole ARS recipe, one progress bar per stage; resumable stage by stage.

use crate::{progress_line, stop_on_ctrl_c};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use sim::Robot;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(clap::Args)]
pub struct PipelineCmd {
    /// cpu, paper, tiny, or a preset TOML with a `[pipeline]` table.
    #[arg(long, default_value = "cpu")]
    preset: String,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_os_t = Robot::default_toml())]
    robot: PathBuf,
}

impl PipelineCmd {
    pub fn run(self) -> Result<()> {
        let Self { preset, out, robot } = self;

        let stop = stop_on_ctrl_c()?;
        let resolved = trainer::ars::preset::Preset::resolve(&preset)?;
        let robot = Arc::new(Robot::load(&robot)?);
        let mut bars = StageBars::new()?;
        let record = trainer::ars::pipeline::run_pipeline(
            &resolved, &preset, &out, robot, &stop, &mut bars,
        )?;
        bars.finish();
        for s in &record.stages {
            let result = match s.summary.as_ref().and_then(|x| x.eval.as_ref()) {
                Some(e) => format!("success {:.1} %", 100.0 * e.success_rate),
                None => "no evaluation".into(),
            };
            println!("{:<18} {result}", s.name);
        }
        if record.complete {
            println!("pipeline complete: {}", out.join("pipeline.json").display());
        } else {
            println!("stopped; run the same command again to resume");
        }
        Ok(())
    }
}

/// One progress bar per pipeline stage: iteration, samples/s, reward, success at episode end, ETA.
struct StageBars {
    bar: Option<ProgressBar>,
    style: ProgressStyle,
}

impl StageBars {
    fn new() -> Result<Self> {
        Ok(Self {
            bar: None,
            style: ProgressStyle::with_template(
                "{prefix:>22} {bar:30} {pos}/{len} it  {msg}  ETA {eta}",
            )
            .context("progress template")?,
        })
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish();
        }
    }
}

impl trainer::ars::pipeline::Observer for StageBars {
    fn stage_started(
        &mut self,
        index: usize,
        count: usize,
        stage: &trainer::ars::pipeline::PlannedStage,
        resumed: bool,
    ) {
        self.finish();
        let bar = ProgressBar::new(stage.iterations).with_style(self.style.clone());
        let how = if resumed { " (resumed)" } else { "" };
        bar.set_prefix(format!("[{}/{count}] {}{how}", index + 1, stage.name));
        self.bar = Some(bar);
    }

    fn stage_skipped(
        &mut self,
        index: usize,
        count: usize,
        stage: &trainer::ars::pipeline::PlannedStage,
        differs: Option<&str>,
    ) {
        self.finish();
        match differs {
            None => println!(
                "[{}/{count}] {}: done earlier, skipped",
                index + 1,
                stage.name
            ),
            Some(how) => println!(
                "[{}/{count}] {}: done earlier, reused as it is ({how})",
                index + 1,
                stage.name
            ),
        }
    }

    fn iteration(&mut self, p: &trainer::ars::train::Progress) {
        if let Some(bar) = &self.bar {
            // An extended skill trains past the plan's iterations.
            bar.set_length(p.total);
            bar.set_position(p.iteration);
            bar.set_message(progress_line(p));
        }
    }

    fn extension(
        &mut self,
        stage: &trainer::ars::pipeline::PlannedStage,
        record: &trainer::ars::extension::ExtensionRecord,
    ) {
        let Some(last) = record.blocks.last() else {
            return;
        };
        let next = match (&record.done, record.training_to) {
            (Some(why), _) => format!(
                "done: {why}; keeps {} iterations",
                record.kept.unwrap_or(last.iterations)
            ),
            (None, Some(to)) => format!("training on to {to} iterations"),
            (None, None) => return,
        };
        let line = format!(
            "{}: {:.1} % at {} iterations; {next}",
            stage.name,
            100.0 * last.score,
            last.iterations
        );
        // Printed beside the bar, and also when the bar is hidden (output not a terminal: a log file).
        match &self.bar {
            Some(bar) => bar.suspend(|| println!("{line}")),
            None => println!("{line}"),
        }
    }

    fn tuning(
        &mut self,
        index: usize,
        steps: usize,
        candidate: &trainer::reference::tune::Candidate,
        best: &trainer::reference::tune::Candidate,
    ) {
        println!(
            "[reference] step {}/{steps}: {:.1} %{} (best {:.1} %)",
            index + 1,
            100.0 * candidate.success_rate,
            if candidate.accepted { ", kept" } else { "" },
            100.0 * best.success_rate
        );
    }
}
