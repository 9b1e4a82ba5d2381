//! The MCAP side of a [`Recorder`](super::Recorder): batches of encoded messages, one per
//! chunk, applied to the file's [`McapWriter`] either at once (on the recording thread) or by
//! a writer thread of their own, which then frames and compresses each chunk on another core
//! while the recording thread simulates and encodes the next.
//!
//! Both ways apply the same operations in the same order to the same writer, so they write
//! the same bytes.

use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

use mcap::records::Metadata;
use mcap::McapError;

use super::file_writer::McapWriter;

/// Batches queued for the writer thread at most (each at most one chunk of messages).
const QUEUE: usize = 2;

/// One operation on the writer, in file order.
#[derive(Debug)]
pub(crate) enum Op {
    /// Register a schema; it gets the next schema index (0, 1, ...).
    Schema { name: String, encoding: &'static str, data: Vec<u8> },
    /// Register a channel for schema index `schema`; it gets the next channel index.
    Channel { schema: usize, topic: String, encoding: &'static str },
    /// A message on channel index `channel`: the next `len` bytes of the batch's data.
    Message { channel: usize, sequence: u32, log_time: u64, len: usize },
    /// A metadata record.
    Metadata(Metadata),
}

/// The operations of (at most) one chunk.
#[derive(Debug, Default)]
pub(crate) struct Batch {
    pub(crate) ops: Vec<Op>,
    /// The messages' bytes, back to back.
    pub(crate) data: Vec<u8>,
    /// Close the chunk and flush it to the operating system after the operations.
    pub(crate) flush: bool,
    /// Messages written through the end of this batch (what is flushed once it is).
    pub(crate) messages: u64,
    /// Told when the batch is applied (or has failed).
    pub(crate) done: Option<SyncSender<()>>,
}

impl Batch {
    pub(crate) fn is_empty(&self) -> bool {
        self.ops.is_empty() && !self.flush && self.done.is_none()
    }
}

/// The file's writer with the ids it gave our schemas and channels.
pub(crate) struct Target<W: Write + Seek> {
    pub(crate) writer: McapWriter<W>,
    schemas: Vec<u16>,
    channels: Vec<u16>,
    /// Messages known to have reached the operating system.
    flushed: Arc<AtomicU64>,
}

impl<W: Write + Seek> Target<W> {
    pub(crate) fn new(writer: McapWriter<W>) -> Self {
        Self { writer, schemas: Vec::new(), channels: Vec::new(), flushed: Arc::new(AtomicU64::new(0)) }
    }

    /// Messages known to have reached the operating system, shared with the recorder.
    pub(crate) fn flushed(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.flushed)
    }

    /// Applies `batch` in order; the first error stops it.
    pub(crate) fn apply(&mut self, batch: &Batch) -> Result<(), McapError> {
        self.apply_ops(batch).map_err(McapError::Io)
    }

    fn apply_ops(&mut self, batch: &Batch) -> std::io::Result<()> {
        let mut at = 0;
        for op in &batch.ops {
            match op {
                Op::Schema { name, encoding, data } => {
                    let id = self.writer.add_schema(name, encoding, data)?;
                    self.schemas.push(id);
                }
                Op::Channel { schema, topic, encoding } => {
                    let schema_id = self.schemas.get(*schema).copied().unwrap_or(0);
                    let id = self.writer.add_channel(schema_id, topic, encoding)?;
                    self.channels.push(id);
                }
                Op::Message { channel, sequence, log_time, len } => {
                    let channel_id = self.channels.get(*channel).copied().unwrap_or(0);
                    let end = (at + len).min(batch.data.len());
                    let data = batch.data.get(at..end).unwrap_or_default();
                    self.writer.write_message(channel_id, *sequence, *log_time, data)?;
                    at = end;
                }
                Op::Metadata(m) => self.writer.write_metadata(&m.name, &m.metadata)?,
            }
        }
        if batch.flush {
            self.writer.flush()?;
            self.flushed.store(batch.messages, Ordering::Release);
        }
        Ok(())
    }
}

/// Where batches go.
pub(crate) enum Backend<W: Write + Seek> {
    /// Applied on the recording thread.
    Direct(Box<Target<W>>),
    /// Sent to the writer thread, which hands the target back when the queue closes.
    Thread {
        queue: SyncSender<Batch>,
        worker: JoinHandle<(Target<W>, Result<(), McapError>)>,
        /// Set by the thread when a batch fails.
        failed: Arc<AtomicBool>,
    },
}

impl<W: Write + Seek + Send + 'static> Backend<W> {
    /// Moves `target` to a writer thread of its own.
    pub(crate) fn spawn(target: Box<Target<W>>) -> std::io::Result<Self> {
        let (queue, rx) = sync_channel::<Batch>(QUEUE);
        let failed = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&failed);
        let worker =
            std::thread::Builder::new().name("clutch-recorder".into()).spawn(move || work(*target, &rx, &flag))?;
        Ok(Self::Thread { queue, worker, failed })
    }
}

/// The writer thread: applies batches until the queue closes or one fails. After a failure
/// it keeps receiving (and dropping) batches, so that the recorder is never blocked, and
/// reports the failure when it is joined.
fn work<W: Write + Seek>(
    mut target: Target<W>,
    rx: &Receiver<Batch>,
    failed: &AtomicBool,
) -> (Target<W>, Result<(), McapError>) {
    let mut result = Ok(());
    for batch in rx {
        if result.is_ok() {
            result = target.apply(&batch);
            if result.is_err() {
                failed.store(true, Ordering::Release);
            }
        }
        if let Some(done) = batch.done {
            let _ = done.send(());
        }
    }
    (target, result)
}

impl<W: Write + Seek> Backend<W> {
    /// Hands `batch` on: applied now, or queued (blocking while the queue is full); with
    /// `wait`, returns once it is applied. `Err(None)` means the writer thread has failed
    /// (on this batch or an earlier one): [`close`](Self::close) reports why.
    pub(crate) fn submit(&mut self, mut batch: Batch, wait: bool) -> Result<(), Option<McapError>> {
        match self {
            Self::Direct(target) => target.apply(&batch).map_err(Some),
            Self::Thread { queue, failed, .. } => {
                let wait = if wait {
                    let (done, wait) = sync_channel(1);
                    batch.done = Some(done);
                    Some(wait)
                } else {
                    None
                };
                queue.send(batch).map_err(|_| None)?;
                if let Some(w) = wait {
                    w.recv().map_err(|_| None)?;
                }
                if failed.load(Ordering::Acquire) {
                    return Err(None);
                }
                Ok(())
            }
        }
    }

    /// The target back, with the first error of the writer thread.
    pub(crate) fn close(self) -> (Option<Target<W>>, Result<(), McapError>) {
        match self {
            Self::Direct(target) => (Some(*target), Ok(())),
            Self::Thread { queue, worker, .. } => {
                drop(queue);
                match worker.join() {
                    Ok((target, result)) => (Some(target), result),
                    Err(_) => (None, Err(thread_gone())),
                }
            }
        }
    }
}

fn thread_gone() -> McapError {
    McapError::Io(std::io::Error::other("the recorder's writer thread has stopped"))
}
