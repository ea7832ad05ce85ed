//! Key → `Action`: a pure mapping, so every binding is unit-tested without a terminal. What a key means depends
//! on what has focus (`KeyContext`): the fleet/detail screens, a text field, a list, a confirmation or help.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// Where key presses go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyContext {
    /// Fleet table or robot detail.
    Screen,
    /// A text field (filter, disturbance values, policy path).
    Text,
    /// A list to pick from (logs, deploy targets).
    List,
    Confirm,
    Help,
}

/// Commands that go to the selected robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotKey {
    Recover,
    Damp,
    Stand,
    Estop,
    Rearm,
}

/// Everything the user can ask the app to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Quit,
    ToggleHelp,
    Up,
    Down,
    /// Open the selected robot / submit a field / pick a list item.
    Enter,
    /// Close the topmost panel or go back to the fleet.
    Back,
    NextSortColumn,
    ReverseSort,
    StartFilter,
    Robot(RobotKey),
    OpenDisturb,
    OpenLogs,
    OpenDeploy,
    /// Text editing.
    Char(char),
    Backspace,
    NextField,
    PrevField,
    /// Left / right: disturbance kind in the panel.
    Left,
    Right,
    NextPreset,
    Yes,
    No,
}

/// The action for `key` in `ctx`, or `None` when the key means nothing there.
pub fn map(key: KeyEvent, ctx: KeyContext) -> Option<Action> {
    if key.kind == KeyEventKind::Release {
        return None;
    }
    let ctrl = key.modifiers.contains(KeyModifiers::CONTROL);
    if ctrl && matches!(key.code, KeyCode::Char('c')) {
        return Some(Action::Quit);
    }
    // E-stop is one key from anywhere except while typing (where the letter is text) — Ctrl-E there.
    if ctrl && matches!(key.code, KeyCode::Char('e')) {
        return Some(Action::Robot(RobotKey::Estop));
    }
    match ctx {
        KeyContext::Screen => screen(key.code),
        KeyContext::Text => text(key.code),
        KeyContext::List => list(key.code),
        KeyContext::Confirm => match key.code {
            KeyCode::Char('y') | KeyCode::Char('Y') | KeyCode::Enter => Some(Action::Yes),
            KeyCode::Char('n') | KeyCode::Char('N') | KeyCode::Esc => Some(Action::No),
            _ => None,
        },
        KeyContext::Help => match key.code {
            KeyCode::Char('q') => Some(Action::Quit),
            _ => Some(Action::ToggleHelp),
        },
    }
}

fn screen(code: KeyCode) -> Option<Action> {
    Some(match code {
        KeyCode::Char('q') => Action::Quit,
        KeyCode::Char('?') | KeyCode::F(1) => Action::ToggleHelp,
        KeyCode::Up | KeyCode::Char('k') => Action::Up,
        KeyCode::Down | KeyCode::Char('j') => Action::Down,
        KeyCode::Enter => Action::Enter,
        KeyCode::Esc | KeyCode::Backspace => Action::Back,
        KeyCode::Char('s') => Action::NextSortColumn,
        KeyCode::Char('S') => Action::ReverseSort,
        KeyCode::Char('/') => Action::StartFilter,
        KeyCode::Char('r') => Action::Robot(RobotKey::Recover),
        KeyCode::Char('d') => Action::Robot(RobotKey::Damp),
        KeyCode::Char('t') => Action::Robot(RobotKey::Stand),
        KeyCode::Char('e') | KeyCode::Char(' ') => Action::Robot(RobotKey::Estop),
        KeyCode::Char('A') => Action::Robot(RobotKey::Rearm),
        KeyCode::Char('x') => Action::OpenDisturb,
        KeyCode::Char('l') => Action::OpenLogs,
        KeyCode::Char('p') => Action::OpenDeploy,
        _ => return None,
    })
}

fn text(code: KeyCode) -> Option<Action> {
    Some(match code {
        KeyCode::Enter => Action::Enter,
        KeyCode::Esc => Action::Back,
        KeyCode::Backspace => Action::Backspace,
        KeyCode::Tab | KeyCode::Down => Action::NextField,
        KeyCode::BackTab | KeyCode::Up => Action::PrevField,
        KeyCode::Left => Action::Left,
        KeyCode::Right => Action::Right,
        KeyCode::PageDown | KeyCode::F(2) => Action::NextPreset,
        KeyCode::Char(c) => Action::Char(c),
        _ => return None,
    })
}

fn list(code: KeyCode) -> Option<Action> {
    Some(match code {
        KeyCode::Up | KeyCode::Char('k') => Action::Up,
        KeyCode::Down | KeyCode::Char('j') => Action::Down,
        KeyCode::Enter => Action::Enter,
        KeyCode::Esc | KeyCode::Char('q') => Action::Back,
        KeyCode::Char(c) => Action::Char(c),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn screen_keys_map_to_robot_commands() {
        let c = KeyContext::Screen;
        assert_eq!(
            map(k(KeyCode::Char('r')), c),
            Some(Action::Robot(RobotKey::Recover))
        );
        assert_eq!(
            map(k(KeyCode::Char('d')), c),
            Some(Action::Robot(RobotKey::Damp))
        );
        assert_eq!(
            map(k(KeyCode::Char('t')), c),
            Some(Action::Robot(RobotKey::Stand))
        );
        assert_eq!(
            map(k(KeyCode::Char(' ')), c),
            Some(Action::Robot(RobotKey::Estop))
        );
        assert_eq!(
            map(k(KeyCode::Char('A')), c),
            Some(Action::Robot(RobotKey::Rearm))
        );
        // Lower-case `a` does nothing: re-arming takes a deliberate Shift.
        assert_eq!(map(k(KeyCode::Char('a')), c), None);
    }

    #[test]
    fn letters_are_text_while_typing_but_ctrl_e_still_estops() {
        assert_eq!(
            map(k(KeyCode::Char('e')), KeyContext::Text),
            Some(Action::Char('e'))
        );
        let ctrl_e = KeyEvent::new(KeyCode::Char('e'), KeyModifiers::CONTROL);
        assert_eq!(
            map(ctrl_e, KeyContext::Text),
            Some(Action::Robot(RobotKey::Estop))
        );
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(map(ctrl_c, KeyContext::Confirm), Some(Action::Quit));
    }

    #[test]
    fn confirmation_takes_only_yes_or_no() {
        let c = KeyContext::Confirm;
        assert_eq!(map(k(KeyCode::Char('y')), c), Some(Action::Yes));
        assert_eq!(map(k(KeyCode::Esc), c), Some(Action::No));
        assert_eq!(map(k(KeyCode::Char('r')), c), None);
    }

    #[test]
    fn any_key_closes_help() {
        assert_eq!(
            map(k(KeyCode::Char('x')), KeyContext::Help),
            Some(Action::ToggleHelp)
        );
        assert_eq!(
            map(k(KeyCode::Char('q')), KeyContext::Help),
            Some(Action::Quit)
        );
    }

    #[test]
    fn releases_are_ignored() {
        let mut e = k(KeyCode::Char('r'));
        e.kind = KeyEventKind::Release;
        assert_eq!(map(e, KeyContext::Screen), None);
    }
}
