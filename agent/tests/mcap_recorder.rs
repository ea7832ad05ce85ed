//! MCAP recorder: files read back with their json/jsonschema channels, a `kill -9`ed writer's file reads back to within
//! a second of the kill, rotation by size, and a write error stops recording with a reason while callers carry on.

use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use agent::mcap_recorder::{now_ns, Recorder, RecorderConfig, Sink, Topic};

mod common;
use common::mcap::python_read;

/// Messages of a possibly unfinished file: everything up to the first unreadable record, with the topic of each.
fn read_partial(path: &Path) -> Vec<(String, u64, Vec<u8>, String)> {
    let bytes = std::fs::read(path).expect("log file readable");
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .expect("starts with the MCAP magic");
    stream
        .map_while(Result::ok)
        .map(|m| {
            let schema = m
                .channel
                .schema
                .as_ref()
                .map(|s| s.encoding.clone())
                .unwrap_or_default();
            assert_eq!(m.channel.message_encoding, "json");
            (
                m.channel.topic.clone(),
                m.log_time,
                m.data.into_owned(),
                schema,
            )
        })
        .collect()
}

fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    files
}

#[test]
fn a_finished_file_has_every_message_on_json_channels_with_schemas() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rec =
        Recorder::start(RecorderConfig::new(dir.path(), "r1"), Box::new(|_| {})).expect("starts");
    for i in 0..100u64 {
        assert!(rec.record(
            Topic::State,
            1000 + i,
            format!("{{\"v\":1,\"seq\":{i}}}").into_bytes()
        ));
    }
    assert!(rec.record(Topic::Event, 5000, b"{\"v\":1}".to_vec()));
    assert!(rec.record(Topic::Command, 6000, b"{\"v\":1}".to_vec()));
    drop(rec);
    let files = mcap_files(dir.path());
    assert_eq!(files.len(), 1);
    let bytes = std::fs::read(&files[0]).expect("read");
    // Finished: the summary is there, so the strict reader works too.
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has a summary");
    assert_eq!(summary.stats.map(|s| s.message_count), Some(102));
    let msgs = read_partial(&files[0]);
    assert_eq!(msgs.len(), 102);
    assert_eq!(msgs[0].0, "ars/robot/r1/state");
    assert_eq!(msgs[0].3, "jsonschema");
    assert_eq!(msgs[100].0, "ars/robot/r1/event");
    assert_eq!(msgs[101].0, "ars/robot/r1/cmd");
    assert_eq!(msgs[99].2, b"{\"v\":1,\"seq\":99}");
}

/// Run only as the child of `a_killed_writer_loses_at_most_a_second`: records until killed.
#[test]
#[ignore = "helper process for the kill -9 test"]
fn helper_record_until_killed() {
    let Ok(dir) = std::env::var("ARS_RECORDER_CHILD_DIR") else {
        return;
    };
    let rec = Recorder::start(RecorderConfig::new(&dir, "r1"), Box::new(|_| {})).expect("starts");
    let mut seq = 0u64;
    loop {
        let t = now_ns();
        rec.record(
            Topic::State,
            t,
            format!("{{\"v\":1,\"seq\":{seq},\"t\":{t}}}").into_bytes(),
        );
        seq += 1;
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_killed_writer_loses_at_most_a_second() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--exact",
            "helper_record_until_killed",
            "--ignored",
            "--test-threads=1",
        ])
        .env("ARS_RECORDER_CHILD_DIR", dir.path())
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("spawn the writer");
    std::thread::sleep(Duration::from_millis(2300));
    let killed_at = now_ns();
    child.kill().expect("SIGKILL"); // SIGKILL on Unix: no destructor, no finish()
    let _ = child.wait();
    let files = mcap_files(dir.path());
    assert_eq!(files.len(), 1, "one file written");
    let msgs = read_partial(&files[0]);
    assert!(msgs.len() > 100, "only {} messages survived", msgs.len());
    let last = msgs.last().map(|m| m.1).unwrap_or(0);
    let lost_ms = (killed_at.saturating_sub(last)) as f64 / 1e6;
    eprintln!(
        "kill -9: {} messages readable, the last {lost_ms:.0} ms before the kill lost",
        msgs.len()
    );
    assert!(lost_ms <= 1000.0, "lost {lost_ms} ms before the kill");
    // Sequence numbers are contiguous: what survived is a prefix, nothing in the middle is lost.
    for (i, m) in msgs.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_slice(&m.2).expect("json message");
        assert_eq!(v["seq"], i as u64);
    }

    // The standard reader cannot open the cut file; recovered, it reads every one of those messages.
    assert!(!agent::mcap_recover::is_finished(&files[0]).unwrap());
    let refused = python_read(&files[0]);
    assert!(
        refused.is_err(),
        "make_reader opened a cut file: {refused:?}"
    );
    let recovered = agent::mcap_recover::recover_dir(dir.path()).expect("recovers");
    assert_eq!(recovered.len(), 1);
    let kept = recovered[0].1.as_ref().expect("recovered");
    assert_eq!(kept.messages, msgs.len() as u64);
    assert!(kept.lost_bytes > 0, "the open chunk is dropped");
    assert!(agent::mcap_recover::is_finished(&files[0]).unwrap());
    let read = python_read(&files[0]).expect("make_reader opens the recovered file");
    assert_eq!(read["messages"], msgs.len() as u64);
    assert_eq!(read["summary_messages"], msgs.len() as u64);
    assert_eq!(
        read["topics"],
        serde_json::json!([
            "ars/robot/r1/cmd",
            "ars/robot/r1/cmd_reply",
            "ars/robot/r1/contacts",
            "ars/robot/r1/event",
            "ars/robot/r1/scene",
            "ars/robot/r1/state",
            "ars/robot/r1/tf"
        ])
    );
    // Nothing is left to recover, and the temporary file is gone.
    assert!(agent::mcap_recover::recover_dir(dir.path())
        .unwrap()
        .is_empty());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn files_rotate_by_size_and_every_one_is_complete() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RecorderConfig::new(dir.path(), "r1");
    cfg.max_file_bytes = 10_000;
    cfg.flush_every = Duration::from_millis(1);
    let rec = Recorder::start(cfg, Box::new(|_| {})).expect("starts");
    // High-entropy payloads so the compressed size grows; paced so the queue never overflows.
    for i in 0..400u64 {
        let noise: String = (0..4u64)
            .map(|k| agent::protocol::transfer::sha256_hex(&(i * 4 + k).to_le_bytes()))
            .collect();
        while !rec.record(
            Topic::State,
            i,
            format!("{{\"v\":1,\"seq\":{i},\"n\":\"{noise}\"}}").into_bytes(),
        ) {
            std::thread::sleep(Duration::from_millis(1));
        }
        if i % 20 == 0 {
            std::thread::sleep(Duration::from_millis(3));
        }
    }
    drop(rec);
    let files = mcap_files(dir.path());
    assert!(files.len() >= 2, "no rotation: {files:?}");
    let mut seqs = Vec::new();
    for f in &files {
        let bytes = std::fs::read(f).expect("read");
        assert!(
            mcap::Summary::read(&bytes).expect("summary").is_some(),
            "{f:?} not finished"
        );
        seqs.extend(read_partial(f).into_iter().map(|m| m.1));
    }
    assert_eq!(
        seqs,
        (0..400).collect::<Vec<_>>(),
        "every record once, in order, across files"
    );
}

/// A sink that fails like a full disk after `room` bytes.
struct FullDisk {
    room: u64,
    pos: u64,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.pos + buf.len() as u64 > self.room {
            return Err(io::Error::new(
                io::ErrorKind::StorageFull,
                "no space left on device",
            ));
        }
        self.pos += buf.len() as u64;
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for FullDisk {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        if let SeekFrom::Start(p) = to {
            self.pos = p;
        }
        Ok(self.pos)
    }
}

#[test]
fn a_full_disk_stops_recording_with_a_reason_and_record_never_blocks() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RecorderConfig::new(dir.path(), "r1");
    cfg.flush_every = Duration::from_millis(5);
    let stops: Arc<Mutex<Vec<String>>> = Arc::default();
    let seen = stops.clone();
    let rec = Recorder::start_with(
        cfg,
        Box::new(|_: &Path| Ok(Box::new(FullDisk { room: 4096, pos: 0 }) as Box<dyn Sink>)),
        Box::new(move |r| seen.lock().expect("lock").push(r)),
    );
    let start = Instant::now();
    while rec.stopped().is_none() && start.elapsed() < Duration::from_secs(10) {
        rec.record(Topic::State, now_ns(), vec![b'x'; 512]);
        std::thread::sleep(Duration::from_millis(1));
    }
    let reason = rec.stopped().expect("recording stopped");
    assert!(reason.contains("no space left"), "{reason}");
    assert_eq!(stops.lock().expect("lock").as_slice(), [reason]);
    // Further records are dropped (counted), not blocked on.
    let before = rec.dropped();
    let t = Instant::now();
    for _ in 0..10_000 {
        assert!(!rec.record(Topic::State, 0, vec![b'x'; 16]));
    }
    assert_eq!(rec.dropped() - before, 10_000);
    assert_eq!(rec.active_file(), None);
    eprintln!("10k dropped records took {:?}", t.elapsed());
}
