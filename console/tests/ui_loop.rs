//! The real UI loop (`runtime::run`) on a TestBackend with the fixture link: frames are drawn, updates flow in,
//! and the buffer shows the animated fleet; key presses fed to the loop (`runtime::run_with_keys`) open and close
//! overlays, and `q` ends it.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use console::app::{App, Screen};
use console::link::fixture_link::FixtureLink;
use console::panels::Panel;
use console::policy_info::default_spec;
use console::runtime::{self, RunOptions};
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Terminal;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn loop_draws_the_streaming_fleet() {
    let Ok(mut terminal) = Terminal::new(TestBackend::new(120, 30));
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    let link = Arc::new(FixtureLink::new(8, 50.0));
    let opts = RunOptions {
        fps: 20.0,
        keys: false,
        stop_after: Some(Duration::from_millis(600)),
    };
    let stats = runtime::run(&mut terminal, link, &mut app, opts).await;
    let Ok(stats) = stats else {
        panic!("{stats:?}");
    };
    assert!(stats.frames >= 5, "{stats:?}");
    // 8 liveliness + at least 15 rounds of 8 samples in 0.6 s at 50 Hz.
    assert!(stats.updates >= 8 + 8 * 15, "{stats:?}");
    let buf = terminal.backend().buffer();
    let text: String = buf.content().iter().map(|c| c.symbol()).collect();
    assert!(
        text.contains("8/8 online") && text.contains("r08"),
        "{text}"
    );
}

/// A link whose update stream is closed from the start and whose requests all fail.
struct ClosedLink;

impl console::link::source::FleetLink for ClosedLink {
    fn updates(&self) -> tokio::sync::mpsc::Receiver<console::link::messages::Update> {
        tokio::sync::mpsc::channel(1).1
    }
    async fn send(
        &self,
        _: &str,
        _: console::link::messages::OperatorCommand,
    ) -> Result<console::link::messages::Reply, console::link::source::LinkError> {
        Err(console::link::source::LinkError::Closed)
    }
    async fn logs_list(
        &self,
        _: &str,
    ) -> Result<Vec<console::link::messages::LogEntry>, console::link::source::LinkError> {
        Err(console::link::source::LinkError::Closed)
    }
    async fn logs_pull(
        &self,
        _: &str,
        _: &str,
        _: &std::path::Path,
        _: tokio::sync::mpsc::Sender<console::link::messages::PullProgress>,
    ) -> Result<console::link::messages::PulledLog, console::link::source::LinkError> {
        Err(console::link::source::LinkError::Closed)
    }
    async fn deploy(
        &self,
        _: console::link::messages::DeployTargets,
        _: &std::path::Path,
        _: Option<&str>,
    ) -> Result<Vec<console::link::messages::DeployOutcome>, console::link::source::LinkError> {
        Err(console::link::source::LinkError::Closed)
    }
    async fn rollback(
        &self,
        _: console::link::messages::DeployTargets,
    ) -> Result<Vec<console::link::messages::DeployOutcome>, console::link::source::LinkError> {
        Err(console::link::source::LinkError::Closed)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_closed_update_stream_is_reported_and_the_ui_keeps_drawing() {
    let Ok(mut terminal) = Terminal::new(TestBackend::new(100, 12));
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    let opts = RunOptions {
        fps: 20.0,
        keys: false,
        stop_after: Some(Duration::from_millis(300)),
    };
    let stats = runtime::run(&mut terminal, Arc::new(ClosedLink), &mut app, opts).await;
    assert!(stats.is_ok_and(|s| s.frames >= 3 && s.updates == 0));
    assert!(app
        .feedback
        .is_some_and(|f| f.text.contains("stream closed")));
    let text: String = terminal
        .backend()
        .buffer()
        .content()
        .iter()
        .map(|c| c.symbol())
        .collect();
    assert!(text.contains("No robots on the network yet"), "{text}");
}

/// Runs the loop on `terminal` with `keys` typed one by one, `gap` apart after an initial `gap`; stops at `limit`.
async fn typed(
    terminal: &mut Terminal<TestBackend>,
    app: &mut App,
    link: Arc<FixtureLink>,
    keys: &[KeyCode],
    gap: Duration,
    limit: Duration,
) -> (runtime::RunStats, Duration) {
    let (tx, rx) = tokio::sync::mpsc::channel(16);
    let keys = keys.to_vec();
    tokio::spawn(async move {
        for code in keys {
            tokio::time::sleep(gap).await;
            if tx
                .send(KeyEvent::new(code, KeyModifiers::NONE))
                .await
                .is_err()
            {
                return;
            }
        }
        // Held open until the loop ends, as the terminal's reader is.
        tx.closed().await;
    });
    let opts = RunOptions {
        fps: 20.0,
        keys: false,
        stop_after: Some(limit),
    };
    let t0 = std::time::Instant::now();
    let stats = runtime::run_with_keys(terminal, link, app, opts, rx).await;
    match stats {
        Ok(s) => (s, t0.elapsed()),
        Err(e) => panic!("the loop failed: {e:#}"),
    }
}

/// A line of the help overlay (the status bar says `? help` at all times).
const HELP_LINE: &str = "open detail / back to fleet";

fn screen_text(terminal: &Terminal<TestBackend>) -> String {
    terminal
        .backend()
        .buffer()
        .content()
        .iter()
        .map(|c| c.symbol())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keys_through_the_loop_open_and_close_overlays_and_q_ends_it() {
    let Ok(mut terminal) = Terminal::new(TestBackend::new(120, 40));
    let mut app = App::new(default_spec(), PathBuf::from("/tmp/unused"));
    let link = Arc::new(FixtureLink::new(4, 50.0));
    let gap = Duration::from_millis(150);
    let limit = Duration::from_millis(2000);

    // Enter opens the selected robot's detail, `?` the help overlay on top.
    let keys = [KeyCode::Enter, KeyCode::Char('?')];
    let (stats, took) = typed(&mut terminal, &mut app, link.clone(), &keys, gap, limit).await;
    assert!(took >= limit && stats.frames >= 10, "{stats:?} in {took:?}");
    assert_eq!(app.screen, Screen::Detail("r01".into()));
    assert!(matches!(app.panel, Panel::Help));
    assert!(screen_text(&terminal).contains(HELP_LINE));

    // Esc closes the overlay, a second Esc goes back to the fleet; a filter takes `q` as a letter, Esc clears it.
    let keys = [
        KeyCode::Esc,
        KeyCode::Esc,
        KeyCode::Char('/'),
        KeyCode::Char('q'),
    ];
    let (_, took) = typed(&mut terminal, &mut app, link.clone(), &keys, gap, limit).await;
    assert!(took >= limit && !app.quit, "q in the filter must not quit");
    assert_eq!(
        (app.screen.clone(), app.filter.as_str()),
        (Screen::Fleet, "q")
    );
    let keys = [KeyCode::Esc];
    typed(&mut terminal, &mut app, link.clone(), &keys, gap, limit).await;
    assert!(matches!(app.panel, Panel::None));
    let text = screen_text(&terminal);
    assert!(
        !text.contains(HELP_LINE) && text.contains("4/4 online"),
        "{text}"
    );

    // `q` on the fleet screen ends the loop at once (well before its 10 s limit), cleanly.
    let (stats, took) = typed(
        &mut terminal,
        &mut app,
        link,
        &[KeyCode::Char('q')],
        gap,
        Duration::from_secs(10),
    )
    .await;
    assert!(
        app.quit && took < Duration::from_secs(3),
        "{stats:?} in {took:?}"
    );
    assert!(stats.frames >= 1, "it drew until the key: {stats:?}");
}
