//! MCAP itself, apart from what a clutch recording puts in it: the file writer, the
//! background sink that runs it on a thread of its own, the record walker and the parser of
//! the records it reads. Nothing here knows the topics, schemas or metadata of a recording.

mod file_writer;
pub(crate) mod parse;
mod sink;
mod walk;

pub(crate) use file_writer::{ChunkCompression, McapWriter};
pub(crate) use sink::{Backend, Batch, Op, Target};
pub(crate) use walk::{verify_chunk, ChunkError, Event, Walker, MAGIC_LEN};
pub use walk::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
