//! The bytes of the records a writer emits: opcode, `u64` length and little-endian fields,
//! strings and byte arrays with a `u32` length, maps as a `u32` byte length and their
//! entries (the MCAP specification's framing). [`Schema`] and [`Channel`] are the two
//! records that go both into a chunk and into the summary.

use std::collections::BTreeMap;
use std::io;

use mcap::records::op;

/// The MCAP magic, at both ends of a file.
pub(crate) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A schema record's fields. Ids are 1, 2, ... in registration order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// Its id (1, 2, ...).
    pub id: u16,
    /// Its name.
    pub name: String,
    /// Its encoding (`protobuf`, `jsonschema`, ...).
    pub encoding: String,
    /// The schema itself.
    pub data: Vec<u8>,
}

/// A channel record's fields (without channel metadata). Ids are 1, 2, ... in registration
/// order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Its id (1, 2, ...).
    pub id: u16,
    /// The id of its schema (0 for none).
    pub schema_id: u16,
    /// Its topic.
    pub topic: String,
    /// Its message encoding (`protobuf`, `json`, ...).
    pub encoding: String,
}

impl Schema {
    /// The schema with id `id`, or an error if a field is over the 4 GiB a record holds.
    ///
    /// # Errors
    /// A field over 4 GiB.
    pub fn new(id: u16, name: &str, encoding: &str, data: Vec<u8>) -> io::Result<Self> {
        for (n, what) in
            [(name.len(), "a schema name"), (encoding.len(), "a schema encoding"), (data.len(), "a schema")]
        {
            len32(n, what)?;
        }
        Ok(Self { id, name: name.into(), encoding: encoding.into(), data })
    }

    pub(crate) fn put(&self, out: &mut Vec<u8>) {
        put_prefix(out, op::SCHEMA, 2 + str_len(&self.name) + str_len(&self.encoding) + 4 + self.data.len() as u64);
        out.extend_from_slice(&self.id.to_le_bytes());
        put_str(out, &self.name);
        put_str(out, &self.encoding);
        put_bytes(out, &self.data);
    }
}

impl Channel {
    /// The channel with id `id`, or an error if a field is over the 4 GiB a record holds.
    ///
    /// # Errors
    /// A field over 4 GiB.
    pub fn new(id: u16, schema_id: u16, topic: &str, encoding: &str) -> io::Result<Self> {
        len32(topic.len(), "a topic")?;
        len32(encoding.len(), "a message encoding")?;
        Ok(Self { id, schema_id, topic: topic.into(), encoding: encoding.into() })
    }

    pub(crate) fn put(&self, out: &mut Vec<u8>) {
        let len = 2 + 2 + str_len(&self.topic) + str_len(&self.encoding) + 4;
        put_prefix(out, op::CHANNEL, len);
        out.extend_from_slice(&self.id.to_le_bytes());
        out.extend_from_slice(&self.schema_id.to_le_bytes());
        put_str(out, &self.topic);
        put_str(out, &self.encoding);
        // No channel metadata: an empty map.
        out.extend_from_slice(&0u32.to_le_bytes());
    }
}

/// The id after `count` registered records (1, 2, ...), or an error naming `what`.
///
/// # Errors
/// More than `u16::MAX` records.
pub fn next_id(count: usize, what: &str) -> io::Result<u16> {
    u16::try_from(count + 1).map_err(|_| io::Error::other(format!("too many {what} for one MCAP file")))
}

/// `n` as the u32 length prefix of a string, byte array or map, or an error naming `what`.
pub(crate) fn len32(n: usize, what: &str) -> io::Result<u32> {
    u32::try_from(n).map_err(|_| io::Error::other(format!("{what} of {n} bytes is over the 4 GiB an MCAP field holds")))
}

fn str_len(s: &str) -> u64 {
    4 + s.len() as u64
}

pub(crate) fn put_prefix(out: &mut Vec<u8>, opcode: u8, len: u64) {
    out.push(opcode);
    out.extend_from_slice(&len.to_le_bytes());
}

pub(crate) fn put_record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
    put_prefix(out, opcode, body.len() as u64);
    out.extend_from_slice(body);
}

pub(crate) fn put_str(out: &mut Vec<u8>, s: &str) {
    put_bytes(out, s.as_bytes());
}

/// Lengths are checked by the callers ([`len32`]).
pub(crate) fn put_bytes(out: &mut Vec<u8>, b: &[u8]) {
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b);
}

pub(crate) fn put_map(out: &mut Vec<u8>, map: &BTreeMap<String, String>) {
    let mut b = Vec::new();
    for (k, v) in map {
        put_str(&mut b, k);
        put_str(&mut b, v);
    }
    put_bytes(out, &b);
}
