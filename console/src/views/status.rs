//! The header (fleet size, sort, filter, key hint) and the feedback line (latest ack / refusal / error).

use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;
use ratatui::Frame;

use super::style;
use crate::app::App;
use crate::panels::Panel;

pub fn header(frame: &mut Frame, area: Rect, app: &App) {
    let online = app.fleet.iter().filter(|r| r.online).count();
    let mut spans = vec![
        Span::styled(" ARS fleet console ", style::title()),
        Span::raw(format!(
            "│ {online}/{} online │ sort: {}{} ",
            app.fleet.len(),
            app.sort.column.title(),
            if app.sort.descending { " ▼" } else { " ▲" }
        )),
    ];
    if app.panel == Panel::Filter {
        spans.push(Span::styled(
            format!("│ filter: {}▏", app.filter),
            style::title(),
        ));
    } else if !app.filter.is_empty() {
        spans.push(Span::raw(format!("│ filter: {} ", app.filter)));
    }
    spans.push(Span::styled("│ ? help", style::dim()));
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
}

pub fn feedback(frame: &mut Frame, area: Rect, app: &App) {
    let line = match &app.feedback {
        Some(f) => Line::styled(format!(" {}", f.text), style::tone(f.tone)),
        None => Line::styled(
            " r recover  d damp  t stand  e/space ESTOP  A rearm  x disturb  l logs  p deploy",
            style::dim(),
        ),
    };
    frame.render_widget(Paragraph::new(line), area);
}
