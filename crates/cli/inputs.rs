//! Loading of vehicles, tires and scenarios from built-in presets or user JSON files, and the
//! rule that turns `--scenario`, `--vehicle` and `--tires` into the list of cases to run.

use anyhow::{Context, Result, bail};
use ridesim_model::{
    Tire, TireSet, VehicleParams, find_tire, paper_scenario, paper_scenarios, paper_tires,
    paper_vehicle, scenario_tire_set,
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

/// Reads a text file, naming it in the error.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

/// The vehicle from `--vehicle FILE`, or the paper's vehicle.
pub fn load_vehicle(path: Option<&Path>) -> Result<VehicleParams> {
    match path {
        None => Ok(paper_vehicle()),
        Some(p) => {
            let text = read_text(p)?;
            Ok(VehicleParams::from_json(
                &text,
                &format!("vehicle file {}", p.display()),
            )?)
        }
    }
}

/// A tire given on the command line: a built-in tire name or a path to a JSON tire record.
pub fn load_tire(spec: &str, builtin: &[Tire]) -> Result<Tire> {
    let path = Path::new(spec);
    if spec.ends_with(".json") || path.is_file() {
        let text = read_text(path)?;
        let tire: Tire =
            serde_json::from_str(&text).with_context(|| format!("tire file {}", path.display()))?;
        tire.validate(&format!("tire file {}", path.display()))?;
        Ok(tire)
    } else {
        Ok(find_tire(builtin, spec)?)
    }
}

/// Parses `FRONT,REAR` into a tire set.
pub fn parse_tire_set(spec: &str) -> Result<TireSet> {
    let parts: Vec<&str> = spec.split(',').map(str::trim).collect();
    if parts.len() != 2 || parts.iter().any(|p| p.is_empty()) {
        bail!("--tires must be FRONT,REAR (two tire names or JSON files), got `{spec}`");
    }
    let builtin = paper_tires();
    Ok(TireSet {
        front: load_tire(parts[0], &builtin)?,
        rear: load_tire(parts[1], &builtin)?,
    })
}

/// The cases selected by the common options.
///
/// - `--tires F,R`: one custom case (on `--vehicle` or the paper vehicle); not with `--scenario`.
/// - `--scenario N...`: those paper scenarios (on `--vehicle` or the paper vehicle).
/// - `--vehicle FILE` alone: that vehicle with the tires in its file.
/// - nothing: `default_all` ? all 12 scenarios : scenario 1.
pub fn select_cases(
    scenarios: &[i64],
    vehicle: Option<&Path>,
    tires: Option<&str>,
    default_all: bool,
) -> Result<Vec<Case>> {
    let base = load_vehicle(vehicle)?;
    if let Some(spec) = tires {
        if !scenarios.is_empty() {
            bail!("--tires and --scenario are mutually exclusive (a scenario fixes the tires)");
        }
        let set = parse_tire_set(spec)?;
        let name = format!("custom: {} front, {} rear", set.front.name, set.rear.name);
        return Ok(vec![Case {
            scenario: None,
            name,
            vehicle: base.with_tires(set),
        }]);
    }
    let numbers: Vec<i64> = if !scenarios.is_empty() {
        scenarios.to_vec()
    } else if vehicle.is_some() {
        return Ok(vec![Case {
            scenario: None,
            name: format!("{} (tires from the vehicle file)", base.name),
            vehicle: base,
        }]);
    } else if default_all {
        (1..=paper_scenarios().len() as i64).collect()
    } else {
        vec![1]
    };
    let builtin = paper_tires();
    numbers
        .iter()
        .map(|&n| {
            let s = paper_scenario(n)?;
            let set = scenario_tire_set(&s, &builtin)?;
            Ok(Case {
                scenario: Some(s.scenario),
                name: s.name.clone(),
                vehicle: base.with_tires(set),
            })
        })
        .collect()
}
