//! Deserializing helpers for config types: fixed-size arrays that refuse extra elements.
//!
//! serde's own `[T; N]` reads the first N elements and ignores the rest, so
//! `kp = [42.5, 36.3, 28.7, "banana", {x = 1}]` used to be accepted. These read the whole
//! array and say how long it should be.

use serde::de::{Deserialize, Deserializer, Error};

/// `#[serde(deserialize_with = "omnitrack_sim::de::array")]` for a `[f64; N]` field.
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| D::Error::invalid_length(n, &format!("an array of {N} numbers").as_str()))
}

/// [`array()`] for an `Option<[f64; N]>` field (give it `#[serde(default)]` too).
pub fn option_array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Option<[f64; N]>, D::Error> {
    match Option::<Vec<f64>>::deserialize(d)? {
        None => Ok(None),
        Some(v) => {
            let n = v.len();
            v.try_into().map(Some).map_err(|_| D::Error::invalid_length(n, &format!("an array of {N} numbers").as_str()))
        }
    }
}

/// `#[serde(skip_serializing_if = "omnitrack_sim::de::is_default")]`: a key at its default is
/// left out of a written file, as a person writing it would.
pub fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}
