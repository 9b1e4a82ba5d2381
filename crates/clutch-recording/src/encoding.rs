//! [`Encoding`]: how the messages of a new recording are encoded, and the MCAP encoding
//! names of each.

use crate::format::{JSON_MESSAGE_ENCODING, JSON_SCHEMA_ENCODING, PROTOBUF_ENCODING};

/// How the messages of a new recording are encoded. Readers take both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    /// Protobuf (proto2) messages described by a `FileDescriptorSet`: about half the bytes
    /// of JSON in the file and several times faster to write and read; the measurements and
    /// every `t` are `double`, the truth and the estimates `float` (see `docs/recording.md`).
    #[default]
    Protobuf,
    /// JSON objects described by JSON Schemas: every number as an `f64`, readable as text.
    Json,
}

impl Encoding {
    /// The names [`parse`](Self::parse) takes, in declaration order.
    pub const NAMES: [&'static str; 2] = ["protobuf", "json"];

    /// The name of the encoding ("protobuf" or "json").
    pub fn name(self) -> &'static str {
        match self {
            Self::Protobuf => "protobuf",
            Self::Json => "json",
        }
    }

    /// The encoding of a name in [`NAMES`](Self::NAMES).
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "protobuf" => Some(Self::Protobuf),
            "json" => Some(Self::Json),
            _ => None,
        }
    }

    /// The MCAP message encoding of its channels.
    pub fn message_encoding(self) -> &'static str {
        match self {
            Self::Protobuf => PROTOBUF_ENCODING,
            Self::Json => JSON_MESSAGE_ENCODING,
        }
    }

    /// The MCAP schema encoding of its schemas.
    pub fn schema_encoding(self) -> &'static str {
        match self {
            Self::Protobuf => PROTOBUF_ENCODING,
            Self::Json => JSON_SCHEMA_ENCODING,
        }
    }

    /// The encoding whose MCAP message encoding is `message_encoding`.
    pub fn of_message_encoding(message_encoding: &str) -> Option<Self> {
        [Self::Protobuf, Self::Json].into_iter().find(|e| e.message_encoding() == message_encoding)
    }
}

impl std::fmt::Display for Encoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Encoding {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::parse(s).ok_or_else(|| format!("unknown encoding {s:?} (expected one of {})", Self::NAMES.join(", ")))
    }
}
