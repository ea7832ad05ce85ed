//! The command line: `console ui`, and the scriptable subcommands. Parsing is separate from running so tests
//! check that bad input maps to exit code 2.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use agent::net_config::{NetArgs, NetConfig};

use crate::exit_code::Exit;

#[derive(Debug, Parser)]
#[command(
    name = "console",
    about = "Operators' terminal for the ARS fleet",
    version
)]
pub struct Cli {
    /// Talk to N animated fake robots instead of the network (preview and tests).
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u16).range(0..=500))]
    pub fixture: Option<u16>,
    /// Seconds to wait for a robot's answer.
    #[arg(long, global = true, default_value_t = 3.0, value_parser = positive_secs)]
    pub timeout: f64,
    #[command(flatten)]
    pub net: NetArgs,
    /// Operator name the robots see as the lease holder.
    #[arg(long, global = true, default_value = "console", value_parser = operator)]
    pub operator: String,
    /// The robot description (TOML) the fleet runs: a policy is checked against it before it is deployed, and the
    /// demo's simulated robots run it. Default: the shipped aidin8.
    // Its own id: the subcommands' positional `robot` (a robot id) shares the name.
    #[arg(id = "robot_toml", long = "robot", global = true, value_name = "TOML")]
    pub robot: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// What policies must fit: the `--robot` description's name and sizes, else the shipped aidin8's. The error
    /// names the file and what is wrong with it.
    pub fn robot_spec(&self) -> Result<agent::policy::RobotSpec, sim::SimError> {
        match &self.robot {
            None => Ok(crate::policy_info::default_spec()),
            Some(path) => sim::Robot::load(path).map(|r| crate::policy_info::spec_of(&r)),
        }
    }

    /// The network settings: a config file's own connect endpoints stand unless `--connect` is given; the default
    /// endpoint applies only when there is no config file (as the agent's `--listen`).
    pub fn net_config(&self) -> NetConfig {
        self.net.client()
    }
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The terminal UI.
    Ui(UiArgs),
    /// Robots on the network with their state; `fleet init` and `fleet add` make a secured fleet's files.
    #[command(args_conflicts_with_subcommands = true)]
    Fleet {
        #[arg(long)]
        json: bool,
        #[command(subcommand)]
        action: Option<FleetAction>,
    },
    /// A mode command to one robot.
    Cmd { robot: String, verb: Verb },
    /// Kick a simulated robot: an impulse in a horizontal direction at a point of the base.
    Kick {
        robot: String,
        /// Direction in degrees, 0 = +x (forward), 90 = +y (left).
        #[arg(long, default_value_t = 90.0, allow_negative_numbers = true)]
        dir: f32,
        /// Impulse (N·s).
        #[arg(long, default_value_t = 80.0)]
        impulse: f32,
        /// Point of the base, x,y,z (m).
        #[arg(long, default_value = "0,0,0.05", value_parser = vec3, allow_hyphen_values = true)]
        point: [f32; 3],
        /// Duration (s).
        #[arg(long, default_value_t = 0.1)]
        duration: f32,
    },
    /// Change a simulated robot's base velocity by Δv x,y,z (m/s).
    Push {
        robot: String,
        #[arg(value_parser = vec3, allow_hyphen_values = true)]
        dv: [f32; 3],
    },
    /// Turn a simulated robot over and drop it from HEIGHT (m).
    Flip {
        robot: String,
        #[arg(long, default_value_t = 0.3)]
        height: f32,
    },
    /// Drop a simulated robot from HEIGHT (m) with roll,pitch,yaw in degrees.
    Drop {
        robot: String,
        #[arg(long)]
        height: f32,
        #[arg(long, default_value = "0,0,0", value_parser = vec3, allow_hyphen_values = true)]
        rpy: [f32; 3],
    },
    /// A robot's MCAP logs.
    Logs {
        #[command(subcommand)]
        action: LogsAction,
    },
    /// Push a policy file to one robot or all (`all`), optionally through a canary first.
    Deploy {
        target: String,
        policy: PathBuf,
        #[arg(long)]
        canary: Option<String>,
    },
    /// Swap back to the previous policy on one robot or all.
    Rollback { target: String },
    /// N simulated agents in this process on loopback, and the TUI on top (or a headless run).
    Demo(DemoArgs),
    /// Print a robot's state as it streams (one line per sample).
    Watch {
        robot: String,
        /// Stop after this many samples.
        #[arg(long)]
        count: Option<u64>,
    },
}

#[derive(Debug, Args)]
pub struct UiArgs {
    /// Frames per second.
    #[arg(long, default_value_t = 20.0, value_parser = fps)]
    pub fps: f64,
    /// Where pulled logs are saved.
    #[arg(long, default_value = "pulled-logs")]
    pub log_dir: PathBuf,
    /// Pre-filled policy path in the deploy panel.
    #[arg(long, default_value = "")]
    pub policy: String,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Simulated robots (ids r1..rN).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..=50))]
    pub robots: u16,
    /// No TUI: run for --seconds, print a fleet summary, exit 0 if every robot was online.
    #[arg(long)]
    pub headless: bool,
    /// How long a headless run lasts.
    #[arg(long, default_value_t = 5.0, value_parser = positive_secs)]
    pub seconds: f64,
    /// Where the agents record MCAP logs (one folder per robot); default: a folder under the system temp dir.
    #[arg(long)]
    pub record_dir: Option<PathBuf>,
    /// Robots start recovering by themselves when they fall.
    #[arg(long)]
    pub auto_recover: bool,
    /// `--policy` here is also the policy the agents run; default: policies/ars.arspol, else
    /// policies/standup.arspol, else the newest runs/*/policy.arspol, else none.
    #[command(flatten)]
    pub ui: UiArgs,
}

/// `console fleet init|add`: the files of a secured fleet (`console::fleet_init`); no network.
#[derive(Debug, Subcommand)]
pub enum FleetAction {
    /// Make a secured fleet in DIR, or complete the one there.
    ///
    /// The fleet CA, each node's certificate and key, the passwords, the router's config with the ACL for exactly
    /// these members, and each client's config. Existing keys, certificates and passwords are kept.
    Init(FleetInitArgs),
    /// Add robots (and operators) to the fleet in DIR.
    ///
    /// Their certificates, keys, passwords, ACL entries and configs; what exists is kept.
    Add(FleetAddArgs),
}

#[derive(Debug, Args)]
pub struct FleetInitArgs {
    /// Robot ids, comma-separated (subjects `agent-<id>`).
    #[arg(long, value_name = "IDS", value_delimiter = ',', value_parser = fleet_robot)]
    pub robots: Vec<String>,
    /// The fleet's folder (new, empty, or made by `console fleet init`).
    #[arg(long, value_name = "DIR")]
    pub dir: PathBuf,
    /// Operators (the console), comma-separated. Default for a new fleet: `operator`.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', value_parser = fleet_operator)]
    pub operators: Option<Vec<String>>,
    /// The trainer's name (`trainer push`). Default: `trainer`.
    #[arg(long, value_name = "NAME", value_parser = fleet_trainer)]
    pub trainer: Option<String>,
    /// A name the router is reached by, in its certificate (repeatable); clients dial the first. Default:
    /// localhost and 127.0.0.1.
    #[arg(long = "router-host", value_name = "HOST", value_parser = fleet_host)]
    pub router_hosts: Vec<String>,
    /// Validity of the node certificates made by this and later runs, in days. Default: 365.
    #[arg(long, value_name = "DAYS", value_parser = clap::value_parser!(u32).range(1..=3650))]
    pub days: Option<u32>,
}

#[derive(Debug, Args)]
pub struct FleetAddArgs {
    /// Robot ids to add.
    #[arg(value_name = "ROBOT", value_parser = fleet_robot)]
    pub robots: Vec<String>,
    /// The fleet's folder (made by `console fleet init`).
    #[arg(long, value_name = "DIR")]
    pub dir: PathBuf,
    /// Operators to add, comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', value_parser = fleet_operator)]
    pub operators: Vec<String>,
}

#[derive(Debug, Subcommand)]
pub enum LogsAction {
    List {
        robot: String,
        #[arg(long)]
        json: bool,
    },
    Pull {
        robot: String,
        name: String,
        #[arg(long, default_value = "pulled-logs")]
        dest: PathBuf,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Verb {
    Recover,
    Damp,
    Stand,
    Estop,
    Rearm,
}

fn vec3(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!(
            "need x,y,z (three comma-separated numbers), got {s:?}"
        ));
    }
    let mut v = [0.0f32; 3];
    for (slot, p) in v.iter_mut().zip(parts) {
        *slot = p
            .trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{p:?} is not a finite number"))?;
    }
    Ok(v)
}

fn positive_secs(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 600.0 => Ok(v),
        _ => Err(format!("need seconds in (0, 600], got {s:?}")),
    }
}

fn operator(s: &str) -> Result<String, String> {
    let ok = (1..=64).contains(&s.chars().count()) && s.chars().all(|c| !c.is_control());
    if ok {
        Ok(s.to_string())
    } else {
        Err(format!("need 1..=64 printable characters, got {s:?}"))
    }
}

fn fleet_robot(s: &str) -> Result<String, String> {
    crate::fleet_init::check_robot(s)
        .map(|_| s.to_string())
        .map_err(|e| e.to_string())
}

fn fleet_operator(s: &str) -> Result<String, String> {
    crate::fleet_init::check_member(crate::fleet_init::Role::Operator, s)
        .map(|()| s.to_string())
        .map_err(|e| e.to_string())
}

fn fleet_trainer(s: &str) -> Result<String, String> {
    crate::fleet_init::check_member(crate::fleet_init::Role::Trainer, s)
        .map(|()| s.to_string())
        .map_err(|e| e.to_string())
}

fn fleet_host(s: &str) -> Result<String, String> {
    crate::fleet_init::check_host(s)
        .map(|()| s.to_string())
        .map_err(|e| e.to_string())
}

fn fps(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (1.0..=120.0).contains(&v) => Ok(v),
        _ => Err(format!("need frames per second in [1, 120], got {s:?}")),
    }
}

/// Parses the arguments; `Err` carries clap's message and the exit code (0 for `--help`/`--version`, else 2).
pub fn parse<I, T>(args: I) -> Result<Cli, (Exit, String)>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    Cli::try_parse_from(args).map_err(|e| {
        let exit = if e.use_stderr() {
            Exit::Usage
        } else {
            Exit::Ok
        };
        (exit, e.render().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(args: &[&str]) -> Exit {
        match parse(std::iter::once("console").chain(args.iter().copied())) {
            Ok(_) => Exit::Ok,
            Err((e, _)) => e,
        }
    }

    #[test]
    fn a_robot_file_that_does_not_load_is_named() {
        let argv = ["console", "--robot", "no-such-robot.toml", "fleet"];
        let cli = parse(argv).map_err(|(_, msg)| msg).unwrap();
        let e = cli.robot_spec().unwrap_err();
        assert!(matches!(e, sim::SimError::Io { .. }), "{e}");
        assert!(e.to_string().contains("no-such-robot.toml"), "{e}");
        let cli = parse(["console", "fleet"]).map_err(|(_, msg)| msg).unwrap();
        assert_eq!(cli.robot_spec().unwrap().name, "aidin8");
    }

    #[test]
    fn good_lines_parse() {
        assert_eq!(code(&["cmd", "r01", "recover"]), Exit::Ok);
        assert_eq!(code(&["--fixture", "5", "fleet", "--json"]), Exit::Ok);
        assert_eq!(code(&["push", "r01", "-1,0.5,0"]), Exit::Ok);
        assert_eq!(
            code(&["kick", "r01", "--dir", "-90", "--point", "-0.2,0,0"]),
            Exit::Ok
        );
        assert_eq!(
            code(&["deploy", "all", "p.arsp", "--canary", "r01"]),
            Exit::Ok
        );
        assert_eq!(code(&["ui", "--fixture", "50"]), Exit::Ok);
        assert_eq!(
            code(&[
                "--connect",
                "tcp/10.0.0.2:7447",
                "--operator",
                "ann",
                "fleet"
            ]),
            Exit::Ok
        );
        assert_eq!(
            code(&["demo", "--headless", "--robots", "2", "--seconds", "2"]),
            Exit::Ok
        );
        assert_eq!(code(&["--help"]), Exit::Ok);
    }

    #[test]
    fn fleet_lists_and_its_subcommands_make_files() {
        assert_eq!(code(&["fleet"]), Exit::Ok);
        assert_eq!(code(&["fleet", "--json"]), Exit::Ok);
        let init = [
            "fleet",
            "init",
            "--robots",
            "r1,r2",
            "--dir",
            "fleet",
            "--operators",
            "ops1,ops2",
            "--trainer",
            "ci",
            "--router-host",
            "router.lan",
            "--router-host",
            "10.0.0.1",
        ];
        match parse(std::iter::once("console").chain(init)) {
            Ok(Cli {
                command:
                    Command::Fleet {
                        json: false,
                        action: Some(FleetAction::Init(a)),
                    },
                ..
            }) => {
                assert_eq!(a.robots, ["r1", "r2"]);
                assert_eq!(
                    a.operators.as_deref(),
                    Some(&["ops1".to_string(), "ops2".into()][..])
                );
                assert_eq!(a.trainer.as_deref(), Some("ci"));
                assert_eq!(a.router_hosts, ["router.lan", "10.0.0.1"]);
                assert_eq!(a.dir, PathBuf::from("fleet"));
            }
            other => panic!("{other:?}"),
        }
        // The global --robot (a robot TOML) and --operator (the lease holder) stay what they were.
        assert_eq!(
            code(&[
                "--robot",
                "a1.toml",
                "--operator",
                "ann",
                "fleet",
                "init",
                "--robots",
                "r1",
                "--dir",
                "f"
            ]),
            Exit::Ok
        );
        assert_eq!(code(&["fleet", "add", "r7", "--dir", "f"]), Exit::Ok);
        assert_eq!(
            code(&["fleet", "add", "--operators", "ops3", "--dir", "f"]),
            Exit::Ok
        );
    }

    #[test]
    fn bad_fleet_lines_are_usage_errors() {
        assert_eq!(
            code(&["fleet", "init", "--robots", "r1"]),
            Exit::Usage,
            "no --dir"
        );
        assert_eq!(
            code(&["fleet", "init", "--robots", "r 1", "--dir", "f"]),
            Exit::Usage
        );
        assert_eq!(
            code(&["fleet", "init", "--robots", "r1,", "--dir", "f"]),
            Exit::Usage
        );
        assert_eq!(code(&["fleet", "add", "r/7", "--dir", "f"]), Exit::Usage);
        assert_eq!(
            code(&["fleet", "add", "r7", "--dir", "f", "--operators", "agent-x"]),
            Exit::Usage
        );
        assert_eq!(
            code(&["fleet", "init", "--dir", "f", "--trainer", "router"]),
            Exit::Usage
        );
        assert_eq!(
            code(&["fleet", "init", "--dir", "f", "--router-host", "tls/x:1"]),
            Exit::Usage
        );
        assert_eq!(
            code(&["fleet", "init", "--dir", "f", "--days", "0"]),
            Exit::Usage
        );
        assert_eq!(
            code(&["fleet", "--json", "init", "--dir", "f"]),
            Exit::Usage
        );
    }

    #[test]
    fn bad_lines_are_usage_errors() {
        assert_eq!(code(&[]), Exit::Usage);
        assert_eq!(code(&["cmd", "r01", "jump"]), Exit::Usage);
        assert_eq!(code(&["cmd", "r01"]), Exit::Usage);
        assert_eq!(code(&["push", "r01", "1,2"]), Exit::Usage);
        assert_eq!(code(&["push", "r01", "1,nan,2"]), Exit::Usage);
        assert_eq!(code(&["drop", "r01"]), Exit::Usage);
        assert_eq!(code(&["--timeout", "0", "fleet"]), Exit::Usage);
        assert_eq!(code(&["--fixture", "9999", "fleet"]), Exit::Usage);
        assert_eq!(code(&["ui", "--fps", "0"]), Exit::Usage);
        assert_eq!(code(&["logs", "pull", "r01"]), Exit::Usage);
        assert_eq!(code(&["demo", "--robots", "0"]), Exit::Usage);
        assert_eq!(code(&["--operator", "", "fleet"]), Exit::Usage);
    }

    fn net(args: &[&str]) -> NetConfig {
        match parse(std::iter::once("console").chain(args.iter().copied())) {
            Ok(cli) => cli.net_config(),
            Err((_, msg)) => panic!("{args:?} should parse: {msg}"),
        }
    }

    #[test]
    fn the_default_endpoint_applies_only_without_a_config_file() {
        let plain = net(&["fleet"]);
        assert_eq!(
            (plain.file, plain.connect),
            (None, vec![agent::net_config::DEFAULT_ENDPOINT.to_string()])
        );

        // A config file's own endpoints stand: nothing is put over them.
        let file = net(&["--zenoh-config", "zenoh/operator.json5", "fleet"]);
        assert_eq!(file.file, Some(PathBuf::from("zenoh/operator.json5")));
        assert!(file.connect.is_empty(), "{:?}", file.connect);

        // --connect, given, overrides the file's endpoints (and is the only endpoint without a file), in order.
        let both = net(&[
            "--zenoh-config",
            "c.json5",
            "--connect",
            "tls/10.0.0.1:7447",
            "--connect",
            "tls/10.0.0.2:7447",
            "fleet",
        ]);
        assert_eq!(both.connect, ["tls/10.0.0.1:7447", "tls/10.0.0.2:7447"]);
        let only = net(&["--connect", "tcp/10.0.0.3:7447", "cmd", "r1", "stand"]);
        assert_eq!(
            (only.file, only.connect),
            (None, vec!["tcp/10.0.0.3:7447".to_string()])
        );
    }
}
