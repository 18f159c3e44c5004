//! Built-in presets from the seed paper: its vehicle (Table 1), its eight tires and its 12 tire
//! scenarios. The JSON files under `crates/model/presets/` are embedded in the binary and are the
//! single source of these numbers; users copy and edit them.

use crate::error::{ModelError, ModelResult};
use crate::params::{Tire, TireSet, VehicleParams, tires_from_json};
use serde::{Deserialize, Serialize};

/// The paper's vehicle as JSON (Table 1, interpreted as documented in docs/model.md).
pub const PAPER_VEHICLE_JSON: &str = include_str!("../presets/paper-vehicle.json");
/// The paper's vehicle with nonlinear suspension elements as JSON: the same linear part, a
/// digressive damper curve with a 2.45:1 rebound/compression ratio, polyurethane bump stops and
/// rebound stops (values and sources in docs/suspension.md).
pub const SEDAN_NONLINEAR_VEHICLE_JSON: &str = include_str!("../presets/sedan-nonlinear.json");
/// The names of the built-in vehicles ([`builtin_vehicle`]) and their JSON.
pub const BUILTIN_VEHICLES: [(&str, &str); 2] = [
    ("paper", PAPER_VEHICLE_JSON),
    ("sedan-nonlinear", SEDAN_NONLINEAR_VEHICLE_JSON),
];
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

/// A built-in vehicle by name: `paper` (the paper's linear vehicle) or `sedan-nonlinear` (the
/// same with nonlinear damper curves and bump and rebound stops), see [`BUILTIN_VEHICLES`].
///
/// # Errors
/// [`ModelError::UnknownVehicle`] listing the known names.
pub fn builtin_vehicle(name: &str) -> ModelResult<VehicleParams> {
    let (_, json) = BUILTIN_VEHICLES
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| ModelError::UnknownVehicle {
            name: name.to_string(),
            known: BUILTIN_VEHICLES
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    VehicleParams::from_json(json, &format!("built-in vehicle {name}"))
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
    fn builtin_vehicles_by_name() {
        assert_eq!(builtin_vehicle("paper").unwrap(), paper_vehicle());
        let e = builtin_vehicle("sedan").unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown vehicle `sedan` (built-in vehicles: paper, sedan-nonlinear; or give a JSON file)"
        );
        // The nonlinear preset is the paper vehicle plus its nonlinear elements, field for field.
        let nl = builtin_vehicle("sedan-nonlinear").unwrap();
        assert!(nl.has_nonlinear_elements() && !paper_vehicle().has_nonlinear_elements());
        let linear_part = VehicleParams {
            name: paper_vehicle().name,
            front_damper_curve: None,
            rear_damper_curve: None,
            front_bump_stop: None,
            rear_bump_stop: None,
            front_rebound_stop: None,
            rear_rebound_stop: None,
            ..nl.clone()
        };
        assert_eq!(linear_part, paper_vehicle());
        // Rebound/compression damping ratio 2–3:1 at low speed, knee in 0.1–0.3 m/s.
        let d = nl.front_damper_curve.as_ref().unwrap();
        let (_, c_comp) = d.eval(0.05);
        let (_, c_reb) = d.eval(-0.05);
        assert!((2.0..=3.0).contains(&(c_reb / c_comp)), "{c_reb} {c_comp}");
        // Bump stop: clearance 20–40 mm, several kN within 20–25 mm of penetration.
        for s in [&nl.front_bump_stop, &nl.rear_bump_stop] {
            let s = s.as_ref().unwrap();
            assert!((0.02..=0.04).contains(&s.clearance_m));
            let (f, _) = s.force(s.clearance_m + 0.02);
            assert!((2000.0..=8000.0).contains(&f), "{f}");
        }
        // Round trip: serialising and parsing again gives the same vehicle.
        let text = serde_json::to_string(&nl).unwrap();
        assert_eq!(VehicleParams::from_json(&text, "t").unwrap(), nl);
        // The paper vehicle serialises without the optional fields (bit for bit as before).
        let paper_text = serde_json::to_string(&paper_vehicle()).unwrap();
        assert!(!paper_text.contains("stop") && !paper_text.contains("curve"));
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
