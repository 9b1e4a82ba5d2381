#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod chunk;
mod file_writer;
mod frame;
mod sink;

pub use chunk::{Chunk, Pending, MESSAGE_HEADER_BYTES};
pub use file_writer::{ChunkCompression, FileSummary, FileWriter};
pub use frame::{next_id, Channel, Schema};
pub use sink::{Batch, ChunkSink, Target};
