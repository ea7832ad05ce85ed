//! `trainer report`: the paper's Table 4 and more for a finished pipeline, as Markdown, JSON and PNG, with the paper's
//! numbers beside ours.
//!
//! For Baseline (π_base), ImitationNet, ARS and SingleNet: success within 5 s on random drops (inverted ones
//! included), mean ± std over the training seeds (π_base trains once: its ± is over three sets of drops); µs per
//! inference in the agent's runtime; σ of the action rate and joint acceleration, overall and per joint (Fig. 2).
//! Then the kick test from standing (Fig. 3), unseen stairs, the two ablations (Fig. 8 curves, Fig. 9 hip − knee
//! torque traces) and a GIF of ARS recovering from an inverted start.

use crate::ars::animation::{record, Start, Trace};
use crate::ars::eval::{evaluate, EvalConfig, EvalReport, KickTest};
use crate::ars::pipeline::stage_policy;
use agent::policy::Controller;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use sim::{InitKind, Robot, TerrainConfig, NUM_LEGS, OBS_DIM};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The paper's Table 4: success %, ± , µs, ±, σ action rate, σ joint acceleration.
pub const PAPER_TABLE4: [(&str, [f64; 6]); 4] = [
    ("Baseline", [90.4, 1.90, 519.0, 18.98, 0.197, 21.15]),
    ("ImitationNet", [90.0, 1.04, 250.0, 3.70, 0.206, 20.91]),
    ("ARS", [90.0, 0.77, 247.0, 3.54, 0.066, 16.36]),
    ("SingleNet", [83.1, 0.68, 247.0, 3.64, 0.451, 83.91]),
];
/// The paper's stairs results for ARS (rise in m, success %).
pub const PAPER_STAIRS: [(f32, f64); 4] = [(0.025, 85.0), (0.05, 80.0), (0.075, 74.0), (0.1, 58.0)];

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{0}: no policy (has `trainer pipeline` finished this stage?)")]
    Missing(PathBuf),
    #[error(transparent)]
    Policy(#[from] agent::policy::PolicyError),
    #[error("{policy}: {source}")]
    Judge {
        policy: PathBuf,
        source: crate::ars::judge::JudgeError,
    },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("drawing {0}")]
    Draw(String),
    #[error(transparent)]
    Plot(#[from] crate::ars::plot::PlotError),
    #[error(transparent)]
    Render(#[from] sim::render::RenderError),
}

/// One policy family of Table 4.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    pub policy: String,
    pub runs: Vec<String>,
    pub success_mean: f64,
    pub success_std: f64,
    pub us_per_inference: f64,
    pub us_std: f64,
    pub sigma_action_rate: f64,
    pub sigma_joint_acceleration: f64,
    pub sigma_action_rate_per_joint: Vec<f64>,
    pub sigma_joint_acceleration_per_joint: Vec<f64>,
    pub hip_limit_exceeded: f64,
    pub evals: Vec<EvalReport>,
    /// The same policies judged in MuJoCo, one per run (empty without a second engine).
    #[serde(default)]
    pub mujoco: Vec<crate::ars::judge::JudgeReport>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    pub episodes: usize,
    /// Base height that counts as recovered (m).
    #[serde(default)]
    pub success_height: f32,
    pub table: Vec<Row>,
    /// Kick test from standing: (policy, share up at the end, σ action rate, σ joint acceleration).
    pub kick: Vec<(String, f64, f64, f64)>,
    /// The kick's sideways impulse (N·s), scaled to the robot.
    #[serde(default)]
    pub kick_impulse: f32,
    /// ARS on stairs: (rise m, success mean, std).
    pub stairs: Vec<(f32, f64, f64)>,
    /// (run, share of leg-steps over the hip limit) for ARS and ARS without the hip term.
    pub hip_ablation: Vec<(String, f64)>,
    /// ARS without imitation: final up rate in training beside ARS's.
    pub imitation_ablation: Vec<(String, Option<f64>)>,
    /// Seconds ARS took to get up from the inverted start of the GIF (none: it did not).
    pub inverted_recovery_s: Option<f32>,
}

fn load(out: &Path, stage: &str, robot: &Robot) -> Result<Controller, ReportError> {
    let path = stage_policy(out, stage);
    if !path.exists() {
        return Err(ReportError::Missing(path));
    }
    Ok(crate::ars::policy_io::load_controller(&path, robot)?)
}

/// Seeds of a family: the `<family>-s<seed>` stage directories, in order.
fn family_runs(out: &Path, family: &str) -> Vec<String> {
    let mut runs: Vec<(u64, String)> = std::fs::read_dir(out)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let seed = name.strip_prefix(&format!("{family}-s"))?.parse().ok()?;
            Some((seed, name))
        })
        .collect();
    runs.sort();
    runs.into_iter().map(|(_, n)| n).collect()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

/// Median µs of one `act` and the std over 20 blocks, on one core, in the agent's runtime.
pub fn time_inference(c: &Controller) -> (f64, f64) {
    let mut scratch = c.scratch();
    let obs: Vec<f32> = (0..OBS_DIM).map(|i| (i as f32 * 0.37).sin()).collect();
    let mut act = vec![0.0; c.act_dim()];
    let mut blocks = Vec::with_capacity(20);
    for _ in 0..22 {
        let t = Instant::now();
        for _ in 0..500 {
            std::hint::black_box(c.act(std::hint::black_box(&obs), &mut scratch, &mut act));
        }
        blocks.push(t.elapsed().as_secs_f64() * 1e6 / 500.0);
    }
    let mut timed = blocks.split_off(2); // the first two warm the caches
    timed.sort_by(f64::total_cmp);
    let (_, std) = mean_std(&timed);
    (timed[timed.len() / 2], std)
}

fn drops(episodes: usize, seed: u64, terrain: TerrainConfig) -> EvalConfig {
    EvalConfig {
        episodes,
        init: InitKind::RandomDrop,
        terrain,
        seed,
        ..Default::default()
    }
}

fn row(policy: &str, runs: Vec<String>, evals: Vec<EvalReport>, timing: (f64, f64)) -> Row {
    let rates: Vec<f64> = evals.iter().map(|e| 100.0 * e.success_rate).collect();
    let (success_mean, success_std) = mean_std(&rates);
    let avg = |f: &dyn Fn(&EvalReport) -> f64| mean_std(&evals.iter().map(f).collect::<Vec<_>>()).0;
    let per_joint = |f: &dyn Fn(&EvalReport) -> &[f64; 12]| -> Vec<f64> {
        (0..12)
            .map(|j| mean_std(&evals.iter().map(|e| f(e)[j]).collect::<Vec<_>>()).0)
            .collect()
    };
    Row {
        policy: policy.into(),
        runs,
        success_mean,
        success_std,
        us_per_inference: timing.0,
        us_std: timing.1,
        sigma_action_rate: avg(&|e| e.sigma_action_rate),
        sigma_joint_acceleration: avg(&|e| e.sigma_joint_acceleration),
        sigma_action_rate_per_joint: per_joint(&|e| &e.sigma_action_rate_per_joint),
        sigma_joint_acceleration_per_joint: per_joint(&|e| &e.sigma_joint_acceleration_per_joint),
        hip_limit_exceeded: avg(&|e| e.hip_limit_exceeded),
        evals,
        mujoco: Vec::new(),
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Evaluates every policy of the pipeline in `run` and writes `report.md`, `report.json`, the figures and the GIF to
/// `dest`.
pub fn report(
    run: &Path,
    dest: &Path,
    robot: Arc<Robot>,
    episodes: usize,
    second_engine: Option<&crate::ars::judge::SecondEngine>,
) -> Result<Report, ReportError> {
    std::fs::create_dir_all(dest).map_err(io(dest))?;
    crate::ars::plot::use_embedded_font(dest)?;
    const EVAL_SEED: u64 = 2_000_000; // not the training runs' own evaluation drops
    let base = load(run, "selector", &robot)?;
    let base_evals = (0..3)
        .map(|k| {
            evaluate(
                &base,
                robot.clone(),
                &drops(episodes, EVAL_SEED + 10_000 * k, TerrainConfig::Flat),
            )
        })
        .collect();
    let mut table = vec![row(
        "Baseline",
        vec!["selector".into()],
        base_evals,
        time_inference(&base),
    )];
    let mut first = std::collections::HashMap::new();
    for (label, family) in [
        ("ImitationNet", "imitationnet"),
        ("ARS", "ars"),
        ("SingleNet", "singlenet"),
    ] {
        let runs = family_runs(run, family);
        let Some(head) = runs.first() else {
            return Err(ReportError::Missing(run.join(format!("{family}-s*"))));
        };
        let c = load(run, head, &robot)?;
        let timing = time_inference(&c);
        first.insert(family, c);
        let evals = runs
            .iter()
            .map(|r| {
                Ok(evaluate(
                    &load(run, r, &robot)?,
                    robot.clone(),
                    &drops(episodes, EVAL_SEED, TerrainConfig::Flat),
                ))
            })
            .collect::<Result<Vec<_>, ReportError>>()?;
        table.push(row(label, runs, evals, timing));
    }
    if let Some(engine) = second_engine {
        let cfg = crate::ars::judge::JudgeConfig {
            episodes,
            seed: EVAL_SEED,
            ..engine.judge.clone()
        };
        for row in &mut table {
            for r in &row.runs {
                let policy = stage_policy(run, r);
                let judged = crate::ars::judge::judge(&engine.robot_toml, &policy, &cfg)
                    .map_err(|source| ReportError::Judge { policy, source })?;
                row.mujoco.push(judged);
            }
        }
    }
    let ars = &first["ars"];

    let kick_cfg = EvalConfig {
        episodes,
        init: InitKind::Standing,
        seed: EVAL_SEED,
        kick: Some(KickTest::sideways_for(&robot)),
        ..Default::default()
    };
    let kick = [("Baseline", &base), ("ARS", ars)]
        .into_iter()
        .map(|(name, c)| {
            let e = evaluate(c, robot.clone(), &kick_cfg);
            (
                name.to_string(),
                e.end_up_rate,
                e.sigma_action_rate,
                e.sigma_joint_acceleration,
            )
        })
        .collect();

    let ars_runs = family_runs(run, "ars");
    let mut stairs = Vec::new();
    for (rise, _) in PAPER_STAIRS {
        let mut rates = Vec::new();
        for r in &ars_runs {
            let terrain = TerrainConfig::Stairs { rise, tread: 0.3 };
            rates.push(
                100.0
                    * evaluate(
                        &load(run, r, &robot)?,
                        robot.clone(),
                        &drops(episodes, EVAL_SEED, terrain),
                    )
                    .success_rate,
            );
        }
        let (m, s) = mean_std(&rates);
        stairs.push((rise, m, s));
    }

    let nohip = load(run, "ablation-nohip", &robot)?;
    let flat = drops(episodes, EVAL_SEED, TerrainConfig::Flat);
    let hip_ablation = vec![
        (
            ars_runs[0].clone(),
            evaluate(ars, robot.clone(), &flat).hip_limit_exceeded,
        ),
        (
            "ablation-nohip".to_string(),
            evaluate(&nohip, robot.clone(), &flat).hip_limit_exceeded,
        ),
    ];
    let start = Start::inverted(&robot);
    let gif = dest.join("ars-inverted.gif");
    let ars_trace = record(ars, robot.clone(), &start, 5.0, Some((&gif, 320, 240)))?;
    let nohip_trace = record(&nohip, robot.clone(), &start, 5.0, None)?;
    draw_hip_traces(
        &[(&ars_runs[0], &ars_trace), ("ablation-nohip", &nohip_trace)],
        &dest.join("fig9-hip-torque.png"),
    )?;

    let curves = [ars_runs[0].as_str(), "ablation-noimit"]
        .iter()
        .map(|r| crate::ars::plot::read_run(&run.join(r)))
        .collect::<Result<Vec<_>, _>>()?;
    crate::ars::plot::plot(&curves, &dest.join("fig8-imitation-ablation.png"), 25)?;
    let imitation_ablation = [ars_runs[0].as_str(), "ablation-noimit"]
        .iter()
        .map(|r| (r.to_string(), final_up_rate(&run.join(r))))
        .collect();
    draw_per_joint(&table, &dest.join("fig2-smoothness.png"))?;

    let kick_impulse = match &kick_cfg.kick {
        Some(KickTest {
            disturbance: sim::Disturbance::Impulse { impulse, .. },
            ..
        }) => impulse[1].abs(),
        _ => 0.0,
    };
    let report = Report {
        episodes,
        success_height: robot.success_height(),
        table,
        kick,
        kick_impulse,
        stairs,
        hip_ablation,
        imitation_ablation,
        inverted_recovery_s: ars_trace.up_at,
    };
    let json = dest.join("report.json");
    let text = serde_json::to_string_pretty(&report).map_err(|e| ReportError::Io {
        path: json.clone(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(&json, text).map_err(io(&json))?;
    let md = dest.join("report.md");
    std::fs::write(&md, markdown(&report)).map_err(io(&md))?;
    Ok(report)
}

/// Mean of the last 50 iterations' share of episodes ending up, from a run's metrics.
fn final_up_rate(run: &Path) -> Option<f64> {
    let c = crate::ars::plot::read_run(run).ok()?;
    let up = &c
        .series
        .iter()
        .find(|(n, _)| n == "env.episode_end_up_rate")?
        .1;
    let tail: Vec<f64> = up.iter().rev().take(50).flatten().copied().collect();
    (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64)
}

pub fn markdown(r: &Report) -> String {
    let mut s = format!(
        "# ARS evaluation\n\n{} random drops (inverted included) per policy and seed; success = base above {:.2} m \
         after the first touchdown, at most 5 s after release (the fall included), held 0.5 s; sensor noise on, \
         as in training. Paper (Table 4) beside ours.\n\n\
         Units: the paper defines the action rate as a_t − a_{{t−1}} of the network output (its §2.4: a_t clipped to \
         ±5, then scaled by k = 0.1 rad into the joint target) and gives no unit for either σ. Ours: σ of the \
         clipped output's change per 10 ms policy step (× 0.1 = rad of joint target) and of q̈ in rad/s² as the \
         change of q̇ over that step. Were the paper's figures of k·a_t, ours would read 10× smaller.\n\n\
         | policy | success % (ours) | paper | µs/inference (ours) | paper | σ action rate | paper | σ joint acc | paper |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        r.episodes, r.success_height
    );
    for row in &r.table {
        let p = PAPER_TABLE4
            .iter()
            .find(|(n, _)| *n == row.policy)
            .map(|(_, v)| *v)
            .unwrap_or([f64::NAN; 6]);
        s += &format!(
            "| {} | {:.1} ± {:.1} | {:.1} ± {:.2} | {:.2} ± {:.2} | {:.0} ± {:.2} | {:.3} | {:.3} | {:.2} | {:.2} |\n",
            row.policy, row.success_mean, row.success_std, p[0], p[1], row.us_per_inference, row.us_std, p[2], p[3],
            row.sigma_action_rate, p[4], row.sigma_joint_acceleration, p[5]
        );
    }
    if r.table.iter().any(|row| !row.mujoco.is_empty()) {
        s += "\n## The same policies in MuJoCo\n\nThe same drops, judged in MuJoCo on the same URDF (`docs/mujoco.md`).\n\n\
              | policy | success % (rapier) | MuJoCo | σ action rate (rapier) | MuJoCo | σ joint acc (rapier) | MuJoCo |\n\
              |---|---|---|---|---|---|---|\n";
        for row in &r.table {
            let m = &row.mujoco;
            let (success, spread) =
                mean_std(&m.iter().map(|j| 100.0 * j.success_rate).collect::<Vec<_>>());
            let ar = mean_std(&m.iter().map(|j| j.sigma_action_rate).collect::<Vec<_>>()).0;
            let qdd = mean_std(
                &m.iter()
                    .map(|j| j.sigma_joint_acceleration)
                    .collect::<Vec<_>>(),
            )
            .0;
            s += &format!(
                "| {} | {:.1} ± {:.1} | {success:.1} ± {spread:.1} | {:.3} | {ar:.3} | {:.2} | {qdd:.2} |\n",
                row.policy, row.success_mean, row.success_std, row.sigma_action_rate, row.sigma_joint_acceleration
            );
        }
    }
    if let Some(standing) = r
        .table
        .iter()
        .flat_map(|row| &row.evals)
        .find(|e| e.final_height.n > 0)
        .map(|e| e.standing_height)
    {
        s += &format!(
            "\n## Where the recovered robot stands\n\nMedian over the episodes that end up, mean over runs; the \
             robot stands at {standing:.3} m under PD in its standing posture.\n\n\
             | policy | final base height (m) | RMS of q − standing posture (rad) |\n|---|---|---|\n"
        );
        for row in &r.table {
            let runs: Vec<&EvalReport> =
                row.evals.iter().filter(|e| e.final_height.n > 0).collect();
            let mean = |f: &dyn Fn(&EvalReport) -> f64| {
                mean_std(&runs.iter().map(|e| f(e)).collect::<Vec<_>>()).0
            };
            if !runs.is_empty() {
                s += &format!(
                    "| {} | {:.3} | {:.3} |\n",
                    row.policy,
                    mean(&|e| e.final_height.p50),
                    mean(&|e| e.final_posture_rms.p50)
                );
            }
        }
    }
    s += &format!(
        "\n## Kick from standing ({:.0} N·s sideways at 1 s)\n\n| policy | up at the end % | σ action rate | σ joint acc |\n|---|---|---|---|\n",
        r.kick_impulse
    );
    for (name, up, ar, qdd) in &r.kick {
        s += &format!("| {name} | {:.1} | {ar:.3} | {qdd:.2} |\n", 100.0 * up);
    }
    s += "\n## ARS on stairs never seen in training\n\n| rise (cm) | success % (ours) | paper |\n|---|---|---|\n";
    for ((rise, m, sd), (_, paper)) in r.stairs.iter().zip(PAPER_STAIRS) {
        s += &format!("| {:.1} | {m:.1} ± {sd:.1} | {paper:.0} |\n", 100.0 * rise);
    }
    s += "\n## Ablations\n\n";
    for (run, up) in &r.imitation_ablation {
        s += &format!(
            "- {run}: up at episode end over the last 50 iterations {}\n",
            up.map_or("-".into(), |u| format!("{:.1} %", 100.0 * u))
        );
    }
    for (run, f) in &r.hip_ablation {
        s += &format!(
            "- {run}: |τ_hip − τ_knee| above the hip limit in {:.2} % of leg-steps\n",
            100.0 * f
        );
    }
    s += &format!(
        "\nFigures: `fig2-smoothness.png` (per-joint σ), `fig8-imitation-ablation.png`, `fig9-hip-torque.png`; \
         `ars-inverted.gif` (ARS from upside down: {}).\n",
        r.inverted_recovery_s.map_or("did not get up within 5 s".into(), |t| format!("up after {t:.2} s"))
    );
    s
}

fn draw_err(e: impl std::fmt::Display) -> ReportError {
    ReportError::Draw(e.to_string())
}

/// Fig. 9: the largest |τ_hip − τ_knee| over the legs against the limit, for each run.
fn draw_hip_traces(runs: &[(&str, &Trace)], out: &Path) -> Result<(), ReportError> {
    let root = BitMapBackend::new(out, (900, 360)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let limit = runs.first().map_or(0.0, |(_, t)| t.hip_limit);
    let peak = runs
        .iter()
        .flat_map(|(_, t)| t.hip_knee.iter().flatten())
        .fold(limit, |a, &b| a.max(b));
    let t_end = runs
        .iter()
        .filter_map(|(_, t)| t.time.last())
        .fold(0.1f32, |a, &b| a.max(b));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "max over legs of |τ_hip − τ_knee| (N·m), inverted start",
            ("sans-serif", 16),
        )
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(50)
        .build_cartesian_2d(0f32..t_end, 0f32..peak * 1.05)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("s")
        .draw()
        .map_err(draw_err)?;
    let colors = [BLUE, RED];
    for (k, (name, t)) in runs.iter().enumerate() {
        let c = colors[k % 2];
        let pts = t
            .time
            .iter()
            .zip(&t.hip_knee)
            .map(|(x, l)| (*x, l.iter().take(NUM_LEGS).fold(0f32, |a, &b| a.max(b))));
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(1)))
            .map_err(draw_err)?
            .label(name.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, limit), (t_end, limit)],
            BLACK.stroke_width(2),
        ))
        .map_err(draw_err)?
        .label("limit")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)
}

/// Fig. 2: σ of the action rate and of the joint acceleration per joint, one line per policy.
fn draw_per_joint(table: &[Row], out: &Path) -> Result<(), ReportError> {
    let root = BitMapBackend::new(out, (1000, 360)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let panels = root.split_evenly((1, 2));
    let colors = [BLACK, BLUE, RED, GREEN];
    for (p, area) in panels.iter().enumerate() {
        let series = |r: &Row| {
            if p == 0 {
                r.sigma_action_rate_per_joint.clone()
            } else {
                r.sigma_joint_acceleration_per_joint.clone()
            }
        };
        let top = table.iter().flat_map(series).fold(1e-6f64, f64::max);
        let title = if p == 0 {
            "σ action rate per joint"
        } else {
            "σ joint acceleration per joint"
        };
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..11.0, 0f64..top * 1.05)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("joint (FL, FR, HL, HR × scap, hip, knee)")
            .draw()
            .map_err(draw_err)?;
        for (k, r) in table.iter().enumerate() {
            let c = colors[k % colors.len()];
            chart
                .draw_series(LineSeries::new(
                    series(r)
                        .into_iter()
                        .enumerate()
                        .map(|(j, v)| (j as f64, v)),
                    c.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(r.policy.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_std() {
        assert_eq!(mean_std(&[2.0]), (2.0, 0.0));
        let (m, s) = mean_std(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (s - 1.0).abs() < 1e-12);
    }

    #[test]
    fn families_are_the_seeded_stage_directories_in_seed_order() {
        let dir = std::env::temp_dir().join(format!("ars-report-fam-{}", std::process::id()));
        for d in ["ars-s10", "ars-s2", "ars-sx", "arsy-s1", "imitationnet-s1"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        assert_eq!(family_runs(&dir, "ars"), vec!["ars-s2", "ars-s10"]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
