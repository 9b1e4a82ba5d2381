//! [`Recorder`]: writes one run into an MCAP file.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use clutch_model::SimSample;
use clutch_observer::Estimate;

use crate::encoding::Encoding;
use crate::error::{DecodeError, RecordingError};
use crate::format::{
    metadata_crc, MetadataMap, CLUTCH_METADATA, LIBRARY_PREFIX, METADATA_CRC_KEY, PROJECT, SCHEMA_VERSION,
    SIMULATION_EPOCH_NS,
};
use crate::output::{OutputFile, PendingFile};
use crate::proto::{descriptor_set, ProtoRecord};
use crate::schema::{
    check_estimate_name, log_time_ns, EstimateRecord, Measurement, TruthRecord, ESTIMATE_SCHEMA, ESTIMATE_SCHEMA_NAME,
    ESTIMATE_TOPIC_PREFIX, MEASUREMENT_SCHEMA, MEASUREMENT_SCHEMA_NAME, MEASUREMENT_TOPIC, TRUTH_SCHEMA,
    TRUTH_SCHEMA_NAME, TRUTH_TOPIC,
};
use clutch_mcap::{
    next_id, Batch, Channel, Chunk, ChunkCompression, ChunkSink, FileWriter, Pending, Schema, MESSAGE_HEADER_BYTES,
};

/// Default chunk span in sample time: 1 s.
pub const DEFAULT_CHUNK_DURATION_NS: u64 = 1_000_000_000;

/// Default upper bound on the uncompressed message bytes of one chunk: 4 MiB.
pub const DEFAULT_CHUNK_BYTES: u64 = 4 << 20;

/// The zstd level of [`RecorderOptions::default`]: 1. Measured on the chunks of a
/// `clutch reproduce` recording (best of two to five, one core): protobuf (121.7 MB of
/// records, with the [`PROTOBUF_MIN_MATCH`]) level 1 34.56 MB in 0.21 s, level 2 34.46 MB in
/// 0.28 s, level 3 33.95 MB in 0.30 s, zstd's own level 3 35.26 MB in 0.28 s; JSON (434 MB,
/// zstd's own parameters) level 1 79.3 MB in 0.69 s, level 2 84.9 MB in 1.05 s, level 3
/// 92.3 MB in 1.9 s. Level 1 is the fast end, under 2 % above level 3 for protobuf and
/// smaller for JSON; the 16-byte message index of every message, which is not compressed,
/// makes the difference in the file smaller still.
pub const DEFAULT_COMPRESSION_LEVEL: u32 = 1;

/// zstd's minimum match length for protobuf chunks, bytes: the width of a `float` field.
/// zstd's own choice for its fast levels (5 or 6 bytes) misses the four-byte repeats of
/// slowly moving estimates: measured on the chunks of a `clutch reproduce` recording, 3.5 to
/// 4.3 % smaller at levels 1, 3, 5 and 9 (at level 1 in 1.2 times the time). JSON text
/// compresses worse with it (28 % larger at level 1) and keeps zstd's choice.
pub const PROTOBUF_MIN_MATCH: u32 = 4;

/// How a [`Recorder`] maps time and cuts chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderOptions {
    /// Log time of `t = 0`, ns since the Unix epoch. Default [`SIMULATION_EPOCH_NS`]; a
    /// recorder of real data passes the wall-clock time of its `t = 0`.
    pub epoch_ns: u64,
    /// A chunk is closed (compressed, written and flushed to the operating system) before the
    /// first message whose log time is this far after the chunk's first message: this bounds
    /// what a killed recorder loses. Default 1 s.
    pub chunk_duration_ns: u64,
    /// A chunk is also closed once its uncompressed messages exceed this many bytes, which
    /// bounds the memory of the writer and of readers for high-rate data. Default 4 MiB.
    pub chunk_bytes: u64,
    /// zstd level (1 to 19); 0 is [`DEFAULT_COMPRESSION_LEVEL`]. Protobuf chunks use a
    /// minimum match of [`PROTOBUF_MIN_MATCH`] bytes at every level.
    pub compression_level: u32,
    /// Message encoding. Default [`Encoding::Protobuf`].
    pub encoding: Encoding,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            epoch_ns: SIMULATION_EPOCH_NS,
            chunk_duration_ns: DEFAULT_CHUNK_DURATION_NS,
            chunk_bytes: DEFAULT_CHUNK_BYTES,
            compression_level: 0,
            encoding: Encoding::Protobuf,
        }
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingSummary {
    /// Messages written, all channels.
    pub messages: u64,
    /// Chunks written.
    pub chunks: u64,
    /// Messages per topic.
    pub topic_messages: BTreeMap<String, u64>,
}

#[derive(Debug, Clone, Default)]
struct ChannelState {
    /// The MCAP channel id (1, 2, ... in registration order).
    id: u16,
    topic: String,
    next_sequence: u32,
}

/// Writes one run as an MCAP file: zstd chunks of about one second each, message indexes,
/// and a summary section with statistics and chunk indexes.
///
/// Channels are registered the first time they are written to. Call [`finish`](Self::finish)
/// and check its result: it writes the summary and reports the last I/O errors.
///
/// The recorder owns the open chunk: each record is framed into it as it is written (a
/// message's payload encoded in place), and a closed chunk goes whole to the file, which
/// only compresses, checksums and writes it.
///
/// A recorder made by [`create`](Self::create) writes a temporary file beside the target
/// (see [`OutputFile`]) that `finish` renames over it: until then an existing file of that
/// name is untouched. Dropped without `finish` (after an error), it leaves the target as it
/// was and removes the temporary file; killed, it leaves the temporary file with every chunk
/// flushed so far; it writes each closed chunk on a thread of its own
/// ([`in_background`](Self::in_background)). A recorder made by [`new`](Self::new) writes each
/// chunk into its writer when the chunk closes, on the caller's thread, and dropped without
/// `finish` still tries to complete the file, but cannot report failure.
pub struct Recorder<W: Write + Seek = OutputFile> {
    /// Where the closed chunks go; `None` once finished or after the writer thread failed.
    sink: Option<ChunkSink<W>>,
    /// The open chunk.
    chunk: Chunk,
    /// Holds the message that opens the next chunk while the open one is handed on.
    carry: Chunk,
    /// What `finish` does to the writer last: rename an [`OutputFile`] over its target.
    commit: fn(&mut W) -> std::io::Result<()>,
    file: String,
    options: RecorderOptions,
    /// Schema id of measurements, truth, estimates, once registered.
    schema_ids: [Option<u16>; 3],
    /// Every schema and channel registered, in id order (the summary repeats them).
    schemas: Vec<Schema>,
    channels: Vec<Channel>,
    measurement: Option<ChannelState>,
    truth: Option<ChannelState>,
    estimates: BTreeMap<String, ChannelState>,
    /// Log time of the first message of the open chunk, if it has one.
    chunk_start_ns: Option<u64>,
    chunk_bytes: u64,
    chunks: u64,
    written: u64,
    /// Messages that reached the operating system (updated by the sink).
    flushed: Arc<AtomicU64>,
}

impl<W: Write + Seek> std::fmt::Debug for Recorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("file", &self.file)
            .field("options", &self.options)
            .field("written", &self.written)
            .field("flushed", &self.messages_flushed())
            .field("chunks", &self.chunks)
            .finish_non_exhaustive()
    }
}

impl Recorder<OutputFile> {
    /// Starts the recording `path` with the default options and writes the metadata records.
    /// `finish` replaces an existing file of that name (see [`Recorder`]).
    pub fn create(path: impl AsRef<Path>, metadata: &MetadataMap) -> Result<Self, RecordingError> {
        Self::create_with(path, metadata, RecorderOptions::default())
    }

    /// Like [`create`](Self::create) with explicit options.
    pub fn create_with(
        path: impl AsRef<Path>,
        metadata: &MetadataMap,
        options: RecorderOptions,
    ) -> Result<Self, RecordingError> {
        let path = path.as_ref();
        let file =
            OutputFile::create(path).map_err(|source| RecordingError::Create { path: path.to_owned(), source })?;
        Self::with_label(file, metadata, options, path.display().to_string(), OutputFile::commit)?.in_background()
    }

    /// Like [`finish`](Self::finish), but leaves the complete recording under its temporary
    /// name ([`PendingFile`]), for the caller to put in place once it knows that the command
    /// succeeded.
    pub fn finish_pending(mut self) -> Result<(PendingFile, RecordingSummary), RecordingError> {
        self.commit = |_| Ok(());
        let file = self.file.clone();
        let (out, summary) = self.finish_into_inner()?;
        let pending = out.finish().map_err(|source| RecordingError::Write { file, source })?;
        Ok((pending, summary))
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Records into any seekable writer (a `Cursor<Vec<u8>>` for in-memory tests).
    pub fn new(writer: W, metadata: &MetadataMap, options: RecorderOptions) -> Result<Self, RecordingError> {
        Self::with_label(writer, metadata, options, "<memory>".to_owned(), |_| Ok(()))
    }

    /// Like [`new`](Self::new); errors name the output `name` (a caller that commits the
    /// writer itself, such as a replay into an [`OutputFile`], names its target).
    pub fn with_name(
        writer: W,
        metadata: &MetadataMap,
        options: RecorderOptions,
        name: String,
    ) -> Result<Self, RecordingError> {
        Self::with_label(writer, metadata, options, name, |_| Ok(()))
    }

    /// Like [`with_name`](Self::with_name); `commit` is what `finish` does to the writer last.
    fn with_label(
        writer: W,
        metadata: &MetadataMap,
        options: RecorderOptions,
        file: String,
        commit: fn(&mut W) -> std::io::Result<()>,
    ) -> Result<Self, RecordingError> {
        let err = |source| RecordingError::Write { file: file.clone(), source };
        let library = format!("{LIBRARY_PREFIX}{}", env!("CARGO_PKG_VERSION"));
        let level = match options.compression_level {
            0 => DEFAULT_COMPRESSION_LEVEL,
            n => n,
        };
        let level = i32::try_from(level).unwrap_or(i32::MAX);
        let min_match = match options.encoding {
            Encoding::Protobuf => Some(PROTOBUF_MIN_MATCH),
            Encoding::Json => None,
        };
        let mut writer = FileWriter::new(writer, &library, ChunkCompression::Zstd { level, min_match }).map_err(err)?;
        let mut all = metadata.clone();
        let ours = all.entry(CLUTCH_METADATA.to_owned()).or_default();
        // The project that wrote the file (every crate of the workspace shares its version).
        ours.insert("crate".to_owned(), PROJECT.to_owned());
        ours.insert("crate_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
        ours.insert("schema_version".to_owned(), SCHEMA_VERSION.to_owned());
        ours.insert("epoch_ns".to_owned(), options.epoch_ns.to_string());
        // Metadata lies outside chunks: its CRC lets a reader check it before the data.
        let crc = metadata_crc(&all);
        all.entry(CLUTCH_METADATA.to_owned()).or_default().insert(METADATA_CRC_KEY.to_owned(), format!("{crc:08x}"));
        for (name, map) in all {
            writer.write_metadata(&name, &map).map_err(err)?;
        }
        // The header and metadata reach the file now, so that even a run killed before its
        // first chunk leaves a file that says what it is.
        writer.flush().map_err(err)?;
        let (sink, flushed) = ChunkSink::new(writer);
        Ok(Self {
            sink: Some(sink),
            chunk: Chunk::default(),
            carry: Chunk::default(),
            commit,
            file,
            options,
            schema_ids: [None; 3],
            schemas: Vec::new(),
            channels: Vec::new(),
            measurement: None,
            truth: None,
            estimates: BTreeMap::new(),
            chunk_start_ns: None,
            chunk_bytes: 0,
            chunks: 0,
            written: 0,
            flushed,
        })
    }

    /// Hands the open chunk (then `metadata`) to the sink, which writes it and, with
    /// `flush`, flushes the file to the operating system; with `wait`, returns once done.
    fn submit(
        &mut self,
        metadata: Option<(String, BTreeMap<String, String>)>,
        flush: bool,
        wait: bool,
    ) -> Result<(), RecordingError> {
        let chunk = std::mem::take(&mut self.chunk);
        let Some(sink) = self.sink.as_mut() else {
            return Err(self.write_err(std::io::Error::other("the recording failed earlier and cannot continue")));
        };
        match sink.submit(Batch::new(chunk, metadata, flush, self.written), wait) {
            Ok(next) => {
                self.chunk = next;
                Ok(())
            }
            Err(Some(e)) => Err(self.write_err(e)),
            Err(None) => {
                // The writer thread failed: its error, from joining it.
                let (_, result) = self.sink.take().map(ChunkSink::close).unwrap_or((None, Ok(())));
                let e = result.err().unwrap_or_else(|| std::io::Error::other("the recorder's writer thread stopped"));
                Err(self.write_err(e))
            }
        }
    }

    fn write_err(&self, source: std::io::Error) -> RecordingError {
        RecordingError::Write { file: self.file.clone(), source }
    }

    /// Writes one measurement on `/measurements`.
    pub fn write_measurement(&mut self, m: &Measurement) -> Result<(), RecordingError> {
        let mut ch = match self.measurement.take() {
            Some(ch) => ch,
            None => {
                self.add_channel::<Measurement>(0, MEASUREMENT_SCHEMA_NAME, MEASUREMENT_SCHEMA, MEASUREMENT_TOPIC)?
            }
        };
        let r = self.write_record(&mut ch, m.t, m);
        self.measurement = Some(ch);
        r
    }

    /// Writes one truth sample on `/truth`.
    pub fn write_truth(&mut self, truth: &TruthRecord) -> Result<(), RecordingError> {
        let mut ch = match self.truth.take() {
            Some(ch) => ch,
            None => self.add_channel::<TruthRecord>(1, TRUTH_SCHEMA_NAME, TRUTH_SCHEMA, TRUTH_TOPIC)?,
        };
        let r = self.write_record(&mut ch, truth.t, truth);
        self.truth = Some(ch);
        r
    }

    /// Writes one estimate of observer `name` on `/estimate/<name>`; the channel is registered
    /// the first time a name is used. A name is 1 to 64 ASCII letters, digits, `_`, `-`, `.`.
    pub fn write_estimate(&mut self, name: &str, estimate: &EstimateRecord) -> Result<(), RecordingError> {
        if !self.estimates.contains_key(name) {
            check_estimate_name(name)?;
            let topic = format!("{ESTIMATE_TOPIC_PREFIX}{name}");
            let ch = self.add_channel::<EstimateRecord>(2, ESTIMATE_SCHEMA_NAME, ESTIMATE_SCHEMA, &topic)?;
            self.estimates.insert(name.to_owned(), ch);
        }
        // Borrowed out of the map and put back (no allocation per message).
        let mut ch = self.estimates.get_mut(name).map(std::mem::take).unwrap_or_default();
        let r = self.write_record(&mut ch, estimate.t, estimate);
        if let Some(slot) = self.estimates.get_mut(name) {
            *slot = ch;
        }
        r
    }

    /// Writes one simulated sample: its measurement, its truth and each named estimate at
    /// its time.
    pub fn write_simulated<'a>(
        &mut self,
        sample: &SimSample,
        estimates: impl IntoIterator<Item = (&'a str, &'a Estimate<f64>)>,
    ) -> Result<(), RecordingError> {
        self.write_measurement(&Measurement::of(sample))?;
        self.write_truth(&TruthRecord::of(sample))?;
        for (name, e) in estimates {
            self.write_estimate(name, &EstimateRecord::new(sample.t, e))?;
        }
        Ok(())
    }

    /// Registers `topic` for records `R`, and their schema on first use (`slot` 0, 1, 2 for
    /// measurements, truth, estimates): their records go into the open chunk.
    fn add_channel<R: ProtoRecord>(
        &mut self,
        slot: usize,
        schema_name: &str,
        json_schema: &str,
        topic: &str,
    ) -> Result<ChannelState, RecordingError> {
        let encoding = self.options.encoding;
        let schema_id = match self.schema_ids[slot] {
            Some(id) => id,
            None => {
                let data = match encoding {
                    Encoding::Protobuf => descriptor_set::<R>(),
                    Encoding::Json => json_schema.as_bytes().to_vec(),
                };
                let schema = next_id(self.schemas.len(), "schemas")
                    .and_then(|id| Schema::new(id, schema_name, encoding.schema_encoding(), data))
                    .map_err(|e| self.write_err(e))?;
                self.chunk.add_schema(&schema);
                let id = schema.id;
                self.schema_ids[slot] = Some(id);
                self.schemas.push(schema);
                id
            }
        };
        let channel = next_id(self.channels.len(), "channels")
            .and_then(|id| Channel::new(id, schema_id, topic, encoding.message_encoding()))
            .map_err(|e| self.write_err(e))?;
        self.chunk.add_channel(&channel);
        let id = channel.id;
        self.channels.push(channel);
        Ok(ChannelState { id, topic: topic.to_owned(), next_sequence: 0 })
    }

    fn write_record<T: serde::Serialize + ProtoRecord>(
        &mut self,
        ch: &mut ChannelState,
        t: f64,
        record: &T,
    ) -> Result<(), RecordingError> {
        let log_time = log_time_ns(self.options.epoch_ns, t, &ch.topic)?;
        // Encoded in place at the end of the open chunk; taken back if it does not encode.
        let message = self.chunk.start_message(ch.id, ch.next_sequence, log_time);
        let encoded = match self.options.encoding {
            Encoding::Protobuf => record.encode_proto(self.chunk.payload()).map_err(DecodeError::Protobuf),
            Encoding::Json => serde_json::to_writer(self.chunk.payload(), record).map_err(DecodeError::Json),
        };
        if let Err(source) = encoded {
            self.chunk.cancel(message);
            return Err(RecordingError::Encode { topic: ch.topic.clone(), source });
        }
        let size = (MESSAGE_HEADER_BYTES + self.chunk.payload_len(&message)) as u64;
        let mut message = message;
        if let Some(start) = self.chunk_start_ns {
            // Close the chunk before it spans more than chunk_duration_ns of sample time or
            // chunk_bytes of messages. (A time that runs backwards also closes it.)
            let span_full = log_time < start || log_time - start >= self.options.chunk_duration_ns;
            if span_full || self.chunk_bytes + size > self.options.chunk_bytes {
                message = self.close_chunk_before(message)?;
            }
        }
        self.chunk.commit(message);
        ch.next_sequence = ch.next_sequence.wrapping_add(1);
        self.chunk_start_ns.get_or_insert(log_time);
        self.chunk_bytes += size;
        self.written += 1;
        Ok(())
    }

    /// Closes the open chunk without the begun `message`, which starts the next chunk.
    fn close_chunk_before(&mut self, message: Pending) -> Result<Pending, RecordingError> {
        // Set aside while the chunk is handed on (a copy of one message per chunk).
        let message = self.chunk.move_into(message, &mut self.carry);
        if let Err(e) = self.close_chunk(false) {
            self.carry.cancel(message);
            return Err(e);
        }
        Ok(self.carry.move_into(message, &mut self.chunk))
    }

    /// Writes a metadata record now, after the chunks written so far (the open chunk is
    /// closed first), and returns once it has reached the operating system. Unlike the
    /// records given at construction, it is covered only by the data section CRC. A reader's
    /// later record of a name replaces an earlier one.
    pub fn write_metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> Result<(), RecordingError> {
        self.end_chunk();
        self.submit(Some((name.to_owned(), map)), true, true)
    }

    /// Counts the open chunk, if it has messages, as closed.
    fn end_chunk(&mut self) {
        if self.chunk_start_ns.is_some() {
            self.chunks += 1;
        }
        self.chunk_start_ns = None;
        self.chunk_bytes = 0;
    }

    /// Closes the open chunk (if any): it goes to the sink with a flush (on the writer
    /// thread, if the recorder has one, without waiting for it unless `wait`).
    fn close_chunk(&mut self, wait: bool) -> Result<(), RecordingError> {
        self.end_chunk();
        self.submit(None, true, wait)
    }

    /// Closes the open chunk now (if any) and flushes it to the operating system; returns
    /// once it is there.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.close_chunk(true)
    }

    /// Messages written so far.
    pub fn messages_written(&self) -> u64 {
        self.written
    }

    /// Messages in closed chunks that have been handed to the operating system: these survive
    /// the recorder process being killed. With a writer thread, this follows the thread.
    pub fn messages_flushed(&self) -> u64 {
        self.flushed.load(Ordering::Acquire)
    }

    /// Writes the last chunk and the summary section, flushes, and returns what was written.
    pub fn finish(self) -> Result<RecordingSummary, RecordingError> {
        self.finish_into_inner().map(|(_, summary)| summary)
    }

    /// Like [`finish`](Self::finish), and hands back the underlying writer.
    pub fn finish_into_inner(mut self) -> Result<(W, RecordingSummary), RecordingError> {
        // The open chunk, then the writer back from its thread.
        if !self.chunk.is_empty() {
            self.submit(None, false, false)?;
        }
        let (writer, result) = match self.sink.take() {
            Some(sink) => sink.close(),
            None => (None, Ok(())),
        };
        result.map_err(|e| self.write_err(e))?;
        let Some(mut writer) = writer else {
            return Err(self.write_err(std::io::Error::other("the recording failed earlier and cannot be finished")));
        };
        let summary = writer.finish(&self.schemas, &self.channels).map_err(|e| self.write_err(e))?;
        let out = RecordingSummary {
            messages: summary.messages,
            chunks: summary.chunks,
            topic_messages: summary.topic_messages,
        };
        let file = std::mem::take(&mut self.file);
        let mut inner = writer.into_inner();
        inner.flush().map_err(|source| RecordingError::Write { file: file.clone(), source })?;
        (self.commit)(&mut inner).map_err(|source| RecordingError::Write { file, source })?;
        Ok((inner, out))
    }
}

impl<W: Write + Seek + Send + 'static> Recorder<W> {
    /// The same recorder with a writer thread of its own: each closed chunk is compressed,
    /// checksummed and written on that thread while the caller goes on (the bytes written are
    /// the same). A write error then surfaces at a later write, [`flush`](Self::flush) or
    /// [`finish`](Self::finish). [`create`](Recorder::create) recorders have one.
    pub fn in_background(mut self) -> Result<Self, RecordingError> {
        if let Some(sink) = self.sink.take() {
            self.sink = Some(sink.spawn().map_err(|e| self.write_err(e))?);
        }
        Ok(self)
    }
}

impl<W: Write + Seek> Drop for Recorder<W> {
    /// Dropped without [`finish`](Self::finish): the open chunk is still handed on and, if
    /// every write so far succeeded, the file is completed (summary and footer); an
    /// [`OutputFile`] then still removes its temporary file. Errors cannot be reported here.
    fn drop(&mut self) {
        if let Some(mut sink) = self.sink.take() {
            let chunk = std::mem::take(&mut self.chunk);
            if !chunk.is_empty() {
                let _ = sink.submit(Batch::new(chunk, None, false, self.written), false);
            }
            // Complete the file only if no batch failed (a failed batch made the writer thread
            // drop the later ones: a summary would then describe a file with a gap).
            if let (Some(mut writer), Ok(())) = sink.close() {
                let _ = writer.finish(&self.schemas, &self.channels);
            }
        }
    }
}
