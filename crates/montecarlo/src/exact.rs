//! Exact floats in the journal.
//!
//! The journal stores every float as a JSON string in Rust's shortest
//! round-trip form (`f64::to_string`: `"0.1"`, `"NaN"`, `"inf"`) and reads it
//! back with `str::parse`, which is correctly rounded. A resumed batch and a
//! merge therefore see bit-for-bit the values the simulation produced,
//! without relying on a JSON parser's float accuracy, and non-finite values
//! survive.
//!
//! A binary format (the journal's postcard frames: `is_human_readable()`
//! is false) gets the float itself, its eight bytes, which is exact too.

use serde::de::{Deserializer, Error as _};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};

/// An `f64` written as its shortest round-trip string.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Exact(pub f64);

impl Serialize for Exact {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            s.collect_str(&self.0)
        } else {
            self.0.serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for Exact {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if !d.is_human_readable() {
            return f64::deserialize(d).map(Exact);
        }
        let s = String::deserialize(d)?;
        s.parse()
            .map(Exact)
            .map_err(|_| D::Error::custom(format!("{s:?} is not a number")))
    }
}

/// An `f32` written as its shortest round-trip string.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Exact32(pub f32);

impl Serialize for Exact32 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            s.collect_str(&self.0)
        } else {
            self.0.serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for Exact32 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if !d.is_human_readable() {
            return f32::deserialize(d).map(Exact32);
        }
        let s = String::deserialize(d)?;
        s.parse()
            .map(Exact32)
            .map_err(|_| D::Error::custom(format!("{s:?} is not a number")))
    }
}

/// `#[serde(with = "exact::opt")]` for an `Option<f64>` (`null` for `None`).
pub(crate) mod opt {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.map(Exact).serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Ok(Option::<Exact>::deserialize(d)?.map(|r| r.0))
    }
}

/// `#[serde(with = "exact::vec")]` for a `Vec<f64>`.
pub(crate) mod vec {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| Exact(*x)))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Exact>::deserialize(d)?
            .into_iter()
            .map(|r| r.0)
            .collect())
    }
}

/// `#[serde(with = "exact::vec32")]` for a `Vec<f32>`.
pub(crate) mod vec32 {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(v: &[f32], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| Exact32(*x)))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f32>, D::Error> {
        Ok(Vec::<Exact32>::deserialize(d)?
            .into_iter()
            .map(|r| r.0)
            .collect())
    }
}

/// `#[serde(with = "exact::metrics")]` for [`Metrics`](closed_loop::Metrics):
/// every float of the metrics as [`Exact`].
pub(crate) mod metrics {
    use closed_loop::Metrics;

    use super::*;

    pub(crate) fn serialize<S: Serializer>(m: &Metrics, s: S) -> Result<S::Ok, S::Error> {
        m.map(Exact).serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Metrics, D::Error> {
        Ok(Metrics::<Exact>::deserialize(d)?.map(|e| e.0))
    }
}
