//! [`Reader`]: streams the typed records of a recording, robust to damaged files.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use crate::encoding::Encoding;
use crate::error::{DecodeError, RecordingError};
use crate::format::{MetadataMap, LIBRARY_PREFIX};
use crate::integrity::{check_leading, MetadataStatus};
use crate::mcap::{parse, ChunkFacts, Event, Walker};
use crate::proto::{Layout, ProtoRecord};
use crate::schema::{
    EstimateRecord, Measurement, Topic, TruthRecord, ESTIMATE_SCHEMA_NAME, MEASUREMENT_SCHEMA_NAME, TRUTH_SCHEMA_NAME,
};

/// One record of a recording, in file order.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A message on `/measurements`.
    Measurement(Measurement),
    /// A message on `/truth`.
    Truth(TruthRecord),
    /// A message on `/estimate/<name>`.
    Estimate {
        /// The observer name: the topic without `/estimate/`.
        name: String,
        /// The estimate.
        record: EstimateRecord,
    },
}

impl Item {
    /// The record's time `t`, s (from the message, not from the MCAP log time).
    pub fn t(&self) -> f64 {
        match self {
            Self::Measurement(m) => m.t,
            Self::Truth(r) => r.t,
            Self::Estimate { record, .. } => record.t,
        }
    }
}

/// A channel as the reader saw it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Message encoding ("protobuf" or "json" for ours).
    pub message_encoding: String,
    /// Name of the channel's schema ("" when it has none).
    pub schema_name: String,
    /// Encoding of the channel's schema ("protobuf" or "jsonschema" for ours).
    pub schema_encoding: String,
    /// The schema: a JSON Schema's text or a protobuf `FileDescriptorSet`.
    pub schema_data: Vec<u8>,
    /// Messages read on this channel so far.
    pub messages: u64,
}

/// How the messages of one of our channels decode.
#[derive(Debug)]
enum Codec {
    Json,
    Protobuf(Box<Layout>),
    /// A protobuf schema that does not give our fields: the problems.
    BadSchema(String),
    /// A message encoding the reader does not take.
    Unsupported,
}

impl Codec {
    fn new(info: &ChannelInfo, topic: &Topic) -> Self {
        match Encoding::of_message_encoding(&info.message_encoding) {
            Some(Encoding::Json) => Self::Json,
            Some(Encoding::Protobuf) => match Layout::new(&info.schema_name, &info.schema_data, topic.proto_fields()) {
                Ok(layout) => Self::Protobuf(Box::new(layout)),
                Err(problems) => Self::BadSchema(problems.join("; ")),
            },
            None => Self::Unsupported,
        }
    }

    fn decode<R: serde::de::DeserializeOwned + ProtoRecord>(&self, bytes: &[u8]) -> Result<R, DecodeError> {
        match self {
            Self::Json => Ok(serde_json::from_slice(bytes)?),
            Self::Protobuf(layout) => {
                layout.decode(bytes).and_then(|slots| R::from_slots(&slots)).map_err(DecodeError::Protobuf)
            }
            Self::BadSchema(_) | Self::Unsupported => Err(DecodeError::Protobuf("no decoder".to_owned())),
        }
    }
}

#[derive(Debug)]
struct ChannelEntry {
    info: ChannelInfo,
    /// Our topic with its decoder, or `None` for a topic that is not ours.
    topic: Option<(Topic, Codec)>,
    /// The sequence number the next message must carry (checked in files this crate wrote).
    next_sequence: u32,
}

/// What the reader saw besides the messages (used by `doctor`).
#[derive(Debug, Clone, Default)]
pub(crate) struct Seen {
    pub(crate) library: Option<String>,
    pub(crate) chunks: u64,
    pub(crate) unverified_chunks: u64,
    pub(crate) statistics: Option<parse::Statistics>,
    pub(crate) data_end: bool,
    /// Whether the data section stored a CRC (which then matched); `None` before its end.
    pub(crate) data_crc: Option<bool>,
    /// Whether the footer stored a summary CRC (which then matched); `None` before it.
    pub(crate) summary_crc: Option<bool>,
    /// CRCs checked so far: the chunks', the data and summary sections', the metadata's.
    pub(crate) checked_crcs: u64,
    /// Of those, the CRCs that cover messages: the chunks' and the data section's.
    pub(crate) message_crcs: u64,
    pub(crate) complete: bool,
    pub(crate) foreign_messages: u64,
    pub(crate) metadata_names: Vec<String>,
    /// The records of the file and where they are, for the doctor to compare the summary
    /// with the data; kept only when asked for ([`Reader::open_with_layout`]).
    pub(crate) layout: Option<FileLayout>,
}

/// Where the records of a file are and what the summary says of them.
#[derive(Debug, Clone, Default)]
pub(crate) struct FileLayout {
    /// The chunks of the data section, in file order.
    pub(crate) chunks: Vec<ChunkSeen>,
    /// The schemas and channels of the data section, in file order.
    pub(crate) schemas: Vec<parse::Schema>,
    pub(crate) channels: Vec<parse::Channel>,
    /// The metadata records of the data section: start, length, name.
    pub(crate) metadata: Vec<(u64, u64, String)>,
    /// Smallest and largest log time of all messages.
    pub(crate) log_times: Option<(u64, u64)>,
    /// What the summary section repeats and indexes.
    pub(crate) summary_schemas: Vec<parse::Schema>,
    pub(crate) summary_channels: Vec<parse::Channel>,
    pub(crate) chunk_indexes: Vec<parse::ChunkIndex>,
    pub(crate) metadata_indexes: Vec<parse::MetadataIndex>,
    pub(crate) summary_offsets: Vec<parse::SummaryOffset>,
    /// Every record of the summary section: opcode, start, length.
    pub(crate) summary_records: Vec<(u8, u64, u64)>,
}

/// A chunk of the data section with the message indexes after it.
#[derive(Debug, Clone)]
pub(crate) struct ChunkSeen {
    pub(crate) facts: ChunkFacts,
    /// The offset of each channel's message index record after the chunk.
    pub(crate) message_indexes: BTreeMap<u16, u64>,
    /// Bytes of those records.
    pub(crate) message_index_length: u64,
    /// Smallest and largest log time of its messages.
    pub(crate) log_times: Option<(u64, u64)>,
}

/// `range` widened to take `t`.
fn widen(range: &mut Option<(u64, u64)>, t: u64) {
    *range = Some(range.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
}

/// Streams the measurements, truth and estimates of an MCAP file in file order.
///
/// Memory stays bounded by one chunk, whatever the file's length. Every chunk's CRC is
/// checked before any of its messages is returned; the data and summary section CRCs are
/// checked when the reader reaches them. The first damage ends the stream with one error item
/// naming the byte offset where it starts ([`RecordingError::Truncated`] for a cut file,
/// [`RecordingError::Damaged`] otherwise), so a damaged file yields every message of the valid
/// chunks before the damage, then the error, then nothing. Nothing is ever returned from a
/// chunk whose bytes differ from those written.
///
/// In files written by this crate (MCAP header `library` starting with `clutch/`) the reader is
/// strict: records of unknown type, messages on undeclared channels and gaps in a channel's
/// sequence numbers are damage. Files from other writers may carry other topics (skipped) and
/// need not number their messages.
///
/// Metadata records are in [`metadata`](Self::metadata) as soon as the reader has passed them;
/// this crate writes them before the first chunk, and opening the file reads that far.
/// Metadata lives outside chunks. The recorder stores a CRC of its records in the `clutch`
/// record ([`METADATA_CRC_KEY`](crate::METADATA_CRC_KEY)), which the reader checks once it
/// has passed them, before the first chunk; the data section CRC at the end of the data
/// covers every record. [`metadata_status`](Self::metadata_status) says what is known: use
/// or copy the metadata only when it is [`Verified`](MetadataStatus::Verified). A damaged
/// record does not end the stream early (the messages are protected by their chunks); the
/// data section CRC reports it at the end.
#[derive(Debug)]
pub struct Reader<R: Read = BufReader<File>> {
    walker: Walker<R>,
    strict: bool,
    schemas: HashMap<u16, parse::Schema>,
    channels: HashMap<u16, ChannelEntry>,
    metadata: MetadataMap,
    pending: Option<Result<Item, RecordingError>>,
    seen: Seen,
    done: bool,
    metadata_status: MetadataStatus,
    /// The metadata before the data has been checked.
    leading_checked: bool,
    /// `log_time - round(t * 1e9)` of the first message decoded, ns.
    implied_epoch_ns: Option<u64>,
}

impl<R> std::fmt::Debug for Walker<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Walker").field("file", &self.file).finish_non_exhaustive()
    }
}

impl Reader<BufReader<File>> {
    /// Opens `path` and reads up to its first message (so the metadata is there).
    ///
    /// Fails for a file that cannot be opened or is not MCAP; damage further on is reported
    /// by the iterator.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, RecordingError> {
        Self::open_keeping(path.as_ref(), None)
    }

    /// [`open`](Self::open), keeping the [`FileLayout`] of the file (memory grows with the
    /// number of chunks).
    pub(crate) fn open_with_layout(path: &Path) -> Result<Self, RecordingError> {
        Self::open_keeping(path, Some(FileLayout::default()))
    }

    fn open_keeping(path: &Path, layout: Option<FileLayout>) -> Result<Self, RecordingError> {
        let open_error = |source| RecordingError::Open { path: path.to_owned(), source };
        // A folder opens on Unix and fails on the first read: say what it is instead.
        if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
            return Err(open_error(std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory")));
        }
        let file = File::open(path).map_err(open_error)?;
        Self::start(BufReader::with_capacity(1 << 16, file), path.display().to_string(), layout)
    }
}

impl<R: Read> Reader<R> {
    /// Reads from any byte source (`&[u8]`, a socket, ...); errors name it `<memory>`.
    pub fn new(source: R) -> Result<Self, RecordingError> {
        Self::with_name(source, "<memory>".to_owned())
    }

    /// Reads from any byte source; errors name it `name`.
    pub fn with_name(source: R, name: String) -> Result<Self, RecordingError> {
        Self::start(source, name, None)
    }

    fn start(source: R, name: String, layout: Option<FileLayout>) -> Result<Self, RecordingError> {
        let mut reader = Self {
            walker: Walker::new(source, name)?,
            strict: false,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            metadata: MetadataMap::new(),
            pending: None,
            seen: Seen { layout, ..Seen::default() },
            done: false,
            metadata_status: MetadataStatus::Unverified,
            leading_checked: false,
            implied_epoch_ns: None,
        };
        match reader.pump() {
            Some(Err(e @ RecordingError::NotMcap { .. })) => Err(e),
            first => {
                reader.pending = first;
                Ok(reader)
            }
        }
    }

    /// The metadata records read so far, by name (a later record of the same name replaces
    /// an earlier one).
    pub fn metadata(&self) -> &MetadataMap {
        &self.metadata
    }

    /// Whether the metadata read so far is known to be as written (see [`Reader`]). Settled
    /// for the records before the data once the reader is open; a record after the data makes
    /// it `Unverified` again until the data section CRC has matched.
    pub fn metadata_status(&self) -> &MetadataStatus {
        &self.metadata_status
    }

    /// The epoch the first message's log time implies, `log_time - round(t * 1e9)` ns: the
    /// recorder's `epoch_ns` in a file of this crate, read from a CRC-checked chunk.
    pub fn implied_epoch_ns(&self) -> Option<u64> {
        self.implied_epoch_ns
    }

    /// Whether the file was written by this crate (and is read strictly).
    pub fn is_ours(&self) -> bool {
        self.strict
    }

    /// Checks the metadata read so far, once: the records before the data.
    fn check_leading_metadata(&mut self) {
        if !self.leading_checked {
            self.leading_checked = true;
            self.metadata_status = check_leading(&self.metadata, self.strict);
            if self.metadata_status.is_verified() {
                self.seen.checked_crcs += 1;
            }
        }
    }

    /// The channels declared so far, by id.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        let mut out: Vec<ChannelInfo> = self.channels.values().map(|c| c.info.clone()).collect();
        out.sort_by_key(|c| c.id);
        out
    }

    /// Whether the reader has reached the end of a complete file, every check passed.
    pub fn is_complete(&self) -> bool {
        self.seen.complete
    }

    /// Whether a CRC that covers the messages read so far was checked: a chunk's or the
    /// data section's (the summary's and the recorder's metadata CRC do not cover them). A
    /// file of another writer may store none (MCAP allows 0 for "not computed"); damage to
    /// its messages then cannot be noticed.
    pub fn crc_checked(&self) -> bool {
        self.seen.message_crcs > 0
    }

    /// Whether the messages read so far are covered by no CRC because the file stores none
    /// (chunks or the data section with 0), as opposed to a CRC that did not match.
    pub fn crc_absent(&self) -> bool {
        self.seen.message_crcs == 0 && (self.seen.unverified_chunks > 0 || self.seen.data_crc == Some(false))
    }

    /// Bytes read from the source so far.
    pub fn bytes_read(&self) -> u64 {
        self.walker.bytes_read()
    }

    pub(crate) fn seen(&self) -> &Seen {
        &self.seen
    }

    fn fail(&mut self, e: RecordingError) -> Option<Result<Item, RecordingError>> {
        self.done = true;
        self.check_leading_metadata();
        Some(Err(e))
    }

    fn damaged(&mut self, offset: u64, detail: String) -> Option<Result<Item, RecordingError>> {
        let e = RecordingError::Damaged { file: self.walker.file.clone(), offset, detail };
        self.fail(e)
    }

    /// Reads records until the next item, the end or an error.
    fn pump(&mut self) -> Option<Result<Item, RecordingError>> {
        if self.done {
            return None;
        }
        loop {
            let event = match self.walker.next_event() {
                None => {
                    self.done = true;
                    self.seen.complete = true;
                    self.check_leading_metadata();
                    return None;
                }
                Some(Err(e)) => return self.fail(e),
                Some(Ok(event)) => event,
            };
            if !matches!(event, Event::Header(_) | Event::Metadata { .. }) {
                self.check_leading_metadata();
            }
            let in_summary = self.walker.in_summary;
            if let (true, Some(layout)) = (in_summary, self.seen.layout.as_mut()) {
                layout.summary_records.push(self.walker.last_record());
            }
            match event {
                Event::Header(h) => {
                    self.strict = h.library.starts_with(LIBRARY_PREFIX);
                    self.seen.library = Some(h.library);
                }
                // The summary repeats schemas and channels; the data section is authoritative
                // (the doctor compares them).
                Event::Schema(s) if in_summary => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.summary_schemas.push(s);
                    }
                }
                Event::Channel(c) if in_summary => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.summary_channels.push(c);
                    }
                }
                Event::Schema(s) => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.schemas.push(s.clone());
                    }
                    if let Some(prev) = self.schemas.get(&s.id) {
                        if *prev != s && self.strict {
                            let offset = self.walker.record_offset();
                            return self.damaged(offset, format!("schema {} is defined twice, differently", s.id));
                        }
                    } else {
                        self.schemas.insert(s.id, s);
                    }
                }
                Event::Channel(c) => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.channels.push(c.clone());
                    }
                    if let Err(detail) = self.add_channel(c) {
                        let offset = self.walker.record_offset();
                        return self.damaged(offset, detail);
                    }
                }
                Event::Message { offset, header, data } => {
                    if in_summary {
                        return self.damaged(offset, "message record in the summary section".to_owned());
                    }
                    if let Some(layout) = self.seen.layout.as_mut() {
                        widen(&mut layout.log_times, header.log_time);
                        if let Some(chunk) = layout.chunks.last_mut().filter(|c| c.facts.offset == offset) {
                            widen(&mut chunk.log_times, header.log_time);
                        }
                    }
                    let strict = self.strict;
                    let Some(entry) = self.channels.get_mut(&header.channel_id) else {
                        if strict {
                            return self.damaged(
                                offset,
                                format!("message on channel {} that was never declared", header.channel_id),
                            );
                        }
                        self.seen.foreign_messages += 1;
                        continue;
                    };
                    if strict && header.sequence != entry.next_sequence {
                        let detail = format!(
                            "message {} on {} where {} was due: messages are missing",
                            header.sequence, entry.info.topic, entry.next_sequence
                        );
                        return self.damaged(offset, detail);
                    }
                    entry.next_sequence = header.sequence.wrapping_add(1);
                    entry.info.messages += 1;
                    let Some((topic, codec)) = &entry.topic else {
                        self.seen.foreign_messages += 1;
                        continue;
                    };
                    match codec {
                        Codec::Unsupported => {
                            let e = RecordingError::WrongEncoding {
                                file: self.walker.file.clone(),
                                topic: entry.info.topic.clone(),
                                encoding: entry.info.message_encoding.clone(),
                            };
                            return self.fail(e);
                        }
                        Codec::BadSchema(detail) => {
                            let e = RecordingError::Schema {
                                file: self.walker.file.clone(),
                                topic: entry.info.topic.clone(),
                                schema_name: entry.info.schema_name.clone(),
                                detail: detail.clone(),
                            };
                            return self.fail(e);
                        }
                        Codec::Json | Codec::Protobuf(_) => {}
                    }
                    let bytes = self.walker.data(&data);
                    let decoded = match topic {
                        Topic::Measurement => codec.decode(bytes).map(Item::Measurement),
                        Topic::Truth => codec.decode(bytes).map(Item::Truth),
                        Topic::Estimate(name) => {
                            codec.decode(bytes).map(|record| Item::Estimate { name: name.clone(), record })
                        }
                    };
                    return match decoded {
                        Ok(item) => {
                            if self.implied_epoch_ns.is_none() {
                                let ns = (item.t() * 1e9).round();
                                // The cast saturates for a wild t; the range check rejects it.
                                let epoch = i128::from(header.log_time) - ns as i128;
                                self.implied_epoch_ns = u64::try_from(epoch).ok().filter(|_| ns.is_finite());
                            }
                            Some(Ok(item))
                        }
                        Err(source) => {
                            let schema = match topic {
                                Topic::Measurement => MEASUREMENT_SCHEMA_NAME,
                                Topic::Truth => TRUTH_SCHEMA_NAME,
                                Topic::Estimate(_) => ESTIMATE_SCHEMA_NAME,
                            };
                            let e = RecordingError::Decode {
                                file: self.walker.file.clone(),
                                topic: entry.info.topic.clone(),
                                schema,
                                sequence: header.sequence,
                                offset,
                                source,
                            };
                            self.fail(e)
                        }
                    };
                }
                Event::Metadata { offset, length, name, map } => {
                    if in_summary {
                        return self.damaged(offset, "metadata record in the summary section".to_owned());
                    }
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.metadata.push((offset, length, name.clone()));
                    }
                    self.seen.metadata_names.push(name.clone());
                    self.metadata.insert(name, map);
                    // A record after the data: only the data section CRC covers it.
                    if self.leading_checked && self.metadata_status.is_verified() {
                        self.metadata_status = MetadataStatus::Unverified;
                    }
                }
                Event::ChunkStart(facts) => {
                    self.seen.chunks += 1;
                    if facts.verified {
                        self.seen.checked_crcs += 1;
                        self.seen.message_crcs += 1;
                    } else {
                        self.seen.unverified_chunks += 1;
                        if self.strict {
                            // The recorder always stores one: a zero is a changed byte, and
                            // what the chunk holds could be changed too.
                            let detail = "the chunk stores no CRC (0), which this writer always writes: its \
                                          records cannot be checked"
                                .to_owned();
                            return self.damaged(facts.offset, detail);
                        }
                    }
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.chunks.push(ChunkSeen {
                            facts,
                            message_indexes: BTreeMap::new(),
                            message_index_length: 0,
                            log_times: None,
                        });
                    }
                }
                Event::MessageIndex { offset, length, channel_id } => {
                    if let Some(chunk) = self.seen.layout.as_mut().and_then(|l| l.chunks.last_mut()) {
                        chunk.message_indexes.insert(channel_id, offset);
                        chunk.message_index_length += length;
                    }
                }
                Event::Statistics(s) => self.seen.statistics = Some(s),
                Event::ChunkIndex(ci) => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.chunk_indexes.push(ci);
                    }
                }
                Event::MetadataIndex(mi) => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.metadata_indexes.push(mi);
                    }
                }
                Event::SummaryOffset(so) => {
                    if let Some(layout) = self.seen.layout.as_mut() {
                        layout.summary_offsets.push(so);
                    }
                }
                Event::DataEnd { crc_checked } => {
                    self.seen.data_end = true;
                    self.seen.data_crc = Some(crc_checked);
                    if crc_checked {
                        self.seen.checked_crcs += 1;
                        self.seen.message_crcs += 1;
                    } else if self.strict {
                        let offset = self.walker.record_offset();
                        let detail = "the data section stores no CRC (0), which this writer always writes: the \
                                      records outside chunks cannot be checked"
                            .to_owned();
                        return self.damaged(offset, detail);
                    }
                    if crc_checked && self.metadata_status == MetadataStatus::Unverified {
                        self.metadata_status = MetadataStatus::Verified;
                    }
                }
                Event::Footer(footer) => {
                    let stored = footer.summary_crc != 0;
                    self.seen.summary_crc = Some(stored);
                    if stored {
                        self.seen.checked_crcs += 1;
                    } else if self.strict && footer.summary_start != 0 {
                        let offset = self.walker.record_offset();
                        let detail =
                            "the summary section stores no CRC (0), which this writer always writes".to_owned();
                        return self.damaged(offset, detail);
                    }
                }
                Event::Unknown { offset, opcode, in_chunk } => {
                    if self.strict {
                        let place = if in_chunk { "inside the chunk" } else { "record" };
                        return self.damaged(
                            offset,
                            format!("{place} has opcode {opcode:#04x}, which this writer never writes"),
                        );
                    }
                }
                Event::Other => {}
            }
        }
    }

    fn add_channel(&mut self, c: parse::Channel) -> Result<(), String> {
        if let Some(prev) = self.channels.get(&c.id) {
            let same = prev.info.topic == c.topic && prev.info.message_encoding == c.message_encoding;
            return if same || !self.strict {
                Ok(())
            } else {
                Err(format!("channel {} is defined twice, differently", c.id))
            };
        }
        let schema = self.schemas.get(&c.schema_id);
        if schema.is_none() && c.schema_id != 0 && self.strict {
            return Err(format!("channel {} refers to undeclared schema {}", c.topic, c.schema_id));
        }
        let info = ChannelInfo {
            id: c.id,
            topic: c.topic.clone(),
            message_encoding: c.message_encoding,
            schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
            schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
            schema_data: schema.map(|s| s.data.clone()).unwrap_or_default(),
            messages: 0,
        };
        let topic = Topic::parse(&c.topic).map(|t| {
            let codec = Codec::new(&info, &t);
            (t, codec)
        });
        self.channels.insert(c.id, ChannelEntry { info, topic, next_sequence: 0 });
        Ok(())
    }
}

impl<R: Read> Iterator for Reader<R> {
    type Item = Result<Item, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(first) = self.pending.take() {
            return Some(first);
        }
        self.pump()
    }
}
