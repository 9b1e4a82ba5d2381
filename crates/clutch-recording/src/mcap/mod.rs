//! MCAP itself, apart from what a clutch recording puts in it: the open [`Chunk`] a writer
//! frames its records into, the [`FileWriter`] that compresses, checksums and writes closed
//! chunks and the summary, the [`ChunkSink`] that runs it at once or on a thread of its own,
//! and on the reading side the record [`Walker`] and the parser of the records it reads.
//! Nothing here knows the topics, schemas or metadata of a recording.

mod chunk;
mod file_writer;
mod frame;
pub(crate) mod parse;
mod sink;
mod walk;

pub(crate) use chunk::{Chunk, Pending, MESSAGE_HEADER_BYTES};
pub(crate) use file_writer::{ChunkCompression, FileWriter};
pub(crate) use frame::{next_id, Channel, Schema};
pub(crate) use sink::{Batch, ChunkSink};
pub(crate) use walk::{verify_chunk, ChunkError, Event, Walker, MAGIC_LEN};
pub use walk::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
