//! A strict `[x, y]` or `[lat, lon]`: exactly two numbers.
//!
//! `Vec2`'s own deserialiser reads `[f64; 2]`, and the toml deserialiser does not complain about
//! elements left over, so `position = [1, 2, 3]` would load as `[1, 2]`. The raw scenario reads
//! points through [`option`] (and geographic points through [`lat_lon`]) instead, which refuse
//! any other length.

use crate::geo::LatLon;
use crate::geom::Vec2;
use serde::de::{Deserializer, Error, SeqAccess, Visitor};
use std::fmt;

/// What a pair means, for the message of a refused one.
const LOCAL: &str = "a point [x, y] of two numbers (m)";
const GEOGRAPHIC: &str = "a point [lat, lon] of two numbers (degrees)";

struct PointVisitor(&'static str);

impl<'de> Visitor<'de> for PointVisitor {
    type Value = Vec2;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec2, A::Error> {
        let x: f64 = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(0, &self))?;
        let y: f64 = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(1, &self))?;
        let mut n = 2;
        while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
            n += 1;
        }
        if n == 2 { Ok(Vec2::new(x, y)) } else { Err(A::Error::invalid_length(n, &self)) }
    }
}

struct OptionVisitor(&'static str);

impl<'de> Visitor<'de> for OptionVisitor {
    type Value = Option<Vec2>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }

    fn visit_none<E: Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_unit<E: Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(PointVisitor(self.0)).map(Some)
    }
}

/// Deserialise an optional strict point (`null` in JSON reads as absent).
pub(super) fn option<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec2>, D::Error> {
    d.deserialize_option(OptionVisitor(LOCAL))
}

/// Deserialise an optional strict `[lat, lon]` pair (degrees), as a [`LatLon`].
pub(super) fn lat_lon<'de, D: Deserializer<'de>>(d: D) -> Result<Option<LatLon>, D::Error> {
    Ok(d.deserialize_option(OptionVisitor(GEOGRAPHIC))?.map(|v| LatLon::new(v.x, v.y)))
}
