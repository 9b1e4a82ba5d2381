//! Reading MCAP, apart from what a clutch recording puts in it: the record [`Walker`] and
//! the bounds-checked parser of the records it reads. Nothing here knows the topics, schemas
//! or metadata of a recording. The writing side is the `clutch-mcap` crate.

pub(crate) mod parse;
mod walk;

pub(crate) use walk::{verify_chunk, ChunkError, ChunkFacts, Event, Walker, MAGIC_LEN};
pub use walk::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
