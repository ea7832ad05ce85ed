//! Learning curves of one or more runs as a PNG (`trainer plot`): reward, the share of episodes that end up,
//! every reward term, and the optimiser's entropy, KL and learning rate — read back from each run's
//! `metrics.jsonl`.

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::{Path, PathBuf};

/// The font for axis labels, embedded so that plotting needs no system fonts (DejaVu licence beside it).
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSansMono.ttf");

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} line {line}: {reason}")]
    Metrics {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    #[error("{0} has no iterations yet")]
    Empty(PathBuf),
    #[error("drawing {path}: {reason}")]
    Draw { path: PathBuf, reason: String },
}

/// One run's series, indexed by sample count.
pub struct Curves {
    pub name: String,
    pub samples: Vec<f64>,
    /// (name, values) in panel order; `None` where an iteration did not report the value.
    pub series: Vec<(String, Vec<Option<f64>>)>,
}

/// The panels, each a key in a metrics line (`env.` keys are inside the `env` object).
pub const PANELS: [&str; 14] = [
    "mean_reward",
    "env.episode_end_up_rate",
    "env.term/joint_position",
    "env.term/orientation",
    "env.term/base_height",
    "env.term/torque",
    "env.term/action",
    "env.term/joint_speed",
    "env.term/joint_acceleration",
    "env.term/hip_torque_limit",
    "entropy",
    "kl",
    "learning_rate",
    "samples_per_s",
];

/// Reads `run/metrics.jsonl`; a malformed line is an error naming it (a truncated last line from a killed run is
/// skipped, since that is how an interrupted writer leaves the file).
pub fn read_run(run: &Path) -> Result<Curves, PlotError> {
    let path = run.join("metrics.jsonl");
    let text = std::fs::read_to_string(&path).map_err(|source| PlotError::Io {
        path: path.clone(),
        source,
    })?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut samples = Vec::with_capacity(lines.len());
    let mut series: Vec<(String, Vec<Option<f64>>)> =
        PANELS.iter().map(|p| (p.to_string(), Vec::new())).collect();
    for (i, line) in lines.iter().enumerate() {
        let v: serde_json::Value = match serde_json::from_str(line) {
            Ok(v) => v,
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => break,
            Err(e) => {
                return Err(PlotError::Metrics {
                    path,
                    line: i + 1,
                    reason: e.to_string(),
                })
            }
        };
        let s = v["samples"].as_f64().ok_or_else(|| PlotError::Metrics {
            path: path.clone(),
            line: i + 1,
            reason: "no numeric \"samples\"".into(),
        })?;
        samples.push(s);
        for (key, values) in &mut series {
            let x = match key.strip_prefix("env.") {
                Some(k) => &v["env"][k],
                None => &v[key.as_str()],
            };
            values.push(x.as_f64().filter(|x| x.is_finite()));
        }
    }
    if samples.is_empty() {
        return Err(PlotError::Empty(path));
    }
    let name = run
        .file_name()
        .map_or_else(|| run.display().to_string(), |n| n.to_string_lossy().into());
    Ok(Curves {
        name,
        samples,
        series,
    })
}

/// Moving average over `window` reported points, so that the curve shows the trend and not the per-iteration
/// noise (episodes end in bursts).
pub fn smooth(values: &[Option<f64>], window: usize) -> Vec<Option<f64>> {
    let w = window.max(1);
    (0..values.len())
        .map(|i| {
            let lo = (i + 1).saturating_sub(w);
            let xs: Vec<f64> = values[lo..=i].iter().flatten().copied().collect();
            (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
        })
        .collect()
}

/// Draws every panel for every run into one PNG.
/// Makes "sans-serif" the embedded font for every chart drawn after it (`out` names the chart in the error).
pub fn use_embedded_font(out: &Path) -> Result<(), PlotError> {
    register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| PlotError::Draw {
        path: out.to_path_buf(),
        reason: "the embedded font does not parse".into(),
    })
}

pub fn plot(runs: &[Curves], out: &Path, window: usize) -> Result<(), PlotError> {
    let draw_err = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: out.to_path_buf(),
        reason: e.to_string(),
    };
    use_embedded_font(out)?;
    let (cols, rows) = (4, PANELS.len().div_ceil(4));
    let root = BitMapBackend::new(out, (420 * cols as u32, 300 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(&e))?;
    let colors = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    for (p, area) in root
        .split_evenly((rows, cols))
        .iter()
        .enumerate()
        .take(PANELS.len())
    {
        let curves: Vec<Vec<(f64, f64)>> = runs
            .iter()
            .map(|r| {
                smooth(&r.series[p].1, window)
                    .iter()
                    .zip(&r.samples)
                    .filter_map(|(v, s)| v.map(|v| (s / 1e6, v)))
                    .collect()
            })
            .collect();
        let pts = curves.iter().flatten();
        let (x1, (y0, y1)) = pts.fold((0.0f64, (f64::MAX, f64::MIN)), |(x, (lo, hi)), &(s, v)| {
            (x.max(s), (lo.min(v), hi.max(v)))
        });
        if y0 > y1 {
            continue; // no run reported this value yet
        }
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        let title = PANELS[p].trim_start_matches("env.");
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x1.max(1e-6), (y0 - pad)..(y1 + pad))
            .map_err(|e| draw_err(&e))?;
        chart
            .configure_mesh()
            .x_desc("samples (M)")
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(|e| draw_err(&e))?;
        for (k, c) in curves.into_iter().enumerate() {
            let color = colors[k % colors.len()];
            let s = chart
                .draw_series(LineSeries::new(c, color.stroke_width(2)))
                .map_err(|e| draw_err(&e))?;
            if p == 0 {
                s.label(runs[k].name.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
            }
        }
        if p == 0 {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 12))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| draw_err(&e))?;
        }
    }
    root.present().map_err(|e| draw_err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_run(dir: &Path, lines: &[String], trailing_newline: bool) {
        std::fs::create_dir_all(dir).unwrap();
        let mut text = lines.join("\n");
        if trailing_newline {
            text.push('\n');
        }
        std::fs::write(dir.join("metrics.jsonl"), text).unwrap();
    }

    fn line(it: u64, reward: f64) -> String {
        serde_json::json!({"iteration": it, "samples": it * 100, "mean_reward": reward,
            "entropy": 1.0, "env": {"term/orientation": 0.5}})
        .to_string()
    }

    #[test]
    fn reads_series_skips_a_torn_last_line_and_draws_a_png() {
        let dir = std::env::temp_dir().join(format!("ars-plot-{}", std::process::id()));
        let mut lines: Vec<String> = (1..=30).map(|i| line(i, i as f64)).collect();
        lines.push("{\"iteration\": 31, \"sampl".into());
        write_run(&dir, &lines, false);
        let c = read_run(&dir).unwrap();
        assert_eq!(c.samples.len(), 30);
        assert_eq!(c.series[0].1[29], Some(30.0));
        let ori = PANELS
            .iter()
            .position(|p| *p == "env.term/orientation")
            .unwrap();
        assert_eq!(c.series[ori].1[0], Some(0.5));
        assert_eq!(c.series[1].1[0], None, "not reported → no point");
        let png = dir.join("curves.png");
        plot(&[c], &png, 5).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_malformed_line_in_the_middle_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("ars-plot-bad-{}", std::process::id()));
        write_run(&dir, &[line(1, 1.0), "not json".into(), line(3, 3.0)], true);
        let e = read_run(&dir).err().unwrap().to_string();
        assert!(e.contains("line 2"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn smoothing_averages_the_reported_points() {
        let v = [Some(1.0), None, Some(3.0), Some(5.0)];
        assert_eq!(
            smooth(&v, 2),
            vec![Some(1.0), Some(1.0), Some(3.0), Some(4.0)]
        );
    }
}
