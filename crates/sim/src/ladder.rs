//! The model ladder: named model forms ("rungs") a study runs side by side on the same road
//! realisations, so that an answer can be checked against the modelling choices that could set
//! it: the tire damping (the paper's 5020 N·s/m, none, or a realistic damping ratio), the
//! contact (a point, or a footprint that averages the road over the contact length) and the
//! road band's upper edge. The built-in rungs are presets (presets/models.json, `ridesim preset
//! models`); users add their own as JSON files of the same form.

use crate::error::{SimError, SimResult};
use crate::road_source::RoadSource;
use ridesim_model::{Footprint, ModelOptions};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The built-in rungs, as JSON.
pub const MODELS_JSON: &str = include_str!("../presets/models.json");

/// The rung whose results a report headlines: realistic tire damping, a footprint and a road
/// band wide enough that the DLC has converged, i.e. the rung whose answer depends least on a
/// modelling choice (docs/compare.md).
pub const HEADLINE_MODEL: &str = "realistic";

/// The rung that reproduces the paper.
pub const PAPER_MODEL: &str = "paper";

/// One model form.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelRung {
    /// Name (unique in a study; used in tables and file names).
    pub name: String,
    /// What the rung assumes, in a sentence.
    #[serde(default)]
    pub description: String,
    /// Whether the tires are damped at all.
    pub tire_damping: bool,
    /// Tire damping from this damping ratio of the wheel on its tire, c_t = 2·ζ·√(k_t·m_u),
    /// instead of the tire's `damping_n_s_per_m`. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tire_damping_ratio: Option<f64>,
    /// The contact model: `"point"`, `"static_deflection"` or `{"length": {"length_m": L}}`.
    #[serde(default)]
    pub footprint: Footprint,
    /// Upper edge of the generated road band, cycles/m, replacing the road's own (generator
    /// roads only; a profile is what it is). Default: the road's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road_n_max_cycles_per_m: Option<f64>,
}

impl ModelRung {
    /// The model options of the rung.
    pub fn model_options(&self) -> ModelOptions {
        ModelOptions {
            tire_damping: self.tire_damping,
            tire_damping_ratio: self.tire_damping_ratio,
            footprint: self.footprint,
        }
    }

    /// Checks the rung's values.
    ///
    /// # Errors
    /// An empty name, a negative damping ratio, a non-positive footprint length or band edge.
    pub fn check(&self) -> SimResult<()> {
        let what = |field: &str| format!("model {}: {field}", self.name);
        if self.name.trim().is_empty() {
            return Err(SimError::invalid("models", "must have a name"));
        }
        if let Some(z) = self.tire_damping_ratio
            && !(z.is_finite() && z >= 0.0)
        {
            return Err(SimError::invalid(
                what("tire_damping_ratio"),
                format!("must be >= 0, got {z}"),
            ));
        }
        if let Footprint::Length { length_m } = self.footprint
            && !(length_m.is_finite() && length_m > 0.0)
        {
            return Err(SimError::invalid(
                what("footprint.length_m"),
                format!("must be > 0 m, got {length_m} m"),
            ));
        }
        if let Some(n) = self.road_n_max_cycles_per_m
            && !(n.is_finite() && n > 0.0)
        {
            return Err(SimError::invalid(
                what("road_n_max_cycles_per_m"),
                format!("must be > 0 cycles/m, got {n} cycles/m"),
            ));
        }
        Ok(())
    }

    /// The road this rung drives: a generator with the rung's band edge (the same random
    /// numbers draw the common band, so the realisation is shared with the other rungs), or
    /// the profile unchanged.
    ///
    /// # Errors
    /// A band edge the road's sample spacing cannot carry (above its Nyquist frequency).
    pub fn road(&self, source: &RoadSource) -> SimResult<RoadSource> {
        match (source, self.road_n_max_cycles_per_m) {
            (RoadSource::Generator { spec, fixed_length }, Some(n)) => {
                let mut spec = spec.clone();
                spec.n_max_cycles_per_m = n;
                spec.validate()?;
                Ok(RoadSource::Generator {
                    spec,
                    fixed_length: *fixed_length,
                })
            }
            (s, _) => Ok(s.clone()),
        }
    }
}

/// The built-in rungs: paper, paper-no-tire-damping, realistic-damping, footprint, realistic.
pub fn builtin_models() -> Vec<ModelRung> {
    serde_json::from_str(MODELS_JSON).expect("the built-in models are valid JSON")
}

/// A built-in rung by name.
///
/// # Errors
/// An unknown name (listing the known ones).
pub fn find_model(name: &str) -> SimResult<ModelRung> {
    let all = builtin_models();
    all.iter().find(|m| m.name == name).cloned().ok_or_else(|| {
        SimError::invalid(
            "models",
            format!(
                "has no model `{name}` (built in: {}; or give a .json file)",
                all.iter()
                    .map(|m| m.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })
}

/// The rungs of a list: built-in names, or JSON files holding one rung or an array of rungs.
/// An empty list is all built-in rungs.
///
/// # Errors
/// An unknown name, an unreadable or invalid file, a duplicate name.
pub fn select_models(items: &[String]) -> SimResult<Vec<ModelRung>> {
    if items.is_empty() {
        return Ok(builtin_models());
    }
    let mut out: Vec<ModelRung> = Vec::new();
    for item in items {
        let item = item.trim();
        if item.ends_with(".json") || Path::new(item).is_file() {
            let text = crate::case::read_text(Path::new(item))?;
            let what = format!("model file {item}");
            let parsed: Vec<ModelRung> = match serde_json::from_str::<Vec<ModelRung>>(&text) {
                Ok(v) => v,
                Err(_) => vec![serde_json::from_str::<ModelRung>(&text).map_err(|e| {
                    SimError::Format {
                        what: what.clone(),
                        message: e.to_string(),
                    }
                })?],
            };
            out.extend(parsed);
        } else {
            out.push(find_model(item)?);
        }
    }
    for (i, m) in out.iter().enumerate() {
        m.check()?;
        if out[..i].iter().any(|o| o.name == m.name) {
            return Err(SimError::invalid(
                "models",
                format!("lists the model `{}` twice", m.name),
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ladder_has_its_five_rungs_in_order() {
        let names: Vec<String> = builtin_models().into_iter().map(|m| m.name).collect();
        assert_eq!(
            names,
            [
                "paper",
                "paper-no-tire-damping",
                "realistic-damping",
                "footprint",
                "realistic"
            ]
        );
        for m in builtin_models() {
            m.check().unwrap();
        }
        // The paper rung is exactly the default model.
        assert_eq!(
            find_model("paper").unwrap().model_options(),
            ModelOptions::default()
        );
        assert!(
            find_model("nope")
                .unwrap_err()
                .to_string()
                .contains("realistic")
        );
        assert!(select_models(&["paper".into(), "paper".into()]).is_err());
    }
}
