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

/// The robots of a scene: at least one.
pub fn at_least_one_robot<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Vec<T>, D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    if v.is_empty() {
        Err(D::Error::custom("a scene needs at least one robot"))
    } else {
        Ok(v)
    }
}

/// The poses of a new path: at least one.
pub fn at_least_one_pose<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Vec<T>, D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    if v.is_empty() {
        Err(D::Error::custom("a new path needs at least one pose"))
    } else {
        Ok(v)
    }
}

/// An optional [`whole`] number.
pub fn opt_whole<'de, D: Deserializer<'de>, T: TryFrom<u64>>(d: D) -> Result<Option<T>, D::Error> {
    #[derive(serde::Deserialize)]
    #[serde(transparent, bound = "T: TryFrom<u64>")]
    struct Whole<T>(#[serde(deserialize_with = "whole")] T);
    Ok(Option::<Whole<T>>::deserialize(d)?.map(|w| w.0))
}

/// A whole number ≥ 0 that fits `T`, read from any number so that `1.5` or `-1` is reported as
/// such rather than as RON's confusion at the `.` or the `-`.
pub fn whole<'de, D: Deserializer<'de>, T: TryFrom<u64>>(d: D) -> Result<T, D::Error> {
    struct Whole;
    impl serde::de::Visitor<'_> for Whole {
        type Value = Result<u64, String>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a whole number >= 0")
        }
        fn visit_u64<E: Error>(self, v: u64) -> Result<Self::Value, E> {
            Ok(Ok(v))
        }
        fn visit_i64<E: Error>(self, v: i64) -> Result<Self::Value, E> {
            Ok(u64::try_from(v).map_err(|_| format!("expected a whole number >= 0, got {v}")))
        }
        fn visit_f64<E: Error>(self, v: f64) -> Result<Self::Value, E> {
            Ok(Err(format!("expected a whole number >= 0, got {v}")))
        }
        fn visit_u128<E: Error>(self, v: u128) -> Result<Self::Value, E> {
            Ok(u64::try_from(v).map_err(|_| format!("{v} is too large")))
        }
        fn visit_i128<E: Error>(self, v: i128) -> Result<Self::Value, E> {
            Ok(u64::try_from(v).map_err(|_| format!("expected a whole number >= 0, got {v}")))
        }
    }
    let v = d.deserialize_any(Whole)?.map_err(D::Error::custom)?;
    T::try_from(v).map_err(|_| {
        D::Error::custom(format!(
            "{v} is too large here (at most {})",
            (0..=64u32)
                .rev()
                .map(|b| if b == 64 { u64::MAX } else { (1u64 << b) - 1 })
                .find(|m| T::try_from(*m).is_ok())
                .unwrap_or(0)
        ))
    })
}
