//! Recovery of MCAP logs that were never finished (power loss, `kill -9`), as `mcap recover` does: every complete
//! record before the damage is kept — schemas, channels and the messages of every chunk that was flushed whole — and
//! written again as a finished file with its summary and footer, which every standard reader opens. The recorder
//! closes a chunk every `flush_every`, so at most that much is lost; the chunk that was open has the placeholder
//! length 2⁶⁴ − 1 and is dropped.

use std::collections::BTreeMap;
use std::io::{self, Cursor, Write};
use std::path::{Path, PathBuf};

use mcap::read::{ChunkFlattener, Options};
use mcap::records::{MessageHeader, Record};

/// The magic bytes that open and close every MCAP file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// What a recovery kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Recovered {
    pub messages: u64,
    /// Bytes of the damaged file after its last complete record (the open chunk, a torn write).
    pub lost_bytes: u64,
    /// Size of the finished file.
    pub size: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    #[error("{}: not an MCAP file (no magic at the start)", .0.display())]
    NotMcap(PathBuf),
    #[error("{}: writing the recovered log: {source}", path.display())]
    Write {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error(transparent)]
    Replace(#[from] crate::atomic_file::WriteError),
}

/// True when the file ends as a finished MCAP does (its closing magic after the footer).
pub fn is_finished(path: &Path) -> io::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path)?;
    let len = f.metadata()?.len();
    if len < 2 * MAGIC.len() as u64 {
        return Ok(false);
    }
    f.seek(SeekFrom::End(-(MAGIC.len() as i64)))?;
    let mut tail = [0u8; 8];
    f.read_exact(&mut tail)?;
    Ok(&tail == MAGIC)
}

/// Rewrites the complete records of `bytes` (an unfinished MCAP) as a finished MCAP into `out`.
pub fn recover_bytes(
    bytes: &[u8],
    out: impl Write + io::Seek,
) -> Result<Recovered, mcap::McapError> {
    let mut writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library("ars-agent (recovered)")
        .create(out)?;
    // Schema and channel ids of the damaged file to those of the new one.
    let mut schemas: BTreeMap<u16, u16> = BTreeMap::new();
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    let mut messages = 0u64;
    let mut lost_bytes = bytes.len() as u64;
    let records = ChunkFlattener::new_with_options(
        bytes,
        Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
    )?;
    // A chunk is decompressed and checked whole before its messages come out, so a torn chunk yields none.
    for record in records {
        let Ok(record) = record else { break };
        match record {
            Record::Schema { header, data } => {
                let id = writer.add_schema(&header.name, &header.encoding, &data)?;
                schemas.insert(header.id, id);
            }
            Record::Channel(c) => {
                let schema = schemas.get(&c.schema_id).copied().unwrap_or(0);
                let id = writer.add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)?;
                channels.insert(c.id, id);
            }
            Record::Message { header, data } => {
                if let Some(&channel_id) = channels.get(&header.channel_id) {
                    let header = MessageHeader {
                        channel_id,
                        ..header
                    };
                    writer.write_to_known_channel(&header, &data)?;
                    messages += 1;
                }
            }
            Record::DataEnd(_) | Record::Footer(_) => break,
            _ => {}
        }
    }
    if let Some(end) = complete_prefix(bytes) {
        lost_bytes = bytes.len() as u64 - end;
    }
    writer.finish()?;
    let size = writer
        .into_inner()
        .stream_position()
        .map_err(mcap::McapError::Io)?;
    Ok(Recovered {
        messages,
        lost_bytes,
        size,
    })
}

/// Length of the part of `bytes` made of complete top-level records (after the opening magic), if any.
fn complete_prefix(bytes: &[u8]) -> Option<u64> {
    let mut at = MAGIC.len();
    if bytes.get(..at)? != MAGIC {
        return None;
    }
    // Every record is an opcode byte, a little-endian u64 length, and that many bytes.
    while let Some(len) = bytes
        .get(at + 1..at + 9)
        .map(|l| u64::from_le_bytes(l.try_into().unwrap_or_default()))
    {
        match (at as u64 + 9).checked_add(len) {
            Some(end) if end <= bytes.len() as u64 => at = end as usize,
            // The open chunk's placeholder length, or a record cut short.
            _ => break,
        }
    }
    // A finished file's closing magic is not a record, and nothing is lost.
    if &bytes[at..] == MAGIC {
        at = bytes.len();
    }
    Some(at as u64)
}

/// Recovers the unfinished log at `path` in place: the finished copy is written beside it and synced, then renamed
/// over it, so the original stays until its replacement is safely on disk.
pub fn recover_file(path: &Path) -> Result<Recovered, RecoverError> {
    let io = |source| RecoverError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bytes = std::fs::read(path).map_err(io)?;
    if bytes.get(..MAGIC.len()) != Some(MAGIC) {
        return Err(RecoverError::NotMcap(path.to_path_buf()));
    }
    let mut out = Cursor::new(Vec::with_capacity(bytes.len()));
    let recovered = recover_bytes(&bytes, &mut out).map_err(|source| RecoverError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    crate::atomic_file::write(path, out.get_ref())?;
    Ok(recovered)
}

/// Recovers every unfinished `*.mcap` directly in `dir` (the agent does this at start-up, before it records);
/// returns each file's name and outcome.
pub fn recover_dir(dir: &Path) -> io::Result<Vec<(String, Result<Recovered, RecoverError>)>> {
    let mut out = Vec::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    let mut names: Vec<String> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| crate::node::logs::safe_name(n))
        .collect();
    names.sort();
    for name in names {
        let path = dir.join(&name);
        if !is_finished(&path)? {
            out.push((name, recover_file(&path)));
        }
    }
    Ok(out)
}

/// A finished copy of a log that is still being written, up to its last flushed chunk (what a pull of the active
/// log serves).
pub fn snapshot(path: &Path) -> Result<Vec<u8>, RecoverError> {
    let bytes = std::fs::read(path).map_err(|source| RecoverError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out = Cursor::new(Vec::with_capacity(bytes.len()));
    recover_bytes(&bytes, &mut out).map_err(|source| RecoverError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sink whose length the test can read while the writer holds it.
    #[derive(Clone, Default)]
    struct Shared(std::sync::Arc<std::sync::Mutex<Cursor<Vec<u8>>>>);

    impl Write for Shared {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            self.0.lock().unwrap().write(buf)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl io::Seek for Shared {
        fn seek(&mut self, to: io::SeekFrom) -> io::Result<u64> {
            self.0.lock().unwrap().seek(to)
        }
    }

    /// A file of `chunks` flushed chunks of 10 messages each, and its length after each flush.
    fn written(chunks: usize) -> (Vec<u8>, Vec<u64>) {
        let sink = Shared::default();
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .create(sink.clone())
            .unwrap();
        let schema = w.add_schema("s", "jsonschema", b"{}").unwrap();
        let ch = w
            .add_channel(schema, "ars/robot/r1/state", "json", &BTreeMap::new())
            .unwrap();
        let mut flushed = Vec::new();
        for c in 0..chunks {
            for i in 0..10u64 {
                let t = (c as u64 * 10 + i) * 1_000_000;
                let header = MessageHeader {
                    channel_id: ch,
                    sequence: 0,
                    log_time: t,
                    publish_time: t,
                };
                w.write_to_known_channel(&header, format!("{{\"t\":{t}}}").as_bytes())
                    .unwrap();
            }
            w.flush().unwrap();
            flushed.push(sink.0.lock().unwrap().get_ref().len() as u64);
        }
        w.finish().unwrap();
        drop(w);
        let bytes = sink.0.lock().unwrap().get_ref().clone();
        (bytes, flushed)
    }

    #[test]
    fn a_cut_log_keeps_every_flushed_chunk() {
        let (full, flushed) = written(3);
        // Cut in the middle of the third chunk's data: the first two chunks' 20 messages survive.
        let cut = &full[..(flushed[1] as usize + 40)];
        let mut out = Cursor::new(Vec::new());
        let r = recover_bytes(cut, &mut out).unwrap();
        assert_eq!(r.messages, 20);
        assert_eq!(r.lost_bytes, 40);
        let recovered = out.into_inner();
        assert_eq!(&recovered[recovered.len() - 8..], MAGIC);
        let msgs: Vec<_> = mcap::MessageStream::new(&recovered)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(msgs.len(), 20);
        assert_eq!(msgs[19].log_time, 19_000_000);
        assert_eq!(msgs[0].channel.topic, "ars/robot/r1/state");
        assert_eq!(&*msgs[0].data, b"{\"t\":0}");
        // The summary is there: a reader that seeks finds the channel and the message count.
        let summary = mcap::Summary::read(&recovered).unwrap().unwrap();
        assert_eq!(summary.stats.unwrap().message_count, 20);
    }

    #[test]
    fn a_finished_log_recovers_to_the_same_messages() {
        let (full, _) = written(2);
        let mut out = Cursor::new(Vec::new());
        let r = recover_bytes(&full, &mut out).unwrap();
        assert_eq!((r.messages, r.lost_bytes), (20, 0));
    }
}
