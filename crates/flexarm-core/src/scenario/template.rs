//! A scenario and dotted edits of it applied on the pool ([`ScenarioTemplate`]): what a
//! sweep sends instead of one whole dict per run.

use super::config::*;


use crate::error::{FlexError, Result};

/// A batch's base scenario kept as its JSON value, from which each run's scenario is
/// made by setting dotted paths (`plant.payload_mass`, or a whole section such as
/// `controller`) to JSON values: what a sweep varies, so that each run need not carry
/// (and the binding parse) its whole scenario. JSON has no NaN or ±∞: a base holding
/// one is refused ([`ScenarioTemplate::new`]).
#[derive(Debug, Clone)]
pub struct ScenarioTemplate {
    base: serde_json::Value,
}

impl ScenarioTemplate {
    pub fn new(base: &Scenario) -> Result<Self> {
        let unrepresentable = || FlexError::param("base", "scenario", "must hold only finite numbers to be a template");
        let value = serde_json::to_value(base).map_err(|_| unrepresentable())?;
        // serde_json writes a non-finite float as null: the round trip then differs.
        match serde_json::from_value::<Scenario>(value.clone()) {
            Ok(back) if back == *base => Ok(ScenarioTemplate { base: value }),
            _ => Err(unrepresentable()),
        }
    }

    /// The base with each dotted `path` set to its value; errors name the path (a
    /// segment that is not a section of the base) or the value serde rejects.
    pub fn with_values(&self, values: &[(String, serde_json::Value)]) -> Result<Scenario> {
        let mut v = self.base.clone();
        for (path, value) in values {
            let (parents, last) = path.rsplit_once('.').unwrap_or(("", path));
            let mut node = &mut v;
            for key in parents.split('.').filter(|k| !k.is_empty()) {
                node = node.get_mut(key).filter(|n| n.is_object()).ok_or_else(|| FlexError::param(path.clone(), key, "not a section of the scenario"))?;
            }
            let section = node.as_object_mut().ok_or_else(|| FlexError::param(path.clone(), last, "not a section of the scenario"))?;
            section.insert(last.to_string(), value.clone());
        }
        serde_json::from_value(v).map_err(|e| FlexError::param("scenario", "edited", e.to_string()))
    }
}
