//! The logs panel: the robot's MCAP files, the pull's progress bar, and where the verified file was saved.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Line;
use ratatui::widgets::{Block, Gauge, List, ListItem, ListState, Paragraph};
use ratatui::Frame;

use super::style;
use crate::panels::LogsPanel;

pub fn draw(frame: &mut Frame, area: Rect, p: &LogsPanel) {
    let block = Block::bordered().title(format!(" logs of {} (Enter: pull, Esc: close) ", p.robot));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let [list_area, gauge_area, result_area] = Layout::vertical([
        Constraint::Min(3),
        Constraint::Length(1),
        Constraint::Length(2),
    ])
    .areas(inner);
    match &p.entries {
        None => frame.render_widget(Paragraph::new("listing …"), list_area),
        Some(Err(e)) => frame.render_widget(
            Paragraph::new(Line::styled(format!("✗ {e}"), style::bad())),
            list_area,
        ),
        Some(Ok(entries)) if entries.is_empty() => {
            frame.render_widget(Paragraph::new("no recordings on this robot"), list_area)
        }
        Some(Ok(entries)) => {
            let items: Vec<ListItem> = entries
                .iter()
                .map(|e| {
                    let short = e.sha256.get(..12).unwrap_or(&e.sha256);
                    ListItem::new(format!(
                        "{:<36} {:>9} KiB  sha256 {short}…",
                        e.name,
                        e.bytes / 1024
                    ))
                })
                .collect();
            let list = List::new(items).highlight_style(style::selected());
            let mut state = ListState::default().with_selected(Some(p.selected));
            frame.render_stateful_widget(list, list_area, &mut state);
        }
    }
    if let Some((name, prog)) = &p.pulling {
        let ratio = if prog.total == 0 {
            1.0
        } else {
            prog.done as f64 / prog.total as f64
        };
        let ratio = ratio.clamp(0.0, 1.0);
        let gauge = Gauge::default().ratio(ratio).label(format!(
            "{name}: {} / {} KiB ({:.0}%)",
            prog.done / 1024,
            prog.total / 1024,
            100.0 * ratio
        ));
        frame.render_widget(gauge, gauge_area);
    }
    let result = match &p.last {
        None => Line::raw(""),
        Some(Ok(l)) => {
            let resumed = if l.resumed_from > 0 {
                format!(" (resumed at {} KiB)", l.resumed_from / 1024)
            } else {
                String::new()
            };
            Line::raw(format!(
                "✓ checksum verified{resumed}; saved to {}",
                l.path.display()
            ))
        }
        Some(Err(e)) => Line::styled(format!("✗ {e}"), style::bad()),
    };
    frame.render_widget(Paragraph::new(result), result_area);
}
