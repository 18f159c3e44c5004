//! Cases: one vehicle with one tire set, from the built-in presets (the paper's vehicle, tires
//! and 12 scenarios) or from the user's JSON files, and the rule that turns a selection
//! (scenario numbers, a vehicle file, a custom tire set) into the list of cases to run.

use crate::error::{SimError, SimResult};
use ridesim_model::{
    BUILTIN_VEHICLES, Tire, TireSet, VehicleParams, builtin_vehicle, find_tire, paper_scenario,
    paper_scenarios, paper_tires, paper_vehicle, scenario_tire_set,
};
use std::path::Path;

/// One vehicle with one tire set to analyse or drive.
#[derive(Clone, Debug)]
pub struct Case {
    /// 1-based paper scenario number, `None` for a custom tire set.
    pub scenario: Option<usize>,
    /// Description of the case.
    pub name: String,
    /// The vehicle with its tires fitted.
    pub vehicle: VehicleParams,
}

impl Case {
    /// The paper's vehicle with the tires of paper scenario `number` (1..=12).
    ///
    /// # Errors
    /// A number outside 1..=12.
    pub fn paper_scenario(number: i64) -> SimResult<Case> {
        Case::scenario_on(&paper_vehicle(), number)
    }

    /// `vehicle` with the tires of paper scenario `number` (1..=12).
    ///
    /// # Errors
    /// A number outside 1..=12.
    pub fn scenario_on(vehicle: &VehicleParams, number: i64) -> SimResult<Case> {
        let s = paper_scenario(number)?;
        let set = scenario_tire_set(&s, &paper_tires())?;
        Ok(Case {
            scenario: Some(s.scenario),
            name: s.name.clone(),
            vehicle: vehicle.with_tires(set),
        })
    }

    /// `vehicle` with a custom tire set.
    pub fn custom(vehicle: &VehicleParams, tires: TireSet) -> Case {
        let name = format!(
            "custom: {} front, {} rear",
            tires.front.name, tires.rear.name
        );
        Case {
            scenario: None,
            name,
            vehicle: vehicle.with_tires(tires),
        }
    }

    /// A vehicle with the tires in its own parameters.
    pub fn vehicle_as_given(vehicle: VehicleParams) -> Case {
        Case {
            scenario: None,
            name: format!("{} (tires from the vehicle file)", vehicle.name),
            vehicle,
        }
    }
}

/// Reads a text file, naming it in the error.
///
/// # Errors
/// The file cannot be read.
pub fn read_text(path: &Path) -> SimResult<String> {
    std::fs::read_to_string(path)
        .map_err(|e| SimError::io(format!("cannot read {}", path.display()), e))
}

/// The vehicle of `--vehicle`: a built-in name (`paper`, `sedan-nonlinear`; see
/// [`BUILTIN_VEHICLES`]) or the path of a JSON file, or the paper's vehicle for `None`. A text
/// is a path when it names an existing file, ends in `.json` or contains a path separator;
/// otherwise it is a built-in name.
///
/// # Errors
/// Unknown built-in name (one line listing the names), unreadable file, invalid JSON, unknown
/// fields or non-physical values (one line naming the field, value and unit).
pub fn load_vehicle(path: Option<&Path>) -> SimResult<VehicleParams> {
    match path {
        None => Ok(paper_vehicle()),
        Some(p) if is_vehicle_name(p) => Ok(builtin_vehicle(&p.to_string_lossy())?),
        Some(p) => {
            let text = read_text(p)?;
            Ok(VehicleParams::from_json(
                &text,
                &format!("vehicle file {}", p.display()),
            )?)
        }
    }
}

/// Whether `--vehicle`'s text is a built-in name rather than a path.
fn is_vehicle_name(p: &Path) -> bool {
    let text = p.to_string_lossy();
    let looks_like_path = p.is_file()
        || text.ends_with(".json")
        || text.contains(std::path::MAIN_SEPARATOR)
        || text.contains('/');
    !looks_like_path || BUILTIN_VEHICLES.iter().any(|(n, _)| *n == text)
}

/// A tire: a built-in tire name or the path of a JSON tire record (a name ending in `.json` or
/// naming an existing file).
///
/// # Errors
/// Unknown name, unreadable or invalid file.
pub fn load_tire(spec: &str, builtin: &[Tire]) -> SimResult<Tire> {
    let path = Path::new(spec);
    if spec.ends_with(".json") || path.is_file() {
        let text = read_text(path)?;
        let what = format!("tire file {}", path.display());
        let tire: Tire = serde_json::from_str(&text).map_err(|e| SimError::Format {
            what: what.clone(),
            message: e.to_string(),
        })?;
        tire.validate(&what)?;
        Ok(tire)
    } else {
        Ok(find_tire(builtin, spec)?)
    }
}

/// Parses `FRONT,REAR` (built-in names or tire JSON files) into a tire set.
///
/// # Errors
/// Not two comma-separated items, or a tire that cannot be loaded.
pub fn parse_tire_set(spec: &str) -> SimResult<TireSet> {
    let parts: Vec<&str> = spec.split(',').map(str::trim).collect();
    if parts.len() != 2 || parts.iter().any(|p| p.is_empty()) {
        return Err(SimError::invalid(
            "tires",
            format!("must be FRONT,REAR (two tire names or JSON files), got `{spec}`"),
        ));
    }
    let builtin = paper_tires();
    Ok(TireSet {
        front: load_tire(parts[0], &builtin)?,
        rear: load_tire(parts[1], &builtin)?,
    })
}

/// The cases of a selection:
///
/// - `tires = Some("F,R")`: one custom case (on the vehicle file or the paper vehicle); not
///   together with scenario numbers;
/// - scenario numbers: those paper scenarios (on the vehicle file or the paper vehicle);
/// - a vehicle file alone: that vehicle with the tires in its file;
/// - nothing: all 12 scenarios if `default_all`, else scenario 1.
///
/// # Errors
/// Conflicting selection, unknown scenario, unloadable vehicle or tire.
pub fn select_cases(
    scenarios: &[i64],
    vehicle: Option<&Path>,
    tires: Option<&str>,
    default_all: bool,
) -> SimResult<Vec<Case>> {
    let base = load_vehicle(vehicle)?;
    if let Some(spec) = tires {
        if !scenarios.is_empty() {
            return Err(SimError::Inconsistent(
                "--tires and --scenario are mutually exclusive (a scenario fixes the tires)".into(),
            ));
        }
        return Ok(vec![Case::custom(&base, parse_tire_set(spec)?)]);
    }
    let numbers: Vec<i64> = if !scenarios.is_empty() {
        scenarios.to_vec()
    } else if vehicle.is_some() {
        return Ok(vec![Case::vehicle_as_given(base)]);
    } else if default_all {
        (1..=paper_scenarios().len() as i64).collect()
    } else {
        vec![1]
    };
    numbers
        .iter()
        .map(|&n| Case::scenario_on(&base, n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_selection_is_the_paper_scenarios() {
        let all = select_cases(&[], None, None, true).unwrap();
        assert_eq!(all.len(), 12);
        assert_eq!(all[3].scenario, Some(4));
        let one = select_cases(&[], None, None, false).unwrap();
        assert_eq!(one[0].scenario, Some(1));
    }

    #[test]
    fn vehicles_by_name_or_path() {
        let paper = load_vehicle(Some(Path::new("paper"))).unwrap();
        assert_eq!(paper, paper_vehicle());
        let nl = load_vehicle(Some(Path::new("sedan-nonlinear"))).unwrap();
        assert!(nl.has_nonlinear_elements());
        let e = load_vehicle(Some(Path::new("no-such-car")))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "unknown vehicle `no-such-car` (built-in vehicles: paper, sedan-nonlinear; or give a JSON file)"
        );
        assert!(!e.contains('\n'));
        // A path still reads the file.
        let dir = std::env::temp_dir().join(format!("ridesim-case-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("car.json");
        std::fs::write(&file, ridesim_model::SEDAN_NONLINEAR_VEHICLE_JSON).unwrap();
        assert_eq!(load_vehicle(Some(&file)).unwrap(), nl);
        let e = load_vehicle(Some(&dir.join("missing.json")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
        // A named vehicle selects that vehicle with its own tires.
        let cases = select_cases(&[], Some(Path::new("sedan-nonlinear")), None, false).unwrap();
        assert_eq!(cases.len(), 1);
        assert!(cases[0].vehicle.has_nonlinear_elements());
    }

    #[test]
    fn tires_and_scenarios_conflict() {
        let err = select_cases(&[1], None, Some("a,b"), false).unwrap_err();
        assert!(err.to_string().contains("mutually exclusive"), "{err}");
        let err = parse_tire_set("only-one").unwrap_err();
        assert!(err.to_string().contains("FRONT,REAR"), "{err}");
    }
}
