//! The MCAP recorder: state, events and commands on json channels with their jsonschema (agent/schema/*.json), so
//! Foxglove shows and plots them, and the robot in 3D on Foxglove's well-known protobuf schemas (frame transforms,
//! scene). zstd chunks are closed and flushed every `flush_every` (default 0.5 s) so that after
//! a `kill -9` the file reads back (with a streaming, summary-less reader) up to that long before the kill. Files rotate
//! by size and age. A write error stops recording, reports the reason once through `on_stop`, and never blocks the
//! caller: `record` only ever does a `try_send` into a bounded queue drained by the recorder's own thread.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// What a record is; each maps to one MCAP channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    State,
    Event,
    Command,
    CommandReply,
    /// `foxglove.FrameTransforms`: world → base → every link, at the state rate.
    Transforms,
    /// `foxglove.SceneUpdate`: the robot's collision shapes in its link frames (latched: written again at the start
    /// of every file).
    Scene,
    /// `foxglove.SceneUpdate`: the feet in contact, at the state rate.
    Contacts,
}

/// One channel: its topic leaf, schema and message encoding.
struct Channel {
    topic: Topic,
    leaf: &'static str,
    schema_name: String,
    schema_encoding: String,
    schema: std::borrow::Cow<'static, [u8]>,
    message_encoding: String,
}

/// Every channel of a log file: our JSON messages with their JSON Schemas (agent/schema/*.json), and Foxglove's
/// well-known protobuf schemas for the 3D panel.
fn channels_spec() -> Vec<Channel> {
    let json = |topic, leaf, name: &str, schema: &'static [u8]| Channel {
        topic,
        leaf,
        schema_name: name.into(),
        schema_encoding: "jsonschema".into(),
        schema: std::borrow::Cow::Borrowed(schema),
        message_encoding: "json".into(),
    };
    let fx = |topic, leaf, s: sim::foxglove::SchemaInfo| Channel {
        topic,
        leaf,
        schema_name: s.name,
        schema_encoding: s.encoding,
        schema: std::borrow::Cow::Owned(s.data),
        message_encoding: s.message_encoding,
    };
    vec![
        json(
            Topic::State,
            "state",
            "ars.StateMsg",
            include_bytes!("../schema/state.json"),
        ),
        json(
            Topic::Event,
            "event",
            "ars.EventMsg",
            include_bytes!("../schema/event.json"),
        ),
        json(
            Topic::Command,
            "cmd",
            "ars.CommandRequest",
            include_bytes!("../schema/command_request.json"),
        ),
        json(
            Topic::CommandReply,
            "cmd_reply",
            "ars.CommandReply",
            include_bytes!("../schema/command_reply.json"),
        ),
        fx(Topic::Transforms, "tf", sim::foxglove::transforms_schema()),
        fx(Topic::Scene, "scene", sim::foxglove::scene_schema()),
        fx(Topic::Contacts, "contacts", sim::foxglove::scene_schema()),
    ]
}

/// Where and how to record.
#[derive(Clone, Debug)]
pub struct RecorderConfig {
    pub dir: PathBuf,
    /// File names are `<prefix>-<unix ms>.mcap`; channels are `ars/robot/<prefix>/<topic>`.
    pub prefix: String,
    pub max_file_bytes: u64,
    pub max_file_age: Duration,
    pub flush_every: Duration,
    /// Records queued before `record` starts dropping.
    pub queue: usize,
}

impl RecorderConfig {
    pub fn new(dir: impl Into<PathBuf>, prefix: impl Into<String>) -> RecorderConfig {
        RecorderConfig {
            dir: dir.into(),
            prefix: prefix.into(),
            max_file_bytes: 64 * 1024 * 1024,
            max_file_age: Duration::from_secs(600),
            flush_every: Duration::from_millis(500),
            queue: 4096,
        }
    }
}

/// A seekable byte sink (a file, or a failing writer in tests).
pub trait Sink: Write + Seek + Send {}
impl<T: Write + Seek + Send> Sink for T {}

/// Opens the sink for a new file path.
pub type Opener = Box<dyn FnMut(&Path) -> io::Result<Box<dyn Sink>> + Send>;

struct Rec {
    topic: Topic,
    log_time_ns: u64,
    payload: Vec<u8>,
    /// Kept and written again at the start of every later file.
    latch: bool,
}

/// State shared with the recorder thread.
#[derive(Default)]
struct Status {
    active: Mutex<Option<String>>,
    stopped: Mutex<Option<String>>,
    dropped: AtomicU64,
}

/// A running recorder; dropping it finishes the current file (summary and footer).
pub struct Recorder {
    tx: Option<SyncSender<Rec>>,
    status: Arc<Status>,
    thread: Option<JoinHandle<()>>,
}

/// Why recording stopped. Its message is the reason `on_stop` gets and `stopped` returns, so it spells out the
/// whole cause chain itself and no variant has a `source` that a chained report would print twice.
#[derive(Debug, thiserror::Error)]
enum RecorderError {
    #[error("no open log file")]
    NoFile,
    #[error("opening {}: {error}", path.display())]
    Open { path: PathBuf, error: io::Error },
    #[error("starting {}: {}", path.display(), causes(error))]
    Start {
        path: PathBuf,
        error: mcap::McapError,
    },
    #[error("writing log record: {}", causes(.0))]
    Write(mcap::McapError),
    #[error("flushing log file: {}", causes(.0))]
    Flush(mcap::McapError),
    #[error("finishing log file: {}", causes(.0))]
    Finish(mcap::McapError),
}

/// An error with its causes (mcap wraps I/O errors, e.g. "no space left on device", in its own).
fn causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(&format!(": {c}"));
        cause = c.source();
    }
    text
}

/// Unix time now in nanoseconds (MCAP log time).
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl Recorder {
    /// Records into files under `config.dir` (created if missing).
    pub fn start(
        config: RecorderConfig,
        on_stop: Box<dyn Fn(String) + Send>,
    ) -> io::Result<Recorder> {
        std::fs::create_dir_all(&config.dir)?;
        let opener: Opener = Box::new(|path: &Path| {
            let file = File::options().write(true).create_new(true).open(path)?;
            Ok(Box::new(BufWriter::with_capacity(64 * 1024, file)) as Box<dyn Sink>)
        });
        Ok(Recorder::start_with(config, opener, on_stop))
    }

    /// Records through `opener` (tests use it to inject write errors).
    pub fn start_with(
        config: RecorderConfig,
        opener: Opener,
        on_stop: Box<dyn Fn(String) + Send>,
    ) -> Recorder {
        let (tx, rx) = mpsc::sync_channel(config.queue.max(1));
        let status = Arc::new(Status::default());
        let st = status.clone();
        let thread = std::thread::Builder::new()
            .name("mcap-recorder".into())
            .spawn(move || {
                let mut w = Worker {
                    config,
                    opener,
                    status: st.clone(),
                    file: None,
                    latched: Vec::new(),
                };
                if let Err(e) = w.run(rx) {
                    let reason = e.to_string();
                    *st.stopped.lock().unwrap_or_else(|e| e.into_inner()) = Some(reason.clone());
                    *st.active.lock().unwrap_or_else(|e| e.into_inner()) = None;
                    on_stop(reason);
                }
            });
        match thread {
            Ok(t) => Recorder {
                tx: Some(tx),
                status,
                thread: Some(t),
            },
            Err(e) => {
                *status.stopped.lock().unwrap_or_else(|e| e.into_inner()) =
                    Some(format!("cannot start recorder thread: {e}"));
                Recorder {
                    tx: None,
                    status,
                    thread: None,
                }
            }
        }
    }

    /// Queues one message, encoded as its channel says (JSON, or protobuf for the Foxglove topics); false (and a
    /// drop counted) if the queue is full or recording has stopped.
    pub fn record(&self, topic: Topic, log_time_ns: u64, payload: Vec<u8>) -> bool {
        self.send(Rec {
            topic,
            log_time_ns,
            payload,
            latch: false,
        })
    }

    /// Like [`record`](Self::record), and the message is written again at the start of every later file (it
    /// replaces an earlier latched one of its topic): what a viewer needs once per file, such as the scene.
    pub fn latch(&self, topic: Topic, log_time_ns: u64, payload: Vec<u8>) -> bool {
        self.send(Rec {
            topic,
            log_time_ns,
            payload,
            latch: true,
        })
    }

    fn send(&self, rec: Rec) -> bool {
        let sent = self.tx.as_ref().map(|tx| tx.try_send(rec));
        match sent {
            Some(Ok(())) => true,
            Some(Err(TrySendError::Full(_) | TrySendError::Disconnected(_))) | None => {
                self.status.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Name of the file being written, if recording.
    pub fn active_file(&self) -> Option<String> {
        self.status
            .active
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Why recording stopped, if it did.
    pub fn stopped(&self) -> Option<String> {
        self.status
            .stopped
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    pub fn dropped(&self) -> u64 {
        self.status.dropped.load(Ordering::Relaxed)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.tx = None; // disconnects: the worker drains, finishes the file and exits
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Counts the bytes a file has reached, for rotation by size.
struct Counting {
    inner: Box<dyn Sink>,
    pos: u64,
    len: Arc<AtomicU64>,
}

impl Write for Counting {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.len.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for Counting {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }
}

struct Open {
    writer: mcap::Writer<Counting>,
    /// MCAP channel id of each of [`channels`]' entries, by topic.
    channels: Vec<(Topic, u16)>,
    len: Arc<AtomicU64>,
    opened: Instant,
    last_flush: Instant,
    dirty: bool,
}

struct Worker {
    config: RecorderConfig,
    opener: Opener,
    status: Arc<Status>,
    file: Option<Open>,
    latched: Vec<Rec>,
}

impl Worker {
    fn run(&mut self, rx: mpsc::Receiver<Rec>) -> Result<(), RecorderError> {
        self.rotate()?;
        loop {
            let wait = self
                .file
                .as_ref()
                .map(|f| {
                    self.config
                        .flush_every
                        .saturating_sub(f.last_flush.elapsed())
                })
                .unwrap_or(self.config.flush_every);
            match rx.recv_timeout(wait) {
                Ok(rec) => self.write(rec)?,
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            self.maintain()?;
        }
        if let Some(mut f) = self.file.take() {
            f.writer.finish().map_err(RecorderError::Finish)?;
        }
        *self.status.active.lock().unwrap_or_else(|e| e.into_inner()) = None;
        Ok(())
    }

    fn write(&mut self, rec: Rec) -> Result<(), RecorderError> {
        self.write_one(&rec)?;
        if rec.latch {
            self.latched.retain(|r| r.topic != rec.topic);
            self.latched.push(rec);
        }
        Ok(())
    }

    fn write_one(&mut self, rec: &Rec) -> Result<(), RecorderError> {
        let f = self.file.as_mut().ok_or(RecorderError::NoFile)?;
        let channel_id = f
            .channels
            .iter()
            .find(|(t, _)| *t == rec.topic)
            .map_or(0, |(_, id)| *id);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: 0,
            log_time: rec.log_time_ns,
            publish_time: rec.log_time_ns,
        };
        f.writer
            .write_to_known_channel(&header, &rec.payload)
            .map_err(RecorderError::Write)?;
        f.dirty = true;
        Ok(())
    }

    /// Flushes the chunk when due, rotates when the file is too big or too old.
    fn maintain(&mut self) -> Result<(), RecorderError> {
        let Some(f) = self.file.as_mut() else {
            return Ok(());
        };
        if f.last_flush.elapsed() >= self.config.flush_every {
            if f.dirty {
                f.writer.flush().map_err(RecorderError::Flush)?;
                f.dirty = false;
            }
            f.last_flush = Instant::now();
        }
        if f.len.load(Ordering::Relaxed) >= self.config.max_file_bytes
            || f.opened.elapsed() >= self.config.max_file_age
        {
            self.rotate()?;
        }
        Ok(())
    }

    fn rotate(&mut self) -> Result<(), RecorderError> {
        if let Some(mut old) = self.file.take() {
            old.writer.finish().map_err(RecorderError::Finish)?;
        }
        let stamp = now_ns() / 1_000_000;
        let mut name = format!("{}-{stamp}.mcap", self.config.prefix);
        let mut n = 1;
        while self.config.dir.join(&name).exists() {
            name = format!("{}-{stamp}-{n}.mcap", self.config.prefix);
            n += 1;
        }
        let path = self.config.dir.join(&name);
        let sink = (self.opener)(&path).map_err(|error| RecorderError::Open {
            path: path.clone(),
            error,
        })?;
        let len = Arc::new(AtomicU64::new(0));
        let counting = Counting {
            inner: sink,
            pos: 0,
            len: len.clone(),
        };
        let fail = |error| RecorderError::Start {
            path: path.clone(),
            error,
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library("ars-agent")
            .create(counting)
            .map_err(fail)?;
        let mut channels = Vec::new();
        let mut schemas: Vec<(String, u16)> = Vec::new();
        for c in channels_spec() {
            // Channels that share a schema (the two scene updates) share its record.
            let schema_id = match schemas.iter().find(|(n, _)| *n == c.schema_name) {
                Some((_, id)) => *id,
                None => {
                    let id = writer
                        .add_schema(&c.schema_name, &c.schema_encoding, &c.schema)
                        .map_err(fail)?;
                    schemas.push((c.schema_name.clone(), id));
                    id
                }
            };
            let topic = format!("ars/robot/{}/{}", self.config.prefix, c.leaf);
            let id = writer
                .add_channel(schema_id, &topic, &c.message_encoding, &BTreeMap::new())
                .map_err(fail)?;
            channels.push((c.topic, id));
        }
        *self.status.active.lock().unwrap_or_else(|e| e.into_inner()) = Some(name);
        let now = Instant::now();
        self.file = Some(Open {
            writer,
            channels,
            len,
            opened: now,
            last_flush: now,
            dirty: false,
        });
        let now_ns = now_ns();
        for i in 0..self.latched.len() {
            let rec = Rec {
                topic: self.latched[i].topic,
                log_time_ns: now_ns,
                payload: self.latched[i].payload.clone(),
                latch: true,
            };
            self.write_one(&rec)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_cannot_be_opened_stops_recording_naming_it() {
        let (tx, rx) = mpsc::channel();
        let rec = Recorder::start_with(
            RecorderConfig::new("not-created", "r9"),
            Box::new(|_: &Path| Err(io::Error::other("read-only file system"))),
            Box::new(move |reason| {
                let _ = tx.send(reason);
            }),
        );
        let reason = rx
            .recv_timeout(Duration::from_secs(10))
            .expect("recording stopped");
        assert!(
            reason.starts_with("opening not-created/r9-")
                && reason.ends_with(".mcap: read-only file system"),
            "{reason}"
        );
        assert_eq!(rec.stopped(), Some(reason));
        assert_eq!(rec.active_file(), None);
    }

    #[test]
    fn mcap_errors_carry_their_causes() {
        let io = io::Error::new(io::ErrorKind::StorageFull, "no space left on device");
        let e = RecorderError::Flush(mcap::McapError::Io(io)).to_string();
        assert!(
            e.starts_with("flushing log file: ") && e.contains("no space left on device"),
            "{e}"
        );
    }
}
