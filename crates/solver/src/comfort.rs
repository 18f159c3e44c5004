//! ISO 2631-1:1997 frequency weighting Wk (vertical whole-body vibration): the analog weighting
//! |W(f)| for spectra, and a digital filter (bilinear transform of each analog section) for time
//! signals. Constants from ISO 2631-1 Annex A (see ../shared/reference/model.md §9).

use std::f64::consts::{PI, SQRT_2};

/// Wk band-limit and weighting constants (Hz, quality factors).
const F1: f64 = 0.4;
const F2: f64 = 100.0;
const F3: f64 = 12.5;
const F4: f64 = 12.5;
const Q4: f64 = 0.63;
const F5: f64 = 2.37;
const Q5: f64 = 0.91;
const F6: f64 = 3.35;
const Q6: f64 = 0.91;

/// One analog second-order section `(b2 s² + b1 s + b0) / (a2 s² + a1 s + a0)`.
#[derive(Clone, Copy, Debug)]
struct Analog {
    b: [f64; 3],
    a: [f64; 3],
}

/// The weighting's sections: (high-pass, a–v transition, upward step), and the band-limiting
/// low-pass.
fn sections() -> ([Analog; 3], Analog) {
    let (w1, w2, w3, w4, w5, w6) = (
        2.0 * PI * F1,
        2.0 * PI * F2,
        2.0 * PI * F3,
        2.0 * PI * F4,
        2.0 * PI * F5,
        2.0 * PI * F6,
    );
    let shaping = [
        // High-pass: 1 / (1 + √2 ω1/s + (ω1/s)²) = s² / (s² + √2 ω1 s + ω1²).
        Analog {
            b: [0.0, 0.0, 1.0],
            a: [w1 * w1, SQRT_2 * w1, 1.0],
        },
        // a–v transition: (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²).
        Analog {
            b: [1.0, 1.0 / w3, 0.0],
            a: [1.0, 1.0 / (Q4 * w4), 1.0 / (w4 * w4)],
        },
        // Upward step: (ω5/ω6)² (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²).
        Analog {
            b: [
                (w5 / w6).powi(2),
                (w5 / w6).powi(2) / (Q5 * w5),
                (w5 / w6).powi(2) / (w5 * w5),
            ],
            a: [1.0, 1.0 / (Q6 * w6), 1.0 / (w6 * w6)],
        },
    ];
    // Low-pass: 1 / (1 + √2 s/ω2 + (s/ω2)²).
    let low_pass = Analog {
        b: [1.0, 0.0, 0.0],
        a: [1.0, SQRT_2 / w2, 1.0 / (w2 * w2)],
    };
    (shaping, low_pass)
}

/// |Wk(f)|, the magnitude of the analog ISO 2631-1 Wk weighting at `f_hz` (band limits included).
pub fn wk_magnitude(f_hz: f64) -> f64 {
    let s = nalgebra::Complex::new(0.0, 2.0 * PI * f_hz);
    let (shaping, low_pass) = sections();
    shaping
        .iter()
        .chain([&low_pass])
        .map(|sec| {
            let num = sec.b[0] + sec.b[1] * s + sec.b[2] * s * s;
            let den = sec.a[0] + sec.a[1] * s + sec.a[2] * s * s;
            (num / den).norm()
        })
        .product()
}

/// One digital biquad in direct form II transposed.
#[derive(Clone, Copy, Debug)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    fn from_analog(sec: Analog, dt_s: f64) -> Self {
        // Bilinear transform s = K (1 − z⁻¹)/(1 + z⁻¹), K = 2/dt.
        let k = 2.0 / dt_s;
        let k2 = k * k;
        let [b0, b1, b2] = sec.b;
        let [a0, a1, a2] = sec.a;
        let nb = [
            b0 + b1 * k + b2 * k2,
            2.0 * b0 - 2.0 * b2 * k2,
            b0 - b1 * k + b2 * k2,
        ];
        let na = [
            a0 + a1 * k + a2 * k2,
            2.0 * a0 - 2.0 * a2 * k2,
            a0 - a1 * k + a2 * k2,
        ];
        Biquad {
            b: [nb[0] / na[0], nb[1] / na[0], nb[2] / na[0]],
            a: [na[1] / na[0], na[2] / na[0]],
            z: [0.0; 2],
        }
    }

    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// Digital ISO 2631-1 Wk filter for a signal sampled every `dt_s`.
///
/// Each analog section is discretised by the bilinear transform. The 100 Hz band-limiting
/// low-pass is applied only when the sampling rate is at least 10 × 100 Hz (below that it would
/// sit near the Nyquist frequency; ride content lies far below it).
#[derive(Clone, Debug)]
pub struct WkFilter {
    /// High-pass, a–v transition and upward step, in that order.
    stages: [Biquad; 3],
    /// The 100 Hz band-limiting low-pass, last, where the sampling rate allows it.
    low_pass: Option<Biquad>,
}

impl WkFilter {
    /// A filter for sample interval `dt_s` (s).
    pub fn new(dt_s: f64) -> Self {
        let include_low_pass = 1.0 / dt_s >= 10.0 * F2;
        let (stages, low_pass) = sections();
        WkFilter {
            stages: stages.map(|s| Biquad::from_analog(s, dt_s)),
            low_pass: include_low_pass.then(|| Biquad::from_analog(low_pass, dt_s)),
        }
    }

    /// Filters one sample (m/s² in, weighted m/s² out). The sections are fixed in number and
    /// held by value, so that a filter that is a local variable of a loop keeps its state in
    /// registers.
    #[inline]
    pub fn filter(&mut self, acc_m_per_s2: f64) -> f64 {
        let [s0, s1, s2] = &mut self.stages;
        let y = s2.step(s1.step(s0.step(acc_m_per_s2)));
        match &mut self.low_pass {
            Some(lp) => lp.step(y),
            None => y,
        }
    }

    /// The four sections side by side, for a filter run in the four lanes of a vector (one
    /// section a lane: high-pass, a–v transition, upward step, low-pass; without the low-pass
    /// the last lane is the identity `y = x`): `[b₀, b₁, b₂, a₁, a₂, z₀, z₁]`, each by lane.
    pub(crate) fn lanes(&self) -> [[f64; 4]; 7] {
        const IDENTITY: Biquad = Biquad {
            b: [1.0, 0.0, 0.0],
            a: [0.0, 0.0],
            z: [0.0, 0.0],
        };
        let [s0, s1, s2] = self.stages;
        let all = [s0, s1, s2, self.low_pass.unwrap_or(IDENTITY)];
        [
            all.map(|s| s.b[0]),
            all.map(|s| s.b[1]),
            all.map(|s| s.b[2]),
            all.map(|s| s.a[0]),
            all.map(|s| s.a[1]),
            all.map(|s| s.z[0]),
            all.map(|s| s.z[1]),
        ]
    }

    /// Sets the sections' states from lanes as [`WkFilter::lanes`] gives them (`z₀`, `z₁`).
    pub(crate) fn set_lanes(&mut self, z0: [f64; 4], z1: [f64; 4]) {
        for (i, s) in self.stages.iter_mut().enumerate() {
            s.z = [z0[i], z1[i]];
        }
        if let Some(lp) = &mut self.low_pass {
            lp.z = [z0[3], z1[3]];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analog_wk_matches_iso_table() {
        // |Wk| × 1000 at one-third-octave centres (model.md §9 regression values, within 1 % of
        // ISO 2631-1 Table 3).
        let table = [
            (0.5, 418.8),
            (1.0, 482.5),
            (2.0, 530.8),
            (4.0, 964.8),
            (5.0, 1039.2),
            (6.3, 1054.4),
            (8.0, 1037.4),
            (10.0, 988.4),
            (16.0, 774.3),
            (31.5, 403.1),
            (63.0, 185.7),
            (100.0, 88.7),
        ];
        for (f, w) in table {
            // Exact third-octave centre frequencies 10^(k/10).
            let fc = 10f64.powf((10.0 * f64::log10(f)).round() / 10.0);
            let got = 1000.0 * wk_magnitude(fc);
            assert!((got - w).abs() < 0.002 * w, "Wk({fc}) = {got}, want {w}");
        }
    }

    #[test]
    fn digital_filter_gain_matches_analog() {
        // Steady-state gain of the digital filter on a sine, at 1 kHz sampling.
        let dt = 1e-3;
        for f in [0.8, 2.0, 5.0, 12.0, 30.0] {
            let mut filt = WkFilter::new(dt);
            let n = (40.0 / dt) as usize;
            let mut sum2 = 0.0;
            let mut count = 0;
            for i in 0..n {
                let t = i as f64 * dt;
                let y = filt.filter((2.0 * PI * f * t).sin());
                if t > 20.0 {
                    sum2 += y * y;
                    count += 1;
                }
            }
            let gain = (2.0 * sum2 / count as f64).sqrt();
            let want = wk_magnitude(f);
            assert!(
                (gain - want).abs() < 0.01 * want + 1e-3,
                "f {f}: digital {gain}, analog {want}"
            );
        }
    }
}
