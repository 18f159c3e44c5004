//! Vehicle and tire parameters as plain serde structs (SI units, unit in every name), their
//! validation, and JSON loading with `deny_unknown_fields`.

use crate::error::{ModelError, ModelResult};
use crate::suspension::{Curve, StopSpec, SuspensionElements};
use crate::wheel::Axle;
use serde::{Deserialize, Serialize};

/// Tire construction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Construction {
    /// Conventional radial tire.
    Conventional,
    /// Self-supporting run-flat tire (reinforced sidewalls).
    RunFlat,
}

/// One tire: identity, operating point and its vertical properties.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tire {
    /// Unique name used on the command line (e.g. `conventional-215-45r16-0.20mpa`).
    pub name: String,
    /// Size designation (e.g. `215/45 R16`).
    pub size: String,
    /// Construction (conventional or run-flat).
    pub construction: Construction,
    /// Inflation pressure, Pa (gauge).
    pub pressure_pa: f64,
    /// Vertical stiffness k_t, N/m (> 0).
    pub vertical_stiffness_n_per_m: f64,
    /// Vertical damping c_t, N·s/m (≥ 0), per tire.
    pub damping_n_s_per_m: f64,
    /// Unloaded (free) radius R, m. Default: from the size designation `W/A RD`,
    /// R = D·25.4/2 mm + W·A/100 mm (the rim radius plus the section height); see
    /// [`Tire::unloaded_radius_m`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unloaded_radius_m: Option<f64>,
}

/// The unloaded radius of a tire size `W/A RD` (e.g. `215/45 R16`: section width W mm, aspect
/// ratio A %, rim diameter D inches), m: D·25.4/2 mm + W·A/100 mm. Letters around the `R` (`ZR`,
/// `R16C`, run-flat suffixes) and a load index after the rim are ignored. `None` if the text is
/// not of that form.
pub fn radius_from_size_m(size: &str) -> Option<f64> {
    let (width, rest) = size.trim().split_once('/')?;
    let width: f64 = width.trim().parse().ok()?;
    let digits = |t: &str| -> String {
        t.chars()
            .skip_while(|c| !c.is_ascii_digit())
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect()
    };
    let aspect_text: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    let aspect: f64 = aspect_text.parse().ok()?;
    let after = &rest.trim_start()[aspect_text.len()..];
    let r = after.find(['R', 'r'])?;
    let rim: f64 = digits(&after[r..]).parse().ok()?;
    let radius_mm = rim * 25.4 / 2.0 + width * aspect / 100.0;
    (width > 0.0 && aspect > 0.0 && rim > 0.0 && radius_mm.is_finite())
        .then_some(radius_mm / 1000.0)
}

impl Tire {
    /// Checks that stiffness is positive and damping non-negative (all finite).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `<prefix>.<field>`.
    pub fn validate(&self, prefix: &str) -> ModelResult<()> {
        positive(
            &format!("{prefix}.vertical_stiffness_n_per_m"),
            self.vertical_stiffness_n_per_m,
            "N/m",
        )?;
        non_negative(
            &format!("{prefix}.damping_n_s_per_m"),
            self.damping_n_s_per_m,
            "N·s/m",
        )?;
        non_negative(&format!("{prefix}.pressure_pa"), self.pressure_pa, "Pa")?;
        if let Some(r) = self.unloaded_radius_m {
            positive(&format!("{prefix}.unloaded_radius_m"), r, "m")?;
        }
        for (field, value, unit) in [
            (
                "vertical_stiffness_n_per_m",
                self.vertical_stiffness_n_per_m,
                "N/m",
            ),
            ("damping_n_s_per_m", self.damping_n_s_per_m, "N·s/m"),
            ("pressure_pa", self.pressure_pa, "Pa"),
        ] {
            in_range(&format!("{prefix}.{field}"), field, value, unit)?;
        }
        if let Some(r) = self.unloaded_radius_m {
            in_range(
                &format!("{prefix}.unloaded_radius_m"),
                "unloaded_radius_m",
                r,
                "m",
            )?;
        }
        Ok(())
    }

    /// The unloaded radius, m: `unloaded_radius_m` if given, else from the size designation.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] if neither is usable.
    pub fn unloaded_radius(&self) -> ModelResult<f64> {
        if let Some(r) = self.unloaded_radius_m {
            return Ok(r);
        }
        radius_from_size_m(&self.size).ok_or_else(|| ModelError::Parse {
            what: format!("tire {}", self.name),
            message: format!(
                "cannot tell the unloaded radius from the size `{}` (expected W/A RD, e.g. 215/45 R16): give unloaded_radius_m",
                self.size
            ),
        })
    }
}

/// A tire set: the tire fitted to the front axle and the one fitted to the rear axle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TireSet {
    /// Tire on both front wheels.
    pub front: Tire,
    /// Tire on both rear wheels.
    pub rear: Tire,
}

impl TireSet {
    /// The tire of an axle.
    pub fn tire(&self, axle: Axle) -> &Tire {
        match axle {
            Axle::Front => &self.front,
            Axle::Rear => &self.rear,
        }
    }
}

fn default_zero() -> f64 {
    0.0
}

/// Chassis parameters of the 7-DOF full car (left/right symmetric, CG on the centreline).
///
/// Per-corner quantities (springs, dampers, unsprung masses) are per wheel; the anti-roll bars
/// are torsional rates per axle. Tires are given as a [`TireSet`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Human-readable name of the vehicle.
    pub name: String,
    /// Sprung (body) mass m, kg.
    pub sprung_mass_kg: f64,
    /// Body roll inertia I_x about the CG, kg·m².
    pub roll_inertia_kg_m2: f64,
    /// Body pitch inertia I_y about the CG, kg·m².
    pub pitch_inertia_kg_m2: f64,
    /// Unsprung mass per front wheel m_f, kg.
    pub front_unsprung_mass_kg: f64,
    /// Unsprung mass per rear wheel m_r, kg.
    pub rear_unsprung_mass_kg: f64,
    /// Horizontal distance CG → front axle a1, m.
    pub cg_to_front_axle_m: f64,
    /// Horizontal distance CG → rear axle a2, m.
    pub cg_to_rear_axle_m: f64,
    /// Full front track width w_f (wheel centre to wheel centre), m.
    pub front_track_m: f64,
    /// Full rear track width w_r, m.
    pub rear_track_m: f64,
    /// Front suspension spring rate per wheel k_f (at the wheel), N/m.
    pub front_spring_n_per_m: f64,
    /// Rear suspension spring rate per wheel k_r, N/m.
    pub rear_spring_n_per_m: f64,
    /// Front damper rate per wheel c_f, N·s/m.
    pub front_damper_n_s_per_m: f64,
    /// Rear damper rate per wheel c_r, N·s/m.
    pub rear_damper_n_s_per_m: f64,
    /// Front anti-roll bar torsional rate k_Rf, N·m/rad (default 0 = no bar).
    #[serde(default = "default_zero")]
    pub front_anti_roll_bar_n_m_per_rad: f64,
    /// Rear anti-roll bar torsional rate k_Rr, N·m/rad (default 0 = no bar).
    #[serde(default = "default_zero")]
    pub rear_anti_roll_bar_n_m_per_rad: f64,
    /// The tires fitted (front and rear).
    pub tires: TireSet,
    /// Front damper curve per wheel: force N (positive opposing compression) vs compression
    /// velocity m/s (positive = wheel moving up towards the body), `[[v, F], ...]` through
    /// (0, 0). Replaces `front_damper_n_s_per_m` in the time-domain solver. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_damper_curve: Option<Curve>,
    /// Rear damper curve per wheel (as `front_damper_curve`). Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rear_damper_curve: Option<Curve>,
    /// Front bump stop per wheel (acts when the compression from static exceeds its
    /// clearance). Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_bump_stop: Option<StopSpec>,
    /// Rear bump stop per wheel. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rear_bump_stop: Option<StopSpec>,
    /// Front rebound stop per wheel (acts when the extension from static exceeds its
    /// clearance). Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_rebound_stop: Option<StopSpec>,
    /// Rear rebound stop per wheel. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rear_rebound_stop: Option<StopSpec>,
}

pub(crate) fn check_finite(field: &str, value: f64, unit: &'static str) -> ModelResult<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            field: field.to_string(),
            value,
            unit,
            requirement: "a finite number",
        })
    }
}

pub(crate) fn positive(field: &str, value: f64, unit: &'static str) -> ModelResult<()> {
    check_finite(field, value, unit)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            field: field.to_string(),
            value,
            unit,
            requirement: "> 0",
        })
    }
}

/// The physical range of a vehicle or tire parameter: generous bounds that every road vehicle
/// satisfies (from a 10 kg toy to a 100 t truck). A value outside is refused as non-physical:
/// the model would still compute, but with infinite accelerations or overflowing loads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicalRange {
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// The requirement as the error message states it.
    pub requirement: &'static str,
}

/// The physical ranges of [`VehicleParams`] and [`Tire`] fields, by field name (the same name in
/// every prefix: `tires.front.vertical_stiffness_n_per_m` uses `vertical_stiffness_n_per_m`).
pub const PHYSICAL_RANGES: [(&str, PhysicalRange); 14] = {
    const fn r(min: f64, max: f64, requirement: &'static str) -> PhysicalRange {
        PhysicalRange {
            min,
            max,
            requirement,
        }
    }
    [
        ("sprung_mass_kg", r(10.0, 1e5, "in [10, 1e5] kg")),
        ("unsprung_mass_kg", r(0.5, 5e3, "in [0.5, 5e3] kg")),
        ("inertia_kg_m2", r(0.1, 1e7, "in [0.1, 1e7] kg·m²")),
        ("cg_to_axle_m", r(0.05, 20.0, "in [0.05, 20] m")),
        ("track_m", r(0.1, 10.0, "in [0.1, 10] m")),
        ("spring_n_per_m", r(100.0, 1e8, "in [100, 1e8] N/m")),
        ("damper_n_s_per_m", r(0.0, 1e6, "in [0, 1e6] N·s/m")),
        (
            "anti_roll_bar_n_m_per_rad",
            r(0.0, 1e8, "in [0, 1e8] N·m/rad"),
        ),
        (
            "vertical_stiffness_n_per_m",
            r(1e3, 1e8, "in [1e3, 1e8] N/m"),
        ),
        ("damping_n_s_per_m", r(0.0, 1e5, "in [0, 1e5] N·s/m")),
        ("pressure_pa", r(0.0, 1e7, "in [0, 1e7] Pa")),
        ("unloaded_radius_m", r(0.05, 3.0, "in [0.05, 3] m")),
        ("tire_damping_ratio", r(0.0, 2.0, "in [0, 2]")),
        ("footprint_length_m", r(1e-3, 2.0, "in [1e-3, 2] m")),
    ]
};

/// Checks `value` of `field` against the physical range `kind` of [`PHYSICAL_RANGES`].
pub(crate) fn in_range(field: &str, kind: &str, value: f64, unit: &'static str) -> ModelResult<()> {
    check_finite(field, value, unit)?;
    let Some((_, r)) = PHYSICAL_RANGES.iter().find(|(k, _)| *k == kind) else {
        return Ok(());
    };
    if (r.min..=r.max).contains(&value) {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            field: field.to_string(),
            value,
            unit,
            requirement: r.requirement,
        })
    }
}

pub(crate) fn non_negative(field: &str, value: f64, unit: &'static str) -> ModelResult<()> {
    check_finite(field, value, unit)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter {
            field: field.to_string(),
            value,
            unit,
            requirement: ">= 0",
        })
    }
}

impl VehicleParams {
    /// Wheelbase L = a1 + a2, m.
    pub fn wheelbase_m(&self) -> f64 {
        self.cg_to_front_axle_m + self.cg_to_rear_axle_m
    }

    /// Track width of an axle, m.
    pub fn track_m(&self, axle: Axle) -> f64 {
        match axle {
            Axle::Front => self.front_track_m,
            Axle::Rear => self.rear_track_m,
        }
    }

    /// Unsprung mass per wheel of an axle, kg.
    pub fn unsprung_mass_kg(&self, axle: Axle) -> f64 {
        match axle {
            Axle::Front => self.front_unsprung_mass_kg,
            Axle::Rear => self.rear_unsprung_mass_kg,
        }
    }

    /// Suspension spring rate per wheel of an axle, N/m.
    pub fn spring_n_per_m(&self, axle: Axle) -> f64 {
        match axle {
            Axle::Front => self.front_spring_n_per_m,
            Axle::Rear => self.rear_spring_n_per_m,
        }
    }

    /// Damper rate per wheel of an axle, N·s/m.
    pub fn damper_n_s_per_m(&self, axle: Axle) -> f64 {
        match axle {
            Axle::Front => self.front_damper_n_s_per_m,
            Axle::Rear => self.rear_damper_n_s_per_m,
        }
    }

    /// Anti-roll bar torsional rate of an axle, N·m/rad.
    pub fn anti_roll_bar_n_m_per_rad(&self, axle: Axle) -> f64 {
        match axle {
            Axle::Front => self.front_anti_roll_bar_n_m_per_rad,
            Axle::Rear => self.rear_anti_roll_bar_n_m_per_rad,
        }
    }

    /// The nonlinear suspension elements of an axle (damper curve, bump and rebound stops).
    pub fn suspension_elements(&self, axle: Axle) -> SuspensionElements {
        let (damper, bump, rebound) = match axle {
            Axle::Front => (
                &self.front_damper_curve,
                &self.front_bump_stop,
                &self.front_rebound_stop,
            ),
            Axle::Rear => (
                &self.rear_damper_curve,
                &self.rear_bump_stop,
                &self.rear_rebound_stop,
            ),
        };
        SuspensionElements {
            damper: damper.clone(),
            bump_stop: bump.clone(),
            rebound_stop: rebound.clone(),
        }
    }

    /// Whether any nonlinear suspension element is given.
    pub fn has_nonlinear_elements(&self) -> bool {
        Axle::ALL.iter().any(|&a| self.suspension_elements(a).any())
    }

    /// Checks every parameter against its physical range.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] for the first field out of range, naming the field, the
    /// value and the unit.
    pub fn validate(&self) -> ModelResult<()> {
        positive("sprung_mass_kg", self.sprung_mass_kg, "kg")?;
        positive("roll_inertia_kg_m2", self.roll_inertia_kg_m2, "kg·m²")?;
        positive("pitch_inertia_kg_m2", self.pitch_inertia_kg_m2, "kg·m²")?;
        positive("front_unsprung_mass_kg", self.front_unsprung_mass_kg, "kg")?;
        positive("rear_unsprung_mass_kg", self.rear_unsprung_mass_kg, "kg")?;
        positive("cg_to_front_axle_m", self.cg_to_front_axle_m, "m")?;
        positive("cg_to_rear_axle_m", self.cg_to_rear_axle_m, "m")?;
        positive("front_track_m", self.front_track_m, "m")?;
        positive("rear_track_m", self.rear_track_m, "m")?;
        positive("front_spring_n_per_m", self.front_spring_n_per_m, "N/m")?;
        positive("rear_spring_n_per_m", self.rear_spring_n_per_m, "N/m")?;
        non_negative(
            "front_damper_n_s_per_m",
            self.front_damper_n_s_per_m,
            "N·s/m",
        )?;
        non_negative("rear_damper_n_s_per_m", self.rear_damper_n_s_per_m, "N·s/m")?;
        non_negative(
            "front_anti_roll_bar_n_m_per_rad",
            self.front_anti_roll_bar_n_m_per_rad,
            "N·m/rad",
        )?;
        non_negative(
            "rear_anti_roll_bar_n_m_per_rad",
            self.rear_anti_roll_bar_n_m_per_rad,
            "N·m/rad",
        )?;
        for (field, kind, value, unit) in [
            (
                "sprung_mass_kg",
                "sprung_mass_kg",
                self.sprung_mass_kg,
                "kg",
            ),
            (
                "roll_inertia_kg_m2",
                "inertia_kg_m2",
                self.roll_inertia_kg_m2,
                "kg·m²",
            ),
            (
                "pitch_inertia_kg_m2",
                "inertia_kg_m2",
                self.pitch_inertia_kg_m2,
                "kg·m²",
            ),
            (
                "front_unsprung_mass_kg",
                "unsprung_mass_kg",
                self.front_unsprung_mass_kg,
                "kg",
            ),
            (
                "rear_unsprung_mass_kg",
                "unsprung_mass_kg",
                self.rear_unsprung_mass_kg,
                "kg",
            ),
            (
                "cg_to_front_axle_m",
                "cg_to_axle_m",
                self.cg_to_front_axle_m,
                "m",
            ),
            (
                "cg_to_rear_axle_m",
                "cg_to_axle_m",
                self.cg_to_rear_axle_m,
                "m",
            ),
            ("front_track_m", "track_m", self.front_track_m, "m"),
            ("rear_track_m", "track_m", self.rear_track_m, "m"),
            (
                "front_spring_n_per_m",
                "spring_n_per_m",
                self.front_spring_n_per_m,
                "N/m",
            ),
            (
                "rear_spring_n_per_m",
                "spring_n_per_m",
                self.rear_spring_n_per_m,
                "N/m",
            ),
            (
                "front_damper_n_s_per_m",
                "damper_n_s_per_m",
                self.front_damper_n_s_per_m,
                "N·s/m",
            ),
            (
                "rear_damper_n_s_per_m",
                "damper_n_s_per_m",
                self.rear_damper_n_s_per_m,
                "N·s/m",
            ),
            (
                "front_anti_roll_bar_n_m_per_rad",
                "anti_roll_bar_n_m_per_rad",
                self.front_anti_roll_bar_n_m_per_rad,
                "N·m/rad",
            ),
            (
                "rear_anti_roll_bar_n_m_per_rad",
                "anti_roll_bar_n_m_per_rad",
                self.rear_anti_roll_bar_n_m_per_rad,
                "N·m/rad",
            ),
        ] {
            in_range(field, kind, value, unit)?;
        }
        self.tires.front.validate("tires.front")?;
        self.tires.rear.validate("tires.rear")?;
        for (field, curve) in [
            ("front_damper_curve", &self.front_damper_curve),
            ("rear_damper_curve", &self.rear_damper_curve),
        ] {
            if let Some(c) = curve {
                c.validate_damper(field)?;
            }
        }
        for (field, stop) in [
            ("front_bump_stop", &self.front_bump_stop),
            ("rear_bump_stop", &self.rear_bump_stop),
            ("front_rebound_stop", &self.front_rebound_stop),
            ("rear_rebound_stop", &self.rear_rebound_stop),
        ] {
            if let Some(s) = stop {
                s.validate(field)?;
            }
        }
        Ok(())
    }

    /// Parses a vehicle from JSON (unknown fields rejected) and validates it.
    ///
    /// # Errors
    /// [`ModelError::Parse`] with serde's message, or [`ModelError::InvalidParameter`].
    pub fn from_json(text: &str, what: &str) -> ModelResult<Self> {
        let v: Self = serde_json::from_str(text).map_err(|e| ModelError::Parse {
            what: what.to_string(),
            message: e.to_string(),
        })?;
        v.validate()?;
        Ok(v)
    }

    /// The same vehicle with another tire set.
    pub fn with_tires(&self, tires: TireSet) -> Self {
        VehicleParams {
            tires,
            ..self.clone()
        }
    }
}

/// Parses a list of tires from JSON and validates each.
///
/// # Errors
/// [`ModelError::Parse`] or [`ModelError::InvalidParameter`] (naming `tires[i].field`).
pub fn tires_from_json(text: &str, what: &str) -> ModelResult<Vec<Tire>> {
    let tires: Vec<Tire> = serde_json::from_str(text).map_err(|e| ModelError::Parse {
        what: what.to_string(),
        message: e.to_string(),
    })?;
    for (i, t) in tires.iter().enumerate() {
        t.validate(&format!("tires[{i}]"))?;
    }
    Ok(tires)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Model, ModelOptions};
    use crate::presets::paper_vehicle;

    type Field = (
        &'static str,
        fn(&mut VehicleParams) -> &mut f64,
        &'static str,
        bool,
    );

    /// Every numeric field: its name in errors, an accessor, its unit and whether 0 is allowed.
    const FIELDS: &[Field] = &[
        ("sprung_mass_kg", |p| &mut p.sprung_mass_kg, "kg", false),
        (
            "roll_inertia_kg_m2",
            |p| &mut p.roll_inertia_kg_m2,
            "kg·m²",
            false,
        ),
        (
            "pitch_inertia_kg_m2",
            |p| &mut p.pitch_inertia_kg_m2,
            "kg·m²",
            false,
        ),
        (
            "front_unsprung_mass_kg",
            |p| &mut p.front_unsprung_mass_kg,
            "kg",
            false,
        ),
        (
            "rear_unsprung_mass_kg",
            |p| &mut p.rear_unsprung_mass_kg,
            "kg",
            false,
        ),
        (
            "cg_to_front_axle_m",
            |p| &mut p.cg_to_front_axle_m,
            "m",
            false,
        ),
        (
            "cg_to_rear_axle_m",
            |p| &mut p.cg_to_rear_axle_m,
            "m",
            false,
        ),
        ("front_track_m", |p| &mut p.front_track_m, "m", false),
        ("rear_track_m", |p| &mut p.rear_track_m, "m", false),
        (
            "front_spring_n_per_m",
            |p| &mut p.front_spring_n_per_m,
            "N/m",
            false,
        ),
        (
            "rear_spring_n_per_m",
            |p| &mut p.rear_spring_n_per_m,
            "N/m",
            false,
        ),
        (
            "front_damper_n_s_per_m",
            |p| &mut p.front_damper_n_s_per_m,
            "N·s/m",
            true,
        ),
        (
            "rear_damper_n_s_per_m",
            |p| &mut p.rear_damper_n_s_per_m,
            "N·s/m",
            true,
        ),
        (
            "front_anti_roll_bar_n_m_per_rad",
            |p| &mut p.front_anti_roll_bar_n_m_per_rad,
            "N·m/rad",
            true,
        ),
        (
            "rear_anti_roll_bar_n_m_per_rad",
            |p| &mut p.rear_anti_roll_bar_n_m_per_rad,
            "N·m/rad",
            true,
        ),
        (
            "tires.front.vertical_stiffness_n_per_m",
            |p| &mut p.tires.front.vertical_stiffness_n_per_m,
            "N/m",
            false,
        ),
        (
            "tires.front.damping_n_s_per_m",
            |p| &mut p.tires.front.damping_n_s_per_m,
            "N·s/m",
            true,
        ),
        (
            "tires.front.pressure_pa",
            |p| &mut p.tires.front.pressure_pa,
            "Pa",
            true,
        ),
        (
            "tires.rear.vertical_stiffness_n_per_m",
            |p| &mut p.tires.rear.vertical_stiffness_n_per_m,
            "N/m",
            false,
        ),
        (
            "tires.rear.damping_n_s_per_m",
            |p| &mut p.tires.rear.damping_n_s_per_m,
            "N·s/m",
            true,
        ),
        (
            "tires.rear.pressure_pa",
            |p| &mut p.tires.rear.pressure_pa,
            "Pa",
            true,
        ),
    ];

    #[test]
    fn every_numeric_field_is_checked() {
        // 21 numeric fields: 16 of the vehicle, 3 of each tire minus the non-numeric ones.
        assert_eq!(FIELDS.len(), 21);
        for &(name, get, unit, zero_ok) in FIELDS {
            let mut bad = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0];
            if !zero_ok {
                bad.push(0.0);
            }
            for value in bad {
                let mut p = paper_vehicle();
                *get(&mut p) = value;
                let e = p.validate().unwrap_err();
                let ModelError::InvalidParameter { field, unit: u, .. } = &e else {
                    panic!("{name} = {value}: {e:?}")
                };
                assert_eq!((field.as_str(), *u), (name, unit), "{e}");
                let text = e.to_string();
                assert!(
                    text.starts_with(&format!("{name} must be "))
                        && text.ends_with(&format!("got {value} {unit}"))
                        && !text.contains('\n'),
                    "{text}"
                );
                // Model::new refuses it with the same error.
                let e2 = Model::new(&p, ModelOptions::default()).unwrap_err();
                assert_eq!(e2.to_string(), text);
            }
            // Zero where allowed, and a positive value in the physical range, pass; a value far
            // beyond any road vehicle (1e30, e.g. a damper of 1e30 N·s/m) is refused.
            let mut p = paper_vehicle();
            let nominal = *get(&mut p);
            *get(&mut p) = if zero_ok { 0.0 } else { 1.01 * nominal };
            p.validate().unwrap();
            *get(&mut p) = 1e30;
            let e = p.validate().unwrap_err().to_string();
            assert!(e.starts_with(&format!("{name} must be in [")), "{e}");
        }
    }

    #[test]
    fn bad_suspension_elements_in_json_name_the_field() {
        let base: serde_json::Value =
            serde_json::from_str(crate::SEDAN_NONLINEAR_VEHICLE_JSON).unwrap();
        let cases: [(&str, serde_json::Value, &str); 6] = [
            (
                "rear_damper_curve",
                serde_json::json!([[-1.0, -100.0], [0.0, 0.0], [0.5, -10.0]]),
                "rear_damper_curve[2][1] must be >= the previous point's force (non-decreasing: a passive element), got -10 N",
            ),
            (
                "front_damper_curve",
                serde_json::json!([[0.1, 10.0], [0.5, 100.0]]),
                "front_damper_curve[0][0] must be part of a curve that contains the point [0, 0], got 0.1 m/s",
            ),
            (
                "front_bump_stop",
                serde_json::json!({"clearance_m": -0.01, "curve": [[0, 0], [0.01, 100]]}),
                "front_bump_stop.clearance_m must be in [0, 1] m, got -0.01 m",
            ),
            (
                "rear_rebound_stop",
                serde_json::json!({"clearance_m": 0.05, "curve": [[0, 0]]}),
                "rear_rebound_stop.curve (number of points) must be at least 2 points [x, y], got 1 points",
            ),
            (
                "front_rebound_stop",
                serde_json::json!({"clearance_m": 0.05, "curve": [[0, 0], [0.01, 100], [0.01, 200]]}),
                "front_rebound_stop.curve[2][0] must be greater than the previous point's x (strictly increasing), got 0.01 m",
            ),
            (
                "rear_bump_stop",
                serde_json::json!({"clearance_m": 0.05, "curve": [[0, 5], [0.01, 100]]}),
                "rear_bump_stop.curve[0][1] must be 0 (a stop curve starts at [0, 0]), got 5 N",
            ),
        ];
        for (field, value, want) in cases {
            let mut v = base.clone();
            v[field] = value;
            let e = VehicleParams::from_json(&v.to_string(), "car.json")
                .unwrap_err()
                .to_string();
            assert_eq!(e, want);
            // One line.
            assert!(!e.contains('\n'));
        }
        // Unknown fields inside a stop are refused; a stop without its curve too.
        let mut v = base.clone();
        v["front_bump_stop"]["stiffness"] = 1.0.into();
        let e = VehicleParams::from_json(&v.to_string(), "car.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `stiffness`"), "{e}");
        let mut v = base;
        v["front_bump_stop"] = serde_json::json!({"clearance_m": 0.03});
        let e = VehicleParams::from_json(&v.to_string(), "car.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing field `curve`"), "{e}");
    }

    #[test]
    fn bad_values_in_json_name_the_field() {
        let mut v: serde_json::Value = serde_json::from_str(crate::PAPER_VEHICLE_JSON).unwrap();
        v["tires"]["rear"]["vertical_stiffness_n_per_m"] = (-5.0).into();
        let e = VehicleParams::from_json(&v.to_string(), "car.json")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "tires.rear.vertical_stiffness_n_per_m must be > 0, got -5 N/m"
        );
        let tires = r#"[{"name": "t", "size": "s", "construction": "conventional",
            "pressure_pa": 2e5, "vertical_stiffness_n_per_m": 2e5, "damping_n_s_per_m": -1}]"#;
        let e = tires_from_json(tires, "tires.json")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "tires[0].damping_n_s_per_m must be >= 0, got -1 N·s/m");
    }
}
