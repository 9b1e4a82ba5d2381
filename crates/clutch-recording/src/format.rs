//! The constants of the file format that writer, reader, doctor and replay share: the MCAP
//! encoding names, the metadata records and keys the recorder and a replay write, the
//! `library` prefix that marks our files, the layout version, and the CRC that protects the
//! metadata records (see the crate docs and `docs/recording.md`).

use std::collections::BTreeMap;

/// Named metadata records: record name → (key → value).
pub type MetadataMap = BTreeMap<String, BTreeMap<String, String>>;

/// MCAP message encoding, and schema encoding, of protobuf channels.
pub const PROTOBUF_ENCODING: &str = "protobuf";
/// MCAP message encoding of JSON channels.
pub const JSON_MESSAGE_ENCODING: &str = "json";
/// MCAP schema encoding of the JSON Schemas of JSON channels.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";

/// Prefix of the MCAP header's `library` field in files this crate writes. The reader is
/// stricter with such files (see [`Reader`](crate::Reader)).
pub const LIBRARY_PREFIX: &str = "clutch/";

/// Name of the metadata record the recorder writes itself.
pub const CLUTCH_METADATA: &str = "clutch";

/// The `crate` value of the [`CLUTCH_METADATA`] record: the project whose recorder wrote the
/// file.
pub(crate) const PROJECT: &str = "clutch";

/// Version of this layout, written into the `clutch` metadata record as `schema_version`.
///
/// - `1`: the first layout.
/// - `2`: the `clutch` record carries `metadata_crc32`, and estimates carry the further
///   adapted parameters `f_hat`, `c_supp_scale` and `c_ex_scale`. Files of version 1 read as
///   before, those fields NaN.
pub const SCHEMA_VERSION: &str = "2";

/// Layout version of files whose `clutch` record has no [`METADATA_CRC_KEY`].
pub(crate) const VERSION_WITHOUT_CRC: &str = "1";

/// Start of simulated time on the Unix epoch: 2026-01-01T00:00:00Z = 1 767 225 600 s,
/// in nanoseconds. A sample at simulation time `t` is logged at
/// `SIMULATION_EPOCH_NS + round(t * 1e9)`.
pub const SIMULATION_EPOCH_NS: u64 = 1_767_225_600_000_000_000;

/// Key of the `clutch` metadata record that holds the CRC-32 (8 hex digits) of the metadata
/// records the recorder wrote before the data: every record's name and entries, in name and
/// key order, each string with its `u32` little-endian length, each record with its entry
/// count, this key itself left out ([`metadata_crc`]).
pub const METADATA_CRC_KEY: &str = "metadata_crc32";

/// Name of the metadata record a replay writes into its output (`source`, `observers`,
/// [`INPUT_METADATA_KEY`] and, for a damaged input, [`INPUT_DAMAGE_KEY`]).
pub const REPLAY_METADATA: &str = "replay";

/// Key of the [`REPLAY_METADATA`] record that marks an output made from a damaged input: the
/// damage, as text. [`doctor`](crate::doctor) reports it as a problem. When the damage is
/// found after the data started, a second `replay` record with this key follows the data.
pub const INPUT_DAMAGE_KEY: &str = "input_damage";

/// Key of the [`REPLAY_METADATA`] record that says whether the input's metadata records were
/// copied: `copied` when they were verified, `not copied: <why>` otherwise.
pub const INPUT_METADATA_KEY: &str = "input_metadata";

/// The CRC of `records` as [`METADATA_CRC_KEY`] describes it.
pub(crate) fn metadata_crc(records: &MetadataMap) -> u32 {
    let mut h = crc32fast::Hasher::new();
    let mut put = |s: &str| {
        // Metadata strings are far below 4 GiB (the reader limits records to 256 MiB).
        h.update(&(s.len() as u32).to_le_bytes());
        h.update(s.as_bytes());
    };
    for (name, map) in records {
        let entries: Vec<(&String, &String)> =
            map.iter().filter(|(k, _)| !(name == CLUTCH_METADATA && k.as_str() == METADATA_CRC_KEY)).collect();
        put(name);
        put(&entries.len().to_string());
        for (k, v) in entries {
            put(k);
            put(v);
        }
    }
    h.finalize()
}
