//! The disturbance panel: kind tabs, the preset, the fields (focused one marked) and the validation message.

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph};
use ratatui::Frame;

use super::style;
use crate::disturb_form::{DisturbForm, Kind};

pub fn draw(frame: &mut Frame, area: Rect, robot: &str, form: &DisturbForm) {
    let tabs: Vec<Span> = Kind::ALL
        .iter()
        .map(|&k| {
            if k == form.kind {
                Span::styled(format!(" [{}] ", k.label()), style::selected())
            } else {
                Span::raw(format!("  {}  ", k.label()))
            }
        })
        .collect();
    let mut lines = vec![
        Line::from(tabs),
        Line::raw(""),
        Line::raw(format!(
            "preset: {}   (PgDn: next preset)",
            form.preset_name()
        )),
        Line::raw(""),
    ];
    for (i, (label, value)) in form.kind.fields().iter().zip(&form.values).enumerate() {
        let text = format!(
            "{} {label:<24} {value}",
            if i == form.focus { "▶" } else { " " }
        );
        lines.push(if i == form.focus {
            Line::styled(format!("{text}▏"), style::title())
        } else {
            Line::raw(text)
        });
    }
    lines.push(Line::raw(""));
    if let Some(e) = &form.error {
        lines.push(Line::styled(format!("✗ {e}"), style::bad()));
    }
    lines.push(Line::styled(
        "←→ kind  Tab/↑↓ field  Enter send  Esc close",
        style::dim(),
    ));
    let block = Block::bordered().title(format!(" disturb {robot} (simulated) "));
    frame.render_widget(Paragraph::new(lines).block(block), area);
}
