//! Whether the metadata of a recording is as written: the CRC the recorder stores with it,
//! and a pass over the data section to its CRC for files without one.
//!
//! Metadata records sit outside chunks, so no chunk CRC covers them, and the data section
//! CRC that does is only reached at the end of the data. The recorder therefore stores a
//! CRC of its metadata records in the `clutch` record ([`METADATA_CRC_KEY`](crate::METADATA_CRC_KEY)), which the
//! reader checks as soon as it has passed them: before the first chunk, and in a file cut
//! short too.

use std::io::Read;

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::format::{metadata_crc, MetadataMap, CLUTCH_METADATA, METADATA_CRC_KEY, VERSION_WITHOUT_CRC};
use crate::mcap::MAX_RECORD_BYTES;

/// Whether the metadata records read are known to be the ones written.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum MetadataStatus {
    /// Checked: against the CRC in the `clutch` record, or by a data section CRC that
    /// matched.
    Verified,
    /// Not checked: the file has no metadata CRC (another writer, an older version) and no
    /// data section CRC has been reached (or the file has none).
    Unverified,
    /// A check failed: a metadata record is damaged or missing. The text says which check.
    Damaged(String),
}

impl MetadataStatus {
    /// Whether the metadata is known to be as written.
    pub fn is_verified(&self) -> bool {
        *self == Self::Verified
    }
}

/// The status of the metadata records read before the data, `records`, from the CRC the
/// recorder stored among them. In a file of this crate (`ours`) a missing `clutch` record, or
/// a missing CRC in a layout version that has one, is damage: the recorder always writes them.
pub(crate) fn check_leading(records: &MetadataMap, ours: bool) -> MetadataStatus {
    let Some(clutch) = records.get(CLUTCH_METADATA) else {
        return if ours {
            MetadataStatus::Damaged(format!("the {CLUTCH_METADATA:?} record is missing"))
        } else {
            MetadataStatus::Unverified
        };
    };
    let Some(stored) = clutch.get(METADATA_CRC_KEY) else {
        let old = clutch.get("schema_version").is_some_and(|v| v == VERSION_WITHOUT_CRC);
        return if ours && !old {
            MetadataStatus::Damaged(format!("the {CLUTCH_METADATA:?} record has no {METADATA_CRC_KEY}"))
        } else {
            MetadataStatus::Unverified
        };
    };
    let calculated = metadata_crc(records);
    match u32::from_str_radix(stored, 16) {
        Ok(crc) if crc == calculated && stored.len() == 8 => MetadataStatus::Verified,
        Ok(crc) => MetadataStatus::Damaged(format!(
            "the metadata records read have CRC {calculated:08x}, the recorder stored {crc:08x}: a record is \
             damaged or missing"
        )),
        Err(_) => MetadataStatus::Damaged(format!("the stored metadata CRC {stored:?} is not a CRC")),
    }
}

/// Reads `source` (a whole recording) to the end of its data section, without
/// decompressing anything, and says whether the data section CRC matched: `Verified` if it
/// did, `Damaged` if it did not or the records before it are malformed, `Unverified` if the
/// file ends first or stores no CRC.
pub fn check_data_section(mut source: impl Read) -> MetadataStatus {
    let options = LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_validate_data_section_crc(true)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let mut linear = LinearReader::new_with_options(options);
    while let Some(event) = linear.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let buf = linear.insert(need.clamp(1 << 12, 1 << 20));
                let read = loop {
                    match source.read(buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        Err(e) => return MetadataStatus::Damaged(format!("read error: {e}")),
                    }
                };
                linear.notify_read(read);
            }
            Ok(LinearReadEvent::Record { opcode: op::DATA_END, data }) => {
                let stored = data.get(..4).and_then(|b| <[u8; 4]>::try_from(b).ok()).map_or(0, u32::from_le_bytes);
                // The linear reader has compared a non-zero CRC; zero means none was stored.
                return if stored == 0 { MetadataStatus::Unverified } else { MetadataStatus::Verified };
            }
            Ok(LinearReadEvent::Record { .. }) => {}
            Err(mcap::McapError::UnexpectedEof) => return MetadataStatus::Unverified,
            Err(e) => return MetadataStatus::Damaged(format!("the data section does not check: {e}")),
        }
    }
    MetadataStatus::Unverified
}
