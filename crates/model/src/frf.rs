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
        // Gaussian elimination with partial pivoting (largest |re| + |im|, as nalgebra's LU) on
        // the augmented matrix [K − ω²M + jωC | K_r + jωC_r], real and imaginary parts in
        // separate rows so that the row updates vectorise: the spectral solution evaluates
        // this at every grid point, and a general complex LU plus four triangular solves was
        // most of its cost.
        const N: usize = 7;
        const W: usize = 11;
        let mut re = [[0.0; W]; N];
        let mut im = [[0.0; W]; N];
        for i in 0..N {
            for j in 0..N {
                re[i][j] = self.stiffness[(i, j)] - w * w * self.mass[(i, j)];
                im[i][j] = w * self.damping[(i, j)];
            }
            for j in 0..4 {
                re[i][N + j] = self.road_stiffness[(i, j)];
                im[i][N + j] = w * self.road_damping[(i, j)];
            }
        }
        for k in 0..N {
            let p = (k..N)
                .max_by(|&a, &b| {
                    let na = re[a][k].abs() + im[a][k].abs();
                    let nb = re[b][k].abs() + im[b][k].abs();
                    na.total_cmp(&nb).then(b.cmp(&a))
                })
                .expect("rows left");
            if re[p][k] == 0.0 && im[p][k] == 0.0 {
                return None;
            }
            re.swap(k, p);
            im.swap(k, p);
            let (pr, pi) = (re[k][k], im[k][k]);
            let d = pr * pr + pi * pi;
            let (ir, ii) = (pr / d, -pi / d);
            let (rk, ik) = (re[k], im[k]);
            for i in k + 1..N {
                let (ar, ai) = (re[i][k], im[i][k]);
                let (mr, mi) = (ar * ir - ai * ii, ar * ii + ai * ir);
                for j in k + 1..W {
                    re[i][j] -= mr * rk[j] - mi * ik[j];
                    im[i][j] -= mr * ik[j] + mi * rk[j];
                }
            }
        }
        let mut h = Frf7x4::zeros();
        for c in 0..4 {
            for i in (0..N).rev() {
                let (mut xr, mut xi) = (re[i][N + c], im[i][N + c]);
                for j in i + 1..N {
                    let (hr, hi) = (h[(j, c)].re, h[(j, c)].im);
                    xr -= re[i][j] * hr - im[i][j] * hi;
                    xi -= re[i][j] * hi + im[i][j] * hr;
                }
                let (pr, pi) = (re[i][i], im[i][i]);
                let d = pr * pr + pi * pi;
                h[(i, c)] = Complex::new((xr * pr + xi * pi) / d, (xi * pr - xr * pi) / d);
            }
        }
        if h.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
            Some(h)
        } else {
            None
        }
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
