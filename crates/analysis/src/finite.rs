//! Finds the non-finite numbers (NaN, infinities) in anything serialisable, by path.
//!
//! JSON has no NaN or infinity: `serde_json` writes them as `null`, indistinguishable from an
//! absent value. The report types hold an `Option` wherever a number can be unknown (and a note
//! says why), so a non-finite `f64` in a report is a defect; [`non_finite_fields`] finds every
//! one of them, and [`crate::analysis::analyse`] lists them in the report
//! (`non_finite_fields`) so that the output never holds such a `null` without saying so.

use serde::ser::{self, Serialize};

/// The paths (e.g. `groups[0].haff.zeta_star`) of every non-finite `f32`/`f64` in `value`.
pub fn non_finite_fields<T: Serialize + ?Sized>(value: &T) -> Vec<String> {
    let mut finder = Finder::default();
    // The finder itself never fails; an error can only come from a `Serialize` impl.
    if let Err(e) = value.serialize(&mut finder) {
        finder.found.push(format!("(not inspected: {e})"));
    }
    finder.found
}

#[derive(Default)]
struct Finder {
    path: Vec<String>,
    found: Vec<String>,
}

impl Finder {
    fn here(&self) -> String {
        let mut s = String::new();
        for p in &self.path {
            if p.starts_with('[') || s.is_empty() {
                s.push_str(p);
            } else {
                s.push('.');
                s.push_str(p);
            }
        }
        if s.is_empty() {
            "(root)".into()
        } else {
            s
        }
    }

    fn within<T: Serialize + ?Sized>(&mut self, key: String, value: &T) -> Result<(), FindError> {
        self.path.push(key);
        let r = value.serialize(&mut *self);
        self.path.pop();
        r
    }
}

/// Never produced by the finder; required by serde.
#[derive(Debug)]
struct FindError(String);

impl std::fmt::Display for FindError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for FindError {}

impl ser::Error for FindError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        FindError(msg.to_string())
    }
}

/// Sequences and maps count their elements for the path.
struct Compound<'a> {
    finder: &'a mut Finder,
    index: usize,
    key: Option<String>,
}

impl<'a> ser::Serializer for &'a mut Finder {
    type Ok = ();
    type Error = FindError;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    fn serialize_bool(self, _: bool) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_i8(self, _: i8) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_i16(self, _: i16) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_i32(self, _: i32) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_i64(self, _: i64) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_u8(self, _: u8) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_u16(self, _: u16) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_u32(self, _: u32) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_u64(self, _: u64) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> Result<(), FindError> {
        self.serialize_f64(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Result<(), FindError> {
        if !v.is_finite() {
            let at = self.here();
            self.found.push(at);
        }
        Ok(())
    }
    fn serialize_char(self, _: char) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_str(self, _: &str) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_none(self) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), FindError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<(), FindError> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<(), FindError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), FindError> {
        self.within(variant.to_string(), value)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, FindError> {
        Ok(Compound {
            finder: self,
            index: 0,
            key: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Compound<'a>, FindError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        len: usize,
    ) -> Result<Compound<'a>, FindError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        len: usize,
    ) -> Result<Compound<'a>, FindError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_map(self, len: Option<usize>) -> Result<Compound<'a>, FindError> {
        self.serialize_seq(len)
    }
    fn serialize_struct(self, _: &'static str, len: usize) -> Result<Compound<'a>, FindError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        len: usize,
    ) -> Result<Compound<'a>, FindError> {
        self.serialize_seq(Some(len))
    }
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FindError> {
        let key = format!("[{}]", self.index);
        self.index += 1;
        self.finder.within(key, value)
    }

    fn field<T: Serialize + ?Sized>(&mut self, key: &str, value: &T) -> Result<(), FindError> {
        self.finder.within(key.to_string(), value)
    }
}

impl ser::SerializeSeq for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FindError> {
        self.element(value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

impl ser::SerializeTuple for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FindError> {
        self.element(value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FindError> {
        self.element(value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

impl ser::SerializeTupleVariant for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FindError> {
        self.element(value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), FindError> {
        // Map keys of the reports are strings; anything else is shown by its position.
        self.key = Some(match serde_json::to_value(key) {
            Ok(serde_json::Value::String(s)) => s,
            _ => format!("[{}]", self.index),
        });
        self.index += 1;
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), FindError> {
        let key = self
            .key
            .take()
            .unwrap_or_else(|| format!("[{}]", self.index));
        self.finder.within(key, value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

impl ser::SerializeStruct for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), FindError> {
        self.field(key, value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

impl ser::SerializeStructVariant for Compound<'_> {
    type Ok = ();
    type Error = FindError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), FindError> {
        self.field(key, value)
    }
    fn end(self) -> Result<(), FindError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize)]
    struct Inner {
        x: f64,
        v: Vec<Option<f64>>,
    }

    #[derive(serde::Serialize)]
    struct Outer {
        a: f64,
        inner: Vec<Inner>,
        none: Option<f64>,
    }

    #[test]
    fn finds_every_non_finite_number_by_path() {
        let o = Outer {
            a: 1.0,
            inner: vec![
                Inner {
                    x: f64::NAN,
                    v: vec![Some(1.0), None],
                },
                Inner {
                    x: 2.0,
                    v: vec![Some(f64::INFINITY)],
                },
            ],
            none: None,
        };
        assert_eq!(
            non_finite_fields(&o),
            vec!["inner[0].x".to_string(), "inner[1].v[0]".to_string()]
        );
        let ok = Outer {
            a: 1.0,
            inner: vec![],
            none: None,
        };
        assert!(non_finite_fields(&ok).is_empty());
    }
}
