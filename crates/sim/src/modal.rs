//! Modal analysis of cases (the paper's analysis): natural frequencies, damping ratios and
//! mass-normalised mode shapes per case, as serialised in the `ridesim modes` JSON contract, and
//! the paper's Fig. 4 heatmap of frequencies per mode and tire set.

use crate::case::Case;
use crate::error::SimResult;
use crate::plot::heatmap::Heatmap;
use ridesim_model::{Mode, ModeLabel, Model, ModelOptions};
use serde::Serialize;

/// Modal results of one case, as serialised in the JSON contract.
#[derive(Serialize, Debug, Clone)]
pub struct CaseModes {
    /// 1-based paper scenario number (null for a custom tire set).
    pub scenario: Option<usize>,
    /// Case description.
    pub name: String,
    /// Front tire name.
    pub front_tire: String,
    /// Rear tire name.
    pub rear_tire: String,
    /// Front tire vertical stiffness, N/m.
    pub front_tire_stiffness_n_per_m: f64,
    /// Rear tire vertical stiffness, N/m.
    pub rear_tire_stiffness_n_per_m: f64,
    /// Whether tire damping is in the model.
    pub tire_damping: bool,
    /// Modes sorted by undamped frequency.
    pub modes: Vec<ModeOut>,
    /// The vehicle analysed (for captions; not serialised).
    #[serde(skip)]
    pub vehicle: ridesim_model::VehicleParams,
}

/// One mode in the JSON contract.
#[derive(Serialize, Debug, Clone)]
pub struct ModeOut {
    /// Label (`bounce`, `pitch`, `roll`, `front_hop_in_phase`, ...).
    pub label: ModeLabel,
    /// Undamped natural frequency, Hz.
    pub undamped_hz: f64,
    /// Damped natural frequency, Hz (null when over-damped).
    pub damped_hz: Option<f64>,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Mass-normalised shape keyed by DOF.
    pub shape: ridesim_model::DofValues,
}

impl From<&Mode> for ModeOut {
    fn from(m: &Mode) -> Self {
        ModeOut {
            label: m.label,
            undamped_hz: m.undamped_hz,
            damped_hz: m.damped_hz,
            damping_ratio: m.damping_ratio,
            shape: m.shape,
        }
    }
}

/// Modal analysis of every case.
///
/// # Errors
/// An invalid vehicle or a numerical failure of the eigen solution.
pub fn analyse(cases: &[Case], options: ModelOptions) -> SimResult<Vec<CaseModes>> {
    cases
        .iter()
        .map(|c| {
            let model = Model::new(&c.vehicle, options)?;
            let modes = model.modes()?;
            Ok(CaseModes {
                scenario: c.scenario,
                name: c.name.clone(),
                front_tire: c.vehicle.tires.front.name.clone(),
                rear_tire: c.vehicle.tires.rear.name.clone(),
                front_tire_stiffness_n_per_m: c.vehicle.tires.front.vertical_stiffness_n_per_m,
                rear_tire_stiffness_n_per_m: c.vehicle.tires.rear.vertical_stiffness_n_per_m,
                tire_damping: options.tire_damping,
                modes: modes.iter().map(ModeOut::from).collect(),
                vehicle: c.vehicle.clone(),
            })
        })
        .collect()
}

/// The scenario number as text (`custom` for a custom tire set).
pub fn scenario_key(c: &CaseModes) -> String {
    c.scenario
        .map_or_else(|| "custom".to_string(), |n| n.to_string())
}

fn caption(results: &[CaseModes], tire_damping: bool) -> Vec<String> {
    let v = &results[0].vehicle;
    vec![
        format!(
            "7-DOF full car (heave, roll, pitch, 4 wheel hops): {}: sprung mass {} kg, unsprung {}/{} kg per wheel, tracks {}/{} m,",
            v.name,
            v.sprung_mass_kg,
            v.front_unsprung_mass_kg,
            v.rear_unsprung_mass_kg,
            v.front_track_m,
            v.rear_track_m
        ),
        format!(
            "springs {}/{} N/m per wheel, anti-roll bars {}/{} N·m/rad; undamped eig(K, M), modes matched across columns by label.",
            v.front_spring_n_per_m,
            v.rear_spring_n_per_m,
            v.front_anti_roll_bar_n_m_per_rad,
            v.rear_anti_roll_bar_n_m_per_rad
        ),
        format!(
            "Tire damping {} (it does not change undamped frequencies). Colour normalised per row. Made by ridesim modes --heatmap.",
            if tire_damping {
                "included"
            } else {
                "left out (as in the paper)"
            }
        ),
    ]
}

/// The heatmap of undamped frequencies: rows keyed by mode label when every case has each label
/// exactly once, otherwise by sorted mode index.
pub fn heatmap(results: &[CaseModes], tire_damping: bool) -> Heatmap {
    let first = &results[0];
    let labels_unique = results.iter().all(|c| {
        let mut l: Vec<_> = c.modes.iter().map(|m| m.label.key()).collect();
        l.sort_unstable();
        l.dedup();
        l.len() == c.modes.len()
            && first
                .modes
                .iter()
                .all(|m| c.modes.iter().any(|n| n.label == m.label))
    });
    let (rows, values): (Vec<String>, Vec<Vec<f64>>) = (0..first.modes.len())
        .map(|i| {
            if labels_unique {
                let label = first.modes[i].label;
                let vals = results
                    .iter()
                    .map(|c| {
                        c.modes
                            .iter()
                            .find(|m| m.label == label)
                            .map_or(f64::NAN, |m| m.undamped_hz)
                    })
                    .collect();
                (label.describe().to_string(), vals)
            } else {
                (
                    format!("mode {}", i + 1),
                    results.iter().map(|c| c.modes[i].undamped_hz).collect(),
                )
            }
        })
        .unzip();
    Heatmap {
        title: "Undamped natural frequencies [Hz] per mode and tire scenario".into(),
        caption: caption(results, tire_damping),
        rows,
        cols: results
            .iter()
            .map(|c| format!("S{}", scenario_key(c)))
            .collect(),
        values,
        decimals: 2,
    }
}
