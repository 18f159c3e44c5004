//! Built-in presets from the seed paper: its vehicle (Table 1), its eight tires and its 12 tire
//! scenarios. The JSON files under `crates/model/presets/` are embedded in the binary and are the
//! single source of these numbers; users copy and edit them.

use crate::error::{ModelError, ModelResult};
use crate::params::{Tire, TireSet, VehicleParams, tires_from_json};
use serde::{Deserialize, Serialize};

/// The paper's vehicle as JSON (Table 1, interpreted as documented in docs/model.md).
pub const PAPER_VEHICLE_JSON: &str = include_str!("../presets/paper-vehicle.json");
/// The paper's eight tires as JSON.
pub const PAPER_TIRES_JSON: &str = include_str!("../presets/paper-tires.json");
/// The paper's 12 tire scenarios as JSON.
pub const PAPER_SCENARIOS_JSON: &str = include_str!("../presets/paper-scenarios.json");

/// A tire scenario: which tire goes on the front axle and which on the rear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// 1-based scenario number.
    pub scenario: usize,
    /// Human-readable description.
    pub name: String,
    /// Name of the front tire (see [`paper_tires`]).
    pub front_tire: String,
    /// Name of the rear tire.
    pub rear_tire: String,
    /// Where the definition comes from (stated in the paper or ridesim's interpretation).
    pub source: String,
}

/// The paper's vehicle with scenario 1's tires.
pub fn paper_vehicle() -> VehicleParams {
    VehicleParams::from_json(PAPER_VEHICLE_JSON, "built-in paper vehicle")
        .expect("built-in vehicle preset is valid (checked by tests)")
}

/// The paper's eight tires.
pub fn paper_tires() -> Vec<Tire> {
    tires_from_json(PAPER_TIRES_JSON, "built-in paper tires")
        .expect("built-in tire presets are valid (checked by tests)")
}

/// The paper's 12 scenarios.
pub fn paper_scenarios() -> Vec<Scenario> {
    serde_json::from_str(PAPER_SCENARIOS_JSON)
        .expect("built-in scenario presets are valid (checked by tests)")
}

/// Finds a tire by name.
///
/// # Errors
/// [`ModelError::UnknownTire`] listing the known names.
pub fn find_tire(tires: &[Tire], name: &str) -> ModelResult<Tire> {
    tires
        .iter()
        .find(|t| t.name == name)
        .cloned()
        .ok_or_else(|| ModelError::UnknownTire {
            name: name.to_string(),
            known: tires
                .iter()
                .map(|t| t.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The tire set of a scenario, resolved against a tire list.
///
/// # Errors
/// [`ModelError::UnknownTire`] if the scenario names a tire that is not in `tires`.
pub fn scenario_tire_set(scenario: &Scenario, tires: &[Tire]) -> ModelResult<TireSet> {
    Ok(TireSet {
        front: find_tire(tires, &scenario.front_tire)?,
        rear: find_tire(tires, &scenario.rear_tire)?,
    })
}

/// The paper's scenario with 1-based `number`.
///
/// # Errors
/// [`ModelError::UnknownScenario`] if `number` is outside 1..=12.
pub fn paper_scenario(number: i64) -> ModelResult<Scenario> {
    let all = paper_scenarios();
    if number < 1 || number as usize > all.len() {
        return Err(ModelError::UnknownScenario {
            number,
            max: all.len(),
        });
    }
    Ok(all[number as usize - 1].clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Construction;

    #[test]
    fn presets_parse_and_resolve() {
        let v = paper_vehicle();
        assert_eq!(v.sprung_mass_kg, 1370.0);
        let tires = paper_tires();
        assert_eq!(tires.len(), 8);
        let scen = paper_scenarios();
        assert_eq!(scen.len(), 12);
        for (i, s) in scen.iter().enumerate() {
            assert_eq!(s.scenario, i + 1);
            scenario_tire_set(s, &tires).unwrap();
        }
        // The vehicle file's default tires are scenario 1's.
        let s1 = scenario_tire_set(&scen[0], &tires).unwrap();
        assert_eq!(v.tires, s1);
    }

    #[test]
    fn scenario_definitions_follow_the_paper() {
        let tires = paper_tires();
        let set = |n: i64| scenario_tire_set(&paper_scenario(n).unwrap(), &tires).unwrap();
        // Scenarios 1-4: same tire on both axles; 3-4 run-flat.
        for n in 1..=4 {
            let s = set(n);
            assert_eq!(s.front, s.rear);
        }
        assert_eq!(set(3).front.construction, Construction::RunFlat);
        // Scenario 5: conventional front, run-flat rear at 0.2 MPa.
        let s5 = set(5);
        assert_eq!(s5.front.construction, Construction::Conventional);
        assert_eq!(s5.rear.construction, Construction::RunFlat);
        assert_eq!(s5.front.pressure_pa, 200_000.0);
        // Scenarios 9-12: 225/45 R17 front, 255/40 R17 rear.
        for n in 9..=12 {
            let s = set(n);
            assert_eq!(s.front.size, "225/45 R17");
            assert_eq!(s.rear.size, "255/40 R17");
        }
        assert!(paper_scenario(0).is_err());
        assert!(paper_scenario(13).is_err());
    }
}
