//! The recorder's own data types: what one step of a drive looks like to the recorder (no solver
//! types here), the static car geometry and the road surface shown in the 3D panel, and the pose
//! maths of the frame tree `world → body → wheel_*`.

use crate::error::{RecordError, RecordResult};
use ridesim_model::{Corners, Wheel};

/// Body (sprung mass) signals of one step, topic `/body`. Displacements from static equilibrium,
/// ISO 8855 axes (x forward, y left, z up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyFrame {
    /// Time since the start of the drive, s.
    pub t_s: f64,
    /// Distance travelled by the front axle since the start, m.
    pub distance_m: f64,
    /// Heave at the CG, m (up).
    pub heave_m: f64,
    /// Roll, rad (left side up).
    pub roll_rad: f64,
    /// Pitch, rad (nose down).
    pub pitch_rad: f64,
    /// Heave velocity, m/s.
    pub heave_rate_m_per_s: f64,
    /// Roll rate, rad/s.
    pub roll_rate_rad_per_s: f64,
    /// Pitch rate, rad/s.
    pub pitch_rate_rad_per_s: f64,
    /// Heave acceleration, m/s².
    pub heave_acc_m_per_s2: f64,
    /// Roll acceleration, rad/s².
    pub roll_acc_rad_per_s2: f64,
    /// Pitch acceleration, rad/s².
    pub pitch_acc_rad_per_s2: f64,
    /// Heave acceleration weighted with ISO 2631-1 Wk, m/s² (JSON field `heave_acc_wk_m_s2`).
    pub heave_acc_wk_m_per_s2: f64,
}

/// One wheel's signals at one step, topics `/wheel/fl` .. `/wheel/rr`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelFrame {
    /// Wheel vertical displacement from static equilibrium, m (up).
    pub hop_m: f64,
    /// Wheel vertical velocity, m/s.
    pub hop_rate_m_per_s: f64,
    /// Road height under the wheel, m.
    pub road_m: f64,
    /// Body displacement above this corner, m (up).
    pub body_corner_m: f64,
    /// Suspension travel = body corner − wheel, m (positive = extension).
    pub suspension_travel_m: f64,
    /// Tire deflection change = road − wheel, m (positive = more compression).
    pub tire_deflection_m: f64,
    /// Total tire load, N.
    pub tire_load_n: f64,
    /// Dynamic tire load = total − static, N.
    pub dynamic_load_n: f64,
    /// Whether the tire touches the road.
    pub in_contact: bool,
    /// The suspension elements' forces, recorded for a vehicle with nonlinear elements (damper
    /// curves, bump or rebound stops); `None` for a linear vehicle (the fields are left out).
    pub suspension: Option<SuspensionForces>,
}

/// The forces of a corner's suspension elements at one step, N (compression positive: a force
/// pushing the wheel down and the body up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SuspensionForces {
    /// Damper force, N (positive opposing compression).
    pub damper_force_n: f64,
    /// Bump-stop force, N (≥ 0; 0 until the compression exceeds the clearance).
    pub bump_stop_force_n: f64,
    /// Rebound-stop force, N (≥ 0, a magnitude; 0 until the extension exceeds the clearance).
    pub rebound_stop_force_n: f64,
}

/// Where the car is at one step, for the 3D topics (`/tf`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseFrame {
    /// World x of the body's CG (the road profile's distance axis), m.
    pub x_m: f64,
    /// Heave at the CG from static equilibrium, m (up).
    pub heave_m: f64,
    /// Roll, rad (left side up).
    pub roll_rad: f64,
    /// Pitch, rad (nose down).
    pub pitch_rad: f64,
    /// Wheel hop from static equilibrium, m (up), per wheel.
    pub wheel_hop_m: Corners<f64>,
}

/// Static geometry of the car as drawn in the 3D panel.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleGeometry {
    /// Wheel centre positions relative to the CG in body axes, `[x, y]`, m (x forward, y left).
    pub wheel_xy_m: Corners<[f64; 2]>,
    /// Wheel (tire) radius, m; the wheel centre sits this high above the road at rest.
    pub wheel_radius_m: f64,
    /// Wheel (tire) width, m.
    pub wheel_width_m: f64,
    /// Height of the CG above the road datum at static equilibrium, m.
    pub cg_height_m: f64,
    /// Extents of the body box `[length, width, height]`, m.
    pub body_size_m: [f64; 3],
    /// Centre of the body box in the body frame (origin at the CG), m.
    pub body_center_m: [f64; 3],
}

impl VehicleGeometry {
    /// A plausible passenger-car shape around the given wheel positions: 0.31 m wheels,
    /// 0.2 m wide, CG 0.55 m above the road, a box 0.9 m longer and 0.2 m wider than the
    /// wheelbase and track, 0.6 m high.
    pub fn passenger_car(wheel_xy_m: Corners<[f64; 2]>) -> Self {
        let xs = wheel_xy_m.0.map(|p| p[0]);
        let ys = wheel_xy_m.0.map(|p| p[1]);
        let max = |v: [f64; 4]| v.into_iter().fold(f64::NEG_INFINITY, f64::max);
        let min = |v: [f64; 4]| v.into_iter().fold(f64::INFINITY, f64::min);
        let (x_front, x_rear) = (max(xs), min(xs));
        let width = max(ys) - min(ys) + 0.2;
        VehicleGeometry {
            wheel_xy_m,
            wheel_radius_m: 0.31,
            wheel_width_m: 0.2,
            cg_height_m: 0.55,
            body_size_m: [x_front - x_rear + 1.8, width, 0.6],
            body_center_m: [(x_front + x_rear) / 2.0, (max(ys) + min(ys)) / 2.0, 0.15],
        }
    }

    /// Checks that every number is finite and every size positive.
    ///
    /// # Errors
    /// [`RecordError::Setup`] naming the field, its value and unit.
    pub fn validate(&self) -> RecordResult<()> {
        let positive = [
            ("wheel radius", self.wheel_radius_m),
            ("wheel width", self.wheel_width_m),
            ("body length", self.body_size_m[0]),
            ("body width", self.body_size_m[1]),
            ("body height", self.body_size_m[2]),
        ];
        for (what, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(RecordError::Setup(format!(
                    "{what} must be > 0 m, got {v} m"
                )));
            }
        }
        let finite = self
            .wheel_xy_m
            .0
            .iter()
            .flatten()
            .chain(&self.body_center_m)
            .chain(std::iter::once(&self.cg_height_m));
        for v in finite {
            if !v.is_finite() {
                return Err(RecordError::Setup(format!(
                    "vehicle geometry must be finite, got {v} m"
                )));
            }
        }
        Ok(())
    }
}

/// The road under both tracks, drawn in frame `world` (x along the road, z up).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RoadSurface {
    /// Sample spacing, m; sample i is at world x = `start_x_m + i · dx_m`.
    pub dx_m: f64,
    /// World x of sample 0, m.
    pub start_x_m: f64,
    /// Left-track heights, m.
    pub left_m: Vec<f64>,
    /// Right-track heights, m.
    pub right_m: Vec<f64>,
    /// Lateral position of the left track, m (y left).
    pub left_y_m: f64,
    /// Lateral position of the right track, m.
    pub right_y_m: f64,
}

impl RoadSurface {
    /// Keeps every n-th sample so that the spacing is at least `min_dx_m` (bounds the size of
    /// the `/scene` messages; the signal topics keep the full-resolution road height).
    #[must_use]
    pub fn decimated(mut self, min_dx_m: f64) -> Self {
        if self.dx_m > 0.0 && min_dx_m > self.dx_m {
            let stride = (min_dx_m / self.dx_m - 1e-9).ceil().max(1.0) as usize;
            self.left_m = self.left_m.iter().step_by(stride).copied().collect();
            self.right_m = self.right_m.iter().step_by(stride).copied().collect();
            self.dx_m *= stride as f64;
        }
        self
    }

    /// Checks spacing, equal track lengths and finite heights.
    ///
    /// # Errors
    /// [`RecordError::Setup`] naming the value and unit.
    pub fn validate(&self) -> RecordResult<()> {
        if !(self.dx_m.is_finite() && self.dx_m > 0.0) {
            return Err(RecordError::Setup(format!(
                "road sample spacing must be > 0 m, got {} m",
                self.dx_m
            )));
        }
        if self.left_m.len() != self.right_m.len() {
            return Err(RecordError::Setup(format!(
                "left and right road tracks differ in length ({} vs {} samples)",
                self.left_m.len(),
                self.right_m.len()
            )));
        }
        for (i, v) in self.left_m.iter().chain(&self.right_m).enumerate() {
            if !v.is_finite() {
                return Err(RecordError::Setup(format!(
                    "road height sample {i} is not finite ({v} m)"
                )));
            }
        }
        for v in [self.start_x_m, self.left_y_m, self.right_y_m] {
            if !v.is_finite() {
                return Err(RecordError::Setup(format!(
                    "road position must be finite, got {v} m"
                )));
            }
        }
        Ok(())
    }
}

/// Frame ids of the tree, as written in `/tf` and `/scene`.
pub const WORLD_FRAME: &str = "world";
/// The body frame (origin at the CG).
pub const BODY_FRAME: &str = "body";

/// Frame id of a wheel (`wheel_fl`, ...).
pub const fn wheel_frame(w: Wheel) -> &'static str {
    match w {
        Wheel::FL => "wheel_fl",
        Wheel::FR => "wheel_fr",
        Wheel::RL => "wheel_rl",
        Wheel::RR => "wheel_rr",
    }
}

/// Quaternion `[x, y, z, w]`.
pub(crate) type Quat = [f64; 4];

/// Rotation of the body: roll φ about x, then pitch θ about y (intrinsic yaw-pitch-roll with zero
/// yaw): q = q_y(θ) · q_x(φ). Positive θ about +y turns +x towards −z (nose down), positive φ
/// about +x turns +y towards +z (left side up), as in ISO 8855.
pub(crate) fn body_rotation(roll_rad: f64, pitch_rad: f64) -> Quat {
    let (sr, cr) = (roll_rad / 2.0).sin_cos();
    let (sp, cp) = (pitch_rad / 2.0).sin_cos();
    // q_y = (0, sp, 0, cp), q_x = (sr, 0, 0, cr); product q_y ⊗ q_x.
    [cp * sr, sp * cr, -sp * sr, cp * cr]
}

/// Rotates vector `v` by the inverse of unit quaternion `q`.
pub(crate) fn rotate_inverse(q: Quat, v: [f64; 3]) -> [f64; 3] {
    rotate([-q[0], -q[1], -q[2], q[3]], v)
}

/// Rotates vector `v` by unit quaternion `q`.
pub(crate) fn rotate(q: Quat, v: [f64; 3]) -> [f64; 3] {
    let (qx, qy, qz, qw) = (q[0], q[1], q[2], q[3]);
    // t = 2 q_vec × v; v' = v + w t + q_vec × t
    let t = [
        2.0 * (qy * v[2] - qz * v[1]),
        2.0 * (qz * v[0] - qx * v[2]),
        2.0 * (qx * v[1] - qy * v[0]),
    ];
    [
        v[0] + qw * t[0] + (qy * t[2] - qz * t[1]),
        v[1] + qw * t[1] + (qz * t[0] - qx * t[2]),
        v[2] + qw * t[2] + (qx * t[1] - qy * t[0]),
    ]
}

/// A transform `parent → child`: the child's origin and orientation in the parent frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Transform {
    pub translation: [f64; 3],
    pub rotation: Quat,
}

/// The five transforms of one step: world → body, then body → each wheel. The wheels move
/// vertically in the world (the model has no wheel kinematics) and stay upright, so their pose
/// relative to the tilted body is the inverse body rotation applied to the world offset.
pub(crate) fn transforms(g: &VehicleGeometry, p: &PoseFrame) -> (Transform, Corners<Transform>) {
    let q = body_rotation(p.roll_rad, p.pitch_rad);
    let body_t = [p.x_m, 0.0, g.cg_height_m + p.heave_m];
    let q_inv = [-q[0], -q[1], -q[2], q[3]];
    let wheels = Corners::from_fn(|w| {
        let [x, y] = g.wheel_xy_m[w];
        let world = [p.x_m + x, y, g.wheel_radius_m + p.wheel_hop_m[w]];
        let rel = [
            world[0] - body_t[0],
            world[1] - body_t[1],
            world[2] - body_t[2],
        ];
        Transform {
            translation: rotate_inverse(q, rel),
            rotation: q_inv,
        }
    });
    (
        Transform {
            translation: body_t,
            rotation: q,
        },
        wheels,
    )
}

/// A car (wheelbase 2.6 m, track 1.5 m) on 1 m of flat road, for the crate's unit tests.
#[cfg(test)]
pub(crate) fn test_car() -> (VehicleGeometry, RoadSurface) {
    let geometry = VehicleGeometry::passenger_car(Corners::from_fn(|w| match w {
        Wheel::FL => [1.2, 0.75],
        Wheel::FR => [1.2, -0.75],
        Wheel::RL => [-1.4, 0.75],
        Wheel::RR => [-1.4, -0.75],
    }));
    let road = RoadSurface {
        dx_m: 0.1,
        start_x_m: 0.0,
        left_m: vec![0.0; 10],
        right_m: vec![0.0; 10],
        left_y_m: 0.75,
        right_y_m: -0.75,
    };
    (geometry, road)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn rotation_signs_follow_iso_8855() {
        // Pitch nose down: the nose (+x) goes down.
        let q = body_rotation(0.0, 0.1);
        let nose = rotate(q, [1.0, 0.0, 0.0]);
        assert!(nose[2] < 0.0);
        // Roll left side up: +y goes up.
        let q = body_rotation(0.1, 0.0);
        let left = rotate(q, [0.0, 1.0, 0.0]);
        assert!(left[2] > 0.0);
        // Inverse undoes.
        let q = body_rotation(0.2, -0.3);
        let v = [0.3, -1.2, 0.7];
        assert!(close(rotate_inverse(q, rotate(q, v)), v));
        let n: f64 = q.iter().map(|c| c * c).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn wheel_world_position_is_recovered() {
        let g = VehicleGeometry::passenger_car(Corners::from_fn(|w| match w {
            Wheel::FL => [1.2, 0.75],
            Wheel::FR => [1.2, -0.75],
            Wheel::RL => [-1.4, 0.76],
            Wheel::RR => [-1.4, -0.76],
        }));
        let p = PoseFrame {
            x_m: 10.0,
            heave_m: 0.02,
            roll_rad: 0.03,
            pitch_rad: -0.02,
            wheel_hop_m: Corners([0.01, -0.02, 0.0, 0.005]),
        };
        let (body, wheels) = transforms(&g, &p);
        for w in Wheel::ALL {
            let t = wheels[w];
            let world = rotate(body.rotation, t.translation);
            let world = [
                world[0] + body.translation[0],
                world[1] + body.translation[1],
                world[2] + body.translation[2],
            ];
            let [x, y] = g.wheel_xy_m[w];
            assert!(close(world, [10.0 + x, y, 0.31 + p.wheel_hop_m[w]]));
            // Upright in the world: composed rotation is the identity.
            let up = rotate(body.rotation, rotate(t.rotation, [0.0, 0.0, 1.0]));
            assert!(close(up, [0.0, 0.0, 1.0]));
        }
    }
}
