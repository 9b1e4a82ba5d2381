//! JSON read strictly, for the configuration files: a key given twice in one object is an
//! error (serde_json keeps the last one), and a struct is read only from an object (serde's
//! derived structs also take an array of their fields in order, so `[..]` would pass for a
//! configuration). Unknown keys are refused by the types themselves
//! (`deny_unknown_fields`).
//!
//! [`from_str`] reads a whole file; [`from_value`] a part of one already parsed by [`parse`].

use serde::de::value::{MapDeserializer, SeqDeserializer, StrDeserializer};
use serde::de::{self, DeserializeOwned, DeserializeSeed, Deserializer, IntoDeserializer, Unexpected, Visitor};
use serde::Deserialize;
use serde_json::{Map, Number, Value};

/// `text` as a JSON value; a key given twice in one object is an error naming it, with its
/// line and column.
///
/// # Errors
/// Text that is not JSON, or a repeated key.
pub(crate) fn parse(text: &str) -> Result<Value, String> {
    let mut de = serde_json::Deserializer::from_str(text);
    let Unique(value) = Unique::deserialize(&mut de).map_err(|e| e.to_string())?;
    de.end().map_err(|e| e.to_string())?;
    Ok(value)
}

/// `text` as a `T`: [`parse`], then read by serde_json (whose errors give the line and
/// column), then by [`from_value`] (which refuses an array where a struct is expected).
///
/// # Errors
/// As [`parse`] and [`from_value`], or a value serde_json does not take as a `T`.
pub(crate) fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, String> {
    let value = parse(text)?;
    serde_json::from_str::<T>(text).map_err(|e| e.to_string())?;
    from_value(&value).map_err(|e| e.to_string())
}

/// `value` as a `T`, every struct in it from an object.
///
/// # Errors
/// A value that is not a `T`: an unknown key (for types that deny them), an array where a
/// struct is expected, a wrong type.
pub(crate) fn from_value<T: DeserializeOwned>(value: &Value) -> Result<T, serde_json::Error> {
    T::deserialize(Strict(value))
}

/// A JSON value built by a visitor that refuses repeated keys.
struct Unique(Value);

impl<'de> Deserialize<'de> for Unique {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(UniqueVisitor)
    }
}

struct UniqueVisitor;

impl<'de> Visitor<'de> for UniqueVisitor {
    type Value = Unique;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, b: bool) -> Result<Unique, E> {
        Ok(Unique(Value::Bool(b)))
    }

    fn visit_i64<E>(self, n: i64) -> Result<Unique, E> {
        Ok(Unique(Value::Number(n.into())))
    }

    fn visit_u64<E>(self, n: u64) -> Result<Unique, E> {
        Ok(Unique(Value::Number(n.into())))
    }

    fn visit_f64<E>(self, x: f64) -> Result<Unique, E> {
        // JSON text has no NaN or infinity, so every number parsed is finite.
        Ok(Unique(Number::from_f64(x).map_or(Value::Null, Value::Number)))
    }

    fn visit_str<E>(self, s: &str) -> Result<Unique, E> {
        Ok(Unique(Value::String(s.to_owned())))
    }

    fn visit_string<E>(self, s: String) -> Result<Unique, E> {
        Ok(Unique(Value::String(s)))
    }

    fn visit_unit<E>(self) -> Result<Unique, E> {
        Ok(Unique(Value::Null))
    }

    fn visit_none<E>(self) -> Result<Unique, E> {
        Ok(Unique(Value::Null))
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Unique, D::Error> {
        Unique::deserialize(d)
    }

    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Unique, A::Error> {
        let mut items = Vec::new();
        while let Some(Unique(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Unique(Value::Array(items)))
    }

    fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<Unique, A::Error> {
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(de::Error::custom(format!("key `{key}` is given twice in one object")));
            }
            let Unique(v) = map.next_value()?;
            out.insert(key, v);
        }
        Ok(Unique(Value::Object(out)))
    }
}

/// A parsed JSON value read as serde_json reads one, except that a struct must be an object.
#[derive(Debug, Clone, Copy)]
struct Strict<'a>(&'a Value);

/// What a value is, for an error message.
fn unexpected(v: &Value) -> Unexpected<'_> {
    match v {
        Value::Null => Unexpected::Unit,
        Value::Bool(b) => Unexpected::Bool(*b),
        Value::Number(n) => Unexpected::Float(n.as_f64().unwrap_or_default()),
        Value::String(s) => Unexpected::Str(s),
        Value::Array(_) => Unexpected::Seq,
        Value::Object(_) => Unexpected::Map,
    }
}

impl<'de> IntoDeserializer<'de, serde_json::Error> for Strict<'_> {
    type Deserializer = Self;

    fn into_deserializer(self) -> Self {
        self
    }
}

impl<'de> Deserializer<'de> for Strict<'_> {
    type Error = serde_json::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_unit(),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
                (Some(u), _, _) => visitor.visit_u64(u),
                (None, Some(i), _) => visitor.visit_i64(i),
                (None, None, x) => visitor.visit_f64(x.unwrap_or(f64::NAN)),
            },
            Value::String(s) => visitor.visit_str(s),
            Value::Array(items) => {
                // `end` refuses elements the visitor left (an array of three for a pair).
                let mut seq = SeqDeserializer::new(items.iter().map(Strict));
                let v = visitor.visit_seq(&mut seq)?;
                seq.end()?;
                Ok(v)
            }
            Value::Object(m) => {
                let mut map = MapDeserializer::new(m.iter().map(|(k, v)| (k.as_str(), Strict(v))));
                let v = visitor.visit_map(&mut map)?;
                map.end()?;
                Ok(v)
            }
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_none(),
            _ => visitor.visit_some(self),
        }
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Array(_) => Err(de::Error::invalid_type(Unexpected::Seq, &visitor)),
            _ => self.deserialize_any(visitor),
        }
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::String(s) => visitor.visit_enum(StrDeserializer::<serde_json::Error>::new(s)),
            Value::Object(m) => {
                let mut entries = m.iter();
                match (entries.next(), entries.next()) {
                    (Some((variant, value)), None) => visitor.visit_enum(Variant { variant, value }),
                    _ => {
                        let keys: Vec<String> = m.keys().map(|k| format!("`{k}`")).collect();
                        Err(de::Error::custom(format!(
                            "{name} takes one variant as an object of one key, not the keys {}",
                            if keys.is_empty() { "(none)".to_owned() } else { keys.join(", ") }
                        )))
                    }
                }
            }
            other => Err(de::Error::invalid_type(unexpected(other), &visitor)),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        visitor.visit_newtype_struct(self)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf unit
        unit_struct seq tuple tuple_struct map identifier ignored_any
    }
}

/// An enum variant given as `{"Variant": value}`.
struct Variant<'a> {
    variant: &'a str,
    value: &'a Value,
}

impl<'de, 'a> de::EnumAccess<'de> for Variant<'a> {
    type Error = serde_json::Error;
    type Variant = Strict<'a>;

    fn variant_seed<S: DeserializeSeed<'de>>(self, seed: S) -> Result<(S::Value, Strict<'a>), Self::Error> {
        let v = seed.deserialize(StrDeserializer::<serde_json::Error>::new(self.variant))?;
        Ok((v, Strict(self.value)))
    }
}

impl<'de> de::VariantAccess<'de> for Strict<'_> {
    type Error = serde_json::Error;

    fn unit_variant(self) -> Result<(), Self::Error> {
        match self.0 {
            Value::Null => Ok(()),
            other => Err(de::Error::invalid_type(unexpected(other), &"a variant without data")),
        }
    }

    fn newtype_variant_seed<S: DeserializeSeed<'de>>(self, seed: S) -> Result<S::Value, Self::Error> {
        seed.deserialize(self)
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value, Self::Error> {
        self.deserialize_seq(visitor)
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        self.deserialize_struct("", fields, visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Pair {
        a: f64,
        b: [u16; 2],
        c: Option<Shape>,
    }

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    enum Shape {
        Dot,
        Box { side: f64 },
    }

    #[test]
    fn objects_read_as_serde_json_reads_them() {
        let p: Pair = from_str(r#"{"a": 1, "b": [2, 3], "c": {"Box": {"side": -0.5}}}"#).unwrap();
        assert_eq!(p, Pair { a: 1.0, b: [2, 3], c: Some(Shape::Box { side: -0.5 }) });
        let p: Pair = from_str(r#"{"a": 1e-3, "b": [0, 65535], "c": "Dot"}"#).unwrap();
        assert_eq!(p, Pair { a: 1e-3, b: [0, 65535], c: Some(Shape::Dot) });
        let p: Pair = from_str(r#"{"a": 0.1, "b": [0, 1], "c": null}"#).unwrap();
        assert_eq!(p.c, None);
        // The number is the one serde_json parses, bit for bit.
        let direct: Pair = serde_json::from_str(r#"{"a": 0.30000000000000004, "b": [0, 1], "c": null}"#).unwrap();
        let strict: Pair = from_str(r#"{"a": 0.30000000000000004, "b": [0, 1], "c": null}"#).unwrap();
        assert_eq!(direct.a.to_bits(), strict.a.to_bits());
    }

    #[test]
    fn repeated_keys_arrays_for_structs_and_extra_elements_are_refused() {
        for (text, needle) in [
            (r#"{"a": 1, "b": [2, 3], "a": 2, "c": null}"#, "key `a` is given twice in one object at line 1"),
            (r#"{"a": 1, "b": [2, 3], "c": {"Box": {"side": 1, "side": 2}}}"#, "key `side` is given twice"),
            (r#"[1, [2, 3], null]"#, "invalid type: sequence, expected struct Pair"),
            (r#"{"a": 1, "b": [2, 3], "c": {"Box": [1]}}"#, "invalid type: sequence"),
            // serde_json's own reading stops first (at the second variant), with the place.
            (r#"{"a": 1, "b": [2, 3], "c": {"Box": {"side": 1}, "Dot": null}}"#, "at line 1 column 46"),
            (r#"{"a": 1, "b": [2, 3], "c": {"Box": {"side": 1, "sides": 2}}}"#, "unknown field `sides`"),
            (r#"{"a": 1, "b": [2, 3], "c": null, "d": 0}"#, "unknown field `d`"),
        ] {
            let e = from_str::<Pair>(text).unwrap_err();
            assert!(e.contains(needle), "{text}: {e}");
        }
        // A part of a file read by itself: two variants named.
        let v = parse(r#"{"a": 1, "b": [2, 3], "c": {"Box": {"side": 1}, "Dot": null}}"#).unwrap();
        let e = from_value::<Pair>(&v).unwrap_err().to_string();
        assert!(e.contains("not the keys `Box`, `Dot`"), "{e}");
        // An element the visitor leaves is refused (serde_json says "trailing characters").
        let v = parse(r#"{"a": 1, "b": [2, 3, 4], "c": null}"#).unwrap();
        let e = from_value::<Pair>(&v).unwrap_err().to_string();
        assert!(e.contains("invalid length 3, expected 2 elements"), "{e}");
        // The array form passes serde_json itself: the strict reading is what refuses it.
        assert!(serde_json::from_str::<Pair>(r#"[1, [2, 3], null]"#).is_ok());
    }
}
