//! [`FileWriter`]: an MCAP file laid out as the mcap crate's writer lays it out (chunked,
//! indexed, with a summary section), written one closed [`Chunk`] at a time.
//!
//! The mcap crate's writer streams every record through zstd as it arrives, in about seven
//! small writes per message (opcode, length, four header fields, payload), each through a
//! CRC update and a `ZSTD_compressStream2` call; for recordings of thousands of small
//! messages per second that per-write cost was about as large as the compression itself.
//! Here the chunk arrives whole, framed by its writer, and its CRC is one pass and its
//! compression one `ZSTD_compress2` over a buffer of known size, with a reused context.
//!
//! Layout (`cargo test -p clutch-mcap file_writer` checks it against the mcap crate's
//! writer byte for byte, uncompressed): magic; header; then, in the order written, metadata
//! records outside chunks and chunks holding the schemas, channels and messages, each chunk
//! followed by one message index per channel with messages in it (in channel order); data
//! end with the data section CRC; the summary section (schemas, channels, statistics, chunk
//! indexes, metadata indexes, then the summary offsets of those groups); the footer with the
//! summary CRC; magic.

use std::collections::BTreeMap;
use std::io::{self, Write};

use mcap::records::op;

use crate::chunk::Chunk;
use crate::frame::{len32, put_map, put_prefix, put_record, put_str, Channel, Schema, MAGIC};

/// How chunks are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkCompression {
    /// zstd at `level` (1 to 19; 0 is zstd's default, 3), with zstd's minimum match length
    /// for that level or the one given.
    Zstd {
        /// The zstd level.
        level: i32,
        /// The minimum match length, bytes, if not zstd's for the level.
        min_match: Option<u32>,
    },
    /// Uncompressed (the empty compression name): what the layout test compares.
    #[cfg_attr(not(test), allow(dead_code))]
    None,
}

/// What a finished file holds, from the statistics record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileSummary {
    /// Messages, all channels.
    pub messages: u64,
    /// Chunks.
    pub chunks: u64,
    /// Messages per topic.
    pub topic_messages: BTreeMap<String, u64>,
}

/// One chunk index record's fields.
#[derive(Debug)]
struct ChunkIndex {
    start: u64,
    end: u64,
    offset: u64,
    length: u64,
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    compressed_size: u64,
    uncompressed_size: u64,
}

#[derive(Debug)]
struct MetadataIndex {
    offset: u64,
    length: u64,
    name: String,
}

/// Writes one MCAP file into `W` (see the module documentation for the layout). An error
/// writing to `W` or compressing leaves the writer failed, and so does any call after
/// [`finish`](Self::finish): later calls return an error. A refused call (a metadata record
/// or a message index over 4 GiB) returns an error and changes nothing.
///
/// It writes the records it is given: schemas and channels are registered by whoever fills
/// the chunks, which also numbers them, and are handed over again for the summary at
/// [`finish`](Self::finish).
pub struct FileWriter<W: Write> {
    out: W,
    /// Bytes written to `out` so far (the offset of the next record).
    position: u64,
    /// CRC of the data section so far (from the leading magic on).
    data_crc: crc32fast::Hasher,
    compression: ChunkCompression,
    compressor: Option<zstd::bulk::Compressor<'static>>,
    /// The finished chunk record and its message indexes, reused between chunks.
    scratch: Vec<u8>,
    chunk_indexes: Vec<ChunkIndex>,
    metadata_indexes: Vec<MetadataIndex>,
    message_bounds: Option<(u64, u64)>,
    channel_messages: BTreeMap<u16, u64>,
    failed: bool,
    finished: bool,
}

impl<W: Write> std::fmt::Debug for FileWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FileWriter")
            .field("position", &self.position)
            .field("compression", &self.compression)
            .field("chunks", &self.chunk_indexes.len())
            .field("failed", &self.failed)
            .field("finished", &self.finished)
            .finish_non_exhaustive()
    }
}

impl<W: Write> FileWriter<W> {
    /// Starts the file: magic and header (profile empty, `library` as given).
    pub fn new(out: W, library: &str, compression: ChunkCompression) -> io::Result<Self> {
        let compressor = match compression {
            ChunkCompression::Zstd { level, min_match } => {
                let mut c = zstd::bulk::Compressor::new(level)?;
                // Single-threaded, no checksum of its own (the chunk has a CRC): the same input
                // gives the same bytes on every machine.
                c.set_parameter(zstd::zstd_safe::CParameter::ChecksumFlag(false))?;
                if let Some(m) = min_match {
                    c.set_parameter(zstd::zstd_safe::CParameter::MinMatch(m))?;
                }
                Some(c)
            }
            ChunkCompression::None => None,
        };
        let mut w = Self {
            out,
            position: 0,
            data_crc: crc32fast::Hasher::new(),
            compression,
            compressor,
            scratch: Vec::new(),
            chunk_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            message_bounds: None,
            channel_messages: BTreeMap::new(),
            failed: false,
            finished: false,
        };
        len32(library.len(), "the library name")?;
        let mut head = MAGIC.to_vec();
        let mut body = Vec::new();
        put_str(&mut body, "");
        put_str(&mut body, library);
        put_record(&mut head, op::HEADER, &body);
        w.write_data(&head)?;
        Ok(w)
    }

    /// Writes a metadata record outside chunks.
    pub fn write_metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> io::Result<()> {
        self.check()?;
        len32(name.len(), "a metadata name")?;
        len32(map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum(), "a metadata record")?;
        let mut body = Vec::new();
        put_str(&mut body, name);
        put_map(&mut body, map);
        let mut rec = Vec::with_capacity(body.len() + 9);
        put_record(&mut rec, op::METADATA, &body);
        let offset = self.position;
        self.write_data(&rec)?;
        self.metadata_indexes.push(MetadataIndex { offset, length: rec.len() as u64, name: name.into() });
        Ok(())
    }

    /// Flushes `W`.
    pub fn flush(&mut self) -> io::Result<()> {
        self.check()?;
        self.out.flush().inspect_err(|_| self.failed = true)
    }

    /// Writes data end, the summary section (with the `schemas` and `channels` the chunks
    /// registered), the footer and the magic, flushes, and returns what the file holds.
    pub fn finish(&mut self, schemas: &[Schema], channels: &[Channel]) -> io::Result<FileSummary> {
        self.check()?;
        // Nothing may follow the closing magic, failed or not.
        self.finished = true;
        let mut data_end = Vec::new();
        put_record(&mut data_end, op::DATA_END, &self.data_crc.clone().finalize().to_le_bytes());
        self.write_all_raw(&data_end)?;
        let summary_start = self.position;
        let mut s = Vec::new();
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |s: &Vec<u8>, opcode: u8, from: usize| {
            if s.len() > from {
                groups.push((opcode, summary_start + from as u64, (s.len() - from) as u64));
            }
        };
        let from = s.len();
        for sc in schemas {
            sc.put(&mut s);
        }
        group(&s, op::SCHEMA, from);
        let from = s.len();
        for ch in channels {
            ch.put(&mut s);
        }
        group(&s, op::CHANNEL, from);
        let from = s.len();
        let stats = self.statistics(schemas.len(), channels.len());
        put_record(&mut s, op::STATISTICS, &stats);
        group(&s, op::STATISTICS, from);
        let from = s.len();
        for ci in &self.chunk_indexes {
            let mut b = Vec::new();
            for v in [ci.start, ci.end, ci.offset, ci.length] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&((ci.message_index_offsets.len() * 10) as u32).to_le_bytes());
            for (id, at) in &ci.message_index_offsets {
                b.extend_from_slice(&id.to_le_bytes());
                b.extend_from_slice(&at.to_le_bytes());
            }
            b.extend_from_slice(&ci.message_index_length.to_le_bytes());
            put_str(&mut b, self.compression_name());
            b.extend_from_slice(&ci.compressed_size.to_le_bytes());
            b.extend_from_slice(&ci.uncompressed_size.to_le_bytes());
            put_record(&mut s, op::CHUNK_INDEX, &b);
        }
        group(&s, op::CHUNK_INDEX, from);
        let from = s.len();
        for mi in &self.metadata_indexes {
            let mut b = Vec::new();
            b.extend_from_slice(&mi.offset.to_le_bytes());
            b.extend_from_slice(&mi.length.to_le_bytes());
            put_str(&mut b, &mi.name);
            put_record(&mut s, op::METADATA_INDEX, &b);
        }
        group(&s, op::METADATA_INDEX, from);
        let summary_offset_start = summary_start + s.len() as u64;
        for (opcode, start, length) in groups {
            let mut b = vec![opcode];
            b.extend_from_slice(&start.to_le_bytes());
            b.extend_from_slice(&length.to_le_bytes());
            put_record(&mut s, op::SUMMARY_OFFSET, &b);
        }
        put_prefix(&mut s, op::FOOTER, 8 + 8 + 4);
        s.extend_from_slice(&summary_start.to_le_bytes());
        s.extend_from_slice(&summary_offset_start.to_le_bytes());
        // The summary CRC covers the summary section and the footer up to the CRC itself.
        let crc = crc32fast::hash(&s);
        s.extend_from_slice(&crc.to_le_bytes());
        s.extend_from_slice(MAGIC);
        self.write_all_raw(&s)?;
        self.out.flush().inspect_err(|_| self.failed = true)?;
        let mut topic_messages = BTreeMap::new();
        for ch in channels {
            let n = self.channel_messages.get(&ch.id).copied().unwrap_or(0);
            if n > 0 {
                *topic_messages.entry(ch.topic.clone()).or_insert(0) += n;
            }
        }
        Ok(FileSummary {
            messages: self.channel_messages.values().sum(),
            chunks: self.chunk_indexes.len() as u64,
            topic_messages,
        })
    }

    /// The underlying writer (complete only after [`finish`](Self::finish)).
    pub fn into_inner(self) -> W {
        self.out
    }

    /// The statistics record's body.
    fn statistics(&self, schemas: usize, channels: usize) -> Vec<u8> {
        let (start, end) = self.message_bounds.unwrap_or((0, 0));
        let mut b = Vec::new();
        b.extend_from_slice(&self.channel_messages.values().sum::<u64>().to_le_bytes());
        // At most u16::MAX of each: their ids are u16.
        b.extend_from_slice(&(schemas as u16).to_le_bytes());
        b.extend_from_slice(&(channels as u32).to_le_bytes());
        // No attachments.
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&(self.metadata_indexes.len() as u32).to_le_bytes());
        b.extend_from_slice(&(self.chunk_indexes.len() as u32).to_le_bytes());
        b.extend_from_slice(&start.to_le_bytes());
        b.extend_from_slice(&end.to_le_bytes());
        b.extend_from_slice(&((self.channel_messages.len() * 10) as u32).to_le_bytes());
        for (id, n) in &self.channel_messages {
            b.extend_from_slice(&id.to_le_bytes());
            b.extend_from_slice(&n.to_le_bytes());
        }
        b
    }

    fn compression_name(&self) -> &'static str {
        match self.compression {
            ChunkCompression::Zstd { .. } => "zstd",
            ChunkCompression::None => "",
        }
    }

    /// Writes `chunk` (if it holds anything): its CRC, its records compressed, then its
    /// message indexes.
    pub fn write_chunk(&mut self, chunk: &Chunk) -> io::Result<()> {
        self.check()?;
        if chunk.is_empty() {
            return Ok(());
        }
        let name = self.compression_name();
        if let Some(n) = chunk.index().iter().map(Vec::len).max() {
            // A message index holds at most u32::MAX bytes of entries: without it the chunk
            // cannot be written, and its messages are lost.
            len32(16 * n, "a chunk's message index").inspect_err(|_| self.failed = true)?;
        }
        let records = chunk.records();
        let uncompressed_crc = crc32fast::hash(records);
        let mut out = std::mem::take(&mut self.scratch);
        out.clear();
        // The chunk record: header fields, then the (compressed) records.
        let (start, end) = chunk.bounds().unwrap_or((0, 0));
        let header_len = 8 + 8 + 8 + 4 + 4 + name.len() as u64 + 8;
        put_prefix(&mut out, op::CHUNK, 0);
        for v in [start, end, records.len() as u64] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&uncompressed_crc.to_le_bytes());
        put_str(&mut out, name);
        let size_at = out.len();
        out.extend_from_slice(&0u64.to_le_bytes());
        let data_at = out.len();
        match self.compressor.as_mut() {
            Some(c) => {
                // Compressed straight into the record, after its header.
                out.reserve(zstd::zstd_safe::compress_bound(records.len()));
                let mut tail = io::Cursor::new(&mut out);
                tail.set_position(data_at as u64);
                if let Err(e) = c.compress_to_buffer(records, &mut tail) {
                    self.scratch = out;
                    self.failed = true;
                    return Err(e);
                }
            }
            None => out.extend_from_slice(records),
        }
        let compressed = (out.len() - data_at) as u64;
        out[size_at..data_at].copy_from_slice(&compressed.to_le_bytes());
        let record_len = header_len + compressed;
        out[1..9].copy_from_slice(&record_len.to_le_bytes());
        let offset = self.position;
        let chunk_length = out.len() as u64;
        // Message indexes, one per channel with messages in the chunk, in channel order.
        let mut message_index_offsets = Vec::new();
        for (id, entries) in chunk.index().iter().enumerate() {
            if entries.is_empty() {
                continue;
            }
            let id = id as u16;
            message_index_offsets.push((id, offset + out.len() as u64));
            put_prefix(&mut out, op::MESSAGE_INDEX, 2 + 4 + 16 * entries.len() as u64);
            out.extend_from_slice(&id.to_le_bytes());
            out.extend_from_slice(&((entries.len() * 16) as u32).to_le_bytes());
            for (t, at) in entries {
                out.extend_from_slice(&t.to_le_bytes());
                out.extend_from_slice(&at.to_le_bytes());
            }
        }
        let message_index_length = out.len() as u64 - chunk_length;
        let written = self.write_data(&out);
        self.scratch = out;
        written?;
        for (id, entries) in chunk.index().iter().enumerate() {
            if !entries.is_empty() {
                *self.channel_messages.entry(id as u16).or_insert(0) += entries.len() as u64;
            }
        }
        if let Some((a, b)) = chunk.bounds() {
            self.message_bounds = Some(match self.message_bounds {
                None => (a, b),
                Some((x, y)) => (x.min(a), y.max(b)),
            });
        }
        self.chunk_indexes.push(ChunkIndex {
            start,
            end,
            offset,
            length: chunk_length,
            message_index_offsets,
            message_index_length,
            compressed_size: compressed,
            uncompressed_size: records.len() as u64,
        });
        Ok(())
    }

    /// Writes bytes of the data section (they enter its CRC).
    fn write_data(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.check()?;
        self.write_all_raw(bytes)?;
        self.data_crc.update(bytes);
        Ok(())
    }

    /// Writes without the state check (the end of [`finish`](Self::finish)).
    fn write_all_raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        if self.failed {
            return Err(failed_earlier());
        }
        self.out.write_all(bytes).inspect_err(|_| self.failed = true)?;
        self.position += bytes.len() as u64;
        Ok(())
    }

    fn check(&self) -> io::Result<()> {
        if self.failed {
            return Err(failed_earlier());
        }
        if self.finished {
            return Err(io::Error::other("the recording is already finished"));
        }
        Ok(())
    }
}

fn failed_earlier() -> io::Error {
    io::Error::other("an earlier write to this recording failed")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chunk::MESSAGE_HEADER_BYTES;
    use crate::frame::next_id;
    use std::io::Cursor;

    const LIBRARY: &str = "clutch/test";

    /// One sequence of operations, for both writers: metadata before and between chunks, two
    /// schemas, three channels (one registered in the second chunk), interleaved messages with
    /// payloads of several lengths, a chunk without messages of one channel.
    fn operations(w: &mut dyn Ops) {
        let mut meta = BTreeMap::new();
        meta.insert("b".to_owned(), "2".to_owned());
        meta.insert("a".to_owned(), "one".to_owned());
        w.metadata("clutch", &meta);
        let s1 = w.schema("clutch.Measurement", "protobuf", b"\x0a\x03abc");
        let s2 = w.schema("clutch.Estimate", "jsonschema", b"{}");
        let c1 = w.channel(s1, "/measurements", "protobuf");
        let c2 = w.channel(s2, "/estimate/full", "json");
        for k in 0..50u32 {
            let t = 1_000_000 * u64::from(k) + 7;
            w.message(c1, k, t, &k.to_le_bytes());
            if k % 3 != 0 {
                w.message(c2, k / 3, t, &vec![k as u8; (k % 7) as usize]);
            }
        }
        w.flush();
        let c3 = w.channel(s1, "/truth", "protobuf");
        for k in 50..80u32 {
            w.message(c3, k - 50, 1_000_000 * u64::from(k), b"truth");
        }
        // A message whose time runs backwards in the same chunk.
        w.message(c1, 50, 3, b"late");
        w.metadata("replay", &BTreeMap::new());
        w.message(c2, 99, 90_000_000, b"");
    }

    trait Ops {
        fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>);
        fn schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16;
        fn channel(&mut self, schema: u16, topic: &str, encoding: &str) -> u16;
        fn message(&mut self, channel: u16, sequence: u32, log_time: u64, data: &[u8]);
        fn flush(&mut self);
    }

    /// Our side as the recorder drives it: records framed into an open chunk, the chunk
    /// written when it closes (before a metadata record, at a flush, at the end).
    struct Ours {
        file: FileWriter<Cursor<Vec<u8>>>,
        chunk: Chunk,
        schemas: Vec<Schema>,
        channels: Vec<Channel>,
    }

    impl Ours {
        fn new(compression: ChunkCompression) -> Self {
            let file = FileWriter::new(Cursor::new(Vec::new()), LIBRARY, compression).unwrap();
            Self { file, chunk: Chunk::default(), schemas: Vec::new(), channels: Vec::new() }
        }

        fn close_chunk(&mut self) {
            self.file.write_chunk(&self.chunk).unwrap();
            self.chunk.clear();
        }

        fn finish(mut self) -> (Vec<u8>, FileSummary) {
            self.close_chunk();
            let summary = self.file.finish(&self.schemas, &self.channels).unwrap();
            (self.file.into_inner().into_inner(), summary)
        }
    }

    impl Ops for Ours {
        fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) {
            self.close_chunk();
            self.file.write_metadata(name, map).unwrap();
        }
        fn schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
            let id = next_id(self.schemas.len(), "schemas").unwrap();
            let schema = Schema::new(id, name, encoding, data.to_vec()).unwrap();
            self.chunk.add_schema(&schema);
            self.schemas.push(schema);
            id
        }
        fn channel(&mut self, schema: u16, topic: &str, encoding: &str) -> u16 {
            let id = next_id(self.channels.len(), "channels").unwrap();
            let channel = Channel::new(id, schema, topic, encoding).unwrap();
            self.chunk.add_channel(&channel);
            self.channels.push(channel);
            id
        }
        fn message(&mut self, channel: u16, sequence: u32, log_time: u64, data: &[u8]) {
            let message = self.chunk.start_message(channel, sequence, log_time);
            self.chunk.payload().extend_from_slice(data);
            self.chunk.commit(message);
        }
        fn flush(&mut self) {
            self.close_chunk();
            self.file.flush().unwrap();
        }
    }

    impl Ops for mcap::Writer<Cursor<Vec<u8>>> {
        fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) {
            self.write_metadata(&mcap::records::Metadata { name: name.into(), metadata: map.clone() }).unwrap();
        }
        fn schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
            self.add_schema(name, encoding, data).unwrap()
        }
        fn channel(&mut self, schema: u16, topic: &str, encoding: &str) -> u16 {
            self.add_channel(schema, topic, encoding, &BTreeMap::new()).unwrap()
        }
        fn message(&mut self, channel: u16, sequence: u32, log_time: u64, data: &[u8]) {
            let header =
                mcap::records::MessageHeader { channel_id: channel, sequence, log_time, publish_time: log_time };
            self.write_to_known_channel(&header, data).unwrap();
        }
        fn flush(&mut self) {
            mcap::Writer::flush(self).unwrap();
        }
    }

    fn ours(compression: ChunkCompression) -> (Vec<u8>, FileSummary) {
        let mut w = Ours::new(compression);
        operations(&mut w);
        w.finish()
    }

    fn theirs(compression: Option<mcap::Compression>) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .compression_threads(0)
            .chunk_size(None)
            .disable_seeking(true)
            .library(LIBRARY)
            .create(Cursor::new(Vec::new()))
            .unwrap();
        operations(&mut w);
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn uncompressed_files_equal_the_mcap_crate_s_byte_for_byte() {
        let (a, summary) = ours(ChunkCompression::None);
        let b = theirs(None);
        assert_eq!(a.len(), b.len());
        assert!(a == b, "first difference at byte {:?}", a.iter().zip(&b).position(|(x, y)| x != y));
        assert_eq!(summary.messages, 50 + 33 + 30 + 2);
        assert_eq!(summary.chunks, 3);
        assert_eq!(summary.topic_messages.get("/truth"), Some(&30));
        assert_eq!(summary.topic_messages.get("/estimate/full"), Some(&34));
    }

    /// Compressed, the bytes differ (one-shot compression against the mcap crate's stream),
    /// but the mcap crate's reader sees the same records: every message, the summary and
    /// the metadata.
    #[test]
    fn compressed_files_read_back_as_the_mcap_crate_s() {
        let (a, _) = ours(ChunkCompression::Zstd { level: 0, min_match: Some(4) });
        let b = theirs(Some(mcap::Compression::Zstd));
        let messages = |f: &[u8]| {
            mcap::MessageStream::new(f)
                .unwrap()
                .map(|m| {
                    let m = m.unwrap();
                    (m.channel.topic.clone(), m.sequence, m.log_time, m.publish_time, m.data.into_owned())
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(messages(&a), messages(&b));
        let sa = mcap::Summary::read(&a).unwrap().unwrap();
        let sb = mcap::Summary::read(&b).unwrap().unwrap();
        assert_eq!(sa.stats, sb.stats);
        assert_eq!(sa.metadata_indexes.len(), 2);
        let chunks = |s: &mcap::Summary| {
            s.chunk_indexes
                .iter()
                .map(|c| (c.message_start_time, c.message_end_time, c.uncompressed_size))
                .collect::<Vec<_>>()
        };
        assert_eq!(chunks(&sa), chunks(&sb));
        // Every message is indexed where it is.
        for ci in &sa.chunk_indexes {
            let idx = sa.read_message_indexes(&a, ci).unwrap();
            let n: usize = idx.values().map(Vec::len).sum();
            assert!(n > 0);
            for (ch, entries) in idx {
                for e in entries {
                    let m = sa.seek_message(&a, ci, &e).unwrap();
                    assert_eq!((m.channel.id, m.log_time), (ch.id, e.log_time));
                }
            }
        }
    }

    /// A chunk with a schema, a channel and one message of `payload`.
    fn one_message(payload: &[u8]) -> (Chunk, Schema, Channel) {
        let schema = Schema::new(1, "s", "protobuf", vec![0; 300]).unwrap();
        let channel = Channel::new(1, 1, "/t", "protobuf").unwrap();
        let mut chunk = Chunk::default();
        chunk.add_schema(&schema);
        chunk.add_channel(&channel);
        let m = chunk.start_message(1, 0, 1);
        chunk.payload().extend_from_slice(payload);
        chunk.commit(m);
        (chunk, schema, channel)
    }

    #[test]
    fn a_failed_write_fails_every_later_call() {
        struct Full(usize);
        impl Write for Full {
            fn write(&mut self, b: &[u8]) -> io::Result<usize> {
                if self.0 < b.len() {
                    return Err(io::Error::other("disk full"));
                }
                self.0 -= b.len();
                Ok(b.len())
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        let mut w = FileWriter::new(Full(200), LIBRARY, ChunkCompression::None).unwrap();
        let (chunk, schema, channel) = one_message(b"x");
        assert!(w.write_chunk(&chunk).is_err());
        assert!(w.write_chunk(&chunk).is_err());
        assert!(w.write_metadata("m", &BTreeMap::new()).is_err());
        assert!(w.flush().is_err());
        assert!(w.finish(&[schema], &[channel]).is_err());
    }

    #[test]
    fn nothing_follows_a_finished_file() {
        let mut w = FileWriter::new(Vec::new(), LIBRARY, ChunkCompression::None).unwrap();
        let (chunk, schema, channel) = one_message(b"x");
        w.write_chunk(&chunk).unwrap();
        let (schemas, channels) = ([schema], [channel]);
        w.finish(&schemas, &channels).unwrap();
        let len = w.out.len();
        assert!(w.finish(&schemas, &channels).is_err());
        assert!(w.write_chunk(&chunk).is_err());
        assert!(w.write_metadata("m", &BTreeMap::new()).is_err());
        assert!(w.flush().is_err());
        let file = w.into_inner();
        assert_eq!(file.len(), len);
        assert_eq!(mcap::MessageStream::new(&file).unwrap().count(), 1);
    }

    /// A message taken back leaves the chunk as it was; one moved to the next chunk is
    /// indexed there, at its new offset, and nowhere else.
    #[test]
    fn begun_messages_are_taken_back_or_moved_whole() {
        let (mut chunk, _, _) = one_message(b"first");
        let before = chunk.records().to_vec();
        let m = chunk.start_message(1, 1, 5);
        chunk.payload().extend_from_slice(b"dropped");
        assert_eq!(chunk.payload_len(&m), 7);
        chunk.cancel(m);
        assert_eq!(chunk.records(), &before[..]);
        assert_eq!((chunk.index()[1].len(), chunk.bounds()), (1, Some((1, 1))));
        let m = chunk.start_message(1, 1, 9);
        chunk.payload().extend_from_slice(b"moved");
        let mut next = Chunk::default();
        let m = chunk.move_into(m, &mut next);
        next.commit(m);
        assert_eq!(chunk.records(), &before[..]);
        assert_eq!(next.index()[1], [(9, 0)]);
        assert_eq!(next.bounds(), Some((9, 9)));
        let len = (MESSAGE_HEADER_BYTES - 9 + 5) as u64;
        assert_eq!(&next.records()[1..9], &len.to_le_bytes());
        assert_eq!(&next.records()[MESSAGE_HEADER_BYTES..], b"moved");
    }
}
