//! The UI loop: fleet updates, finished requests, key presses and the frame timer, multiplexed on tokio.
//! Generic over the backend (a real terminal or a `TestBackend` for the bench) and over the `FleetLink`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use ratatui::backend::Backend;
use ratatui::crossterm::event::{self, Event};
use ratatui::Terminal;
use tokio::sync::mpsc;
use tokio::time::Instant;

use crate::app::{App, Tone};
use crate::keymap;
use crate::link::messages::{DeployTargets, Update};
use crate::link::source::FleetLink;
use crate::panels::{Outcome, Request};
use crate::views;

/// How the loop runs.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Frames per second drawn.
    pub fps: f64,
    /// Read keys from the real terminal (off for the bench).
    pub keys: bool,
    /// Stop after this long (the bench); `None` runs until the user quits.
    pub stop_after: Option<Duration>,
}

/// What a run did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    pub frames: u64,
    pub updates: u64,
}

/// Runs the console until quit (or `stop_after`), reading keys from the terminal when `opts.keys`.
pub async fn run<B: Backend, L: FleetLink>(
    terminal: &mut Terminal<B>,
    link: Arc<L>,
    app: &mut App,
    opts: RunOptions,
) -> anyhow::Result<RunStats>
where
    B::Error: Send + Sync + 'static,
{
    let (key_tx, key_rx) = mpsc::channel(64);
    let stop_keys = Arc::new(AtomicBool::new(false));
    // Without a reader the sender stays here, so the loop's key branch simply never fires.
    let _idle_keys = if opts.keys {
        spawn_key_reader(key_tx, stop_keys.clone());
        None
    } else {
        Some(key_tx)
    };
    let result = run_with_keys(terminal, link, app, opts, key_rx).await;
    stop_keys.store(true, Ordering::Relaxed);
    result
}

/// The loop of [`run`] with key presses from `key_rx` (the terminal's reader there; a test's channel on a
/// `TestBackend`), mapped and handled exactly as typed ones. `opts.keys` is not looked at.
pub async fn run_with_keys<B: Backend, L: FleetLink>(
    terminal: &mut Terminal<B>,
    link: Arc<L>,
    app: &mut App,
    opts: RunOptions,
    mut key_rx: mpsc::Receiver<event::KeyEvent>,
) -> anyhow::Result<RunStats>
where
    B::Error: Send + Sync + 'static,
{
    let start = Instant::now();
    let mut updates = link.updates();
    let mut updates_open = true;
    let (out_tx, mut outcomes) = mpsc::channel::<Outcome>(256);
    let mut frame = tokio::time::interval(Duration::from_secs_f64(1.0 / opts.fps.max(0.5)));
    frame.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut stats = RunStats::default();
    let deadline = opts.stop_after.map(|d| start + d);
    loop {
        if app.quit || deadline.is_some_and(|d| Instant::now() >= d) {
            break Ok(stats);
        }
        tokio::select! {
            u = updates.recv(), if updates_open => match u {
                Some(u) => {
                    apply(app, &u, start, &mut stats);
                    // Drain the burst so one frame covers all robots' samples.
                    while let Ok(u) = updates.try_recv() {
                        apply(app, &u, start, &mut stats);
                    }
                }
                None => {
                    // Keep the UI up (logs and commands may still work) but stop polling a closed stream.
                    updates_open = false;
                    app.notify(Tone::Error, "the fleet update stream closed; the table is no longer live");
                }
            },
            Some(o) = outcomes.recv() => app.on_outcome(o),
            Some(key) = key_rx.recv() => {
                if let Some(action) = keymap::map(key, app.key_context()) {
                    if let Some(req) = app.handle(action) {
                        spawn_request(link.clone(), req, out_tx.clone(), app.log_dir.clone());
                    }
                }
            }
            _ = frame.tick() => {
                app.now = start.elapsed();
                if let Err(e) = terminal.draw(|f| views::draw(f, app)) {
                    break Err(anyhow::Error::new(e).context("drawing the console"));
                }
                stats.frames += 1;
            }
        }
    }
}

fn apply(app: &mut App, u: &Update, start: Instant, stats: &mut RunStats) {
    app.on_update(u, start.elapsed());
    stats.updates += 1;
}

/// Crossterm's reader blocks, so it gets its own thread; it polls so it can notice `stop`.
fn spawn_key_reader(tx: mpsc::Sender<event::KeyEvent>, stop: Arc<AtomicBool>) {
    std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            match event::poll(Duration::from_millis(100)) {
                Ok(true) => {
                    if let Ok(Event::Key(k)) = event::read() {
                        if tx.blocking_send(k).is_err() {
                            return;
                        }
                    }
                }
                Ok(false) => {}
                Err(_) => return,
            }
        }
    });
}

/// Runs one request as a task; its outcome (and a pull's progress) comes back on `out`.
pub fn spawn_request<L: FleetLink>(
    link: Arc<L>,
    req: Request,
    out: mpsc::Sender<Outcome>,
    log_dir: PathBuf,
) {
    tokio::spawn(async move {
        let outcome = match req {
            Request::Send { robot, command } => {
                let label = command.label();
                let result = link.send(&robot, command).await.map_err(|e| e.to_string());
                Outcome::Replied {
                    robot,
                    command: label,
                    result,
                }
            }
            Request::LogsList { robot } => {
                let result = link.logs_list(&robot).await.map_err(|e| e.to_string());
                Outcome::LogsListed { robot, result }
            }
            Request::LogsPull { robot, name } => {
                let (ptx, mut prx) = mpsc::channel(32);
                let forward = {
                    let (out, robot) = (out.clone(), robot.clone());
                    tokio::spawn(async move {
                        while let Some(progress) = prx.recv().await {
                            let msg = Outcome::PullProgress {
                                robot: robot.clone(),
                                progress,
                            };
                            if out.send(msg).await.is_err() {
                                return;
                            }
                        }
                    })
                };
                let result = link
                    .logs_pull(&robot, &name, &log_dir, ptx)
                    .await
                    .map_err(|e| e.to_string());
                // Progress first, then the result, so the bar never reappears after the pull.
                let _ = forward.await;
                Outcome::Pulled { robot, result }
            }
            Request::Deploy {
                targets,
                policy,
                canary,
            } => {
                let result = link
                    .deploy(targets, &policy, canary.as_deref())
                    .await
                    .map_err(|e| e.to_string());
                Outcome::Deployed {
                    rollback: false,
                    result,
                }
            }
            Request::Rollback { targets } => {
                let result = link.rollback(targets).await.map_err(|e| e.to_string());
                Outcome::Deployed {
                    rollback: true,
                    result,
                }
            }
        };
        let _ = out.send(outcome).await;
    });
}

/// `all` or a robot id.
pub fn parse_targets(s: &str) -> DeployTargets {
    if s == "all" {
        DeployTargets::All
    } else {
        DeployTargets::One(s.to_string())
    }
}
