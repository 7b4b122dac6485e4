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
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Real(pub f64);

impl Serialize for Real {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            s.collect_str(&self.0)
        } else {
            self.0.serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for Real {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if !d.is_human_readable() {
            return f64::deserialize(d).map(Real);
        }
        let s = String::deserialize(d)?;
        s.parse()
            .map(Real)
            .map_err(|_| D::Error::custom(format!("{s:?} is not a number")))
    }
}

/// An `f32` written as its shortest round-trip string.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Real32(pub f32);

impl Serialize for Real32 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            s.collect_str(&self.0)
        } else {
            self.0.serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for Real32 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if !d.is_human_readable() {
            return f32::deserialize(d).map(Real32);
        }
        let s = String::deserialize(d)?;
        s.parse()
            .map(Real32)
            .map_err(|_| D::Error::custom(format!("{s:?} is not a number")))
    }
}

/// `#[serde(with = "real")]` for an `f64`.
pub(crate) fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    Real(*v).serialize(s)
}

/// `#[serde(with = "real")]` for an `f64`.
pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Real::deserialize(d).map(|r| r.0)
}

/// `#[serde(with = "real::opt")]` for an `Option<f64>` (`null` for `None`).
pub(crate) mod opt {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.map(Real).serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Ok(Option::<Real>::deserialize(d)?.map(|r| r.0))
    }
}

/// `#[serde(with = "real::vec")]` for a `Vec<f64>`.
pub(crate) mod vec {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| Real(*x)))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Real>::deserialize(d)?
            .into_iter()
            .map(|r| r.0)
            .collect())
    }
}

/// `#[serde(with = "real::vec32")]` for a `Vec<f32>`.
pub(crate) mod vec32 {
    use super::*;

    pub(crate) fn serialize<S: Serializer>(v: &[f32], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| Real32(*x)))
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f32>, D::Error> {
        Ok(Vec::<Real32>::deserialize(d)?
            .into_iter()
            .map(|r| r.0)
            .collect())
    }
}

/// `#[serde(with = "real::arr6")]` for a `[f64; 6]`.
pub(crate) mod arr6 {
    use super::*;

    /// A tuple, as `[T; 6]` is read back (a sequence would carry its
    /// length, which binary formats then expect to read).
    pub(crate) fn serialize<S: Serializer>(v: &[f64; 6], s: S) -> Result<S::Ok, S::Error> {
        v.map(Real).serialize(s)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 6], D::Error> {
        let v = <[Real; 6]>::deserialize(d)?;
        Ok(v.map(|r| r.0))
    }
}
