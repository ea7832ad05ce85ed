//! The benchmark's measurements below the fleet protocol: state latencies from Zenoh timestamps, and the anchors — an
//! echo session, a put/sub ping-pong, plain gets, the same bytes as plain gets, a loopback TCP copy.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::time::{Duration, Instant, SystemTime};

use anyhow::{bail, Context, Result};

use agent::net_config::NetConfig;
use agent::protocol::StateMsg;
use zenoh::Session;

/// Milliseconds.
pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Collects state latencies (ms) from every robot for `secs`: now − the agent's put timestamp, after decoding.
pub async fn state_latencies(session: &Session, secs: f64) -> Result<Vec<f64>> {
    let sub = session
        .declare_subscriber("ars/robot/*/state")
        .await
        .map_err(|e| anyhow::anyhow!("subscribe: {e}"))?;
    let end = tokio::time::Instant::now() + Duration::from_secs_f64(secs);
    let mut out = Vec::new();
    let mut untimed = 0usize;
    while let Ok(Ok(sample)) = tokio::time::timeout_at(end, sub.recv_async()).await {
        let bytes = sample.payload().to_bytes();
        // The console's work on each sample: decode it.
        let msg: StateMsg = serde_json::from_slice(&bytes).context("state message")?;
        let now = SystemTime::now();
        match sample.timestamp() {
            Some(ts) => {
                let sent = ts.get_time().to_system_time();
                out.push(now.duration_since(sent).map(ms).unwrap_or(0.0));
            }
            None => untimed += 1,
        }
        std::hint::black_box(msg.seq);
    }
    if out.is_empty() {
        bail!("no timestamped state samples ({untimed} without a timestamp): is timestamping on?");
    }
    Ok(out)
}

/// A second session that echoes `bench/ping` puts on `bench/pong` and answers gets on `bench/echo` with their payload.
pub async fn echo(net: &NetConfig) -> Result<(Session, Vec<tokio::task::JoinHandle<()>>)> {
    let s = net.open().await.context("echo session")?;
    let ping = s
        .declare_subscriber("bench/ping")
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let q = s
        .declare_queryable("bench/echo")
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let pub_s = s.clone();
    let t1 = tokio::spawn(async move {
        while let Ok(sample) = ping.recv_async().await {
            let _ = pub_s
                .put("bench/pong", sample.payload().to_bytes().into_owned())
                .await;
        }
    });
    let t2 = tokio::spawn(async move {
        while let Ok(query) = q.recv_async().await {
            let body = query
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            let _ = query.reply(query.key_expr().clone(), body).await;
        }
    });
    Ok((s, vec![t1, t2]))
}

/// Plain Zenoh one-way time (ms): put → echo's subscriber → put back → our subscriber, halved; one round every
/// `every`, so that it runs beside the state stream it is the anchor for.
pub async fn pingpong(
    session: &Session,
    size: usize,
    rounds: usize,
    every: Duration,
) -> Result<Vec<f64>> {
    let pong = session
        .declare_subscriber("bench/pong")
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let payload = vec![b'x'; size];
    let mut out = Vec::with_capacity(rounds);
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    // The first rounds only warm routes up.
    for i in 0..rounds + 20 {
        tick.tick().await;
        let t = Instant::now();
        session
            .put("bench/ping", payload.clone())
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        tokio::time::timeout(Duration::from_secs(5), pong.recv_async())
            .await
            .context("no pong within 5 s")?
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        if i >= 20 {
            out.push(ms(t.elapsed()) / 2.0);
        }
    }
    Ok(out)
}

/// Plain Zenoh get round trips (ms) to the echo queryable.
pub async fn get_rtt(session: &Session, size: usize, rounds: usize) -> Result<Vec<f64>> {
    let payload = vec![b'x'; size];
    let mut out = Vec::with_capacity(rounds);
    for i in 0..rounds + 20 {
        let t = Instant::now();
        let replies = session
            .get("bench/echo")
            .payload(payload.clone())
            .timeout(Duration::from_secs(5))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let reply = replies
            .recv_async()
            .await
            .map_err(|e| anyhow::anyhow!("no echo: {e}"))?;
        if reply.result().is_err() {
            bail!("echo answered with an error");
        }
        if i >= 20 {
            out.push(ms(t.elapsed()));
        }
    }
    Ok(out)
}

/// Sends `bytes` as 256 KiB gets to the echo queryable, `times` over: the transfer without any protocol on top.
pub async fn plain_transfer(session: &Session, bytes: &[u8], times: usize) -> Result<Duration> {
    let t = Instant::now();
    for _ in 0..times {
        for chunk in bytes.chunks(agent::protocol::MAX_CHUNK_BYTES) {
            let replies = session
                .get("bench/echo")
                .payload(chunk.to_vec())
                .timeout(Duration::from_secs(10))
                .await
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            replies
                .recv_async()
                .await
                .map_err(|e| anyhow::anyhow!("no echo: {e}"))?;
        }
    }
    Ok(t.elapsed())
}

pub fn tcp_copy(src: &Path, dst: &Path) -> Result<Duration> {
    let listener = TcpListener::bind("127.0.0.1:0")?;
    let addr = listener.local_addr()?;
    let data = std::fs::read(src)?;
    let t = Instant::now();
    let server = std::thread::spawn(move || -> std::io::Result<()> {
        let (mut s, _) = listener.accept()?;
        s.write_all(&data)
    });
    let mut c = TcpStream::connect(addr)?;
    let mut out = std::fs::File::create(dst)?;
    let mut buf = vec![0u8; 256 * 1024];
    loop {
        let n = c.read(&mut buf)?;
        if n == 0 {
            break;
        }
        out.write_all(&buf[..n])?;
    }
    out.flush()?;
    let took = t.elapsed();
    server
        .join()
        .map_err(|_| anyhow::anyhow!("tcp server panicked"))??;
    Ok(took)
}
