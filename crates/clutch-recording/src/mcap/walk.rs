//! The record walker under [`Reader`](super::Reader) and [`doctor`](super::doctor): streams
//! an MCAP file record by record with bounded memory and checks every checksum.
//!
//! Framing, the record-length limit and the data and summary section CRCs come from the mcap
//! crate's sans-io `LinearReader` (never `MessageStream`, which trusts lengths). Chunks are
//! taken whole from it (`emit_chunks`), decompressed here into a buffer whose size is checked
//! first, and their CRC is checked before any record inside them is looked at, so a message
//! is only ever handed out from a chunk whose bytes are exactly those written.

use std::io::Read;
use std::ops::Range;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;

use super::parse::{self, MessageHeader};
use crate::error::RecordingError;

/// Largest record (including a whole compressed chunk) the reader accepts: 256 MiB.
pub const MAX_RECORD_BYTES: usize = 256 << 20;
/// Largest uncompressed chunk the reader accepts: 256 MiB.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Bytes handed to the linear reader per read: at least this many (fewer calls)...
const READ_MIN: usize = 64 << 10;
/// ...and at most this many, so a lying length costs no memory beyond the real file.
const READ_MAX: usize = 1 << 20;

/// Where a message's bytes are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Data {
    /// In the current chunk.
    Chunk(Range<usize>),
    /// In a top-level message record.
    TopLevel(Range<usize>),
}

/// One record, parsed.
#[derive(Debug, Clone)]
pub(crate) enum Event {
    Header(parse::Header),
    Schema(parse::Schema),
    Channel(parse::Channel),
    /// `offset` is the start of the chunk holding the message, or of the message record.
    Message {
        offset: u64,
        header: MessageHeader,
        data: Data,
    },
    /// A metadata record starting at `offset`, `length` bytes long (opcode and length
    /// included).
    Metadata {
        offset: u64,
        length: u64,
        name: String,
        map: std::collections::BTreeMap<String, String>,
    },
    /// A chunk passed its checks; its records follow.
    ChunkStart(ChunkFacts),
    /// A message index record (after a chunk), `length` bytes with opcode and length.
    MessageIndex {
        offset: u64,
        length: u64,
        channel_id: u16,
    },
    Statistics(parse::Statistics),
    /// The end of the data section; `crc_checked` when it stored a data section CRC, which
    /// then matched (the linear reader fails otherwise).
    DataEnd {
        crc_checked: bool,
    },
    ChunkIndex(parse::ChunkIndex),
    MetadataIndex(parse::MetadataIndex),
    SummaryOffset(parse::SummaryOffset),
    /// The footer; a summary CRC it stores has matched (the linear reader fails otherwise).
    Footer(parse::Footer),
    /// A record with a known opcode the reader does not need (attachment, its index...).
    Other,
    /// A record with an opcode the MCAP spec does not define (`in_chunk`: inside a chunk).
    Unknown {
        offset: u64,
        opcode: u8,
        in_chunk: bool,
    },
}

/// A chunk as the data section holds it, to compare its chunk index with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChunkFacts {
    /// Start of the chunk record.
    pub(crate) offset: u64,
    /// Bytes of the record, opcode and length included.
    pub(crate) length: u64,
    pub(crate) message_start_time: u64,
    pub(crate) message_end_time: u64,
    pub(crate) compression: String,
    pub(crate) compressed_size: u64,
    pub(crate) uncompressed_size: u64,
    /// False when the writer stored no CRC (0): the records could not be checked.
    pub(crate) verified: bool,
}

pub(crate) struct Walker<R> {
    source: R,
    linear: LinearReader,
    pub(crate) file: String,
    /// Start of the next top-level record.
    offset: u64,
    /// Start of the last top-level record returned.
    last_start: u64,
    /// Opcode and length (with opcode and length fields) of the last top-level record.
    last_opcode: u8,
    last_length: u64,
    /// Bytes read from the source.
    fed: u64,
    /// Whether the start magic has been passed (a record was seen).
    started: bool,
    pub(crate) in_summary: bool,
    summary_start: Option<u64>,
    /// Body of the last top-level record.
    scratch: Vec<u8>,
    /// Decompressed records of the current chunk, and the read position in them.
    chunk_buf: Vec<u8>,
    chunk_pos: usize,
    chunk_offset: Option<u64>,
    zstd: zstd::bulk::Decompressor<'static>,
    done: bool,
}

impl<R: Read> Walker<R> {
    pub(crate) fn new(source: R, file: String) -> Result<Self, RecordingError> {
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(MAX_RECORD_BYTES);
        let zstd = zstd::bulk::Decompressor::new().map_err(|source| RecordingError::Read {
            file: file.clone(),
            offset: 0,
            source,
        })?;
        Ok(Self {
            source,
            linear: LinearReader::new_with_options(options),
            file,
            offset: MAGIC_LEN,
            last_start: 0,
            last_opcode: 0,
            last_length: 0,
            fed: 0,
            started: false,
            in_summary: false,
            summary_start: None,
            scratch: Vec::new(),
            chunk_buf: Vec::new(),
            chunk_pos: 0,
            chunk_offset: None,
            zstd,
            done: false,
        })
    }

    /// Bytes of a message returned by the last [`next_event`](Self::next_event).
    pub(crate) fn data(&self, data: &Data) -> &[u8] {
        match data {
            Data::Chunk(r) => self.chunk_buf.get(r.clone()).unwrap_or_default(),
            Data::TopLevel(r) => self.scratch.get(r.clone()).unwrap_or_default(),
        }
    }

    /// Start of the record last returned: the chunk holding it, or the record itself.
    pub(crate) fn record_offset(&self) -> u64 {
        self.chunk_offset.unwrap_or(self.last_start)
    }

    /// The last top-level record: its opcode, start and length (opcode and length fields
    /// included).
    pub(crate) fn last_record(&self) -> (u8, u64, u64) {
        (self.last_opcode, self.last_start, self.last_length)
    }

    /// Bytes read from the source so far.
    pub(crate) fn bytes_read(&self) -> u64 {
        self.fed
    }

    /// The next record; after the first error or the end, `None`.
    pub(crate) fn next_event(&mut self) -> Option<Result<Event, RecordingError>> {
        if self.done {
            return None;
        }
        match self.step() {
            Ok(Some(ev)) => Some(Ok(ev)),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }

    fn damaged(&self, offset: u64, detail: impl Into<String>) -> RecordingError {
        RecordingError::Damaged { file: self.file.clone(), offset, detail: detail.into() }
    }

    fn step(&mut self) -> Result<Option<Event>, RecordingError> {
        loop {
            if let Some(chunk_offset) = self.chunk_offset {
                if self.chunk_pos < self.chunk_buf.len() {
                    return self.chunk_record(chunk_offset).map(Some);
                }
                self.chunk_offset = None;
            }
            let (opcode, start) = match self.linear.next_event() {
                None => return Ok(None),
                Some(Err(e)) => return Err(self.linear_error(e)),
                Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                    self.feed(need)?;
                    continue;
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    self.scratch.clear();
                    self.scratch.extend_from_slice(data);
                    let start = self.offset;
                    self.offset += 9 + data.len() as u64;
                    (opcode, start)
                }
            };
            self.started = true;
            self.last_start = start;
            self.last_opcode = opcode;
            self.last_length = self.offset - start;
            return self.top_level(opcode, start).map(Some);
        }
    }

    fn feed(&mut self, need: usize) -> Result<(), RecordingError> {
        let n = need.clamp(READ_MIN, READ_MAX);
        let buf = self.linear.insert(n);
        let read = loop {
            match self.source.read(buf) {
                Ok(k) => break k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(source) => return Err(RecordingError::Read { file: self.file.clone(), offset: self.fed, source }),
            }
        };
        self.linear.notify_read(read);
        self.fed += read as u64;
        Ok(())
    }

    fn linear_error(&self, e: McapError) -> RecordingError {
        let offset = self.offset;
        match e {
            McapError::BadMagic | McapError::UnexpectedEof if !self.started => {
                RecordingError::NotMcap { file: self.file.clone() }
            }
            McapError::UnexpectedEof => {
                RecordingError::Truncated { file: self.file.clone(), offset, file_len: self.fed }
            }
            McapError::BadMagic => self.damaged(offset, "the end magic after the footer is wrong"),
            McapError::RecordTooLarge { opcode: op::CHUNK, len: u64::MAX } => {
                RecordingError::Unfinished { file: self.file.clone(), offset }
            }
            McapError::RecordTooLarge { opcode, len } => self.damaged(
                offset,
                format!(
                    "record with opcode {opcode:#04x} claims {len} bytes, over the limit of {} MiB",
                    MAX_RECORD_BYTES >> 20
                ),
            ),
            McapError::BadDataCrc { saved, calculated } => self.damaged(
                offset,
                format!(
                    "data section CRC {calculated:08x} does not match the stored {saved:08x}: a byte \
                     before this offset is damaged, outside the chunks (whose own CRCs matched)"
                ),
            ),
            McapError::BadSummaryCrc { saved, calculated } => {
                let start = self.summary_start.unwrap_or(offset);
                self.damaged(
                    start,
                    format!(
                        "summary section (bytes {start}..{offset}) CRC {calculated:08x} does not match \
                         the stored {saved:08x}"
                    ),
                )
            }
            other => self.damaged(offset, other.to_string()),
        }
    }

    fn top_level(&mut self, opcode: u8, start: u64) -> Result<Event, RecordingError> {
        let malformed =
            |w: &Self, m: parse::Malformed| w.damaged(start, format!("malformed record {opcode:#04x}: {}", m.0));
        let body = &self.scratch;
        Ok(match opcode {
            op::HEADER => Event::Header(parse::header(body).map_err(|m| malformed(self, m))?),
            op::SCHEMA => Event::Schema(parse::schema(body).map_err(|m| malformed(self, m))?),
            op::CHANNEL => Event::Channel(parse::channel(body).map_err(|m| malformed(self, m))?),
            op::MESSAGE => {
                let (header, data) = parse::message(body).map_err(|m| malformed(self, m))?;
                let range = body.len() - data.len()..body.len();
                Event::Message { offset: start, header, data: Data::TopLevel(range) }
            }
            op::CHUNK => self.load_chunk(start)?,
            op::METADATA => {
                let (name, map) = parse::metadata(body).map_err(|m| malformed(self, m))?;
                Event::Metadata { offset: start, length: 9 + body.len() as u64, name, map }
            }
            op::MESSAGE_INDEX => Event::MessageIndex {
                offset: start,
                length: 9 + body.len() as u64,
                channel_id: parse::message_index_channel(body).map_err(|m| malformed(self, m))?,
            },
            op::STATISTICS => Event::Statistics(parse::statistics(body).map_err(|m| malformed(self, m))?),
            op::CHUNK_INDEX => Event::ChunkIndex(parse::chunk_index(body).map_err(|m| malformed(self, m))?),
            op::METADATA_INDEX => Event::MetadataIndex(parse::metadata_index(body).map_err(|m| malformed(self, m))?),
            op::SUMMARY_OFFSET => Event::SummaryOffset(parse::summary_offset(body).map_err(|m| malformed(self, m))?),
            op::DATA_END => {
                self.in_summary = true;
                self.summary_start = Some(self.offset);
                let crc = body.get(..4).and_then(|b| <[u8; 4]>::try_from(b).ok()).map_or(0, u32::from_le_bytes);
                Event::DataEnd { crc_checked: crc != 0 }
            }
            op::FOOTER => Event::Footer(parse::footer(body).map_err(|m| malformed(self, m))?),
            op::ATTACHMENT | op::ATTACHMENT_INDEX => Event::Other,
            opcode => Event::Unknown { offset: start, opcode, in_chunk: false },
        })
    }

    fn load_chunk(&mut self, start: u64) -> Result<Event, RecordingError> {
        let verified = match verify_chunk(&self.scratch, &mut self.zstd, &mut self.chunk_buf) {
            Ok(v) => v,
            Err(ChunkError::Unsupported(compression)) => {
                return Err(RecordingError::UnsupportedCompression {
                    file: self.file.clone(),
                    offset: start,
                    compression,
                })
            }
            Err(ChunkError::Damaged(detail)) => return Err(self.damaged(start, detail)),
        };
        let header = parse::chunk(&self.scratch).map_err(|m| self.damaged(start, m.0))?;
        let facts = ChunkFacts {
            offset: start,
            length: 9 + self.scratch.len() as u64,
            message_start_time: header.message_start_time,
            message_end_time: header.message_end_time,
            compression: header.compression,
            compressed_size: header.compressed_size,
            uncompressed_size: header.uncompressed_size,
            verified,
        };
        self.chunk_pos = 0;
        self.chunk_offset = Some(start);
        Ok(Event::ChunkStart(facts))
    }

    fn chunk_record(&mut self, chunk_offset: u64) -> Result<Event, RecordingError> {
        let pos = self.chunk_pos;
        let rest = &self.chunk_buf[pos..];
        let bad = |w: &Self, what: String| {
            w.damaged(chunk_offset, format!("record at byte {pos} of the uncompressed chunk: {what}"))
        };
        if rest.len() < 9 {
            return Err(bad(self, format!("chunk ends inside a record header ({} bytes left)", rest.len())));
        }
        let opcode = rest[0];
        let mut len_bytes = [0; 8];
        len_bytes.copy_from_slice(&rest[1..9]);
        let len = u64::from_le_bytes(len_bytes);
        if len > (rest.len() - 9) as u64 {
            return Err(bad(self, format!("length {len} runs past the end of the chunk")));
        }
        let body_start = pos + 9;
        let end = body_start + len as usize;
        self.chunk_pos = end;
        let body = &self.chunk_buf[body_start..end];
        Ok(match opcode {
            op::SCHEMA => Event::Schema(parse::schema(body).map_err(|m| bad(self, m.0))?),
            op::CHANNEL => Event::Channel(parse::channel(body).map_err(|m| bad(self, m.0))?),
            op::MESSAGE => {
                let (header, data) = parse::message(body).map_err(|m| bad(self, m.0))?;
                let range = end - data.len()..end;
                Event::Message { offset: chunk_offset, header, data: Data::Chunk(range) }
            }
            opcode => Event::Unknown { offset: chunk_offset, opcode, in_chunk: true },
        })
    }
}

/// Length of the MCAP magic at both ends of a file.
pub(crate) const MAGIC_LEN: u64 = 8;

pub(crate) enum ChunkError {
    Unsupported(String),
    Damaged(String),
}

/// Decompresses the chunk record `body` into `out` and checks its size and CRC. Returns
/// whether a CRC was there to check.
pub(crate) fn verify_chunk(
    body: &[u8],
    zstd: &mut zstd::bulk::Decompressor<'static>,
    out: &mut Vec<u8>,
) -> Result<bool, ChunkError> {
    let chunk = parse::chunk(body).map_err(|m| ChunkError::Damaged(format!("malformed chunk header: {}", m.0)))?;
    if chunk.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(ChunkError::Damaged(format!(
            "chunk claims {} uncompressed bytes, over the limit of {} MiB",
            chunk.uncompressed_size,
            MAX_CHUNK_BYTES >> 20
        )));
    }
    // Checked against MAX_CHUNK_BYTES above, so it fits.
    let size = chunk.uncompressed_size as usize;
    out.clear();
    match chunk.compression.as_str() {
        "" => out.extend_from_slice(chunk.records),
        "zstd" => {
            out.reserve(size);
            zstd.decompress_to_buffer(chunk.records, out)
                .map_err(|e| ChunkError::Damaged(format!("zstd data does not decompress: {e}")))?;
        }
        "lz4" => {
            out.reserve(size);
            // One byte more than the header promises, so that a longer output is noticed.
            lz4_flex::frame::FrameDecoder::new(chunk.records)
                .take(chunk.uncompressed_size + 1)
                .read_to_end(out)
                .map_err(|e| ChunkError::Damaged(format!("lz4 data does not decompress: {e}")))?;
        }
        other => return Err(ChunkError::Unsupported(other.to_owned())),
    }
    if out.len() != size {
        return Err(ChunkError::Damaged(format!("chunk decompresses to {} bytes, its header says {size}", out.len())));
    }
    if chunk.uncompressed_crc == 0 {
        return Ok(false);
    }
    let calculated = crc32fast::hash(out);
    if calculated != chunk.uncompressed_crc {
        return Err(ChunkError::Damaged(format!(
            "chunk CRC {calculated:08x} does not match the stored {:08x}",
            chunk.uncompressed_crc
        )));
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// A chunk record body holding `records`, compressed as `compression` says.
    fn chunk_body(records: &[u8], compression: &str) -> Vec<u8> {
        let compressed = match compression {
            "" => records.to_vec(),
            "lz4" => {
                let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
                enc.write_all(records).unwrap();
                enc.finish().unwrap()
            }
            "zstd" => zstd::bulk::compress(records, 3).unwrap(),
            _ => unreachable!(),
        };
        let mut body = Vec::new();
        body.extend_from_slice(&0u64.to_le_bytes());
        body.extend_from_slice(&0u64.to_le_bytes());
        body.extend_from_slice(&(records.len() as u64).to_le_bytes());
        body.extend_from_slice(&crc32fast::hash(records).to_le_bytes());
        body.extend_from_slice(&(compression.len() as u32).to_le_bytes());
        body.extend_from_slice(compression.as_bytes());
        body.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
        body.extend_from_slice(&compressed);
        body
    }

    #[test]
    fn chunks_decompress_and_fail_their_crc_when_damaged() {
        let records: Vec<u8> = (0..5000u32).flat_map(|i| (i % 251).to_le_bytes()).collect();
        let mut zstd = zstd::bulk::Decompressor::new().unwrap();
        let mut out = Vec::new();
        for compression in ["", "lz4", "zstd"] {
            let body = chunk_body(&records, compression);
            assert!(matches!(verify_chunk(&body, &mut zstd, &mut out), Ok(true)), "{compression:?}");
            assert_eq!(out, records, "{compression:?}");
            // A flipped bit in the compressed data is noticed, one way or another.
            let mut bad = body.clone();
            let last = bad.len() - 1;
            bad[last - 100] ^= 0x04;
            assert!(matches!(verify_chunk(&bad, &mut zstd, &mut out), Err(ChunkError::Damaged(_))), "{compression:?}");
            // So is a header that promises more than the data gives.
            let mut bad = body.clone();
            bad[16] = bad[16].wrapping_add(1);
            assert!(matches!(verify_chunk(&bad, &mut zstd, &mut out), Err(ChunkError::Damaged(_))), "{compression:?}");
        }
        let body = chunk_body(&records, "");
        let mut odd = body[..28].to_vec();
        odd.extend_from_slice(&3u32.to_le_bytes());
        odd.extend_from_slice(b"bz2");
        odd.extend_from_slice(&body[32..]);
        assert!(matches!(verify_chunk(&odd, &mut zstd, &mut out), Err(ChunkError::Unsupported(c)) if c == "bz2"));
    }
}
