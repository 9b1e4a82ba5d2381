//! [`doctor`]: checks a recording and says where any damage is.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::op;

use crate::encoding::Encoding;
use crate::format::{INPUT_DAMAGE_KEY, INPUT_METADATA_KEY, JSON_SCHEMA_ENCODING, PROTOBUF_ENCODING, REPLAY_METADATA};
use crate::integrity::MetadataStatus;
use crate::mcap::{parse, verify_chunk, ChunkError, MAGIC_LEN, MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
use crate::proto::Layout;
use crate::reader::Reader;

mod summary;
use crate::schema::{Topic, MEASUREMENT_TOPIC};

/// One channel as found by [`doctor`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelReport {
    /// Topic.
    pub topic: String,
    /// Schema name ("" for none).
    pub schema_name: String,
    /// Messages read.
    pub messages: u64,
    /// Messages the summary's statistics claim, when the file has them.
    pub summary_messages: Option<u64>,
}

/// A chunk that fails its checks, found through the summary's chunk index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DamagedChunk {
    /// Start of the chunk record.
    pub offset: u64,
    /// What is wrong.
    pub detail: String,
}

/// What [`doctor`] found. `Display` gives a readable report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Report {
    /// The file checked.
    pub path: PathBuf,
    /// Its length, bytes (`None` when it could not be read).
    pub file_len: Option<u64>,
    /// The MCAP header's `library` (the writing program).
    pub library: Option<String>,
    /// Chunks read (up to the damage, if any).
    pub chunks: u64,
    /// Chunks whose CRC was checked; a chunk that stores 0 ("not computed") is not.
    pub checked_chunks: u64,
    /// The data section's CRC: `Some(true)` checked, `Some(false)` not stored (0), `None`
    /// not reached.
    pub data_crc: Option<bool>,
    /// The summary section's CRC, as `data_crc`.
    pub summary_crc: Option<bool>,
    /// Channels, by topic.
    pub channels: Vec<ChannelReport>,
    /// Names of the metadata records.
    pub metadata: Vec<String>,
    /// Whether the metadata records are known to be as written (see
    /// [`Reader::metadata_status`](crate::Reader::metadata_status)).
    pub metadata_status: MetadataStatus,
    /// For the output of a replay whose input was damaged: the damage, as the replay
    /// recorded it (a problem: the file holds only what could be read before it).
    pub input_damage: Option<String>,
    /// Where the damage starts, when the file is damaged or truncated.
    pub damage_offset: Option<u64>,
    /// Chunks after the first damage that are damaged too (from the chunk index; empty when
    /// the file has no readable summary).
    pub damaged_chunks: Vec<DamagedChunk>,
    /// Chunks after the first damage that pass their checks: an indexed reader could still
    /// recover them.
    pub intact_chunks_after_damage: u64,
    /// Everything wrong, one sentence each. Empty for a healthy file.
    pub problems: Vec<String>,
    /// Remarks that are not problems.
    pub notes: Vec<String>,
}

impl Report {
    /// Whether the file passed every check.
    pub fn is_healthy(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Checks the recording at `path`: every CRC (chunks, data section, summary section), message
/// counts against the summary's statistics, that our channels have what the reader needs (the
/// JSON message encoding, and in their JSON Schema our required fields with our types; a
/// schema of another name is a note, not a problem), and that the file has a `/measurements`
/// channel at all. For a damaged file it says where
/// the damage starts and, through the summary's chunk index when that is intact, which later
/// chunks are damaged too.
pub fn doctor(path: impl AsRef<Path>) -> Report {
    let path = path.as_ref();
    let mut report = Report {
        path: path.to_owned(),
        file_len: std::fs::metadata(path).ok().map(|m| m.len()),
        library: None,
        chunks: 0,
        checked_chunks: 0,
        data_crc: None,
        summary_crc: None,
        channels: Vec::new(),
        metadata: Vec::new(),
        metadata_status: MetadataStatus::Unverified,
        input_damage: None,
        damage_offset: None,
        damaged_chunks: Vec::new(),
        intact_chunks_after_damage: 0,
        problems: Vec::new(),
        notes: Vec::new(),
    };
    let mut reader = match Reader::open_with_layout(path) {
        Ok(r) => r,
        Err(e) => {
            report.problems.push(e.to_string());
            return report;
        }
    };
    let mut error = None;
    for item in reader.by_ref() {
        if let Err(e) = item {
            error = Some(e);
        }
    }
    let seen = reader.seen().clone();
    report.library = seen.library.clone();
    report.chunks = seen.chunks;
    report.checked_chunks = seen.chunks - seen.unverified_chunks;
    report.data_crc = seen.data_crc;
    report.summary_crc = seen.summary_crc;
    report.metadata = seen.metadata_names.clone();
    report.metadata_status = reader.metadata_status().clone();
    if let MetadataStatus::Damaged(why) = &report.metadata_status {
        report.problems.push(format!("metadata: {why}"));
    }
    if let Some(replay) = reader.metadata().get(REPLAY_METADATA) {
        let source = replay.get("source").map_or("?", String::as_str);
        if let Some(damage) = replay.get(INPUT_DAMAGE_KEY) {
            report.input_damage = Some(damage.clone());
            report.problems.push(format!("made by replaying a damaged input ({source}): {damage}"));
        } else if let Some(m) = replay.get(INPUT_METADATA_KEY).filter(|m| m.starts_with("not copied")) {
            report.notes.push(format!("replayed from {source}, whose metadata was {m}"));
        }
    }

    let channels = reader.channels();
    let stats = seen.statistics.as_ref().filter(|_| seen.complete);
    for ch in &channels {
        report.channels.push(ChannelReport {
            topic: ch.topic.clone(),
            schema_name: ch.schema_name.clone(),
            messages: ch.messages,
            summary_messages: stats.map(|s| s.channel_message_counts.get(&ch.id).copied().unwrap_or(0)),
        });
        let Some(topic) = Topic::parse(&ch.topic) else {
            continue;
        };
        // What the reader needs: the topic, a message encoding it takes with the matching
        // schema encoding, and our field names with their types (the optional ones may be
        // missing). The schema's name is documentation: another name is a note.
        let (name, _) = topic.schema();
        match Encoding::of_message_encoding(&ch.message_encoding) {
            None => report.problems.push(format!(
                "{} has message encoding {:?}, expected one of {}",
                ch.topic,
                ch.message_encoding,
                Encoding::NAMES.map(|n| format!("{n:?}")).join(", ")
            )),
            Some(Encoding::Protobuf) => {
                if ch.schema_encoding != PROTOBUF_ENCODING {
                    report.problems.push(format!(
                        "{} has protobuf messages but schema encoding {:?}: the reader needs the FileDescriptorSet",
                        ch.topic, ch.schema_encoding
                    ));
                } else if let Err(problems) = Layout::new(&ch.schema_name, &ch.schema_data, topic.proto_fields()) {
                    for p in problems {
                        report.problems.push(format!("{}: schema {:?} {p}", ch.topic, ch.schema_name));
                    }
                }
            }
            Some(Encoding::Json) => {
                if ch.schema_encoding != JSON_SCHEMA_ENCODING {
                    report.notes.push(format!(
                        "{} has no JSON Schema (schema encoding {:?}): its fields were checked message by message only",
                        ch.topic, ch.schema_encoding
                    ));
                } else {
                    for p in schema_problems(&topic, &ch.schema_data) {
                        report.problems.push(format!("{}: schema {:?} {p}", ch.topic, ch.schema_name));
                    }
                }
            }
        }
        if ch.schema_name != name {
            report.notes.push(format!(
                "{} has schema {:?}, documented as {name:?}: the name is not needed to read it",
                ch.topic, ch.schema_name
            ));
        }
    }
    if !channels.iter().any(|c| c.topic == MEASUREMENT_TOPIC) && error.is_none() {
        let topics: Vec<&str> = channels.iter().map(|c| c.topic.as_str()).collect();
        report.problems.push(format!(
            "no {MEASUREMENT_TOPIC} channel: not a clutch recording (topics found: {})",
            if topics.is_empty() { "none".to_owned() } else { topics.join(", ") }
        ));
    }
    // A zero CRC means "not computed" in MCAP: in a file of ours it is damage (the reader
    // says so), in another writer's file it is not checked, and said.
    if seen.unverified_chunks > 0 {
        report.notes.push(format!(
            "{} of {} chunks carry no CRC (0), so their contents were not checked",
            seen.unverified_chunks, seen.chunks
        ));
    }
    for (crc, what) in [(seen.data_crc, "data"), (seen.summary_crc, "summary")] {
        if crc == Some(false) {
            report.notes.push(format!("the {what} section stores no CRC (0): not checked"));
        }
    }
    if seen.checked_crcs == 0 && error.is_none() {
        report.notes.push("no CRC of this file was checked: damage to it could not be noticed".to_owned());
    } else if seen.message_crcs == 0 && error.is_none() {
        report.notes.push(
            "no CRC covers the messages (chunks and data section store 0): damage to them could not be noticed"
                .to_owned(),
        );
    }
    if seen.foreign_messages > 0 {
        report.notes.push(format!("{} messages on other topics were skipped", seen.foreign_messages));
    }

    if let Some(e) = error {
        report.problems.push(e.to_string());
        if let Some(offset) = e.offset().filter(|_| e.is_damage()) {
            report.damage_offset = Some(offset);
            scan_chunks_after(path, offset, &mut report);
        }
    } else {
        if let Some(s) = stats {
            let read: u64 = channels.iter().map(|c| c.messages).sum();
            if s.message_count != read {
                report.problems.push(format!("summary counts {} messages, the file holds {read}", s.message_count));
            }
            for ch in &report.channels {
                if let Some(n) = ch.summary_messages.filter(|&n| n != ch.messages) {
                    report
                        .problems
                        .push(format!("{}: summary counts {n} messages, the file holds {}", ch.topic, ch.messages));
                }
            }
            if u64::from(s.chunk_count) != seen.chunks {
                report
                    .problems
                    .push(format!("summary counts {} chunks, the file holds {}", s.chunk_count, seen.chunks));
            }
            let declared: BTreeMap<u16, u64> = s.channel_message_counts.clone();
            for id in declared.keys() {
                if !channels.iter().any(|c| c.id == *id) {
                    report
                        .problems
                        .push(format!("summary counts messages on channel {id}, which the file never declares"));
                }
            }
        } else {
            // Optional in MCAP; the reader does not need it.
            report.notes.push("the file has no statistics record: the message counts were not compared".to_owned());
        }
        if let Some(layout) = &seen.layout {
            report.problems.extend(summary::compare(layout, stats));
        }
    }
    report
}

/// What the JSON Schema `data` gets wrong for the reader of `topic`, one phrase each: a
/// required field of ours it does not list, or a field it gives another type. Fields the
/// reader treats as optional may be missing, and extra fields are ignored, as by the reader.
fn schema_problems(topic: &Topic, data: &[u8]) -> Vec<String> {
    let (_, ours) = topic.schema();
    let Ok(theirs) = serde_json::from_slice::<serde_json::Value>(data) else {
        return vec!["is not valid JSON".to_owned()];
    };
    let Ok(ours) = serde_json::from_str::<serde_json::Value>(ours) else {
        return Vec::new();
    };
    let (Some(want), Some(required)) = (ours["properties"].as_object(), ours["required"].as_array()) else {
        return Vec::new();
    };
    let have = theirs.get("properties").and_then(|p| p.as_object());
    let mut problems = Vec::new();
    // Required fields in record order (our `required` list).
    let missing: Vec<&str> =
        required.iter().filter_map(|r| r.as_str()).filter(|r| !have.is_some_and(|h| h.contains_key(*r))).collect();
    if !missing.is_empty() {
        problems.push(format!("lacks the fields {} that the reader needs", missing.join(", ")));
    }
    for (field, spec) in want {
        if let Some(theirs) = have.and_then(|h| h.get(field)) {
            let want_type = spec["type"].as_str().unwrap_or_default();
            if let Some(t) = theirs.get("type").filter(|t| !type_allows(t, want_type)) {
                problems.push(format!("gives field {field} the type {t}, the reader needs {want_type:?}"));
            }
        }
    }
    problems
}

/// Whether a JSON Schema `type` (a name or a list of names) admits values of our type
/// `want`; an integer is a number to the reader.
fn type_allows(t: &serde_json::Value, want: &str) -> bool {
    let admits = |name: &str| name == want || (want == "number" && name == "integer");
    match t {
        serde_json::Value::String(name) => admits(name),
        serde_json::Value::Array(names) => names.iter().filter_map(|n| n.as_str()).any(admits),
        _ => false,
    }
}

/// Footer record: opcode, length, summary start, summary offset start, summary CRC.
const FOOTER_RECORD_LEN: u64 = 1 + 8 + 8 + 8 + 4;

/// Finds the chunk index through the footer and checks every chunk after `damage`.
fn scan_chunks_after(path: &Path, damage: u64, report: &mut Report) {
    match chunk_index(path) {
        Ok(indexes) => {
            let mut zstd = match zstd::bulk::Decompressor::new() {
                Ok(z) => z,
                Err(_) => return,
            };
            let mut buf = Vec::new();
            let Ok(mut file) = File::open(path) else {
                return;
            };
            for ci in indexes.iter().filter(|ci| ci.chunk_start_offset + ci.chunk_length > damage) {
                match check_chunk_at(&mut file, ci, &mut zstd, &mut buf) {
                    Ok(()) => report.intact_chunks_after_damage += 1,
                    Err(detail) => report.damaged_chunks.push(DamagedChunk { offset: ci.chunk_start_offset, detail }),
                }
            }
        }
        Err(why) => report.notes.push(format!("chunks after the damage were not checked: {why}")),
    }
}

fn check_chunk_at(
    file: &mut File,
    ci: &parse::ChunkIndex,
    zstd: &mut zstd::bulk::Decompressor<'static>,
    out: &mut Vec<u8>,
) -> Result<(), String> {
    if ci.chunk_length > MAX_RECORD_BYTES as u64 || ci.chunk_length < 9 {
        return Err(format!("the chunk index gives an impossible length {}", ci.chunk_length));
    }
    let mut record = vec![0; ci.chunk_length as usize];
    file.seek(SeekFrom::Start(ci.chunk_start_offset)).map_err(|e| e.to_string())?;
    file.read_exact(&mut record).map_err(|e| format!("cannot read the chunk: {e}"))?;
    if record[0] != op::CHUNK {
        return Err("no chunk record where the index points".to_owned());
    }
    match verify_chunk(&record[9..], zstd, out) {
        Ok(_) => Ok(()),
        Err(ChunkError::Damaged(d) | ChunkError::Unsupported(d)) => Err(d),
    }
}

/// The chunk indexes of the summary section, if the footer and summary are intact.
fn chunk_index(path: &Path) -> Result<Vec<parse::ChunkIndex>, String> {
    let mut file = File::open(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map_err(|e| e.to_string())?.len();
    if len < 2 * MAGIC_LEN + FOOTER_RECORD_LEN {
        return Err("the file is too short to have a footer".to_owned());
    }
    let footer_start = len - MAGIC_LEN - FOOTER_RECORD_LEN;
    let mut tail = [0; (FOOTER_RECORD_LEN + MAGIC_LEN) as usize];
    file.seek(SeekFrom::Start(footer_start)).map_err(|e| e.to_string())?;
    file.read_exact(&mut tail).map_err(|e| e.to_string())?;
    if tail[..9] != [op::FOOTER, 20, 0, 0, 0, 0, 0, 0, 0] || &tail[29..] != mcap::MAGIC {
        return Err("the file does not end with a footer (it was not finished)".to_owned());
    }
    let mut c = parse::Cursor::new(&tail[9..29]);
    let summary_start = c.u64("summary start").map_err(|m| m.0)?;
    let _offsets = c.u64("summary offset start").map_err(|m| m.0)?;
    let summary_crc = c.u32("summary crc").map_err(|m| m.0)?;
    if summary_start == 0 || summary_start >= footer_start || footer_start - summary_start > MAX_CHUNK_BYTES {
        return Err("the footer does not point at a summary section".to_owned());
    }
    let mut summary = vec![0; (footer_start - summary_start) as usize];
    file.seek(SeekFrom::Start(summary_start)).map_err(|e| e.to_string())?;
    file.read_exact(&mut summary).map_err(|e| e.to_string())?;
    let mut hasher = crc32fast::Hasher::new();
    hasher.update(&summary);
    hasher.update(&tail[..25]);
    if summary_crc != 0 && hasher.finalize() != summary_crc {
        return Err("the summary section is damaged too".to_owned());
    }
    let mut out = Vec::new();
    let mut c = parse::Cursor::new(&summary);
    while c.remaining() > 0 {
        let opcode = c.bytes(1, "opcode").map_err(|m| m.0)?[0];
        let n = c.u64("record length").map_err(|m| m.0)?;
        let body = c.bytes(usize::try_from(n).unwrap_or(usize::MAX), "record").map_err(|m| m.0)?;
        if opcode == op::CHUNK_INDEX {
            out.push(parse::chunk_index(body).map_err(|m| m.0)?);
        }
    }
    Ok(out)
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let len = self.file_len.map_or("unreadable".to_owned(), |n| format!("{n} bytes"));
        writeln!(f, "{} ({len})", self.path.display())?;
        if let Some(lib) = &self.library {
            writeln!(f, "  written by: {lib}")?;
        }
        writeln!(f, "  chunks read: {}", self.chunks)?;
        let section = |crc: Option<bool>| match crc {
            Some(true) => "checked",
            Some(false) => "not checked (stored as 0)",
            None => "not reached",
        };
        writeln!(
            f,
            "  CRCs: {} of {} chunks checked; data section {}; summary section {}",
            self.checked_chunks,
            self.chunks,
            section(self.data_crc),
            section(self.summary_crc)
        )?;
        if !self.metadata.is_empty() {
            let status = match self.metadata_status {
                MetadataStatus::Verified => "verified",
                MetadataStatus::Damaged(_) => "DAMAGED",
                _ => "not verified",
            };
            writeln!(f, "  metadata ({status}): {}", self.metadata.join(", "))?;
        }
        if !self.channels.is_empty() {
            writeln!(f, "  channels:")?;
            let width = self.channels.iter().map(|c| c.topic.len()).max().unwrap_or(0);
            for c in &self.channels {
                let summary = c.summary_messages.map_or(String::new(), |n| format!(" (summary: {n})"));
                writeln!(
                    f,
                    "    {:width$}  {:20}  {} messages{summary}",
                    c.topic,
                    if c.schema_name.is_empty() { "-" } else { &c.schema_name },
                    c.messages
                )?;
            }
        }
        match self.damage_offset {
            Some(offset) => writeln!(f, "  DAMAGED from byte {offset} on")?,
            None if self.is_healthy() => writeln!(f, "  OK: every check passed")?,
            None => writeln!(f, "  NOT OK")?,
        }
        if self.damage_offset.is_some() && (self.intact_chunks_after_damage > 0 || !self.damaged_chunks.is_empty()) {
            writeln!(
                f,
                "  after the damage: {} intact chunks, {} damaged",
                self.intact_chunks_after_damage,
                self.damaged_chunks.len()
            )?;
            for c in &self.damaged_chunks {
                writeln!(f, "    chunk at byte {}: {}", c.offset, c.detail)?;
            }
        }
        for p in &self.problems {
            writeln!(f, "  problem: {p}")?;
        }
        for n in &self.notes {
            writeln!(f, "  note: {n}")?;
        }
        Ok(())
    }
}
