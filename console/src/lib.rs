//! The operators' terminal: a ratatui app that shows the fleet, triggers recovery, kicks simulated robots, pulls
//! logs and deploys policies over Zenoh, plus scriptable subcommands and `console demo`. Built on `agent`'s wire
//! protocol; filled by the console issue.
