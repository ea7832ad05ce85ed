//! `console`: the operators' terminal (`console ui`) and the scriptable subcommands. Exit codes: see
//! `console::exit_code` (0 ok, 2 usage, 3 refused, 4 unreachable, 5 bad data, 1 internal).

use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;

use console::app::App;
use console::cli::{self, Cli, Command, UiArgs};
use console::exit_code::Exit;
use console::fixture_link::FixtureLink;
use console::policy_info::default_spec;
use console::runtime::{self, RunOptions};
use console::source::FleetLink;
use console::terminal::TerminalGuard;

/// Rate of the fake robots' state streams (the agent's default).
const FIXTURE_RATE_HZ: f64 = 50.0;

fn main() -> ExitCode {
    let cli = match cli::parse(std::env::args_os()) {
        Ok(c) => c,
        Err((exit, msg)) => {
            // --help and --version go to stdout with code 0; usage errors to stderr with code 2.
            let _ = if exit == Exit::Ok {
                write!(std::io::stdout(), "{msg}")
            } else {
                write!(std::io::stderr(), "{msg}")
            };
            return exit.into();
        }
    };
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("console: cannot start the async runtime: {e}");
            return Exit::Internal.into();
        }
    };
    rt.block_on(dispatch(cli)).into()
}

async fn dispatch(cli: Cli) -> Exit {
    let Some(n) = cli.fixture else {
        // The seam the lead wires: `ZenohLink::connect(...)` goes here and into `with_link`.
        eprintln!("console: no network client in this build yet; use --fixture N for the animated fake fleet");
        return Exit::Unreachable;
    };
    with_link(
        &cli,
        Arc::new(FixtureLink::new(usize::from(n), FIXTURE_RATE_HZ)),
    )
    .await
}

async fn with_link<L: FleetLink>(cli: &Cli, link: Arc<L>) -> Exit {
    match &cli.command {
        Command::Ui(args) => match ui(args, link).await {
            Ok(()) => Exit::Ok,
            Err(e) => {
                eprintln!("console: {e:#}");
                Exit::Internal
            }
        },
        cmd => {
            let timeout = Duration::from_secs_f64(cli.timeout);
            let (mut out, mut err) = (std::io::stdout(), std::io::stderr());
            console::commands::run(cmd, link, timeout, &mut out, &mut err).await
        }
    }
}

async fn ui<L: FleetLink>(args: &UiArgs, link: Arc<L>) -> anyhow::Result<()> {
    let mut app = App::new(default_spec(), args.log_dir.clone());
    app.default_policy.clone_from(&args.policy);
    let mut guard = TerminalGuard::enter().context("entering the terminal UI")?;
    let opts = RunOptions {
        fps: args.fps,
        keys: true,
        stop_after: None,
    };
    runtime::run(&mut guard.terminal, link, &mut app, opts).await?;
    Ok(())
}
