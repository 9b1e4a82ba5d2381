//! [`ChunkSink`]: where the closed chunks of a file go. Either the [`FileWriter`] writes each
//! at once, on the thread that filled it, or a writer thread of its own does, which then
//! compresses, checksums and writes a chunk on another core while the filling thread goes
//! on with the next. Both write the same batches in the same order: the same bytes.

use std::collections::BTreeMap;
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

use crate::chunk::Chunk;
use crate::file_writer::FileWriter;

/// Batches queued for the writer thread at most (each at most one chunk).
const QUEUE: usize = 2;

/// One hand-over, written in this order: a closed chunk (nothing if it is empty), a metadata
/// record, a flush to the operating system.
#[derive(Debug, Default)]
pub struct Batch {
    chunk: Chunk,
    /// A metadata record `(name, entries)` after the chunk.
    metadata: Option<(String, BTreeMap<String, String>)>,
    /// Flush the file to the operating system at the end.
    flush: bool,
    /// Messages written through the end of this batch (what is flushed once it is).
    messages: u64,
    /// Told when the batch is written (or has failed).
    done: Option<SyncSender<()>>,
}

impl Batch {
    /// `chunk`, then `metadata`, then a flush if `flush`; `messages` written through its end.
    pub fn new(chunk: Chunk, metadata: Option<(String, BTreeMap<String, String>)>, flush: bool, messages: u64) -> Self {
        Self { chunk, metadata, flush, messages, done: None }
    }
}

/// The file's writer and what is known to have reached the operating system.
#[derive(Debug)]
pub struct Target<W: Write> {
    writer: FileWriter<W>,
    /// Messages known to have reached the operating system, shared with the filling side.
    flushed: Arc<AtomicU64>,
}

impl<W: Write> Target<W> {
    /// Writes `batch` in order; the first error stops it.
    fn write(&mut self, batch: &Batch) -> io::Result<()> {
        self.writer.write_chunk(&batch.chunk)?;
        if let Some((name, map)) = &batch.metadata {
            self.writer.write_metadata(name, map)?;
        }
        if batch.flush {
            self.writer.flush()?;
            self.flushed.store(batch.messages, Ordering::Release);
        }
        Ok(())
    }
}

/// Where the batches of one file go.
#[derive(Debug)]
pub enum ChunkSink<W: Write> {
    /// Written on the thread that hands them over.
    Direct(Box<Target<W>>),
    /// Sent to the writer thread, which hands the target back when the queue closes and each
    /// written chunk's buffers back through `spare`.
    Thread {
        /// The batches to write.
        queue: SyncSender<Batch>,
        /// Written chunks' buffers, for reuse.
        spare: Receiver<Chunk>,
        /// The writer thread.
        worker: JoinHandle<(Target<W>, io::Result<()>)>,
        /// Set by the thread when a batch fails.
        failed: Arc<AtomicBool>,
        /// The most record bytes of a chunk so far: what a new chunk has room for.
        largest: usize,
    },
}

impl<W: Write> ChunkSink<W> {
    /// Batches written at once into `writer`, and the count of messages known to have
    /// reached the operating system (updated as batches with a flush are written).
    pub fn new(writer: FileWriter<W>) -> (Self, Arc<AtomicU64>) {
        let flushed = Arc::new(AtomicU64::new(0));
        (Self::Direct(Box::new(Target { writer, flushed: Arc::clone(&flushed) })), flushed)
    }

    /// Hands `batch` on: written now, or queued (blocking while the queue is full); with
    /// `wait`, returns once it is written. Returns an empty chunk for the next records: the
    /// same buffers when written at once, a written chunk's from the writer thread if one
    /// has come back. `Err(None)` means the writer thread has failed (on this batch or an
    /// earlier one): [`close`](Self::close) reports why.
    pub fn submit(&mut self, mut batch: Batch, wait: bool) -> Result<Chunk, Option<io::Error>> {
        match self {
            Self::Direct(target) => {
                target.write(&batch).map_err(Some)?;
                batch.chunk.clear();
                Ok(batch.chunk)
            }
            Self::Thread { queue, spare, failed, largest, .. } => {
                *largest = (*largest).max(batch.chunk.records().len());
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
                Ok(spare.try_recv().unwrap_or_else(|_| Chunk::with_capacity(*largest)))
            }
        }
    }

    /// The file's writer back, with the first error of the writer thread.
    pub fn close(self) -> (Option<FileWriter<W>>, io::Result<()>) {
        match self {
            Self::Direct(target) => (Some(target.writer), Ok(())),
            Self::Thread { queue, worker, .. } => {
                drop(queue);
                match worker.join() {
                    Ok((target, result)) => (Some(target.writer), result),
                    Err(_) => (None, Err(io::Error::other("the recorder's writer thread has stopped"))),
                }
            }
        }
    }
}

impl<W: Write + Send + 'static> ChunkSink<W> {
    /// The same sink with a writer thread of its own (unchanged if it has one).
    pub fn spawn(self) -> io::Result<Self> {
        let Self::Direct(target) = self else { return Ok(self) };
        let (queue, rx) = sync_channel::<Batch>(QUEUE);
        // Room for every chunk that can be in flight, so the thread never blocks on it.
        let (back, spare) = sync_channel::<Chunk>(QUEUE + 2);
        let failed = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&failed);
        let worker = std::thread::Builder::new()
            .name("clutch-recorder".into())
            .spawn(move || work(*target, &rx, &back, &flag))?;
        Ok(Self::Thread { queue, spare, worker, failed, largest: 0 })
    }
}

/// The writer thread: writes batches until the queue closes or one fails, and hands each
/// chunk's buffers back. After a failure it keeps receiving (and dropping) batches, so that
/// the filling side is never blocked, and reports the failure when it is joined.
fn work<W: Write>(
    mut target: Target<W>,
    rx: &Receiver<Batch>,
    back: &SyncSender<Chunk>,
    failed: &AtomicBool,
) -> (Target<W>, io::Result<()>) {
    let mut result = Ok(());
    for batch in rx {
        if result.is_ok() {
            result = target.write(&batch);
            if result.is_err() {
                failed.store(true, Ordering::Release);
            }
        }
        if let Some(done) = &batch.done {
            let _ = done.send(());
        }
        let mut chunk = batch.chunk;
        chunk.clear();
        // A full return queue only means the other side has spares enough.
        let _ = back.try_send(chunk);
    }
    (target, result)
}
