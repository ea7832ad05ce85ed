//! `ars-router`: a Zenoh session in router mode for the cross-process tests — what `zenohd` would be, in a few lines,
//! built from the workspace's own zenoh (no second zenoh build, no plugins). Prints `ars-router: up <endpoints>` once it
//! listens; runs until killed (tests kill it with SIGKILL or SIGTERM).

use anyhow::{bail, Context, Result};

use agent::net_config::NetConfig;

fn main() -> Result<()> {
    let mut listen = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--listen" => listen.push(args.next().context("--listen needs an endpoint")?),
            "-h" | "--help" => {
                println!("usage: ars-router --listen ENDPOINT [--listen ENDPOINT …]");
                return Ok(());
            }
            other => bail!("unknown argument {other:?} (usage: ars-router --listen ENDPOINT)"),
        }
    }
    if listen.is_empty() {
        bail!("need at least one --listen ENDPOINT, e.g. tcp/127.0.0.1:7447");
    }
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
