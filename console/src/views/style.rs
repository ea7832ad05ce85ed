//! Colours shared by the views: one meaning per colour across the console.

use ratatui::style::{Color, Modifier, Style};

use crate::app::Tone;
use crate::link::messages::Mode;

pub fn mode(mode: Option<Mode>) -> Style {
    let c = match mode {
        Some(Mode::Estop) => {
            return Style::new()
                .fg(Color::White)
                .bg(Color::Red)
                .add_modifier(Modifier::BOLD)
        }
        Some(Mode::Recover) => Color::Cyan,
        Some(Mode::Stand) => Color::Green,
        Some(Mode::Damp) => Color::Yellow,
        None => Color::DarkGray,
    };
    Style::new().fg(c)
}

pub fn tone(tone: Tone) -> Style {
    Style::new().fg(match tone {
        Tone::Info => Color::Gray,
        Tone::Ok => Color::Green,
        Tone::Refused => Color::Yellow,
        Tone::Error => Color::Red,
    })
}

pub fn title() -> Style {
    Style::new().add_modifier(Modifier::BOLD)
}

pub fn dim() -> Style {
    Style::new().fg(Color::DarkGray)
}

pub fn bad() -> Style {
    Style::new().fg(Color::Red).add_modifier(Modifier::BOLD)
}

pub fn selected() -> Style {
    Style::new().add_modifier(Modifier::REVERSED)
}

/// Colours cycled through chart series.
pub const SERIES: [Color; 6] = [
    Color::Cyan,
    Color::Magenta,
    Color::Yellow,
    Color::Green,
    Color::Blue,
    Color::LightRed,
];
