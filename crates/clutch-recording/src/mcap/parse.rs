//! Bounds-checked parsing of the MCAP records the reader needs.
//!
//! The mcap crate's `parse_record` reserves memory for a string from its untrusted length
//! prefix before checking it against the record; a flipped bit in a length could ask for
//! gigabytes. These parsers check every length against the bytes that are actually there, so
//! damaged input costs no more memory than its own size.

use std::collections::BTreeMap;

/// Little-endian cursor over one record body.
pub(crate) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
}

/// A record body ended early or held something impossible.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Malformed(pub(crate) String);

type Parsed<T> = Result<T, Malformed>;

impl<'a> Cursor<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    pub(crate) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    pub(crate) fn bytes(&mut self, n: usize, what: &str) -> Parsed<&'a [u8]> {
        if n > self.remaining() {
            return Err(Malformed(format!(
                "{what} needs {n} bytes at body offset {}, only {} left",
                self.pos,
                self.remaining()
            )));
        }
        let out = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    pub(crate) fn rest(&mut self) -> &'a [u8] {
        let out = &self.buf[self.pos..];
        self.pos = self.buf.len();
        out
    }

    fn array<const N: usize>(&mut self, what: &str) -> Parsed<[u8; N]> {
        let b = self.bytes(N, what)?;
        let mut out = [0; N];
        out.copy_from_slice(b);
        Ok(out)
    }

    pub(crate) fn u16(&mut self, what: &str) -> Parsed<u16> {
        self.array(what).map(u16::from_le_bytes)
    }

    pub(crate) fn u32(&mut self, what: &str) -> Parsed<u32> {
        self.array(what).map(u32::from_le_bytes)
    }

    pub(crate) fn u64(&mut self, what: &str) -> Parsed<u64> {
        self.array(what).map(u64::from_le_bytes)
    }

    /// A `uint32` length-prefixed byte string.
    pub(crate) fn prefixed(&mut self, what: &str) -> Parsed<&'a [u8]> {
        let len = self.u32(what)?;
        self.bytes(len as usize, what)
    }

    /// A `uint32` length-prefixed UTF-8 string.
    pub(crate) fn string(&mut self, what: &str) -> Parsed<String> {
        let b = self.prefixed(what)?;
        String::from_utf8(b.to_vec()).map_err(|_| Malformed(format!("{what} is not UTF-8")))
    }

    /// A `Map<string, string>`: a `uint32` byte length, then key/value strings.
    pub(crate) fn string_map(&mut self, what: &str) -> Parsed<BTreeMap<String, String>> {
        let body = self.prefixed(what)?;
        let mut c = Cursor::new(body);
        let mut map = BTreeMap::new();
        while c.remaining() > 0 {
            let k = c.string(what)?;
            let v = c.string(what)?;
            if map.insert(k, v).is_some() {
                return Err(Malformed(format!("{what} has a duplicate key")));
            }
        }
        Ok(map)
    }

    /// A `Map<uint16, uint64>`.
    pub(crate) fn u16_u64_map(&mut self, what: &str) -> Parsed<BTreeMap<u16, u64>> {
        let body = self.prefixed(what)?;
        let mut c = Cursor::new(body);
        let mut map = BTreeMap::new();
        while c.remaining() > 0 {
            let k = c.u16(what)?;
            let v = c.u64(what)?;
            if map.insert(k, v).is_some() {
                return Err(Malformed(format!("{what} has a duplicate key")));
            }
        }
        Ok(map)
    }
}

/// Header record (op 0x01).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Header {
    pub(crate) profile: String,
    pub(crate) library: String,
}

pub(crate) fn header(body: &[u8]) -> Parsed<Header> {
    let mut c = Cursor::new(body);
    Ok(Header { profile: c.string("header profile")?, library: c.string("header library")? })
}

/// Schema record (op 0x03).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Schema {
    pub(crate) id: u16,
    pub(crate) name: String,
    pub(crate) encoding: String,
    pub(crate) data: Vec<u8>,
}

pub(crate) fn schema(body: &[u8]) -> Parsed<Schema> {
    let mut c = Cursor::new(body);
    Ok(Schema {
        id: c.u16("schema id")?,
        name: c.string("schema name")?,
        encoding: c.string("schema encoding")?,
        data: c.prefixed("schema data")?.to_vec(),
    })
}

/// Channel record (op 0x04).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Channel {
    pub(crate) id: u16,
    pub(crate) schema_id: u16,
    pub(crate) topic: String,
    pub(crate) message_encoding: String,
    pub(crate) metadata: BTreeMap<String, String>,
}

pub(crate) fn channel(body: &[u8]) -> Parsed<Channel> {
    let mut c = Cursor::new(body);
    Ok(Channel {
        id: c.u16("channel id")?,
        schema_id: c.u16("channel schema id")?,
        topic: c.string("channel topic")?,
        message_encoding: c.string("channel message encoding")?,
        metadata: c.string_map("channel metadata")?,
    })
}

/// The fixed part of a Message record (op 0x05).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct MessageHeader {
    pub(crate) channel_id: u16,
    pub(crate) sequence: u32,
    pub(crate) log_time: u64,
    pub(crate) publish_time: u64,
}

/// A message header and the message data.
pub(crate) fn message(body: &[u8]) -> Parsed<(MessageHeader, &[u8])> {
    let mut c = Cursor::new(body);
    let header = MessageHeader {
        channel_id: c.u16("message channel id")?,
        sequence: c.u32("message sequence")?,
        log_time: c.u64("message log time")?,
        publish_time: c.u64("message publish time")?,
    };
    Ok((header, c.rest()))
}

/// Chunk record (op 0x06): header fields and the compressed records.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Chunk<'a> {
    pub(crate) message_start_time: u64,
    pub(crate) message_end_time: u64,
    pub(crate) uncompressed_size: u64,
    pub(crate) uncompressed_crc: u32,
    pub(crate) compression: String,
    pub(crate) compressed_size: u64,
    pub(crate) records: &'a [u8],
}

pub(crate) fn chunk(body: &[u8]) -> Parsed<Chunk<'_>> {
    let mut c = Cursor::new(body);
    let message_start_time = c.u64("chunk message start time")?;
    let message_end_time = c.u64("chunk message end time")?;
    let uncompressed_size = c.u64("chunk uncompressed size")?;
    let uncompressed_crc = c.u32("chunk uncompressed crc")?;
    let compression = c.string("chunk compression")?;
    let compressed_size = c.u64("chunk compressed size")?;
    let n = usize::try_from(compressed_size)
        .map_err(|_| Malformed(format!("chunk compressed size {compressed_size} too large")))?;
    let records = c.bytes(n, "chunk records")?;
    Ok(Chunk {
        message_start_time,
        message_end_time,
        uncompressed_size,
        uncompressed_crc,
        compression,
        compressed_size,
        records,
    })
}

/// Message Index record (op 0x07): the channel it indexes (its entries are not needed).
pub(crate) fn message_index_channel(body: &[u8]) -> Parsed<u16> {
    Cursor::new(body).u16("message index channel id")
}

/// Metadata record (op 0x0C).
pub(crate) fn metadata(body: &[u8]) -> Parsed<(String, BTreeMap<String, String>)> {
    let mut c = Cursor::new(body);
    Ok((c.string("metadata name")?, c.string_map("metadata map")?))
}

/// Statistics record (op 0x0B).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Statistics {
    pub(crate) message_count: u64,
    pub(crate) schema_count: u16,
    pub(crate) channel_count: u32,
    pub(crate) metadata_count: u32,
    pub(crate) chunk_count: u32,
    pub(crate) message_start_time: u64,
    pub(crate) message_end_time: u64,
    pub(crate) channel_message_counts: BTreeMap<u16, u64>,
}

pub(crate) fn statistics(body: &[u8]) -> Parsed<Statistics> {
    let mut c = Cursor::new(body);
    let message_count = c.u64("statistics message count")?;
    let schema_count = c.u16("statistics schema count")?;
    let channel_count = c.u32("statistics channel count")?;
    let _attachments = c.u32("statistics attachment count")?;
    let metadata_count = c.u32("statistics metadata count")?;
    let chunk_count = c.u32("statistics chunk count")?;
    let message_start_time = c.u64("statistics message start time")?;
    let message_end_time = c.u64("statistics message end time")?;
    let channel_message_counts = c.u16_u64_map("statistics channel message counts")?;
    Ok(Statistics {
        message_count,
        schema_count,
        channel_count,
        metadata_count,
        chunk_count,
        message_start_time,
        message_end_time,
        channel_message_counts,
    })
}

/// Footer record (op 0x02).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Footer {
    pub(crate) summary_start: u64,
    /// 0 when the writer stored none.
    pub(crate) summary_crc: u32,
}

pub(crate) fn footer(body: &[u8]) -> Parsed<Footer> {
    let mut c = Cursor::new(body);
    let summary_start = c.u64("footer summary start")?;
    let _offsets = c.u64("footer summary offset start")?;
    Ok(Footer { summary_start, summary_crc: c.u32("footer summary crc")? })
}

/// Chunk Index record (op 0x08): where a chunk is and what it holds, as an indexed reader
/// trusts it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChunkIndex {
    pub(crate) message_start_time: u64,
    pub(crate) message_end_time: u64,
    pub(crate) chunk_start_offset: u64,
    pub(crate) chunk_length: u64,
    /// The offset of each channel's message index record after the chunk.
    pub(crate) message_index_offsets: BTreeMap<u16, u64>,
    /// Bytes of the message index records after the chunk.
    pub(crate) message_index_length: u64,
    pub(crate) compression: String,
    pub(crate) compressed_size: u64,
    pub(crate) uncompressed_size: u64,
}

pub(crate) fn chunk_index(body: &[u8]) -> Parsed<ChunkIndex> {
    let mut c = Cursor::new(body);
    Ok(ChunkIndex {
        message_start_time: c.u64("chunk index message start time")?,
        message_end_time: c.u64("chunk index message end time")?,
        chunk_start_offset: c.u64("chunk index chunk start offset")?,
        chunk_length: c.u64("chunk index chunk length")?,
        message_index_offsets: c.u16_u64_map("chunk index message index offsets")?,
        message_index_length: c.u64("chunk index message index length")?,
        compression: c.string("chunk index compression")?,
        compressed_size: c.u64("chunk index compressed size")?,
        uncompressed_size: c.u64("chunk index uncompressed size")?,
    })
}

/// Metadata Index record (op 0x0D): where a metadata record is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct MetadataIndex {
    pub(crate) offset: u64,
    pub(crate) length: u64,
    pub(crate) name: String,
}

pub(crate) fn metadata_index(body: &[u8]) -> Parsed<MetadataIndex> {
    let mut c = Cursor::new(body);
    Ok(MetadataIndex {
        offset: c.u64("metadata index offset")?,
        length: c.u64("metadata index length")?,
        name: c.string("metadata index name")?,
    })
}

/// Summary Offset record (op 0x0E): where the records of one opcode are in the summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SummaryOffset {
    pub(crate) group_opcode: u8,
    pub(crate) group_start: u64,
    pub(crate) group_length: u64,
}

pub(crate) fn summary_offset(body: &[u8]) -> Parsed<SummaryOffset> {
    let mut c = Cursor::new(body);
    Ok(SummaryOffset {
        group_opcode: c.bytes(1, "summary offset group opcode")?[0],
        group_start: c.u64("summary offset group start")?,
        group_length: c.u64("summary offset group length")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lying_lengths_are_errors_not_allocations() {
        // A metadata record whose name claims 4 GiB.
        let mut body = vec![0xff, 0xff, 0xff, 0xff];
        body.extend_from_slice(b"abc");
        assert!(metadata(&body).is_err());
        // A well-formed one.
        let mut ok = Vec::new();
        ok.extend_from_slice(&1u32.to_le_bytes());
        ok.extend_from_slice(b"n");
        ok.extend_from_slice(&10u32.to_le_bytes());
        ok.extend_from_slice(&1u32.to_le_bytes());
        ok.extend_from_slice(b"k");
        ok.extend_from_slice(&1u32.to_le_bytes());
        ok.extend_from_slice(b"v");
        let (name, map) = metadata(&ok).unwrap();
        assert_eq!(name, "n");
        assert_eq!(map.get("k").map(String::as_str), Some("v"));
    }
}
