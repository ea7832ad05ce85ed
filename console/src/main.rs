//! `console`: the operators' terminal (`console ui`), the scriptable subcommands and `console demo`. Without
//! `--fixture` every command talks to the robots through `ZenohLink` (`--connect`; without it, a `--zenoh-config`
//! file's own endpoints, else the agent binary's `tcp/127.0.0.1:7447`). Exit codes: see `console::exit_code` (0 ok, 2 usage, 3 refused, 4 unreachable,
//! 5 bad data, 1 internal).

use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;

use agent::policy::RobotSpec;

use console::app::{App, Tone};
use console::cli::{self, Cli, Command, DemoArgs, UiArgs};
use console::demo::{DemoFleet, DemoOptions};
use console::exit_code::Exit;
use console::link::fixture_link::FixtureLink;
use console::link::source::FleetLink;
use console::link::zenoh_link::{LinkOptions, ZenohLink};
use console::runtime::{self, RunOptions};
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
    if let Command::Demo(args) = &cli.command {
        return match demo(&cli, args).await {
            Ok(exit) => exit,
            Err(e) => {
                eprintln!("console demo: {e:#}");
                Exit::Internal
            }
        };
    }
    if let Command::Fleet {
        action: Some(action),
        ..
    } = &cli.command
    {
        // Files only: no robot description, no network.
        let (mut out, mut err) = (std::io::stdout(), std::io::stderr());
        return console::commands::fleet_files(action, &mut out, &mut err);
    }
    let spec = match cli.robot_spec() {
        Ok(spec) => spec,
        Err(e) => {
            eprintln!("console: {e}");
            return Exit::BadData;
        }
    };
    if let Some(n) = cli.fixture {
        let link = FixtureLink::new(usize::from(n), FIXTURE_RATE_HZ);
        return with_link(&cli, Arc::new(link), spec).await;
    }
    let mut opts = LinkOptions::new(cli.net_config(), &cli.operator);
    opts.timeout = Duration::from_secs_f64(cli.timeout);
    let link = match ZenohLink::connect(opts).await {
        Ok(l) => Arc::new(l),
        Err(e) => {
            eprintln!("console: cannot join the network: {e}");
            return Exit::Unreachable;
        }
    };
    let exit = with_link(&cli, link.clone(), spec).await;
    link.close().await;
    exit
}

async fn demo(cli: &Cli, args: &DemoArgs) -> anyhow::Result<Exit> {
    let policy = (!args.ui.policy.is_empty()).then(|| args.ui.policy.clone().into());
    let mut opts = DemoOptions {
        robots: usize::from(args.robots),
        robot: cli
            .robot
            .clone()
            .unwrap_or_else(|| DemoOptions::default().robot),
        policy,
        log_dir: args.record_dir.clone(),
        auto_recover: args.auto_recover,
        operator: cli.operator.clone(),
        timeout: Duration::from_secs_f64(cli.timeout),
        ..DemoOptions::default()
    };
    if args.headless {
        let mut out = std::io::stdout();
        let summary = console::demo::headless(&opts, args.seconds, &mut out).await?;
        return Ok(if summary.online == summary.robots {
            Exit::Ok
        } else {
            Exit::Unreachable
        });
    }
    if opts.log_dir.is_none() {
        // Recorded so the logs panel has something to list and pull.
        opts.log_dir = Some(std::env::temp_dir().join(format!("ars-demo-{}", std::process::id())));
    }
    let fleet = DemoFleet::start(&opts)
        .await
        .context("starting the simulated agents")?;
    let link = ZenohLink::connect(fleet.link_options(&opts.operator, opts.timeout)).await;
    let result = match link {
        Ok(link) => {
            let link = Arc::new(link);
            let mut ui_args_policy = args.ui.policy.clone();
            let note = match &fleet.policy {
                Some(p) => {
                    if ui_args_policy.is_empty() {
                        ui_args_policy = p.path.display().to_string();
                    }
                    (Tone::Info, format!("demo: {} robots running {} ({})", opts.robots, p.path.display(), p.origin))
                }
                None => (
                    Tone::Refused,
                    format!("demo: {} robots, no policy found (policies/ars.arspol, policies/standup.arspol, runs/*/policy.arspol): recover will be refused", opts.robots),
                ),
            };
            let ui_args = UiArgs {
                fps: args.ui.fps,
                log_dir: args.ui.log_dir.clone(),
                policy: ui_args_policy,
            };
            let r = ui(&ui_args, link.clone(), fleet.spec.clone(), Some(note)).await;
            link.close().await;
            r
        }
        Err(e) => Err(anyhow::Error::new(e).context("connecting to the simulated agents")),
    };
    // The terminal is restored by now, so the shutdown report is readable.
    for (id, report) in fleet.shutdown().await {
        match report {
            Ok(r) => eprintln!(
                "{id}: stopped after {} control ticks ({} missed deadlines)",
                r.ticks, r.stats.missed_deadlines
            ),
            Err(e) => eprintln!("{id}: did not stop cleanly: {e}"),
        }
    }
    result.map(|()| Exit::Ok)
}

async fn with_link<L: FleetLink>(cli: &Cli, link: Arc<L>, spec: RobotSpec) -> Exit {
    match &cli.command {
        Command::Ui(args) => match ui(args, link, spec, None).await {
            Ok(()) => Exit::Ok,
            Err(e) => {
                eprintln!("console: {e:#}");
                Exit::Internal
            }
        },
        cmd => {
            let timeout = Duration::from_secs_f64(cli.timeout);
            let (mut out, mut err) = (std::io::stdout(), std::io::stderr());
            console::commands::run(cmd, link, &spec, timeout, &mut out, &mut err).await
        }
    }
}

async fn ui<L: FleetLink>(
    args: &UiArgs,
    link: Arc<L>,
    spec: RobotSpec,
    note: Option<(Tone, String)>,
) -> anyhow::Result<()> {
    let mut app = App::new(spec, args.log_dir.clone());
    app.default_policy.clone_from(&args.policy);
    if let Some((tone, text)) = note {
        app.notify(tone, text);
    }
    let mut guard = TerminalGuard::enter().context("entering the terminal UI")?;
    let opts = RunOptions {
        fps: args.fps,
        keys: true,
        stop_after: None,
    };
    runtime::run(&mut guard.terminal, link, &mut app, opts).await?;
    Ok(())
}
