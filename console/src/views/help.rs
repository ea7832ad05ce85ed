//! The help overlay: every key binding, grouped by where it applies.

use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph};
use ratatui::Frame;

use super::style;

const KEYS: &[(&str, &[(&str, &str)])] = &[
    (
        "fleet / detail",
        &[
            ("↑↓ j k", "select robot"),
            ("Enter / Esc", "open detail / back to fleet"),
            ("s / S", "next sort column / reverse order"),
            ("/", "filter (Enter keeps, Esc clears)"),
            ("q, Ctrl-C", "quit"),
        ],
    ),
    (
        "commands to the selected robot",
        &[
            ("r", "recover (ARS active)"),
            ("d", "damp"),
            ("t", "stand"),
            ("e, Space, Ctrl-E", "E-STOP (latched, works in any panel)"),
            ("A", "re-arm from e-stop (asks first)"),
        ],
    ),
    (
        "panels",
        &[
            (
                "x",
                "disturb a simulated robot: ←→ kind, Tab field, PgDn preset, Enter send",
            ),
            (
                "l",
                "logs: ↑↓ choose, Enter pull (resumes, verifies checksum)",
            ),
            (
                "p",
                "deploy: path + Enter, then 1 one / a all / c canary / b B rollback / e edit path",
            ),
        ],
    ),
];

pub fn draw(frame: &mut Frame, area: Rect) {
    let mut lines = Vec::new();
    for (group, keys) in KEYS {
        lines.push(Line::styled(*group, style::title()));
        for (k, what) in *keys {
            lines.push(Line::raw(format!("  {k:<18} {what}")));
        }
        lines.push(Line::raw(""));
    }
    lines.push(Line::styled("any key closes this help", style::dim()));
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" help ")),
        area,
    );
}
