//! The fleet table: one row per robot, sortable and filterable, with an empty state instead of an empty grid.

use ratatui::layout::{Constraint, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Cell, Paragraph, Row, Table, TableState};
use ratatui::Frame;

use super::style;
use crate::app::App;
use crate::fleet::Column;
use crate::model::RobotView;

pub const EMPTY_FLEET: &str = "No robots on the network yet — waiting for liveliness tokens.";

pub fn draw(frame: &mut Frame, area: Rect, app: &App) {
    let block = Block::bordered().title(" fleet ");
    let rows = app.fleet.rows(&app.filter, app.sort);
    if rows.is_empty() {
        let text = if app.fleet.is_empty() {
            EMPTY_FLEET.to_string()
        } else {
            format!(
                "No robot matches the filter {:?} ({} hidden).",
                app.filter,
                app.fleet.len()
            )
        };
        frame.render_widget(
            Paragraph::new(Line::styled(text, style::dim())).block(block),
            area,
        );
        return;
    }
    let header = Row::new(Column::ALL.iter().map(|&c| {
        let mark = match (c == app.sort.column, app.sort.descending) {
            (false, _) => "",
            (true, false) => " ▲",
            (true, true) => " ▼",
        };
        Cell::from(format!("{}{mark}", c.title()))
    }))
    .style(style::title());
    let selected = app
        .selected
        .as_ref()
        .and_then(|s| rows.iter().position(|r| &r.id == s));
    let body = rows.iter().map(|r| row(r, app));
    let widths = [
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Min(14),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(8),
        Constraint::Length(9),
        Constraint::Length(10),
    ];
    let table = Table::new(body, widths)
        .header(header)
        .block(block)
        .row_highlight_style(style::selected());
    let mut state = TableState::default().with_selected(selected);
    frame.render_stateful_widget(table, area, &mut state);
}

fn row<'a>(r: &'a RobotView, app: &App) -> Row<'a> {
    let seen = if r.online {
        format!("{:.1}s", r.age(app.now).as_secs_f32())
    } else {
        "offline".into()
    };
    let upright = if r.mode.is_none() {
        Span::styled("-", style::dim())
    } else if r.upright {
        Span::raw("yes")
    } else {
        Span::styled("NO", style::bad())
    };
    let latency = r
        .latency
        .map_or("-".into(), |l| format!("{:.1}ms", l.as_secs_f64() * 1e3));
    let row = Row::new([
        Cell::from(r.id.as_str()),
        Cell::from(Span::styled(r.mode_label(), style::mode(r.mode))),
        Cell::from(r.policy_id.as_str()),
        Cell::from(format!("{:.2}m", r.base_height)),
        Cell::from(upright),
        Cell::from(seen),
        Cell::from(latency),
        Cell::from(r.lease_holder.as_deref().unwrap_or("-")),
    ]);
    if r.online {
        row
    } else {
        row.style(style::dim())
    }
}
