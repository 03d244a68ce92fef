//! `Num`: a scalar numeric field of a scenario file — one number, or a non-empty list of
//! numbers (a sweep axis).

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// One value, or a sweep axis (a non-empty list of values).
#[derive(Debug, Clone, PartialEq)]
pub enum Num {
    One(f64),
    List(Vec<f64>),
}

impl Default for Num {
    fn default() -> Self {
        Num::One(0.0)
    }
}

impl From<f64> for Num {
    fn from(x: f64) -> Self {
        Num::One(x)
    }
}

struct NumVisitor;

impl<'de> Visitor<'de> for NumVisitor {
    type Value = Num;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or a non-empty list of numbers (a sweep axis)")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
        Ok(Num::One(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
        Ok(Num::One(v as f64))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
        Ok(Num::One(v))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Num, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = seq.next_element::<Elem>()? {
            v.push(x.0);
        }
        if v.is_empty() {
            return Err(de::Error::custom(
                "empty sweep axis: expected a number or a non-empty list of numbers",
            ));
        }
        Ok(Num::List(v))
    }
}

struct Elem(f64);

impl<'de> Deserialize<'de> for Elem {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Elem, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Elem;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (element of a sweep axis)")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Elem, E> {
                Ok(Elem(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Elem, E> {
                Ok(Elem(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Elem, E> {
                Ok(Elem(v))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Num, D::Error> {
        d.deserialize_any(NumVisitor)
    }
}

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Num::One(x) => s.serialize_f64(*x),
            Num::List(v) => v.serialize(s),
        }
    }
}
