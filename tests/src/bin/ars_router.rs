//! `ars-router`: a Zenoh session in router mode for the cross-process tests — what `zenohd` would be, in a few lines,
//! built from the workspace's own zenoh (no second zenoh build, no plugins). Prints `ars-router: up <endpoints>` once it
//! listens; runs until killed (the tests send SIGKILL).

use anyhow::{Context, Result};
use clap::Parser;

use agent::net_config::NetConfig;

#[derive(Parser)]
#[command(
    name = "ars-router",
    about = "A Zenoh session in router mode for the cross-process tests"
)]
struct Args {
    /// Endpoint to listen on, e.g. tcp/127.0.0.1:7447; repeat for several.
    #[arg(long, value_name = "ENDPOINT", required = true)]
    listen: Vec<String>,
}

fn main() -> Result<()> {
    let Args { listen } = Args::parse();
    let net = NetConfig {
        mode: Some("router".into()),
        listen: listen.clone(),
        ..NetConfig::default()
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting tokio")?;
    rt.block_on(async move {
        let session = net.open().await.context("opening the router session")?;
        println!("ars-router: up {}", listen.join(" "));
        // Until the process is killed: the router's work happens inside the session.
        std::future::pending::<()>().await;
        drop(session);
        Ok(())
    })
}
