//! The real UI loop (`runtime::run`) on a TestBackend with the fixture link: frames are drawn, updates flow in,
//! and the buffer shows the animated fleet.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use console::app::App;
use console::fixture_link::FixtureLink;
use console::policy_info::default_spec;
use console::runtime::{self, RunOptions};
use ratatui::backend::TestBackend;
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

impl console::source::FleetLink for ClosedLink {
    fn updates(&self) -> tokio::sync::mpsc::Receiver<console::messages::Update> {
        tokio::sync::mpsc::channel(1).1
    }
    async fn send(
        &self,
        _: &str,
        _: console::messages::OperatorCommand,
    ) -> Result<console::messages::Reply, console::source::LinkError> {
        Err(console::source::LinkError::Closed)
    }
    async fn logs_list(
        &self,
        _: &str,
    ) -> Result<Vec<console::messages::LogEntry>, console::source::LinkError> {
        Err(console::source::LinkError::Closed)
    }
    async fn logs_pull(
        &self,
        _: &str,
        _: &str,
        _: &std::path::Path,
        _: tokio::sync::mpsc::Sender<console::messages::PullProgress>,
    ) -> Result<console::messages::PulledLog, console::source::LinkError> {
        Err(console::source::LinkError::Closed)
    }
    async fn deploy(
        &self,
        _: console::messages::DeployTargets,
        _: &std::path::Path,
        _: Option<&str>,
    ) -> Result<Vec<console::messages::DeployOutcome>, console::source::LinkError> {
        Err(console::source::LinkError::Closed)
    }
    async fn rollback(
        &self,
        _: console::messages::DeployTargets,
    ) -> Result<Vec<console::messages::DeployOutcome>, console::source::LinkError> {
        Err(console::source::LinkError::Closed)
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
