//! [`Chunk`]: the open chunk, filled by its writer record by record. Schema and channel
//! records are framed into it when they are registered and each message record when it is
//! written, its payload encoded in place: a message is in memory once, in the chunk that
//! goes to the file. Compressing, checksumming and writing it is the file writer's
//! ([`FileWriter::write_chunk`](super::FileWriter::write_chunk)).

use mcap::records::op;

use crate::frame::{put_prefix, Channel, Schema};

/// Bytes of a message record before its payload: opcode, length, channel, sequence, log
/// time, publish time.
pub const MESSAGE_HEADER_BYTES: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// The records of one chunk, uncompressed, and what its message indexes need.
#[derive(Debug, Default)]
pub struct Chunk {
    records: Vec<u8>,
    /// Log time range of its messages.
    bounds: Option<(u64, u64)>,
    /// Message index entries (log time, offset in `records`) per channel id; channel ids are
    /// small and dense (1, 2, ...), so a vector indexed by id.
    index: Vec<Vec<(u64, u64)>>,
}

/// A message record begun in a [`Chunk`]: its header is there, its payload is being
/// appended. [`Chunk::commit`] completes and indexes it, [`Chunk::cancel`] takes it back.
#[derive(Debug)]
#[must_use = "a begun message is completed by `commit` or taken back by `cancel`"]
pub struct Pending {
    /// Offset of the record in the chunk.
    at: usize,
    channel: u16,
    log_time: u64,
}

impl Chunk {
    /// An empty chunk with room for `bytes` of records.
    pub fn with_capacity(bytes: usize) -> Self {
        Self { records: Vec::with_capacity(bytes), ..Self::default() }
    }

    /// Whether it holds no record at all (an empty chunk is never written).
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The records, uncompressed.
    pub fn records(&self) -> &[u8] {
        &self.records
    }

    /// Log time range of the messages, `None` without any.
    pub fn bounds(&self) -> Option<(u64, u64)> {
        self.bounds
    }

    /// The message index entries of each channel id, `(log time, offset)`.
    pub fn index(&self) -> &[Vec<(u64, u64)>] {
        &self.index
    }

    /// Frames a schema record into the chunk.
    pub fn add_schema(&mut self, schema: &Schema) {
        schema.put(&mut self.records);
    }

    /// Frames a channel record into the chunk.
    pub fn add_channel(&mut self, channel: &Channel) {
        channel.put(&mut self.records);
    }

    /// Begins a message record (publish time = log time); its payload is then appended to
    /// [`payload`](Self::payload).
    pub fn start_message(&mut self, channel: u16, sequence: u32, log_time: u64) -> Pending {
        let at = self.records.len();
        let r = &mut self.records;
        // The length is filled in by `commit`.
        put_prefix(r, op::MESSAGE, 0);
        r.extend_from_slice(&channel.to_le_bytes());
        r.extend_from_slice(&sequence.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        Pending { at, channel, log_time }
    }

    /// Where the payload of the begun message goes: its bytes are appended here.
    pub fn payload(&mut self) -> &mut Vec<u8> {
        &mut self.records
    }

    /// Bytes of the begun message's payload so far.
    pub fn payload_len(&self, message: &Pending) -> usize {
        self.records.len().saturating_sub(message.at + MESSAGE_HEADER_BYTES)
    }

    /// Takes the begun message back out: the chunk is as before [`start_message`](Self::start_message).
    pub fn cancel(&mut self, message: Pending) {
        self.records.truncate(message.at);
    }

    /// Moves the begun message to the end of `next` (the chunk that follows this one).
    pub fn move_into(&mut self, message: Pending, next: &mut Self) -> Pending {
        let at = next.records.len();
        next.records.extend_from_slice(self.records.get(message.at..).unwrap_or_default());
        self.records.truncate(message.at);
        Pending { at, ..message }
    }

    /// Completes the begun message: its length, its message index entry, the time bounds.
    pub fn commit(&mut self, message: Pending) {
        let Pending { at, channel, log_time } = message;
        let len = self.records.len().saturating_sub(at + 9) as u64;
        if let Some(field) = self.records.get_mut(at + 1..at + 9) {
            field.copy_from_slice(&len.to_le_bytes());
        }
        let slot = usize::from(channel);
        if self.index.len() <= slot {
            self.index.resize_with(slot + 1, Vec::new);
        }
        if let Some(entries) = self.index.get_mut(slot) {
            entries.push((log_time, at as u64));
        }
        self.bounds = Some(match self.bounds {
            None => (log_time, log_time),
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
        });
    }

    /// Empties the chunk and keeps its buffers for the next one.
    pub fn clear(&mut self) {
        self.records.clear();
        self.bounds = None;
        self.index.iter_mut().for_each(Vec::clear);
    }
}
