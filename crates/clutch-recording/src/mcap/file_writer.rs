//! [`McapWriter`]: the MCAP records of a [`Recorder`](super::Recorder)'s file, laid out as the
//! mcap crate's writer lays them out (chunked, indexed, with a summary section), but each
//! chunk gathered uncompressed in memory and compressed in one call.
//!
//! The mcap crate's writer streams every record through zstd as it arrives, in about seven
//! small writes per message (opcode, length, four header fields, payload), each through a
//! CRC update and a `ZSTD_compressStream2` call; for recordings of thousands of small
//! messages per second that per-write cost was about as large as the compression itself.
//! Here a message is copied once into the open chunk, and at its close the chunk's CRC is
//! one pass and its compression one `ZSTD_compress2` over a buffer of known size, with a
//! reused context.
//!
//! Layout (`cargo test -p clutch-lab file_writer` checks it against the mcap crate's writer
//! byte for byte, uncompressed): magic; header; then, in the order written, metadata records
//! outside chunks and chunks holding the schemas, channels and messages, each chunk followed
//! by one message index per channel with messages in it (in channel order); data end with the data
//! section CRC; the summary section (schemas, channels, statistics, chunk indexes, metadata
//! indexes, then the summary offsets of those groups); the footer with the summary CRC;
//! magic.

use std::collections::BTreeMap;
use std::io::{self, Write};

use mcap::records::op;

/// The MCAP magic, at both ends of a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// How chunks are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ChunkCompression {
    /// zstd at `level` (1 to 19; 0 is zstd's default, 3), with zstd's minimum match length
    /// for that level or the one given.
    Zstd { level: i32, min_match: Option<u32> },
    /// Uncompressed (the empty compression name): what the layout test compares.
    #[cfg_attr(not(test), allow(dead_code))]
    None,
}

/// What a finished file holds, from the statistics record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FileSummary {
    pub(crate) messages: u64,
    pub(crate) chunks: u64,
    /// Messages per topic.
    pub(crate) topic_messages: BTreeMap<String, u64>,
}

struct SchemaRecord {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct ChannelRecord {
    id: u16,
    schema_id: u16,
    topic: String,
    encoding: String,
}

/// One chunk index record's fields.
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

struct MetadataIndex {
    offset: u64,
    length: u64,
    name: String,
}

/// The open chunk: its records uncompressed and, per channel, its message index.
#[derive(Default)]
struct OpenChunk {
    records: Vec<u8>,
    /// Log time range of its messages.
    bounds: Option<(u64, u64)>,
    /// Message index entries (log time, offset in `records`) per channel id; channel ids are
    /// small and dense (1, 2, ...), so a vector indexed by id.
    index: Vec<Vec<(u64, u64)>>,
}

/// Writes one MCAP file into `W` (see the module documentation for the layout). An error
/// writing to `W` or compressing leaves the writer failed, and so does any call after
/// [`finish`](Self::finish): later calls return an error. A refused call (a message on an
/// unknown channel, too many schemas or channels, a string or schema over 4 GiB) returns an
/// error and changes nothing.
///
/// It registers what it is given: unlike the mcap crate's writer it neither merges identical
/// schemas or channels nor checks that a channel's schema exists (the recorder registers
/// each once).
pub(crate) struct McapWriter<W: Write> {
    out: W,
    /// Bytes written to `out` so far (the offset of the next record).
    position: u64,
    /// CRC of the data section so far (from the leading magic on).
    data_crc: crc32fast::Hasher,
    compression: ChunkCompression,
    compressor: Option<zstd::bulk::Compressor<'static>>,
    chunk: OpenChunk,
    /// The finished chunk record and its message indexes, reused between chunks.
    scratch: Vec<u8>,
    /// The compressed records of a chunk, reused between chunks.
    packed: Vec<u8>,
    schemas: Vec<SchemaRecord>,
    channels: Vec<ChannelRecord>,
    chunk_indexes: Vec<ChunkIndex>,
    metadata_indexes: Vec<MetadataIndex>,
    message_bounds: Option<(u64, u64)>,
    channel_messages: BTreeMap<u16, u64>,
    failed: bool,
    finished: bool,
}

impl<W: Write> McapWriter<W> {
    /// Starts the file: magic and header (profile empty, `library` as given).
    pub(crate) fn new(out: W, library: &str, compression: ChunkCompression) -> io::Result<Self> {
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
            chunk: OpenChunk::default(),
            scratch: Vec::new(),
            packed: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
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

    /// Registers a schema (ids 1, 2, ...); its record goes into the open chunk.
    pub(crate) fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        self.check()?;
        let id = next_id(self.schemas.len(), "schemas")?;
        for (n, what) in
            [(name.len(), "a schema name"), (encoding.len(), "a schema encoding"), (data.len(), "a schema")]
        {
            len32(n, what)?;
        }
        let sc = SchemaRecord { id, name: name.into(), encoding: encoding.into(), data: data.into() };
        put_schema(&mut self.chunk.records, &sc);
        self.schemas.push(sc);
        Ok(id)
    }

    /// Registers a channel without metadata (ids 1, 2, ...); its record goes into the open
    /// chunk.
    pub(crate) fn add_channel(&mut self, schema_id: u16, topic: &str, encoding: &str) -> io::Result<u16> {
        self.check()?;
        let id = next_id(self.channels.len(), "channels")?;
        len32(topic.len(), "a topic")?;
        len32(encoding.len(), "a message encoding")?;
        let ch = ChannelRecord { id, schema_id, topic: topic.into(), encoding: encoding.into() };
        put_channel(&mut self.chunk.records, &ch);
        self.channels.push(ch);
        Ok(id)
    }

    /// Appends a message to the open chunk (publish time = log time).
    pub(crate) fn write_message(&mut self, channel: u16, sequence: u32, log_time: u64, data: &[u8]) -> io::Result<()> {
        self.check()?;
        if channel == 0 || usize::from(channel) > self.channels.len() {
            return Err(io::Error::other(format!("message on unknown channel {channel}")));
        }
        let c = &mut self.chunk;
        let slot = usize::from(channel);
        if c.index.len() <= slot {
            c.index.resize_with(slot + 1, Vec::new);
        }
        if let Some(entries) = c.index.get_mut(slot) {
            entries.push((log_time, c.records.len() as u64));
        }
        c.bounds = Some(widen(c.bounds, log_time));
        let r = &mut c.records;
        put_prefix(r, op::MESSAGE, 2 + 4 + 8 + 8 + data.len() as u64);
        r.extend_from_slice(&channel.to_le_bytes());
        r.extend_from_slice(&sequence.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(data);
        self.message_bounds = Some(widen(self.message_bounds, log_time));
        *self.channel_messages.entry(channel).or_insert(0) += 1;
        Ok(())
    }

    /// Closes the open chunk, then writes a metadata record outside chunks.
    pub(crate) fn write_metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> io::Result<()> {
        self.check()?;
        len32(name.len(), "a metadata name")?;
        len32(map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum(), "a metadata record")?;
        self.close_chunk()?;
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

    /// Closes the open chunk (if any) and flushes `W`.
    pub(crate) fn flush(&mut self) -> io::Result<()> {
        self.close_chunk()?;
        self.out.flush().inspect_err(|_| self.failed = true)
    }

    /// Closes the open chunk, writes data end, the summary section, the footer and the magic,
    /// flushes, and returns what the file holds.
    pub(crate) fn finish(&mut self) -> io::Result<FileSummary> {
        self.close_chunk()?;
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
        for sc in &self.schemas {
            put_schema(&mut s, sc);
        }
        group(&s, op::SCHEMA, from);
        let from = s.len();
        for ch in &self.channels {
            put_channel(&mut s, ch);
        }
        group(&s, op::CHANNEL, from);
        let from = s.len();
        let stats = self.statistics();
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
        for ch in &self.channels {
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
    pub(crate) fn into_inner(self) -> W {
        self.out
    }

    /// The statistics record's body.
    fn statistics(&self) -> Vec<u8> {
        let (start, end) = self.message_bounds.unwrap_or((0, 0));
        let mut b = Vec::new();
        b.extend_from_slice(&self.channel_messages.values().sum::<u64>().to_le_bytes());
        b.extend_from_slice(&(self.schemas.len() as u16).to_le_bytes());
        b.extend_from_slice(&(self.channels.len() as u32).to_le_bytes());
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

    /// Writes the open chunk (if it holds anything) and its message indexes.
    fn close_chunk(&mut self) -> io::Result<()> {
        self.check()?;
        if self.chunk.records.is_empty() {
            return Ok(());
        }
        let name = self.compression_name();
        if let Some(n) = self.chunk.index.iter().map(Vec::len).max() {
            // A message index holds at most u32::MAX bytes of entries: without it the chunk
            // cannot be written, and its messages are lost.
            len32(16 * n, "a chunk's message index").inspect_err(|_| self.failed = true)?;
        }
        let chunk = std::mem::take(&mut self.chunk);
        let records = &chunk.records;
        let uncompressed_crc = crc32fast::hash(records);
        let mut out = std::mem::take(&mut self.scratch);
        out.clear();
        // The chunk record: header fields, then the (compressed) records.
        let (start, end) = chunk.bounds.unwrap_or((0, 0));
        let header_len = 8 + 8 + 8 + 4 + str_len(name) + 8;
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
                let mut packed = std::mem::take(&mut self.packed);
                packed.clear();
                packed.reserve(zstd::zstd_safe::compress_bound(records.len()));
                let done = c.compress_to_buffer(records.as_slice(), &mut packed);
                out.extend_from_slice(&packed);
                self.packed = packed;
                if let Err(e) = done {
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
        for (id, entries) in chunk.index.iter().enumerate() {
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
        // Keep the buffers' capacity for the next chunk.
        let mut records = chunk.records;
        records.clear();
        let mut index = chunk.index;
        index.iter_mut().for_each(Vec::clear);
        self.chunk = OpenChunk { records, bounds: None, index };
        Ok(())
    }

    /// Writes bytes of the data section (they enter its CRC).
    fn write_data(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.write_raw(bytes)?;
        self.data_crc.update(bytes);
        Ok(())
    }

    fn write_raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.check()?;
        self.write_all_raw(bytes)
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

/// `n` as the u32 length prefix of a string, byte array or map, or an error naming `what`.
fn len32(n: usize, what: &str) -> io::Result<u32> {
    u32::try_from(n).map_err(|_| io::Error::other(format!("{what} of {n} bytes is over the 4 GiB an MCAP field holds")))
}

fn next_id(count: usize, what: &str) -> io::Result<u16> {
    u16::try_from(count + 1).map_err(|_| io::Error::other(format!("too many {what} for one MCAP file")))
}

fn widen(bounds: Option<(u64, u64)>, t: u64) -> (u64, u64) {
    match bounds {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    }
}

fn str_len(s: &str) -> u64 {
    4 + s.len() as u64
}

fn put_prefix(out: &mut Vec<u8>, opcode: u8, len: u64) {
    out.push(opcode);
    out.extend_from_slice(&len.to_le_bytes());
}

fn put_record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
    put_prefix(out, opcode, body.len() as u64);
    out.extend_from_slice(body);
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    put_bytes(out, s.as_bytes());
}

/// Lengths are checked by the callers ([`len32`]).
fn put_bytes(out: &mut Vec<u8>, b: &[u8]) {
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b);
}

fn put_map(out: &mut Vec<u8>, map: &BTreeMap<String, String>) {
    let mut b = Vec::new();
    for (k, v) in map {
        put_str(&mut b, k);
        put_str(&mut b, v);
    }
    put_bytes(out, &b);
}

fn put_schema(out: &mut Vec<u8>, sc: &SchemaRecord) {
    put_prefix(out, op::SCHEMA, 2 + str_len(&sc.name) + str_len(&sc.encoding) + 4 + sc.data.len() as u64);
    out.extend_from_slice(&sc.id.to_le_bytes());
    put_str(out, &sc.name);
    put_str(out, &sc.encoding);
    put_bytes(out, &sc.data);
}

fn put_channel(out: &mut Vec<u8>, ch: &ChannelRecord) {
    let len = 2 + 2 + str_len(&ch.topic) + str_len(&ch.encoding) + 4;
    put_prefix(out, op::CHANNEL, len);
    out.extend_from_slice(&ch.id.to_le_bytes());
    out.extend_from_slice(&ch.schema_id.to_le_bytes());
    put_str(out, &ch.topic);
    put_str(out, &ch.encoding);
    // No channel metadata: an empty map.
    out.extend_from_slice(&0u32.to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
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

    impl Ops for McapWriter<Cursor<Vec<u8>>> {
        fn metadata(&mut self, name: &str, map: &BTreeMap<String, String>) {
            self.write_metadata(name, map).unwrap();
        }
        fn schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
            self.add_schema(name, encoding, data).unwrap()
        }
        fn channel(&mut self, schema: u16, topic: &str, encoding: &str) -> u16 {
            self.add_channel(schema, topic, encoding).unwrap()
        }
        fn message(&mut self, channel: u16, sequence: u32, log_time: u64, data: &[u8]) {
            self.write_message(channel, sequence, log_time, data).unwrap();
        }
        fn flush(&mut self) {
            McapWriter::flush(self).unwrap();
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
        let mut w = McapWriter::new(Cursor::new(Vec::new()), LIBRARY, compression).unwrap();
        operations(&mut w);
        let summary = w.finish().unwrap();
        (w.into_inner().into_inner(), summary)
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
        let mut w = McapWriter::new(Full(200), LIBRARY, ChunkCompression::Zstd { level: 1, min_match: None }).unwrap();
        let s = w.add_schema("s", "protobuf", &[0; 300]).unwrap();
        let c = w.add_channel(s, "/t", "protobuf").unwrap();
        w.write_message(c, 0, 1, b"x").unwrap();
        assert!(w.flush().is_err());
        assert!(w.write_message(c, 1, 2, b"y").is_err());
        assert!(w.finish().is_err());
        assert!(w.write_message(9, 0, 0, b"").is_err());
    }

    #[test]
    fn nothing_follows_a_finished_file() {
        let mut w = McapWriter::new(Vec::new(), LIBRARY, ChunkCompression::None).unwrap();
        let s = w.add_schema("s", "protobuf", b"").unwrap();
        let c = w.add_channel(s, "/t", "protobuf").unwrap();
        w.write_message(c, 0, 1, b"x").unwrap();
        w.finish().unwrap();
        let len = w.out.len();
        assert!(w.finish().is_err());
        assert!(w.write_message(c, 1, 2, b"y").is_err());
        assert!(w.write_metadata("m", &BTreeMap::new()).is_err());
        assert!(w.add_channel(s, "/u", "protobuf").is_err());
        assert!(w.flush().is_err());
        let file = w.into_inner();
        assert_eq!(file.len(), len);
        assert_eq!(mcap::MessageStream::new(&file).unwrap().count(), 1);
    }

    #[test]
    fn messages_on_unknown_channels_are_refused() {
        let mut w = McapWriter::new(Vec::new(), LIBRARY, ChunkCompression::None).unwrap();
        assert!(w.write_message(0, 0, 0, b"").is_err());
        assert!(w.write_message(1, 0, 0, b"").is_err());
        let s = w.add_schema("s", "protobuf", b"").unwrap();
        let c = w.add_channel(s, "/t", "protobuf").unwrap();
        assert!(w.write_message(c, 0, 0, b"").is_ok());
    }
}
