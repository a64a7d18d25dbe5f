//! How an adaptive robot estimates m and J: the paper's laws (12)–(13) (`Paper`, the default) or
//! the composite law (`Composite`, `Composite()` or `Composite(field: value, …)`; see docs/model.md).

use super::check;
use crate::control::CompositeOptions;
use serde::de::{self, Deserializer, EnumAccess, VariantAccess, Visitor};
use serde::{Deserialize, Serialize};

/// `estimator:` of `Adaptive(..)`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub enum EstimatorSpec {
    /// The paper's tracking-error laws (12)–(13): the default.
    #[default]
    Paper,
    /// Laws (12)–(13) plus a prediction-error term: least squares on a filtered model (4).
    Composite(CompositeSpec),
}

/// The composite estimator's settings; every field has the default of `CompositeOptions`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompositeSpec {
    /// λ_f of the filter W = λ_f/(s + λ_f) (rad/s).
    #[serde(deserialize_with = "check::positive")]
    pub filter_rad_s: f64,
    /// Time over which old data is forgotten (s).
    #[serde(deserialize_with = "check::positive")]
    pub memory_s: f64,
    /// Least-squares gain at the start: how far the first estimates may be off.
    #[serde(deserialize_with = "check::positive")]
    pub initial_gain: f64,
    /// The largest the least-squares gain may grow while the motion excites nothing.
    #[serde(deserialize_with = "check::positive")]
    pub max_gain: f64,
    /// Identify the wheel and roller Coulomb friction (f_W, f_T) and feed it forward.
    pub friction: bool,
    /// v_s of the friction regressors' tanh(v/v_s) (m/s).
    #[serde(deserialize_with = "check::positive")]
    pub smoothing_mps: f64,
    /// Prediction errors beyond this (N at the wheels) are left out; `None` keeps every sample.
    #[serde(deserialize_with = "check::opt_positive")]
    pub outlier_n: Option<f64>,
    /// Huber's bound on the prediction error (N at the wheels); `None`: plain least squares.
    #[serde(deserialize_with = "check::opt_positive")]
    pub huber_n: Option<f64>,
    /// No update while the voltages are saturated and the error is beyond Huber's bound.
    pub pause_saturated: bool,
}

impl Default for CompositeSpec {
    fn default() -> Self {
        let o = CompositeOptions::default();
        Self {
            filter_rad_s: o.filter_rad_s,
            memory_s: o.memory_s,
            initial_gain: o.initial_gain,
            max_gain: o.max_gain,
            friction: o.friction,
            smoothing_mps: o.smoothing_mps,
            outlier_n: o.outlier_n,
            huber_n: o.huber_n,
            pause_saturated: o.pause_saturated,
        }
    }
}

impl CompositeSpec {
    /// The estimator's options, field for field.
    pub fn to_options(self) -> CompositeOptions {
        CompositeOptions {
            filter_rad_s: self.filter_rad_s,
            memory_s: self.memory_s,
            initial_gain: self.initial_gain,
            max_gain: self.max_gain,
            friction: self.friction,
            smoothing_mps: self.smoothing_mps,
            outlier_n: self.outlier_n,
            huber_n: self.huber_n,
            pause_saturated: self.pause_saturated,
        }
    }
}

const VARIANTS: &[&str] = &["Paper", "Composite"];
const FIELDS: &[&str] = &[
    "filter_rad_s",
    "memory_s",
    "initial_gain",
    "max_gain",
    "friction",
    "smoothing_mps",
    "outlier_n",
    "huber_n",
    "pause_saturated",
];

// By hand so that a bare `Composite` (no parentheses) means its defaults, as `Composite()` does.
impl<'de> Deserialize<'de> for EstimatorSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = EstimatorSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("`Paper`, `Composite` or `Composite(…)`")
            }
            fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<Self::Value, A::Error> {
                #[derive(Deserialize)]
                enum Tag {
                    Paper,
                    Composite,
                }
                let (tag, access) = data.variant::<Tag>()?;
                match tag {
                    Tag::Paper => access.unit_variant().map(|_| EstimatorSpec::Paper),
                    Tag::Composite => {
                        match access.struct_variant(FIELDS, CompositeVisitor) {
                            Ok(spec) => Ok(EstimatorSpec::Composite(spec)),
                            // RON's "no `(` after the name": the bare name, all defaults.
                            Err(e) if e.to_string() == "Expected opening `(`" => {
                                Ok(EstimatorSpec::Composite(CompositeSpec::default()))
                            }
                            Err(e) => Err(e),
                        }
                    }
                }
            }
        }
        d.deserialize_enum("EstimatorSpec", VARIANTS, V)
    }
}

/// The fields of `Composite(…)`, through `CompositeSpec`'s own (derived) checks.
struct CompositeVisitor;

impl<'de> Visitor<'de> for CompositeVisitor {
    type Value = CompositeSpec;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("the composite estimator's settings")
    }
    fn visit_map<M: de::MapAccess<'de>>(self, map: M) -> Result<Self::Value, M::Error> {
        CompositeSpec::deserialize(de::value::MapAccessDeserializer::new(map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<EstimatorSpec, ron::error::SpannedError> {
        ron::from_str(text)
    }

    #[test]
    fn composite_alone_or_with_fields_and_paper_parse() {
        assert_eq!(parse("Paper").unwrap(), EstimatorSpec::Paper);
        let defaults = EstimatorSpec::Composite(CompositeSpec::default());
        assert_eq!(parse("Composite").unwrap(), defaults);
        assert_eq!(parse("Composite()").unwrap(), defaults);
        let EstimatorSpec::Composite(c) =
            parse("Composite(memory_s: 4.0, friction: false)").unwrap()
        else {
            panic!()
        };
        assert_eq!((c.memory_s, c.friction), (4.0, false));
        let e = parse("Composite(memroy_s: 4.0)").unwrap_err().to_string();
        assert!(e.contains("memroy_s"), "{e}");
        assert!(parse("Composite(memory_s: -1.0)").is_err());
    }
}
