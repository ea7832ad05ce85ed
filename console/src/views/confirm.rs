//! The confirmation dialog shown before re-arming from e-stop and before deploying or rolling back.

use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Wrap};
use ratatui::Frame;

use super::style;
use crate::panels::Confirm;

pub fn draw(frame: &mut Frame, area: Rect, c: &Confirm) {
    let lines = vec![
        Line::styled(c.question.as_str(), style::title()),
        Line::raw("[y] yes    [n] no"),
    ];
    let block = Block::bordered()
        .title(" confirm ")
        .border_style(Style::new().fg(Color::Yellow));
    frame.render_widget(
        Paragraph::new(lines).wrap(Wrap { trim: true }).block(block),
        area,
    );
}
