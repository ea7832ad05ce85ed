//! Drawing: one function per view, all reading `App` and nothing else, so a `TestBackend` frame shows exactly
//! what the terminal would.

mod confirm;
mod deploy;
mod detail;
mod disturb;
mod fleet_table;
mod help;
mod logs;
mod status;
mod style;

use ratatui::layout::{Constraint, Layout};
use ratatui::widgets::Clear;
use ratatui::Frame;

use crate::app::{App, Screen};
use crate::panels::Panel;

/// Draws the whole console: header, screen, feedback line, and the open panel on top.
pub fn draw(frame: &mut Frame, app: &App) {
    let [header, body, feedback] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(3),
        Constraint::Length(1),
    ])
    .areas(frame.area());
    status::header(frame, header, app);
    match &app.screen {
        Screen::Fleet => fleet_table::draw(frame, body, app),
        Screen::Detail(id) => detail::draw(frame, body, app, id),
    }
    status::feedback(frame, feedback, app);
    let popup =
        |w: u16, h: u16| body.centered(Constraint::Percentage(w), Constraint::Percentage(h));
    match &app.panel {
        Panel::None | Panel::Filter => {}
        Panel::Help => {
            let area = popup(70, 90);
            frame.render_widget(Clear, area);
            help::draw(frame, area);
        }
        Panel::Confirm(c) => {
            let area = body.centered(Constraint::Percentage(60), Constraint::Length(5));
            frame.render_widget(Clear, area);
            confirm::draw(frame, area, c);
        }
        Panel::Disturb { robot, form } => {
            let area = popup(70, 70);
            frame.render_widget(Clear, area);
            disturb::draw(frame, area, robot, form);
        }
        Panel::Logs(p) => {
            let area = popup(80, 70);
            frame.render_widget(Clear, area);
            logs::draw(frame, area, p);
        }
        Panel::Deploy(p) => {
            let area = popup(80, 85);
            frame.render_widget(Clear, area);
            deploy::draw(frame, area, p);
        }
    }
}
