//! The summary section against the data section: what an indexed reader (Foxglove's, the
//! mcap crate's) trusts instead of reading the data. A summary edited with its CRC
//! recomputed passes every CRC; only this comparison notices it.

use std::collections::BTreeMap;

use crate::mcap::parse;
use crate::reader::FileLayout;

/// What the summary gets wrong about the data, one sentence each: schemas and channels
/// that differ from the data section's, chunk and metadata indexes that do not describe the
/// records they point at, statistics that do not count what is there, summary offsets that
/// do not frame their groups.
pub(super) fn compare(layout: &FileLayout, stats: Option<&parse::Statistics>) -> Vec<String> {
    let mut problems = Vec::new();
    schemas(layout, &mut problems);
    channels(layout, &mut problems);
    chunk_indexes(layout, &mut problems);
    metadata_indexes(layout, &mut problems);
    if let Some(s) = stats {
        statistics(layout, s, &mut problems);
    }
    summary_offsets(layout, &mut problems);
    problems
}

/// Repeated schemas equal to the data section's. A summary that repeats some but not all
/// leaves an indexed reader unable to decode the rest.
fn schemas(layout: &FileLayout, problems: &mut Vec<String>) {
    for s in &layout.summary_schemas {
        match layout.schemas.iter().find(|d| d.id == s.id) {
            None => problems.push(format!(
                "the summary repeats schema {} ({:?}), which the data section never defines",
                s.id, s.name
            )),
            Some(d) if d != s => {
                let what =
                    [(d.name != s.name, "name"), (d.encoding != s.encoding, "encoding"), (d.data != s.data, "data")];
                problems.push(format!(
                    "the summary's schema {} ({:?}) differs from the data section's in its {}",
                    s.id,
                    s.name,
                    differing(&what)
                ));
            }
            Some(_) => {}
        }
    }
    if !layout.summary_schemas.is_empty() {
        for d in layout.schemas.iter().filter(|d| !layout.summary_schemas.iter().any(|s| s.id == d.id)) {
            problems.push(format!("the summary lacks schema {} ({:?}) of the data section", d.id, d.name));
        }
    }
}

/// Repeated channels equal to the data section's, as [`schemas`].
fn channels(layout: &FileLayout, problems: &mut Vec<String>) {
    for c in &layout.summary_channels {
        match layout.channels.iter().find(|d| d.id == c.id) {
            None => problems.push(format!(
                "the summary repeats channel {} ({}), which the data section never declares",
                c.id, c.topic
            )),
            Some(d) if d != c => {
                let what = [
                    (d.topic != c.topic, "topic"),
                    (d.schema_id != c.schema_id, "schema"),
                    (d.message_encoding != c.message_encoding, "message encoding"),
                    (d.metadata != c.metadata, "metadata"),
                ];
                problems.push(format!(
                    "the summary's channel {} ({}) differs from the data section's in its {}",
                    c.id,
                    c.topic,
                    differing(&what)
                ));
            }
            Some(_) => {}
        }
    }
    if !layout.summary_channels.is_empty() {
        for d in layout.channels.iter().filter(|d| !layout.summary_channels.iter().any(|c| c.id == d.id)) {
            problems.push(format!("the summary lacks channel {} ({}) of the data section", d.id, d.topic));
        }
    }
}

/// The names of the parts flagged as different, joined.
fn differing(what: &[(bool, &str)]) -> String {
    what.iter().filter(|(d, _)| *d).map(|(_, n)| *n).collect::<Vec<_>>().join(", ")
}

/// One chunk index per chunk, each giving the chunk's place, size, compression, time range
/// and message indexes as they are; and each chunk's time range that of its messages.
fn chunk_indexes(layout: &FileLayout, problems: &mut Vec<String>) {
    for chunk in &layout.chunks {
        let f = &chunk.facts;
        if let Some((first, last)) = chunk.log_times {
            if (first, last) != (f.message_start_time, f.message_end_time) {
                problems.push(format!(
                    "the chunk at byte {} says its messages run from log time {} to {} ns, they run from {first} \
                     to {last}",
                    f.offset, f.message_start_time, f.message_end_time
                ));
            }
        }
    }
    if layout.chunk_indexes.is_empty() {
        return;
    }
    for ci in &layout.chunk_indexes {
        let Some(chunk) = layout.chunks.iter().find(|c| c.facts.offset == ci.chunk_start_offset) else {
            problems.push(format!("a chunk index points at byte {}, where no chunk starts", ci.chunk_start_offset));
            continue;
        };
        let f = &chunk.facts;
        let fields: [(&str, String, String); 8] = [
            ("length", ci.chunk_length.to_string(), f.length.to_string()),
            ("message start time", ci.message_start_time.to_string(), f.message_start_time.to_string()),
            ("message end time", ci.message_end_time.to_string(), f.message_end_time.to_string()),
            ("compression", format!("{:?}", ci.compression), format!("{:?}", f.compression)),
            ("compressed size", ci.compressed_size.to_string(), f.compressed_size.to_string()),
            ("uncompressed size", ci.uncompressed_size.to_string(), f.uncompressed_size.to_string()),
            ("message index offsets", offsets(&ci.message_index_offsets), offsets(&chunk.message_indexes)),
            ("message index length", ci.message_index_length.to_string(), chunk.message_index_length.to_string()),
        ];
        for (name, index, actual) in fields.iter().filter(|(_, a, b)| a != b) {
            problems.push(format!(
                "the chunk index of the chunk at byte {} gives its {name} as {index}, it is {actual}",
                f.offset
            ));
        }
    }
    for chunk in &layout.chunks {
        let n = layout.chunk_indexes.iter().filter(|ci| ci.chunk_start_offset == chunk.facts.offset).count();
        match n {
            0 => problems.push(format!(
                "the chunk at byte {} has no chunk index: an indexed reader does not see its messages",
                chunk.facts.offset
            )),
            1 => {}
            n => problems.push(format!("the chunk at byte {} has {n} chunk indexes", chunk.facts.offset)),
        }
    }
}

/// `{channel: offset, ..}`.
fn offsets(map: &BTreeMap<u16, u64>) -> String {
    let parts: Vec<String> = map.iter().map(|(c, o)| format!("{c}: {o}")).collect();
    format!("{{{}}}", parts.join(", "))
}

/// Each metadata index pointing at a metadata record of its name and length, and each
/// record indexed once (where the file indexes metadata at all).
fn metadata_indexes(layout: &FileLayout, problems: &mut Vec<String>) {
    if layout.metadata_indexes.is_empty() {
        return;
    }
    for mi in &layout.metadata_indexes {
        match layout.metadata.iter().find(|(offset, _, _)| *offset == mi.offset) {
            None => problems.push(format!(
                "the metadata index of {:?} points at byte {}, where no metadata record starts",
                mi.name, mi.offset
            )),
            Some((_, length, name)) if (length, name) != (&mi.length, &mi.name) => problems.push(format!(
                "the metadata index at byte {} gives {:?} of {} bytes, the record there is {name:?} of {length} bytes",
                mi.offset, mi.name, mi.length
            )),
            Some(_) => {}
        }
    }
    for (offset, _, name) in &layout.metadata {
        if !layout.metadata_indexes.iter().any(|mi| mi.offset == *offset) {
            problems.push(format!("the metadata record {name:?} at byte {offset} has no metadata index"));
        }
    }
}

/// The counts and the time range of the statistics that the reader's own count does not
/// cover (messages, chunks and channels' messages are compared by the doctor).
fn statistics(layout: &FileLayout, s: &parse::Statistics, problems: &mut Vec<String>) {
    let distinct = |ids: Vec<u16>| ids.into_iter().collect::<std::collections::BTreeSet<_>>().len();
    let schemas = distinct(layout.schemas.iter().map(|x| x.id).collect());
    let channels = distinct(layout.channels.iter().map(|x| x.id).collect());
    for (what, claimed, held) in [
        ("schemas", usize::from(s.schema_count), schemas),
        ("channels", s.channel_count as usize, channels),
        ("metadata records", s.metadata_count as usize, layout.metadata.len()),
    ] {
        if claimed != held {
            problems.push(format!("the statistics count {claimed} {what}, the file holds {held}"));
        }
    }
    if let Some((first, last)) = layout.log_times {
        if (first, last) != (s.message_start_time, s.message_end_time) {
            problems.push(format!(
                "the statistics say the messages run from log time {} to {} ns, they run from {first} to {last}",
                s.message_start_time, s.message_end_time
            ));
        }
    }
}

/// Each summary offset framing exactly the summary records of its opcode.
fn summary_offsets(layout: &FileLayout, problems: &mut Vec<String>) {
    for so in &layout.summary_offsets {
        let group: Vec<&(u8, u64, u64)> = layout
            .summary_records
            .iter()
            .skip_while(|(_, start, _)| *start != so.group_start)
            .take_while(|(opcode, _, _)| *opcode == so.group_opcode)
            .collect();
        let length: u64 = group.iter().map(|(_, _, len)| len).sum();
        let all = layout.summary_records.iter().filter(|(opcode, _, _)| *opcode == so.group_opcode).count();
        // An empty group (the official writer's offsets of index kinds it wrote none of):
        // no bytes, no records.
        if so.group_length == 0 && all == 0 {
            continue;
        }
        if group.is_empty() || length != so.group_length || group.len() != all {
            problems.push(format!(
                "the summary offset of opcode {:#04x} gives bytes {} to {}, which do not hold exactly its {all} \
                 records",
                so.group_opcode,
                so.group_start,
                so.group_start.saturating_add(so.group_length)
            ));
        }
    }
}
