//! The protobuf encoding of the records (`message_encoding` and schema encoding
//! `"protobuf"`), the default for new recordings.
//!
//! Each record is a flat proto2 message in package `clutch` whose fields are numbered 1, 2,
//! ... in record order (the field tables of `schema.rs`), so the messages, their
//! `FileDescriptorSet` schemas and the decoders all come from one list. Every field is
//! written in every message (proto2 keeps presence, so `-0.0` and NaN survive); only
//! `p_a_meas` is left out when it was not measured.
//!
//! Types: the measurements and every `t` are `double`, so a replay sees exactly the inputs
//! of the live run. The truth and the estimates (other than `t`) are `float`: a relative
//! precision of 6e-8 (0.012 Pa at 2 bar, 0.5 nm at 9 mm), five orders below any sensor or
//! estimation error, for half the bytes. `adapting` is a `bool` and `status` the enum
//! `clutch.Status`, whose values are the labels of `clutch_observer::Status::LABELS` with
//! their index as number.
//!
//! The reader does not assume this numbering: it maps the fields of the file's own
//! descriptor to ours by name (a `double` or `float` for a number, a `bool`, and an enum
//! whose value names are our labels or a `string` for `status`), so a third-party writer
//! with its own field numbers reads as well as ours. In a proto3 schema a field without
//! `optional` has implicit presence: a proto3 writer leaves it out when it is 0 (the duty of
//! a closed valve, most samples), and the reader takes it as 0, as protobuf does (so a
//! proto3 writer that may not have measured `p_a_meas` declares it `optional`). In proto2,
//! and for proto3 `optional` fields, a field left out is not set, and a message without one
//! the reader needs does not decode.

use clutch_observer::Status;
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto, FileDescriptorProto,
    FileDescriptorSet,
};

/// The protobuf package of the records.
const PACKAGE: &str = "clutch";

/// Name of the status enum inside [`PACKAGE`].
const STATUS_ENUM: &str = "Status";

/// Upper bound on the fields of one record.
pub(crate) const MAX_FIELDS: usize = 32;

/// How a field of ours is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A number written as `double`.
    Double,
    /// A number written as `float`.
    Float,
    /// A `bool`.
    Bool,
    /// An observer status: the enum `clutch.Status`.
    Status,
}

/// One field of a record, numbered by its place in the record's list (from 1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ProtoField {
    pub(crate) name: &'static str,
    pub(crate) kind: Kind,
    /// A message without it does not decode.
    pub(crate) required: bool,
}

/// A record with a protobuf form, generated from its field table in `schema.rs`.
pub(crate) trait ProtoRecord: Sized {
    /// Message name inside package `clutch`.
    const MESSAGE: &'static str;
    /// The fields in record order: field `i` has number `i + 1`.
    const PROTO_FIELDS: &'static [ProtoField];
    /// Appends the message.
    fn encode_proto(&self, out: &mut Vec<u8>) -> Result<(), String>;
    /// The record from decoded values (indexed like [`PROTO_FIELDS`](Self::PROTO_FIELDS)).
    fn from_slots(slots: &Slots) -> Result<Self, String>;
}

/// The values of one decoded message, by the index of our field: numbers as `f64`, `bool`
/// as 0 or 1, a status as its index in `Status::LABELS`.
#[derive(Debug, Clone)]
pub(crate) struct Slots {
    values: [f64; MAX_FIELDS],
    present: u64,
}

impl Slots {
    fn new() -> Self {
        Self { values: [f64::NAN; MAX_FIELDS], present: 0 }
    }

    fn set(&mut self, i: usize, x: f64) {
        if let Some(v) = self.values.get_mut(i) {
            *v = x;
            self.present |= 1 << i;
        }
    }

    /// Field `i`, `None` if the message did not carry it.
    pub(crate) fn get(&self, i: usize) -> Option<f64> {
        (self.present & (1 << i) != 0).then(|| self.values.get(i).copied()).flatten()
    }

    /// Field `i` of `fields`, or an error naming it.
    pub(crate) fn required(&self, fields: &[ProtoField], i: usize) -> Result<f64, String> {
        self.get(i).ok_or_else(|| format!("field {} is missing", fields.get(i).map_or("?", |f| f.name)))
    }

    /// The status label of field `i`.
    pub(crate) fn status(&self, fields: &[ProtoField], i: usize) -> Result<String, String> {
        let x = self.required(fields, i)?;
        Status::LABELS.get(x as usize).map(|l| (*l).to_owned()).ok_or_else(|| format!("status value {x} is unknown"))
    }
}

// ----- writing -----

const WIRE_VARINT: u32 = 0;
const WIRE_FIXED64: u32 = 1;
const WIRE_LEN: u32 = 2;
const WIRE_FIXED32: u32 = 5;

fn put_varint(out: &mut Vec<u8>, mut x: u64) {
    while x >= 0x80 {
        out.push((x as u8) | 0x80);
        x >>= 7;
    }
    out.push(x as u8);
}

fn put_key(out: &mut Vec<u8>, number: u32, wire: u32) {
    put_varint(out, u64::from(number << 3 | wire));
}

/// Appends field `number` as a `double`.
pub(crate) fn put_double(out: &mut Vec<u8>, number: u32, x: f64) {
    put_key(out, number, WIRE_FIXED64);
    out.extend_from_slice(&x.to_le_bytes());
}

/// Appends field `number` as a `float` (rounded to nearest; NaN and infinities kept).
pub(crate) fn put_float(out: &mut Vec<u8>, number: u32, x: f64) {
    put_key(out, number, WIRE_FIXED32);
    out.extend_from_slice(&(x as f32).to_le_bytes());
}

/// Appends field `number` as a `bool`.
pub(crate) fn put_bool(out: &mut Vec<u8>, number: u32, b: bool) {
    put_key(out, number, WIRE_VARINT);
    out.push(u8::from(b));
}

/// Appends field `number` as the `clutch.Status` value of `label`.
pub(crate) fn put_status(out: &mut Vec<u8>, number: u32, label: &str) -> Result<(), String> {
    let i = Status::LABELS
        .iter()
        .position(|l| *l == label)
        .ok_or_else(|| format!("status {label:?} is not one of {}", Status::LABELS.join(", ")))?;
    put_key(out, number, WIRE_VARINT);
    put_varint(out, i as u64);
    Ok(())
}

/// The `FileDescriptorSet` of record `R`, as stored in its MCAP schema record.
pub(crate) fn descriptor_set<R: ProtoRecord>() -> Vec<u8> {
    let field = R::PROTO_FIELDS
        .iter()
        .zip(1..)
        .map(|(f, number)| {
            let (ty, type_name) = match f.kind {
                Kind::Double => (Type::Double, None),
                Kind::Float => (Type::Float, None),
                Kind::Bool => (Type::Bool, None),
                Kind::Status => (Type::Enum, Some(format!(".{PACKAGE}.{STATUS_ENUM}"))),
            };
            FieldDescriptorProto {
                name: Some(f.name.to_owned()),
                number: Some(number),
                label: Some(Label::Optional as i32),
                r#type: Some(ty as i32),
                type_name,
                ..FieldDescriptorProto::default()
            }
        })
        .collect();
    let uses_status = R::PROTO_FIELDS.iter().any(|f| f.kind == Kind::Status);
    let enum_type = if uses_status {
        vec![EnumDescriptorProto {
            name: Some(STATUS_ENUM.to_owned()),
            value: Status::LABELS
                .iter()
                .zip(0..)
                .map(|(l, number)| EnumValueDescriptorProto {
                    name: Some((*l).to_owned()),
                    number: Some(number),
                    ..EnumValueDescriptorProto::default()
                })
                .collect(),
            ..EnumDescriptorProto::default()
        }]
    } else {
        Vec::new()
    };
    let file = FileDescriptorProto {
        name: Some(format!("{PACKAGE}/{}.proto", R::MESSAGE.to_lowercase())),
        package: Some(PACKAGE.to_owned()),
        message_type: vec![DescriptorProto { name: Some(R::MESSAGE.to_owned()), field, ..DescriptorProto::default() }],
        enum_type,
        syntax: Some("proto2".to_owned()),
        ..FileDescriptorProto::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// The `.proto` source of record `R` (for the documentation; the files carry
/// [`descriptor_set`]; a test checks that `docs/recording.md` shows it).
#[cfg(test)]
pub(crate) fn proto_source<R: ProtoRecord>() -> String {
    let mut s = format!("syntax = \"proto2\";\npackage {PACKAGE};\n\nmessage {} {{\n", R::MESSAGE);
    for (f, number) in R::PROTO_FIELDS.iter().zip(1..) {
        let ty = match f.kind {
            Kind::Double => "double",
            Kind::Float => "float",
            Kind::Bool => "bool",
            Kind::Status => STATUS_ENUM,
        };
        s.push_str(&format!("  optional {ty} {} = {number};\n", f.name));
    }
    s.push_str("}\n");
    if R::PROTO_FIELDS.iter().any(|f| f.kind == Kind::Status) {
        s.push_str(&format!("\nenum {STATUS_ENUM} {{\n"));
        for (i, l) in Status::LABELS.iter().enumerate() {
            s.push_str(&format!("  {l} = {i};\n"));
        }
        s.push_str("}\n");
    }
    s
}

// ----- reading -----

/// How one field of the file is read into our slots.
#[derive(Debug, Clone)]
enum Read {
    Double(usize),
    Float(usize),
    Bool(usize),
    /// An enum: the file's value number → index in `Status::LABELS`.
    Enum(usize, Vec<(i32, usize)>),
    /// A status written as its label.
    Text(usize),
}

/// The file's field numbers mapped to our fields, built from the channel's schema.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    /// `(number, how)`, sorted by number.
    fields: Vec<(u32, Read)>,
    /// `direct[n]` is the index into `fields` of number `n`, for small numbers.
    direct: Vec<Option<usize>>,
    /// What a message holds before its fields are read: the defaults of the fields a proto3
    /// writer leaves out when they are 0, nothing else.
    template: Slots,
}

/// A message descriptor by its full name (`package.Name`, nested names with dots), with the
/// file that defines it.
fn find_message<'a>(
    set: &'a FileDescriptorSet,
    full_name: &str,
) -> Option<(&'a DescriptorProto, &'a FileDescriptorProto)> {
    fn search<'a>(scope: &str, messages: &'a [DescriptorProto], want: &str) -> Option<(&'a DescriptorProto, String)> {
        for m in messages {
            let name = if scope.is_empty() { m.name().to_owned() } else { format!("{scope}.{}", m.name()) };
            if name == want {
                return Some((m, name));
            }
            if let Some(found) = search(&name, &m.nested_type, want) {
                return Some(found);
            }
        }
        None
    }
    let want = full_name.trim_start_matches('.');
    set.file.iter().find_map(|f| search(f.package(), &f.message_type, want).map(|(m, _)| (m, f)))
}

/// Whether `field` of a message in `file` has implicit presence: proto3 without `optional`
/// and outside a `oneof`, so that a writer leaves it out when it equals its default (0,
/// false, the enum's value 0, ""). proto2 and proto3 `optional` fields have explicit
/// presence: left out means not set.
fn implicit_presence(file: &FileDescriptorProto, field: &FieldDescriptorProto) -> bool {
    file.syntax() == "proto3" && !field.proto3_optional() && field.oneof_index.is_none()
}

/// An enum descriptor by its full type name (`.package.Name`).
fn find_enum<'a>(set: &'a FileDescriptorSet, type_name: &str) -> Option<&'a EnumDescriptorProto> {
    fn search<'a>(scope: &str, messages: &'a [DescriptorProto], want: &str) -> Option<&'a EnumDescriptorProto> {
        for m in messages {
            let name = if scope.is_empty() { m.name().to_owned() } else { format!("{scope}.{}", m.name()) };
            if let Some(e) = m.enum_type.iter().find(|e| format!("{name}.{}", e.name()) == want) {
                return Some(e);
            }
            if let Some(e) = search(&name, &m.nested_type, want) {
                return Some(e);
            }
        }
        None
    }
    let want = type_name.trim_start_matches('.');
    set.file.iter().find_map(|f| {
        let prefix = if f.package().is_empty() { String::new() } else { format!("{}.", f.package()) };
        f.enum_type
            .iter()
            .find(|e| format!("{prefix}{}", e.name()) == want)
            .or_else(|| search(f.package(), &f.message_type, want))
    })
}

fn type_label(t: Option<Type>) -> &'static str {
    match t {
        Some(Type::Double) => "double",
        Some(Type::Float) => "float",
        Some(Type::Bool) => "bool",
        Some(Type::Enum) => "enum",
        Some(Type::String) => "string",
        Some(_) => "a type the reader does not take",
        None => "no type",
    }
}

impl Layout {
    /// The layout of message `schema_name` in the `FileDescriptorSet` `data` for our
    /// `fields`, or what is wrong with it (one phrase each).
    pub(crate) fn new(schema_name: &str, data: &[u8], fields: &[ProtoField]) -> Result<Self, Vec<String>> {
        let set =
            FileDescriptorSet::decode(data).map_err(|e| vec![format!("is not a protobuf FileDescriptorSet ({e})")])?;
        let (message, file) = find_message(&set, schema_name)
            .ok_or_else(|| vec![format!("does not define the message {schema_name:?} it is named for")])?;
        let mut problems = Vec::new();
        let mut missing = Vec::new();
        let mut out: Vec<(u32, Read)> = Vec::new();
        // The values of the fields a message leaves out when they are 0 (proto3).
        let mut template = Slots::new();
        for (i, ours) in fields.iter().enumerate() {
            let Some(theirs) = message.field.iter().find(|f| f.name() == ours.name) else {
                if ours.required {
                    missing.push(ours.name);
                }
                continue;
            };
            if theirs.label() == Label::Repeated {
                problems.push(format!("makes field {} repeated, the reader needs one value", ours.name));
                continue;
            }
            let ty = Type::try_from(theirs.r#type.unwrap_or(0)).ok();
            let read = match (ours.kind, ty) {
                (Kind::Double | Kind::Float, Some(Type::Double)) => Some(Read::Double(i)),
                (Kind::Double | Kind::Float, Some(Type::Float)) => Some(Read::Float(i)),
                (Kind::Bool, Some(Type::Bool)) => Some(Read::Bool(i)),
                (Kind::Status, Some(Type::String)) => Some(Read::Text(i)),
                (Kind::Status, Some(Type::Enum)) => match find_enum(&set, theirs.type_name()) {
                    Some(e) => {
                        let map = e
                            .value
                            .iter()
                            .filter_map(|v| {
                                let label = Status::LABELS.iter().position(|l| l.eq_ignore_ascii_case(v.name()))?;
                                Some((v.number(), label))
                            })
                            .collect();
                        Some(Read::Enum(i, map))
                    }
                    None => {
                        problems.push(format!(
                            "refers to enum {:?} for {}, which it does not define",
                            theirs.type_name(),
                            ours.name
                        ));
                        None
                    }
                },
                _ => {
                    let want = match ours.kind {
                        Kind::Double | Kind::Float => "double or float",
                        Kind::Bool => "bool",
                        Kind::Status => "an enum of the status labels or a string",
                    };
                    problems.push(format!(
                        "gives field {} the type {}, the reader needs {want}",
                        ours.name,
                        type_label(ty)
                    ));
                    None
                }
            };
            if let (Some(read), true) = (&read, implicit_presence(file, theirs)) {
                let default = match read {
                    Read::Double(i) | Read::Float(i) | Read::Bool(i) => Some((*i, 0.0)),
                    // The label of the enum's value 0, if it is one of ours.
                    Read::Enum(i, map) => map.iter().find(|(n, _)| *n == 0).map(|(_, l)| (*i, *l as f64)),
                    // "" is not a status label: a missing status stays missing.
                    Read::Text(_) => None,
                };
                if let Some((i, x)) = default {
                    template.set(i, x);
                }
            }
            if let Some(read) = read {
                let number = u32::try_from(theirs.number()).unwrap_or(0);
                if number == 0 || out.iter().any(|(n, _)| *n == number) {
                    problems.push(format!(
                        "gives field {} the number {}, which is invalid or used twice",
                        ours.name,
                        theirs.number()
                    ));
                } else {
                    out.push((number, read));
                }
            }
        }
        if !missing.is_empty() {
            problems.insert(0, format!("lacks the fields {} that the reader needs", missing.join(", ")));
        }
        if !problems.is_empty() {
            return Err(problems);
        }
        out.sort_by_key(|(n, _)| *n);
        let mut direct = vec![None; out.last().map_or(0, |(n, _)| (*n as usize + 1).min(256))];
        for (k, (n, _)) in out.iter().enumerate() {
            if let Some(d) = direct.get_mut(*n as usize) {
                *d = Some(k);
            }
        }
        Ok(Self { fields: out, direct, template })
    }

    fn lookup(&self, number: u32) -> Option<&Read> {
        let k = match self.direct.get(number as usize) {
            Some(k) => *k,
            None => self.fields.binary_search_by_key(&number, |(n, _)| *n).ok(),
        }?;
        self.fields.get(k).map(|(_, r)| r)
    }

    /// Decodes one message into slots; unknown fields are skipped, and a proto3 field with
    /// implicit presence that the message leaves out is its default.
    pub(crate) fn decode(&self, mut bytes: &[u8]) -> Result<Slots, String> {
        let mut slots = self.template.clone();
        while !bytes.is_empty() {
            let key = varint(&mut bytes)?;
            let number = u32::try_from(key >> 3).map_err(|_| format!("field key {key} is out of range"))?;
            let wire = (key & 7) as u32;
            let read = self.lookup(number);
            let wrong = |want: &str| format!("field {number} has wire type {wire}, its schema type needs {want}");
            match (read, wire) {
                (Some(Read::Double(i)), WIRE_FIXED64) => slots.set(*i, f64::from_le_bytes(take(&mut bytes)?)),
                (Some(Read::Float(i)), WIRE_FIXED32) => slots.set(*i, f64::from(f32::from_le_bytes(take(&mut bytes)?))),
                (Some(Read::Bool(i)), WIRE_VARINT) => slots.set(*i, if varint(&mut bytes)? != 0 { 1.0 } else { 0.0 }),
                (Some(Read::Enum(i, map)), WIRE_VARINT) => {
                    // Enum values are int32, sign-extended to 64 bits on the wire.
                    let v = varint(&mut bytes)? as i64 as i32;
                    let label = map.iter().find(|(n, _)| *n == v).map(|(_, l)| *l).ok_or_else(|| {
                        format!(
                            "field {number}: status value {v} is not one of the labels {}",
                            Status::LABELS.join(", ")
                        )
                    })?;
                    slots.set(*i, label as f64);
                }
                (Some(Read::Text(i)), WIRE_LEN) => {
                    let text = length_delimited(&mut bytes)?;
                    let label = Status::LABELS.iter().position(|l| l.as_bytes() == text).ok_or_else(|| {
                        format!(
                            "field {number}: status {:?} is not one of {}",
                            String::from_utf8_lossy(text),
                            Status::LABELS.join(", ")
                        )
                    })?;
                    slots.set(*i, label as f64);
                }
                (Some(Read::Double(_)), _) => return Err(wrong("fixed64")),
                (Some(Read::Float(_)), _) => return Err(wrong("fixed32")),
                (Some(Read::Bool(_) | Read::Enum(..)), _) => return Err(wrong("varint")),
                (Some(Read::Text(_)), _) => return Err(wrong("length-delimited")),
                (None, _) => skip(&mut bytes, wire, number)?,
            }
        }
        Ok(slots)
    }
}

fn varint(bytes: &mut &[u8]) -> Result<u64, String> {
    let mut x = 0u64;
    for shift in (0..64).step_by(7) {
        let (&b, rest) = bytes.split_first().ok_or("the message ends inside a varint")?;
        *bytes = rest;
        x |= u64::from(b & 0x7f) << shift;
        if b < 0x80 {
            return Ok(x);
        }
    }
    Err("a varint is longer than 10 bytes".to_owned())
}

fn take<const N: usize>(bytes: &mut &[u8]) -> Result<[u8; N], String> {
    let (head, rest) = bytes.split_first_chunk::<N>().ok_or("the message ends inside a field")?;
    *bytes = rest;
    Ok(*head)
}

fn length_delimited<'a>(bytes: &mut &'a [u8]) -> Result<&'a [u8], String> {
    let n = varint(bytes)?;
    let n = usize::try_from(n).ok().filter(|&n| n <= bytes.len()).ok_or("a field is longer than the message")?;
    let (head, rest) = bytes.split_at(n);
    *bytes = rest;
    Ok(head)
}

fn skip(bytes: &mut &[u8], wire: u32, number: u32) -> Result<(), String> {
    match wire {
        WIRE_VARINT => varint(bytes).map(|_| ()),
        WIRE_FIXED64 => take::<8>(bytes).map(|_| ()),
        WIRE_LEN => length_delimited(bytes).map(|_| ()),
        WIRE_FIXED32 => take::<4>(bytes).map(|_| ()),
        _ => Err(format!(
            "field {number} has wire type {wire}, which the reader does not take (groups are not supported)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_round_trip_and_reject_overlong_input() {
        for x in [0u64, 1, 127, 128, 300, u64::from(u32::MAX), u64::MAX] {
            let mut out = Vec::new();
            put_varint(&mut out, x);
            let mut b = &out[..];
            assert_eq!(varint(&mut b).unwrap(), x);
            assert!(b.is_empty());
        }
        assert!(varint(&mut &[0x80u8; 11][..]).is_err());
        assert!(varint(&mut &[0x80u8][..]).is_err());
        // Known bytes: field 1 fixed64 key is 0x09, field 2 fixed32 0x15, field 16 varint 0x80 0x01.
        let mut out = Vec::new();
        put_double(&mut out, 1, 1.0);
        put_float(&mut out, 2, 1.0);
        put_bool(&mut out, 16, true);
        assert_eq!(out, [0x09, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f, 0x15, 0, 0, 0x80, 0x3f, 0x80, 0x01, 0x01]);
    }
}
