//! Frequency response of the linear model to road inputs:
//! `H(jω) = (K − ω² M + jω C)⁻¹ (K_r + jω C_r)`, the complex displacement response of every
//! coordinate per metre of road height under each wheel (the road-velocity term `C_r ẏ` is
//! folded in with ẏ = jω y).

use crate::model::Model;
use nalgebra::{Complex, SMatrix};
use std::f64::consts::PI;

/// Complex 7×4 frequency-response matrix (coordinates × wheels).
pub type Frf7x4 = SMatrix<Complex<f64>, 7, 4>;
/// Complex 7×7 matrix.
pub type CMat7 = SMatrix<Complex<f64>, 7, 7>;

impl Model {
    /// Displacement frequency response at `f_hz`: column w is the response of q to a unit
    /// harmonic road height under wheel w (and only there).
    ///
    /// Returns `None` only if the dynamic stiffness is singular (undamped system exactly at a
    /// natural frequency).
    pub fn frequency_response(&self, f_hz: f64) -> Option<Frf7x4> {
        let w = 2.0 * PI * f_hz;
        let dyn_stiffness = CMat7::from_fn(|i, j| {
            Complex::new(
                self.stiffness[(i, j)] - w * w * self.mass[(i, j)],
                w * self.damping[(i, j)],
            )
        });
        let rhs = Frf7x4::from_fn(|i, j| {
            Complex::new(self.road_stiffness[(i, j)], w * self.road_damping[(i, j)])
        });
        dyn_stiffness.lu().solve(&rhs)
    }
}

#[cfg(test)]
mod tests {
    use crate::model::{Model, ModelOptions};
    use crate::presets::paper_vehicle;
    use crate::wheel::Dof;

    #[test]
    fn static_limit_is_rigid_translation() {
        // At f → 0 a unit road height under all four wheels lifts everything by 1 m.
        let m = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
        let h = m.frequency_response(1e-6).unwrap();
        for d in Dof::ALL {
            let sum: nalgebra::Complex<f64> = (0..4).map(|w| h[(d.index(), w)]).sum();
            let expect = if matches!(d, Dof::Roll | Dof::Pitch) {
                0.0
            } else {
                1.0
            };
            assert!((sum.re - expect).abs() < 1e-6, "{d:?}: {sum}");
            assert!(sum.im.abs() < 1e-6);
        }
    }
}
