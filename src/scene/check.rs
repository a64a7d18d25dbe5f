//! Value checks run while a scene is deserialized, so that a bad number is reported at its
//! line:column by the RON parser. Each is a `deserialize_with` helper.

use serde::de::{Deserialize, Deserializer, Error};

fn finite_value<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a finite number, got {v}"
        )))
    }
}

/// Any finite number (rejects NaN and ±inf).
pub fn finite<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    finite_value(d)
}

/// A finite number > 0.
pub fn positive<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = finite_value(d)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!("expected a number > 0, got {v}")))
    }
}

/// A finite number ≥ 0.
pub fn non_negative<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = finite_value(d)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!("expected a number >= 0, got {v}")))
    }
}

/// An optional finite number > 0.
pub fn opt_positive<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    match Option::<f64>::deserialize(d)? {
        None => Ok(None),
        Some(v) if v.is_finite() && v > 0.0 => Ok(Some(v)),
        Some(v) => Err(D::Error::custom(format!(
            "expected a finite number > 0, got {v}"
        ))),
    }
}

/// An optional finite number ≥ 0.
pub fn opt_non_negative<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    match Option::<f64>::deserialize(d)? {
        None => Ok(None),
        Some(v) if v.is_finite() && v >= 0.0 => Ok(Some(v)),
        Some(v) => Err(D::Error::custom(format!(
            "expected a finite number >= 0, got {v}"
        ))),
    }
}

/// Two finite numbers (x, y).
pub fn finite2<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
    let (a, b) = <(f64, f64)>::deserialize(d)?;
    if a.is_finite() && b.is_finite() {
        Ok((a, b))
    } else {
        Err(D::Error::custom(format!(
            "expected finite numbers, got ({a}, {b})"
        )))
    }
}

/// Two finite numbers > 0.
pub fn positive2<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
    let (a, b) = finite2(d)?;
    if a > 0.0 && b > 0.0 {
        Ok((a, b))
    } else {
        Err(D::Error::custom(format!(
            "expected numbers > 0, got ({a}, {b})"
        )))
    }
}

/// Three finite numbers > 0 (a diagonal gain).
pub fn positive3<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = <(f64, f64, f64)>::deserialize(d)?;
    let v = [v.0, v.1, v.2];
    if v.iter().all(|x| x.is_finite() && *x > 0.0) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected three numbers > 0, got ({}, {}, {})",
            v[0], v[1], v[2]
        )))
    }
}

/// Three finite numbers (wheel voltages).
pub fn finite3<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = <(f64, f64, f64)>::deserialize(d)?;
    let v = [v.0, v.1, v.2];
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected three finite numbers, got ({}, {}, {})",
            v[0], v[1], v[2]
        )))
    }
}

/// A range (lo, hi) with 0 ≤ lo ≤ hi, finite.
pub fn range<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
    let (lo, hi) = finite2(d)?;
    if 0.0 <= lo && lo <= hi {
        Ok((lo, hi))
    } else {
        Err(D::Error::custom(format!(
            "expected a range (lo, hi) with 0 <= lo <= hi, got ({lo}, {hi})"
        )))
    }
}

/// A list with at least two entries.
pub fn at_least_two<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Vec<T>, D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    if v.len() >= 2 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "a path needs at least two poses, got {}",
            v.len()
        )))
    }
}

/// A list with at least one entry.
pub fn at_least_one<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Vec<T>, D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    if v.is_empty() {
        Err(D::Error::custom("a scene needs at least one robot"))
    } else {
        Ok(v)
    }
}
