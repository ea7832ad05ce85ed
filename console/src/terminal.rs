//! The real terminal: raw mode + alternate screen on entry, restored on every way out — normal exit, an error
//! returned with `?` (the guard's `Drop`) and a panic (ratatui's hook, installed by `try_init`).

use ratatui::DefaultTerminal;

/// Holds the terminal in TUI mode; dropping it restores the user's terminal.
pub struct TerminalGuard {
    pub terminal: DefaultTerminal,
}

impl TerminalGuard {
    /// Enters the TUI. `ratatui::try_init` also chains a panic hook that restores the terminal before the
    /// panic message is printed, so a crash never leaves the shell in raw mode.
    pub fn enter() -> std::io::Result<TerminalGuard> {
        Ok(TerminalGuard {
            terminal: ratatui::try_init()?,
        })
    }
}

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        ratatui::restore();
    }
}
