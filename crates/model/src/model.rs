//! Assembly of the 7-DOF equations of motion `M q̈ + C q̇ + K q = K_r y + C_r ẏ` from corner
//! geometry vectors, the state-space form, static equilibrium under gravity and the static tire
//! loads.
//!
//! Coordinates q = [heave, roll, pitch, FL, FR, RL, RR] (ISO 8855, measured from static
//! equilibrium). For corner i at (x_i, y_i) from the CG the geometry vector is
//! `G_i = e_heave + y_i e_roll − x_i e_pitch − e_i`, so `G_iᵀ q` is the body-corner displacement
//! minus the wheel displacement (suspension compression is its negative). Then
//!
//! ```text
//! K = Σ k_i G_i G_iᵀ + Σ k_ti e_i e_iᵀ + Σ_axles k_R g g ᵀ,   g = e_roll − (e_L − e_R)/w
//! C = Σ c_i G_i G_iᵀ + Σ c_ti e_i e_iᵀ
//! ```
//!
//! See docs/model.md for the derivation and every entry written out.

use crate::error::{ModelError, ModelResult};
use crate::params::{VehicleParams, check_finite, non_negative, positive};
use crate::suspension::SuspensionElements;
use crate::wheel::{Axle, Corners, Dof, Side, Wheel};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// 7×7 matrix over the model coordinates.
pub type Mat7 = SMatrix<f64, 7, 7>;
/// Vector over the model coordinates.
pub type Vec7 = SVector<f64, 7>;
/// 7×4 road-input matrix (coordinates × wheels).
pub type Mat7x4 = SMatrix<f64, 7, 4>;
/// 14×14 state matrix.
pub type Mat14 = SMatrix<f64, 14, 14>;
/// 14×8 state input matrix (inputs `[y; ẏ]`).
pub type Mat14x8 = SMatrix<f64, 14, 8>;

/// Standard gravity g_n, m/s² (ISO 80000-3).
pub const STANDARD_GRAVITY_M_PER_S2: f64 = 9.80665;

/// How the tire's contact with the road is modelled: which road each wheel sees.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Footprint {
    /// A point contact: the wheel sees the road height under its centre (the paper).
    #[default]
    Point,
    /// The road averaged over a contact patch of this length, m (a moving average along the
    /// wheel path; transfer sinc(n·L) at spatial frequency n).
    Length {
        /// Contact length L, m (> 0).
        length_m: f64,
    },
    /// The contact length from the tire's static deflection under the car's static load:
    /// L = 2·√(2·R·δ), δ = F_static / k_t, R the unloaded radius (the chord of the undeformed
    /// circle at the deflected depth, δ ≪ R), per wheel.
    StaticDeflection,
}

/// Options that change how a [`VehicleParams`] is turned into matrices.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelOptions {
    /// Include the tire damping c_t in C and C_r (default true). The seed paper leaves it out.
    pub tire_damping: bool,
    /// Replace each tire's damping by c_t = 2·ζ·√(k_t·m_u) for this damping ratio ζ of the
    /// wheel on its tire alone (k_t the tire's stiffness, m_u the corner's unsprung mass).
    /// Default none (the tire's own `damping_n_s_per_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tire_damping_ratio: Option<f64>,
    /// The contact model. Default a point contact.
    #[serde(default)]
    pub footprint: Footprint,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            tire_damping: true,
            tire_damping_ratio: None,
            footprint: Footprint::Point,
        }
    }
}

impl ModelOptions {
    /// The options with tire damping on or off and everything else default.
    pub fn with_tire_damping(tire_damping: bool) -> Self {
        ModelOptions {
            tire_damping,
            ..Default::default()
        }
    }
}

/// Everything the assembly needs to know about one corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CornerSpec {
    /// Longitudinal position from the CG x_i, m (front positive).
    pub x_m: f64,
    /// Lateral position from the CG y_i, m (left positive).
    pub y_m: f64,
    /// Unsprung mass of this wheel, kg.
    pub unsprung_mass_kg: f64,
    /// Suspension spring rate at the wheel, N/m.
    pub spring_n_per_m: f64,
    /// Suspension damper rate at the wheel, N·s/m.
    pub damper_n_s_per_m: f64,
    /// Tire vertical stiffness, N/m.
    pub tire_stiffness_n_per_m: f64,
    /// Tire vertical damping, N·s/m (0 when tire damping is switched off).
    pub tire_damping_n_s_per_m: f64,
}

/// Body (sprung mass) properties and anti-roll bars; with four [`CornerSpec`]s this defines a
/// model of any corner layout (also asymmetric ones, used to check against published sets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodySpec {
    /// Sprung mass, kg.
    pub sprung_mass_kg: f64,
    /// Roll inertia about the CG, kg·m².
    pub roll_inertia_kg_m2: f64,
    /// Pitch inertia about the CG, kg·m².
    pub pitch_inertia_kg_m2: f64,
    /// Front anti-roll bar torsional rate, N·m/rad.
    pub front_anti_roll_bar_n_m_per_rad: f64,
    /// Rear anti-roll bar torsional rate, N·m/rad.
    pub rear_anti_roll_bar_n_m_per_rad: f64,
}

impl BodySpec {
    /// Checks the body values: sprung mass and inertias finite and > 0, anti-roll bars finite
    /// and ≥ 0.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `body.<field>`, the value and the unit.
    pub fn validate(&self) -> ModelResult<()> {
        positive("body.sprung_mass_kg", self.sprung_mass_kg, "kg")?;
        positive("body.roll_inertia_kg_m2", self.roll_inertia_kg_m2, "kg·m²")?;
        positive(
            "body.pitch_inertia_kg_m2",
            self.pitch_inertia_kg_m2,
            "kg·m²",
        )?;
        non_negative(
            "body.front_anti_roll_bar_n_m_per_rad",
            self.front_anti_roll_bar_n_m_per_rad,
            "N·m/rad",
        )?;
        non_negative(
            "body.rear_anti_roll_bar_n_m_per_rad",
            self.rear_anti_roll_bar_n_m_per_rad,
            "N·m/rad",
        )
    }
}

impl CornerSpec {
    /// Checks the corner values: position finite, unsprung mass, spring rate and tire stiffness
    /// finite and > 0, damper and tire damping finite and ≥ 0.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `corners.<wheel>.<field>` (e.g.
    /// `corners.fl.spring_n_per_m`), the value and the unit.
    pub fn validate(&self, wheel: Wheel) -> ModelResult<()> {
        let field = |name: &str| format!("corners.{}.{name}", wheel.key());
        check_finite(&field("x_m"), self.x_m, "m")?;
        check_finite(&field("y_m"), self.y_m, "m")?;
        positive(&field("unsprung_mass_kg"), self.unsprung_mass_kg, "kg")?;
        positive(&field("spring_n_per_m"), self.spring_n_per_m, "N/m")?;
        non_negative(&field("damper_n_s_per_m"), self.damper_n_s_per_m, "N·s/m")?;
        positive(
            &field("tire_stiffness_n_per_m"),
            self.tire_stiffness_n_per_m,
            "N/m",
        )?;
        non_negative(
            &field("tire_damping_n_s_per_m"),
            self.tire_damping_n_s_per_m,
            "N·s/m",
        )
    }
}

/// The assembled linear 7-DOF model.
#[derive(Clone, Debug)]
pub struct Model {
    /// Body properties.
    pub body: BodySpec,
    /// Corner data (positions, masses, rates).
    pub corners: Corners<CornerSpec>,
    /// Mass matrix M (diagonal), kg and kg·m².
    pub mass: Mat7,
    /// Full stiffness matrix K (suspension + tires + bars).
    pub stiffness: Mat7,
    /// Full damping matrix C (suspension + tire damping if enabled).
    pub damping: Mat7,
    /// Suspension and anti-roll-bar stiffness only (no tire springs), for unilateral contact.
    pub suspension_stiffness: Mat7,
    /// Suspension damping only (no tire damping), for unilateral contact.
    pub suspension_damping: Mat7,
    /// Road stiffness input matrix K_r: generalised force per metre of road height under each wheel.
    pub road_stiffness: Mat7x4,
    /// Road damping input matrix C_r: generalised force per m/s of road height rate.
    pub road_damping: Mat7x4,
    /// Static deflection under gravity from the unloaded springs q_g (K q_g = −g m), m and rad.
    pub static_deflection: Vec7,
    /// Static tire loads F_st,i = −k_ti q_g,i, N (positive = compression).
    pub static_tire_load_n: Corners<f64>,
    /// Contact length of each tire, m (0 = point contact): the length of the road each wheel
    /// averages (see [`Footprint`]).
    pub footprint_length_m: Corners<f64>,
    /// The nonlinear suspension elements of each corner (damper curve, bump and rebound stops;
    /// none by default). The matrices above are the linear model: a corner's damper curve
    /// replaces its `damper_n_s_per_m` in the time-domain solver only, the stops act beyond
    /// their clearances. See docs/suspension.md.
    pub elements: Corners<SuspensionElements>,
}

fn unit(d: Dof) -> Vec7 {
    let mut v = Vec7::zeros();
    v[d.index()] = 1.0;
    v
}

impl Model {
    /// Builds the model of a (left/right symmetric) vehicle.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] if a parameter is out of range,
    /// [`ModelError::Numerical`] if K is singular.
    pub fn new(params: &VehicleParams, options: ModelOptions) -> ModelResult<Self> {
        params.validate()?;
        let corners = Corners::from_fn(|w| {
            let axle = w.axle();
            let tire = params.tires.tire(axle);
            let half_track = params.track_m(axle) / 2.0;
            CornerSpec {
                x_m: match axle {
                    Axle::Front => params.cg_to_front_axle_m,
                    Axle::Rear => -params.cg_to_rear_axle_m,
                },
                y_m: match w.side() {
                    Side::Left => half_track,
                    Side::Right => -half_track,
                },
                unsprung_mass_kg: params.unsprung_mass_kg(axle),
                spring_n_per_m: params.spring_n_per_m(axle),
                damper_n_s_per_m: params.damper_n_s_per_m(axle),
                tire_stiffness_n_per_m: tire.vertical_stiffness_n_per_m,
                tire_damping_n_s_per_m: match (options.tire_damping, options.tire_damping_ratio) {
                    (false, _) => 0.0,
                    (true, None) => tire.damping_n_s_per_m,
                    (true, Some(zeta)) => {
                        2.0 * zeta
                            * (tire.vertical_stiffness_n_per_m * params.unsprung_mass_kg(axle))
                                .sqrt()
                    }
                },
            }
        });
        if let Some(zeta) = options.tire_damping_ratio {
            crate::params::in_range("tire_damping_ratio", "tire_damping_ratio", zeta, "")?;
        }
        let body = BodySpec {
            sprung_mass_kg: params.sprung_mass_kg,
            roll_inertia_kg_m2: params.roll_inertia_kg_m2,
            pitch_inertia_kg_m2: params.pitch_inertia_kg_m2,
            front_anti_roll_bar_n_m_per_rad: params.front_anti_roll_bar_n_m_per_rad,
            rear_anti_roll_bar_n_m_per_rad: params.rear_anti_roll_bar_n_m_per_rad,
        };
        let mut model = Self::from_corners(body, corners)?;
        model.elements = Corners::from_fn(|w| params.suspension_elements(w.axle()));
        model.footprint_length_m = match options.footprint {
            Footprint::Point => Corners::from_fn(|_| 0.0),
            Footprint::Length { length_m } => {
                crate::params::in_range("footprint.length_m", "footprint_length_m", length_m, "m")?;
                Corners::from_fn(|_| length_m)
            }
            Footprint::StaticDeflection => {
                let mut l = Corners::from_fn(|_| 0.0);
                for w in Wheel::ALL {
                    let tire = params.tires.tire(w.axle());
                    let radius = tire.unloaded_radius()?;
                    let deflection = model.static_tire_load_n[w] / tire.vertical_stiffness_n_per_m;
                    l[w] = 2.0 * (2.0 * radius * deflection).sqrt();
                }
                l
            }
        };
        Ok(model)
    }

    /// Builds the model from explicit corner data (general positions, not necessarily symmetric).
    ///
    /// The body and corner values are checked like [`VehicleParams::validate`] does: masses,
    /// inertias, spring rates and tire stiffnesses finite and > 0, dampers, tire damping and
    /// anti-roll bars finite and ≥ 0, positions finite.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the first value out of range (`body.<field>` or
    /// `corners.<wheel>.<field>`) or a track width (y_left − y_right) that is not positive, or
    /// [`ModelError::Numerical`] if the stiffness matrix is not positive definite.
    pub fn from_corners(body: BodySpec, corners: Corners<CornerSpec>) -> ModelResult<Self> {
        body.validate()?;
        for (w, c) in corners.iter() {
            c.validate(w)?;
        }
        let mut mass = Mat7::zeros();
        mass[(Dof::Heave.index(), Dof::Heave.index())] = body.sprung_mass_kg;
        mass[(Dof::Roll.index(), Dof::Roll.index())] = body.roll_inertia_kg_m2;
        mass[(Dof::Pitch.index(), Dof::Pitch.index())] = body.pitch_inertia_kg_m2;
        let mut ks = Mat7::zeros();
        let mut cs = Mat7::zeros();
        let mut kt = Mat7::zeros();
        let mut ct = Mat7::zeros();
        let mut kr = Mat7x4::zeros();
        let mut cr = Mat7x4::zeros();
        for (w, c) in corners.iter() {
            let e = unit(w.dof());
            mass[(w.dof().index(), w.dof().index())] = c.unsprung_mass_kg;
            let g = unit(Dof::Heave) + unit(Dof::Roll) * c.y_m - unit(Dof::Pitch) * c.x_m - e;
            ks += g * g.transpose() * c.spring_n_per_m;
            cs += g * g.transpose() * c.damper_n_s_per_m;
            kt += e * e.transpose() * c.tire_stiffness_n_per_m;
            ct += e * e.transpose() * c.tire_damping_n_s_per_m;
            kr[(w.dof().index(), w.index())] = c.tire_stiffness_n_per_m;
            cr[(w.dof().index(), w.index())] = c.tire_damping_n_s_per_m;
        }
        for axle in Axle::ALL {
            let k_bar = match axle {
                Axle::Front => body.front_anti_roll_bar_n_m_per_rad,
                Axle::Rear => body.rear_anti_roll_bar_n_m_per_rad,
            };
            let (l, r) = axle.wheels();
            let track_m = corners[l].y_m - corners[r].y_m;
            if track_m <= 0.0 || !track_m.is_finite() {
                return Err(ModelError::InvalidParameter {
                    field: format!("{axle:?} track (y_left - y_right)").to_lowercase(),
                    value: track_m,
                    unit: "m",
                    requirement: "> 0",
                });
            }
            if k_bar != 0.0 {
                let g = unit(Dof::Roll) - (unit(l.dof()) - unit(r.dof())) / track_m;
                ks += g * g.transpose() * k_bar;
            }
        }
        let stiffness = ks + kt;
        let damping = cs + ct;
        // Gravity acts on the translational DOFs only (not on roll and pitch).
        let mut gravity_load = -mass.diagonal() * STANDARD_GRAVITY_M_PER_S2;
        gravity_load[Dof::Roll.index()] = 0.0;
        gravity_load[Dof::Pitch.index()] = 0.0;
        let chol = stiffness.cholesky().ok_or_else(|| {
            ModelError::Numerical("stiffness matrix K is not positive definite".into())
        })?;
        let static_deflection = chol.solve(&gravity_load);
        let static_tire_load_n =
            corners.map(|w, c| -c.tire_stiffness_n_per_m * static_deflection[w.dof().index()]);
        Ok(Model {
            body,
            corners,
            mass,
            stiffness,
            damping,
            suspension_stiffness: ks,
            suspension_damping: cs,
            road_stiffness: kr,
            road_damping: cr,
            static_deflection,
            static_tire_load_n,
            footprint_length_m: Corners::from_fn(|_| 0.0),
            elements: Corners::from_fn(|_| SuspensionElements::default()),
        })
    }

    /// Whether any corner has a nonlinear suspension element.
    pub fn has_nonlinear_elements(&self) -> bool {
        self.elements.0.iter().any(SuspensionElements::any)
    }

    /// The same model with these nonlinear suspension elements (validated: damper curves
    /// through (0, 0), stop curves from (0, 0), clearances in [0, 1] m).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `elements.<wheel>.<element>...`, the value and
    /// the unit.
    pub fn with_elements(mut self, elements: Corners<SuspensionElements>) -> ModelResult<Self> {
        for (w, e) in elements.iter() {
            let field = |name: &str| format!("elements.{}.{name}", w.key());
            if let Some(d) = &e.damper {
                d.validate_damper(&field("damper"))?;
            }
            if let Some(s) = &e.bump_stop {
                s.validate(&field("bump_stop"))?;
            }
            if let Some(s) = &e.rebound_stop {
                s.validate(&field("rebound_stop"))?;
            }
        }
        self.elements = elements;
        Ok(self)
    }

    /// Wheelbase from the corner positions (x_FL − x_RL), m.
    pub fn wheelbase_m(&self) -> f64 {
        self.corners[Wheel::FL].x_m - self.corners[Wheel::RL].x_m
    }

    /// Track width of an axle from the corner positions (y_left − y_right), m.
    pub fn track_m(&self, axle: Axle) -> f64 {
        let (l, r) = axle.wheels();
        self.corners[l].y_m - self.corners[r].y_m
    }

    /// Total weight carried by the tires, N (= g · total mass).
    pub fn total_weight_n(&self) -> f64 {
        (self.body.sprung_mass_kg
            + self
                .corners
                .0
                .iter()
                .map(|c| c.unsprung_mass_kg)
                .sum::<f64>())
            * STANDARD_GRAVITY_M_PER_S2
    }

    /// Geometry vector G_i of a corner (body-corner minus wheel displacement per unit q).
    pub fn geometry_vector(&self, wheel: Wheel) -> Vec7 {
        let c = &self.corners[wheel];
        unit(Dof::Heave) + unit(Dof::Roll) * c.y_m - unit(Dof::Pitch) * c.x_m - unit(wheel.dof())
    }

    /// First-order state-space form x = [q; q̇], u = [y; ẏ]:
    /// `A = [[0, I], [−M⁻¹K, −M⁻¹C]]`, `B = [[0, 0], [M⁻¹K_r, M⁻¹C_r]]`.
    pub fn state_space(&self) -> (Mat14, Mat14x8) {
        let minv = Mat7::from_diagonal(&self.mass.diagonal().map(|m| 1.0 / m));
        let mut a = Mat14::zeros();
        a.fixed_view_mut::<7, 7>(0, 7).copy_from(&Mat7::identity());
        a.fixed_view_mut::<7, 7>(7, 0)
            .copy_from(&(-minv * self.stiffness));
        a.fixed_view_mut::<7, 7>(7, 7)
            .copy_from(&(-minv * self.damping));
        let mut b = Mat14x8::zeros();
        b.fixed_view_mut::<7, 4>(7, 0)
            .copy_from(&(minv * self.road_stiffness));
        b.fixed_view_mut::<7, 4>(7, 4)
            .copy_from(&(minv * self.road_damping));
        (a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::paper_vehicle;
    use approx::assert_relative_eq;

    fn paper() -> Model {
        Model::new(&paper_vehicle(), ModelOptions::default()).unwrap()
    }

    #[test]
    fn matrices_symmetric_and_definite() {
        let m = paper();
        for mat in [m.mass, m.stiffness, m.damping] {
            assert_relative_eq!(mat, mat.transpose(), epsilon = 1e-9);
        }
        assert!(m.mass.cholesky().is_some());
        assert!(m.stiffness.cholesky().is_some());
        let ev = m.damping.symmetric_eigenvalues();
        let scale = m.damping.norm();
        assert!(ev.iter().all(|&e| e > -1e-12 * scale), "C not PSD: {ev}");
        // K q = 0 only for q = 0: smallest eigenvalue clearly positive.
        let kev = m.stiffness.symmetric_eigenvalues();
        assert!(kev.min() > 1e-6 * kev.max());
    }

    #[test]
    fn entries_match_closed_form_table() {
        // docs/model.md §3 entries, symmetric per-axle half tracks, with bars.
        let mut p = paper_vehicle();
        p.front_anti_roll_bar_n_m_per_rad = 12_000.0;
        p.rear_anti_roll_bar_n_m_per_rad = 5_000.0;
        let m = Model::new(&p, ModelOptions::default()).unwrap();
        let (kf, kr) = (p.front_spring_n_per_m, p.rear_spring_n_per_m);
        let (a1, a2) = (p.cg_to_front_axle_m, p.cg_to_rear_axle_m);
        let (bf, br) = (p.front_track_m / 2.0, p.rear_track_m / 2.0);
        let (wf, wr) = (p.front_track_m, p.rear_track_m);
        let (krf, krr) = (12_000.0, 5_000.0);
        let ktf = p.tires.front.vertical_stiffness_n_per_m;
        let k = |a: Dof, b: Dof| m.stiffness[(a.index(), b.index())];
        use Dof::*;
        assert_relative_eq!(k(Heave, Heave), 2.0 * kf + 2.0 * kr);
        assert_relative_eq!(
            k(Heave, Pitch),
            2.0 * a2 * kr - 2.0 * a1 * kf,
            epsilon = 1e-9
        );
        assert_relative_eq!(k(Heave, Roll), 0.0, epsilon = 1e-9);
        assert_relative_eq!(k(Roll, Pitch), 0.0, epsilon = 1e-9);
        assert_relative_eq!(k(Heave, WheelFL), -kf);
        assert_relative_eq!(k(Heave, WheelRR), -kr);
        assert_relative_eq!(
            k(Roll, Roll),
            2.0 * bf * bf * kf + 2.0 * br * br * kr + krf + krr,
            epsilon = 1e-9
        );
        assert_relative_eq!(k(Roll, WheelFL), -bf * kf - krf / wf, epsilon = 1e-9);
        assert_relative_eq!(k(Roll, WheelFR), bf * kf + krf / wf, epsilon = 1e-9);
        assert_relative_eq!(k(Roll, WheelRL), -br * kr - krr / wr, epsilon = 1e-9);
        assert_relative_eq!(
            k(Pitch, Pitch),
            2.0 * a1 * a1 * kf + 2.0 * a2 * a2 * kr,
            epsilon = 1e-9
        );
        assert_relative_eq!(k(Pitch, WheelFL), a1 * kf, epsilon = 1e-9);
        assert_relative_eq!(k(Pitch, WheelRL), -a2 * kr, epsilon = 1e-9);
        assert_relative_eq!(
            k(WheelFL, WheelFL),
            kf + ktf + krf / (wf * wf),
            epsilon = 1e-9
        );
        assert_relative_eq!(k(WheelFL, WheelFR), -krf / (wf * wf), epsilon = 1e-9);
        assert_relative_eq!(k(WheelRL, WheelRR), -krr / (wr * wr), epsilon = 1e-9);
        assert_relative_eq!(k(WheelFL, WheelRL), 0.0);
        let c = |a: Dof, b: Dof| m.damping[(a.index(), b.index())];
        let (cf, ctf) = (p.front_damper_n_s_per_m, p.tires.front.damping_n_s_per_m);
        assert_relative_eq!(c(WheelFL, WheelFL), cf + ctf);
        assert_relative_eq!(c(WheelFL, WheelFR), 0.0);
        assert_relative_eq!(m.road_stiffness[(WheelFL.index(), 0)], ktf);
        assert_relative_eq!(m.road_damping[(WheelFL.index(), 0)], ctf);
    }

    #[test]
    fn static_loads_match_lever_split_and_sum_to_weight() {
        let p = paper_vehicle();
        let m = paper();
        let g = STANDARD_GRAVITY_M_PER_S2;
        let l = p.wheelbase_m();
        let front =
            p.sprung_mass_kg * g * p.cg_to_rear_axle_m / (2.0 * l) + p.front_unsprung_mass_kg * g;
        let rear =
            p.sprung_mass_kg * g * p.cg_to_front_axle_m / (2.0 * l) + p.rear_unsprung_mass_kg * g;
        assert_relative_eq!(m.static_tire_load_n[Wheel::FL], front, max_relative = 1e-10);
        assert_relative_eq!(m.static_tire_load_n[Wheel::FR], front, max_relative = 1e-10);
        assert_relative_eq!(m.static_tire_load_n[Wheel::RL], rear, max_relative = 1e-10);
        let sum: f64 = m.static_tire_load_n.0.iter().sum();
        assert_relative_eq!(sum, m.total_weight_n(), max_relative = 1e-12);
    }

    #[test]
    fn from_corners_refuses_non_physical_values() {
        let base = paper();
        // (name, setter, unit, lowest allowed value: None = any finite value).
        type Corner = fn(&mut CornerSpec, f64);
        let corner_fields: [(&str, Corner, &str, Option<f64>); 7] = [
            ("x_m", |c, v| c.x_m = v, "m", None),
            ("y_m", |c, v| c.y_m = v, "m", None),
            (
                "unsprung_mass_kg",
                |c, v| c.unsprung_mass_kg = v,
                "kg",
                Some(f64::MIN_POSITIVE),
            ),
            (
                "spring_n_per_m",
                |c, v| c.spring_n_per_m = v,
                "N/m",
                Some(f64::MIN_POSITIVE),
            ),
            (
                "damper_n_s_per_m",
                |c, v| c.damper_n_s_per_m = v,
                "N·s/m",
                Some(0.0),
            ),
            (
                "tire_stiffness_n_per_m",
                |c, v| c.tire_stiffness_n_per_m = v,
                "N/m",
                Some(f64::MIN_POSITIVE),
            ),
            (
                "tire_damping_n_s_per_m",
                |c, v| c.tire_damping_n_s_per_m = v,
                "N·s/m",
                Some(0.0),
            ),
        ];
        for (name, set, unit, lowest) in corner_fields {
            let mut bad = vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
            match lowest {
                Some(0.0) => bad.push(-1.0),
                Some(_) => bad.extend([-1.0, 0.0]),
                None => {}
            }
            for value in bad {
                let mut corners = base.corners;
                set(&mut corners[Wheel::RR], value);
                let e = Model::from_corners(base.body, corners)
                    .unwrap_err()
                    .to_string();
                let field = format!("corners.rr.{name} must be ");
                assert!(e.starts_with(&field), "{e}");
                assert!(e.ends_with(&format!("got {value} {unit}")), "{e}");
            }
        }
        // Damping may be zero but not negative; positions may be negative.
        let mut corners = base.corners;
        corners[Wheel::FL].damper_n_s_per_m = -1.0;
        let e = Model::from_corners(base.body, corners)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "corners.fl.damper_n_s_per_m must be >= 0, got -1 N·s/m");
        type Body = fn(&mut BodySpec, f64);
        let body_fields: [(&str, Body, &str, bool); 5] = [
            ("sprung_mass_kg", |b, v| b.sprung_mass_kg = v, "kg", false),
            (
                "roll_inertia_kg_m2",
                |b, v| b.roll_inertia_kg_m2 = v,
                "kg·m²",
                false,
            ),
            (
                "pitch_inertia_kg_m2",
                |b, v| b.pitch_inertia_kg_m2 = v,
                "kg·m²",
                false,
            ),
            (
                "front_anti_roll_bar_n_m_per_rad",
                |b, v| b.front_anti_roll_bar_n_m_per_rad = v,
                "N·m/rad",
                true,
            ),
            (
                "rear_anti_roll_bar_n_m_per_rad",
                |b, v| b.rear_anti_roll_bar_n_m_per_rad = v,
                "N·m/rad",
                true,
            ),
        ];
        for (name, set, unit, zero_ok) in body_fields {
            let mut bad = vec![f64::NAN, f64::NEG_INFINITY, -2.0];
            if !zero_ok {
                bad.push(0.0);
            }
            for value in bad {
                let mut body = base.body;
                set(&mut body, value);
                let e = Model::from_corners(body, base.corners)
                    .unwrap_err()
                    .to_string();
                assert!(e.starts_with(&format!("body.{name} must be ")), "{e}");
                assert!(e.ends_with(&format!("got {value} {unit}")), "{e}");
            }
        }
        // A right wheel left of the left wheel: a negative track.
        let mut corners = base.corners;
        corners[Wheel::RL].y_m = -1.0;
        let e = Model::from_corners(base.body, corners)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("rear track (y_left - y_right) must be > 0, got"),
            "{e}"
        );
    }

    #[test]
    fn from_corners_of_valid_data_is_model_new_bit_for_bit() {
        let m = paper();
        let again = Model::from_corners(m.body, m.corners).unwrap();
        assert_eq!(again.stiffness, m.stiffness);
        assert_eq!(again.damping, m.damping);
        assert_eq!(again.static_deflection, m.static_deflection);
    }

    #[test]
    fn tire_damping_switch_only_changes_damping() {
        let p = paper_vehicle();
        let with = Model::new(&p, ModelOptions::with_tire_damping(true)).unwrap();
        let without = Model::new(&p, ModelOptions::with_tire_damping(false)).unwrap();
        assert_eq!(with.stiffness, without.stiffness);
        assert_eq!(without.road_damping, Mat7x4::zeros());
        assert!(with.damping != without.damping);
    }
}
