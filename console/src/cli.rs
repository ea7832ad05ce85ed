//! The command line: `console ui`, and the scriptable subcommands. Parsing is separate from running so tests
//! check that bad input maps to exit code 2.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use agent::net_config::NetConfig;

use crate::exit_code::Exit;

/// Where the console connects when neither `--connect` nor `--zenoh-config` says: the agent binary's default
/// listen endpoint.
pub const DEFAULT_CONNECT: &str = "tcp/127.0.0.1:7447";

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
    /// Zenoh endpoint of an agent or router to connect to (repeatable). Without it and without --zenoh-config:
    /// the agent binary's default listen endpoint, tcp/127.0.0.1:7447; with a config file, its own endpoints.
    #[arg(long, global = true, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh json5 config (mode, endpoints, TLS); --connect, when given, overrides its connect endpoints.
    #[arg(long, global = true, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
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
    /// What policies must fit: the `--robot` description's name and sizes, else the shipped aidin8's.
    pub fn robot_spec(&self) -> Result<agent::policy::RobotSpec, String> {
        match &self.robot {
            None => Ok(crate::policy_info::default_spec()),
            Some(path) => sim::Robot::load(path)
                .map(|r| crate::policy_info::spec_of(&r))
                .map_err(|e| e.to_string()),
        }
    }

    /// The network settings: a config file's own connect endpoints stand unless `--connect` is given; the default
    /// endpoint applies only when there is no config file (as the agent's `--listen`).
    pub fn net_config(&self) -> NetConfig {
        let connect = if self.connect.is_empty() && self.zenoh_config.is_none() {
            vec![DEFAULT_CONNECT.to_string()]
        } else {
            self.connect.clone()
        };
        NetConfig {
            file: self.zenoh_config.clone(),
            mode: None,
            listen: Vec::new(),
            connect,
        }
    }
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The terminal UI.
    Ui(UiArgs),
    /// Robots on the network with their state.
    Fleet {
        #[arg(long)]
        json: bool,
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
            (None, vec![DEFAULT_CONNECT.to_string()])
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
