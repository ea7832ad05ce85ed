//! The deploy panel: the policy path, its metadata as the agent's loader reads it (and whether a signature goes
//! with it), the target choices and the per-robot outcome of the last deploy or rollback.

use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Wrap};
use ratatui::Frame;

use super::style;
use crate::link::messages::Reply;
use crate::panels::{DeployPanel, DeployStage};

pub fn draw(frame: &mut Frame, area: Rect, p: &DeployPanel) {
    let mut lines = Vec::new();
    let cursor = if p.stage == DeployStage::Path {
        "▏"
    } else {
        ""
    };
    lines.push(Line::raw(format!("policy file: {}{cursor}", p.path)));
    match &p.summary {
        None => lines.push(Line::styled(
            "type a path and press Enter to load it",
            style::dim(),
        )),
        Some(Err(e)) => lines.push(Line::styled(format!("✗ rejected: {e}"), style::bad())),
        Some(Ok(s)) => {
            let opt = |v: &Option<String>| v.clone().unwrap_or_else(|| "-".into());
            lines.push(Line::raw(format!("  id        {}", s.policy_id)));
            lines.push(Line::raw(format!("  robot     {}  ({})", s.robot, s.kind)));
            lines.push(Line::raw(format!(
                "  dims      obs {} → act {}",
                s.obs_dim, s.act_dim
            )));
            for n in &s.networks {
                lines.push(Line::raw(format!("  network   {n}")));
            }
            lines.push(Line::raw(format!(
                "  run       {}  task {}",
                opt(&s.run_name),
                opt(&s.task)
            )));
            let eval = s
                .eval_success
                .map_or("-".into(), |e| format!("{:.1} %", 100.0 * e));
            lines.push(Line::raw(format!("  eval      success {eval}")));
            lines.push(Line::raw(format!("  created   {}", opt(&s.created_at))));
            lines.push(Line::raw(format!("  signature {}", s.signing())));
        }
    }
    lines.push(Line::raw(""));
    if p.stage == DeployStage::Choose {
        let one = p.robot.as_deref().unwrap_or("(no robot selected)");
        lines.push(Line::styled(
            format!("1 → {one}   a → all   c → canary {one} then all   b / B rollback {one} / all   e edit path"),
            style::title(),
        ));
    }
    if p.busy {
        lines.push(Line::raw("sending …"));
    }
    for o in &p.results {
        lines.push(match &o.reply {
            Reply::Ack => Line::raw(format!("  {} ack", o.robot)),
            Reply::Refused(why) => {
                Line::styled(format!("  {} refused: {why}", o.robot), style::bad())
            }
        });
    }
    let block = Block::bordered().title(" deploy (Esc: close) ");
    frame.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .block(block),
        area,
    );
}
