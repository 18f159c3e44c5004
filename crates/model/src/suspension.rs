//! Nonlinear suspension elements: a piecewise-linear damper curve and bump and rebound stops,
//! per axle and all optional (absent = the linear damper of the axle, no stops), with their
//! validation and evaluation (force and tangent slope).
//!
//! Signs (docs/suspension.md): the suspension **compression** s = z_wheel − z_body-corner is
//! positive when the wheel moves up towards the body (the negative of
//! `suspension_travel_m`), measured from static equilibrium; a force is positive when it
//! opposes compression (pushes the body up and the wheel down).
//!
//! - A damper curve gives the force against the compression velocity ṡ (m/s); it passes
//!   through (0, 0) and replaces the axle's linear damper.
//! - A bump stop gives no force until s exceeds its clearance, then `curve(s − clearance)`
//!   opposing compression.
//! - A rebound stop gives no force until the extension −s exceeds its clearance, then
//!   `curve(−s − clearance)` opposing extension (a negative compression-positive force).
//!
//! Curves are piecewise linear through their points and extrapolated linearly with the slope
//! of the end segments.

use crate::error::{ModelError, ModelResult};
use serde::{Deserialize, Serialize};

/// The most points a curve may have. A measured damper curve has tens to a few hundred; the
/// bound keeps a vehicle file's curves small and every segment search short (O(log n)).
pub const MAX_CURVE_POINTS: usize = 1000;

/// The steepest segment a damper curve may have, N·s/m: the largest linear damper rate of
/// [`crate::PHYSICAL_RANGES`] (`damper_n_s_per_m`, 1e6 N·s/m).
pub const MAX_DAMPER_CURVE_SLOPE_N_S_PER_M: f64 = 1e6;

/// The steepest segment a bump- or rebound-stop curve may have, N/m: the largest spring and tire
/// stiffness of [`crate::PHYSICAL_RANGES`] (`spring_n_per_m`, `vertical_stiffness_n_per_m`,
/// 1e8 N/m). A steeper segment is a rigid wall, not a stop: the time step cannot resolve it
/// (the average-acceleration Newmark scheme gains energy at each engagement of such a segment
/// and runs away, RK4's stability limit falls below any usable step).
pub const MAX_STOP_CURVE_SLOPE_N_PER_M: f64 = 1e8;

/// A piecewise-linear curve `[[x, y], ...]`: x strictly increasing, y non-decreasing, all
/// finite, at least two points; linear extrapolation beyond the end points with the slope of the
/// first and last segment. The units of x and y depend on where it is used (damper: m/s and N;
/// stop: m and N).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Curve {
    /// The points `[x, y]`.
    pub points: Vec<[f64; 2]>,
}

impl Curve {
    /// A curve through these points (not validated: see [`Curve::validate`]).
    pub fn new(points: Vec<[f64; 2]>) -> Self {
        Curve { points }
    }

    /// The segment of `x`: `i` such that x lies in [x_i, x_{i+1}) (0 below the first point, the
    /// last segment above the last point, 0 for a NaN). A valid curve has at least one segment.
    /// O(log n): [`Curve::segment_of`].
    #[inline]
    pub fn segment(&self, x: f64) -> usize {
        Self::segment_of(&self.points, x, |p| p[0])
    }

    /// The segment search shared by every evaluation of a curve (this crate's [`Curve::segment`]
    /// and the solver's prepared curves): among `points` (at least two) whose x, read by
    /// `x_of`, is strictly increasing, the `i` such that x lies in [x_i, x_{i+1}), 0 below the
    /// second point (and for a NaN `x`), the last segment (n − 2) from the last-but-one point
    /// on. A binary search over the interior breakpoints (O(log n), ≤ 10 comparisons at
    /// [`MAX_CURVE_POINTS`]), giving what a linear scan from the first segment gave.
    #[inline]
    pub fn segment_of<T>(points: &[T], x: f64, x_of: impl Fn(&T) -> f64) -> usize {
        // The number of interior breakpoints x_1 … x_{n−2} at or below x (none for NaN).
        points[1..points.len() - 1].partition_point(|p| x_of(p) <= x)
    }

    /// The value and slope dy/dx at `x` on segment `i` (extended linearly beyond its ends).
    #[inline]
    pub fn eval_on(&self, i: usize, x: f64) -> (f64, f64) {
        let [x0, y0] = self.points[i];
        let [x1, y1] = self.points[i + 1];
        let slope = (y1 - y0) / (x1 - x0);
        (y0 + slope * (x - x0), slope)
    }

    /// The value and slope dy/dx at `x`.
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        self.eval_on(self.segment(x), x)
    }

    /// The largest slope of any segment (the stiffest part of the curve), ≥ 0 for a valid curve.
    pub fn max_slope(&self) -> f64 {
        self.points
            .windows(2)
            .map(|w| (w[1][1] - w[0][1]) / (w[1][0] - w[0][0]))
            .fold(0.0, f64::max)
    }

    /// Checks the curve: two to [`MAX_CURVE_POINTS`] points, every coordinate finite, x strictly
    /// increasing and y non-decreasing (a passive element). `x_unit` and `y_unit` name the units
    /// in errors.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `field[i][0]` (an x) or `field[i][1]` (a y), the
    /// value and the unit, or `field` (with the number of points) for fewer than two or more
    /// than [`MAX_CURVE_POINTS`].
    pub fn validate(
        &self,
        field: &str,
        x_unit: &'static str,
        y_unit: &'static str,
    ) -> ModelResult<()> {
        if self.points.len() < 2 {
            return Err(ModelError::InvalidParameter {
                field: format!("{field} (number of points)"),
                value: self.points.len() as f64,
                unit: "points",
                requirement: "at least 2 points [x, y]",
            });
        }
        if self.points.len() > MAX_CURVE_POINTS {
            return Err(ModelError::InvalidParameter {
                field: format!("{field} (number of points)"),
                value: self.points.len() as f64,
                unit: "points",
                requirement: "at most 1000 points [x, y] (MAX_CURVE_POINTS)",
            });
        }
        for (i, [x, y]) in self.points.iter().enumerate() {
            crate::params::check_finite(&format!("{field}[{i}][0]"), *x, x_unit)?;
            crate::params::check_finite(&format!("{field}[{i}][1]"), *y, y_unit)?;
            // |x|, |y| beyond these bounds are not a road vehicle's (and would overflow the
            // solver's products).
            for (c, v, unit, max) in [(0, *x, x_unit, 1e3), (1, *y, y_unit, 1e8)] {
                if v.abs() > max {
                    return Err(ModelError::InvalidParameter {
                        field: format!("{field}[{i}][{c}]"),
                        value: v,
                        unit,
                        requirement: if c == 0 {
                            "in [-1e3, 1e3]"
                        } else {
                            "in [-1e8, 1e8]"
                        },
                    });
                }
            }
            if i > 0 {
                let [xp, yp] = self.points[i - 1];
                if *x <= xp {
                    return Err(ModelError::InvalidParameter {
                        field: format!("{field}[{i}][0]"),
                        value: *x,
                        unit: x_unit,
                        requirement: "greater than the previous point's x (strictly increasing)",
                    });
                }
                if *y < yp {
                    return Err(ModelError::InvalidParameter {
                        field: format!("{field}[{i}][1]"),
                        value: *y,
                        unit: y_unit,
                        requirement: ">= the previous point's force (non-decreasing: a passive element)",
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks the curve ([`Curve::validate`]) and that it contains the point (0, 0) exactly.
    fn validate_through_origin(
        &self,
        field: &str,
        x_unit: &'static str,
        y_unit: &'static str,
    ) -> ModelResult<()> {
        self.validate(field, x_unit, y_unit)?;
        match self.points.iter().position(|p| p[0] == 0.0) {
            Some(i) if self.points[i][1] == 0.0 => Ok(()),
            Some(i) => Err(ModelError::InvalidParameter {
                field: format!("{field}[{i}][1]"),
                value: self.points[i][1],
                unit: y_unit,
                requirement: "0 at x = 0 (the curve passes through [0, 0])",
            }),
            None => Err(ModelError::InvalidParameter {
                field: format!("{field}[0][0]"),
                value: self.points[0][0],
                unit: x_unit,
                requirement: "part of a curve that contains the point [0, 0]",
            }),
        }
    }

    /// Checks that no segment is steeper than `max` (`unit`), naming the first that is as
    /// `field[i-1]..[i] slope`.
    fn validate_slopes(
        &self,
        field: &str,
        max: f64,
        unit: &'static str,
        requirement: &'static str,
    ) -> ModelResult<()> {
        for (i, w) in self.points.windows(2).enumerate() {
            let slope = (w[1][1] - w[0][1]) / (w[1][0] - w[0][0]);
            // A slope that overflowed to infinity is refused by the comparison, a NaN by its test.
            if slope.is_nan() || slope > max {
                return Err(ModelError::InvalidParameter {
                    field: format!("{field}[{i}]..[{}] slope", i + 1),
                    value: slope,
                    unit,
                    requirement,
                });
            }
        }
        Ok(())
    }

    /// Checks a damper curve (force N vs compression velocity m/s): a valid curve through (0, 0)
    /// with no segment steeper than [`MAX_DAMPER_CURVE_SLOPE_N_S_PER_M`].
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the point (or the segment), the value and the
    /// unit.
    pub fn validate_damper(&self, field: &str) -> ModelResult<()> {
        self.validate_through_origin(field, "m/s", "N")?;
        self.validate_slopes(
            field,
            MAX_DAMPER_CURVE_SLOPE_N_S_PER_M,
            "N·s/m",
            "<= 1e6 N·s/m (the stiffest damper of the physical ranges)",
        )
    }
}

/// A bump or rebound stop: no force until the compression (bump) or extension (rebound) from
/// static equilibrium exceeds `clearance_m`, then `curve(penetration)` with penetration =
/// travel − clearance, m, and force in N; the curve starts at (0, 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSpec {
    /// Free travel from static equilibrium before the stop engages, m (≥ 0).
    pub clearance_m: f64,
    /// Force N against penetration m, `[[0, 0], [p1, F1], ...]`.
    pub curve: Curve,
}

impl StopSpec {
    /// The stop force for a travel `travel_m` towards the stop (compression for a bump stop,
    /// extension for a rebound stop), N (≥ 0), and its slope dF/d(travel), N/m.
    #[inline]
    pub fn force(&self, travel_m: f64) -> (f64, f64) {
        let p = travel_m - self.clearance_m;
        if p > 0.0 {
            self.curve.eval(p)
        } else {
            (0.0, 0.0)
        }
    }

    /// Checks the clearance (finite, in [0, 1] m) and the curve (valid, starting at (0, 0), no
    /// segment steeper than [`MAX_STOP_CURVE_SLOPE_N_PER_M`]).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming `field.clearance_m`, `field.curve[i][j]` or
    /// `field.curve[i]..[j] slope`, the value and the unit.
    pub fn validate(&self, field: &str) -> ModelResult<()> {
        let c = format!("{field}.clearance_m");
        crate::params::check_finite(&c, self.clearance_m, "m")?;
        if !(0.0..=1.0).contains(&self.clearance_m) {
            return Err(ModelError::InvalidParameter {
                field: c,
                value: self.clearance_m,
                unit: "m",
                requirement: "in [0, 1] m",
            });
        }
        let curve = format!("{field}.curve");
        self.curve.validate(&curve, "m", "N")?;
        let [p0, f0] = self.curve.points[0];
        if p0 != 0.0 || f0 != 0.0 {
            let (i, v) = if p0 != 0.0 { (0, p0) } else { (1, f0) };
            return Err(ModelError::InvalidParameter {
                field: format!("{curve}[0][{i}]"),
                value: v,
                unit: if i == 0 { "m" } else { "N" },
                requirement: "0 (a stop curve starts at [0, 0])",
            });
        }
        self.curve.validate_slopes(
            &curve,
            MAX_STOP_CURVE_SLOPE_N_PER_M,
            "N/m",
            "<= 1e8 N/m (the stiffest spring or tire of the physical ranges; a steeper stop is a rigid wall the time step cannot resolve)",
        )
    }
}

/// The nonlinear suspension elements of one corner (all optional).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SuspensionElements {
    /// Damper force N vs compression velocity m/s; replaces the corner's linear damper.
    pub damper: Option<Curve>,
    /// Bump stop (acts in compression).
    pub bump_stop: Option<StopSpec>,
    /// Rebound stop (acts in extension).
    pub rebound_stop: Option<StopSpec>,
}

impl SuspensionElements {
    /// Whether the corner has any nonlinear element.
    pub fn any(&self) -> bool {
        self.damper.is_some() || self.bump_stop.is_some() || self.rebound_stop.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bilinear() -> Curve {
        Curve::new(vec![[-0.2, -1200.0], [0.0, 0.0], [0.2, 400.0]])
    }

    #[test]
    fn evaluates_and_extrapolates_linearly() {
        let c = bilinear();
        assert_eq!(c.eval(0.1), (200.0, 2000.0));
        assert_eq!(c.eval(-0.1), (-600.0, 6000.0));
        // Beyond the end points with the end slopes.
        assert_eq!(c.eval(0.4), (800.0, 2000.0));
        assert_eq!(c.eval(-0.4), (-2400.0, 6000.0));
        assert_eq!(c.eval(0.0), (0.0, 2000.0));
        assert_eq!(c.max_slope(), 6000.0);
        let stop = StopSpec {
            clearance_m: 0.03,
            curve: Curve::new(vec![[0.0, 0.0], [0.01, 500.0], [0.02, 3000.0]]),
        };
        assert_eq!(stop.force(0.02), (0.0, 0.0));
        let (f, k) = stop.force(0.035);
        assert!(
            (f - 250.0).abs() < 1e-9 && (k - 5e4).abs() < 1e-6,
            "{f} {k}"
        );
        let (f, k) = stop.force(0.06);
        assert!(
            (f - 5500.0).abs() < 1e-9 && (k - 2.5e5).abs() < 1e-6,
            "{f} {k}"
        );
    }

    #[test]
    fn invalid_curves_are_refused_with_field_value_and_unit() {
        let cases: Vec<(Vec<[f64; 2]>, &str)> = vec![
            (
                vec![[0.0, 0.0]],
                "d (number of points) must be at least 2 points [x, y], got 1 points",
            ),
            (
                vec![[0.0, 0.0], [f64::NAN, 1.0]],
                "d[1][0] must be a finite number, got NaN m/s",
            ),
            (
                vec![[0.0, 0.0], [0.1, f64::INFINITY]],
                "d[1][1] must be a finite number, got inf N",
            ),
            (
                vec![[0.0, 0.0], [0.0, 1.0]],
                "d[1][0] must be greater than the previous point's x (strictly increasing), got 0 m/s",
            ),
            (
                vec![[0.0, 0.0], [0.1, -1.0]],
                "d[1][1] must be >= the previous point's force (non-decreasing: a passive element), got -1 N",
            ),
            (
                vec![[-0.1, -10.0], [0.1, 10.0]],
                "d[0][0] must be part of a curve that contains the point [0, 0], got -0.1 m/s",
            ),
            (
                vec![[-0.1, -10.0], [0.0, 5.0], [0.1, 10.0]],
                "d[1][1] must be 0 at x = 0 (the curve passes through [0, 0]), got 5 N",
            ),
            (
                vec![[0.0, 0.0], [1e4, 1.0]],
                "d[1][0] must be in [-1e3, 1e3], got 10000 m/s",
            ),
        ];
        for (points, want) in cases {
            let e = Curve::new(points)
                .validate_damper("d")
                .unwrap_err()
                .to_string();
            assert_eq!(e, want);
        }
        bilinear().validate_damper("d").unwrap();
        let stop = |c: f64, points: Vec<[f64; 2]>| StopSpec {
            clearance_m: c,
            curve: Curve::new(points),
        };
        let ok = vec![[0.0, 0.0], [0.01, 100.0]];
        stop(0.0, ok.clone()).validate("s").unwrap();
        for (s, want) in [
            (
                stop(-0.01, ok.clone()),
                "s.clearance_m must be in [0, 1] m, got -0.01 m",
            ),
            (
                stop(f64::NAN, ok.clone()),
                "s.clearance_m must be a finite number, got NaN m",
            ),
            (
                stop(0.02, vec![[0.001, 0.0], [0.01, 100.0]]),
                "s.curve[0][0] must be 0 (a stop curve starts at [0, 0]), got 0.001 m",
            ),
            (
                stop(0.02, vec![[0.0, 10.0], [0.01, 100.0]]),
                "s.curve[0][1] must be 0 (a stop curve starts at [0, 0]), got 10 N",
            ),
        ] {
            assert_eq!(s.validate("s").unwrap_err().to_string(), want);
        }
    }

    /// The linear scan the binary search replaced: the reference for
    /// `segment_search_is_the_linear_scan`.
    fn linear_segment(points: &[[f64; 2]], x: f64) -> usize {
        let last = points.len() - 2;
        let mut i = 0;
        while i < last && x >= points[i + 1][0] {
            i += 1;
        }
        i
    }

    /// The binary search gives the linear scan's segment for every x: below, at and between
    /// the breakpoints, beyond the ends, ±0, ±inf and NaN, for curves of 2 to 1000 points.
    #[test]
    fn segment_search_is_the_linear_scan() {
        for n in [2usize, 3, 4, 5, 6, 17, 64, 999, MAX_CURVE_POINTS] {
            let points: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let x = -1.0 + 2.0 * (i as f64 / (n - 1) as f64).powf(1.3);
                    [x, 10.0 * x]
                })
                .collect();
            let c = Curve::new(points.clone());
            let mut xs = vec![
                f64::NEG_INFINITY,
                -2.0,
                -0.0,
                0.0,
                2.0,
                f64::INFINITY,
                f64::NAN,
            ];
            for p in &points {
                xs.extend([p[0], p[0].next_down(), p[0].next_up()]);
            }
            for w in points.windows(2) {
                xs.push(0.5 * (w[0][0] + w[1][0]));
            }
            for x in xs {
                let want = linear_segment(&points, x);
                assert_eq!(c.segment(x), want, "n = {n}, x = {x}");
                assert_eq!(Curve::segment_of(&points, x, |p| p[0]), want);
            }
        }
        // Every segment of the largest curve, a thousand times each.
        let big = Curve::new(
            (0..MAX_CURVE_POINTS)
                .map(|i| [i as f64, i as f64])
                .collect(),
        );
        let mut sum = 0usize;
        for k in 0..1_000_000u64 {
            sum += big.segment((k % 1000) as f64 + 0.5);
        }
        assert_eq!(sum, 1000 * (0..999).sum::<usize>() + 1000 * 998);
    }

    /// The bounds on the curves: the number of points and the steepest segment, each refused in
    /// one line naming the field, the value, the unit and the limit; the limits are those of
    /// the physical ranges.
    #[test]
    fn curve_size_and_slope_are_bounded() {
        let range = |k: &str| {
            crate::PHYSICAL_RANGES
                .iter()
                .find(|(n, _)| *n == k)
                .unwrap()
                .1
                .max
        };
        assert_eq!(MAX_DAMPER_CURVE_SLOPE_N_S_PER_M, range("damper_n_s_per_m"));
        assert_eq!(MAX_STOP_CURVE_SLOPE_N_PER_M, range("spring_n_per_m"));
        assert_eq!(
            MAX_STOP_CURVE_SLOPE_N_PER_M,
            range("vertical_stiffness_n_per_m")
        );
        // The damper curve of 100 001 points, and one just past the limit.
        for n in [100_001usize, MAX_CURVE_POINTS + 1] {
            let points: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let v = -1.0 + 2.0 * i as f64 / (n - 1) as f64;
                    [v, 1000.0 * v]
                })
                .collect();
            let e = Curve::new(points).validate_damper("d").unwrap_err();
            assert_eq!(
                e.to_string(),
                format!(
                    "d (number of points) must be at most 1000 points [x, y] (MAX_CURVE_POINTS), got {n} points"
                )
            );
        }
        let at_limit: Vec<[f64; 2]> = (0..MAX_CURVE_POINTS)
            .map(|i| {
                let v = (i as f64 - 500.0) / 500.0;
                [v, 1000.0 * v]
            })
            .collect();
        Curve::new(at_limit).validate_damper("d").unwrap();
        // The stop curve: 1e17 N/m.
        let stop = StopSpec {
            clearance_m: 0.0,
            curve: Curve::new(vec![[0.0, 0.0], [1e-9, 1e8]]),
        };
        assert_eq!(
            stop.validate("front_rebound_stop").unwrap_err().to_string(),
            "front_rebound_stop.curve[0]..[1] slope must be <= 1e8 N/m (the stiffest spring or tire of the physical ranges; a steeper stop is a rigid wall the time step cannot resolve), got 1e17 N/m"
        );
        // The steepest segment is named, wherever it is; at the limit it is accepted.
        let stop = |points: Vec<[f64; 2]>| StopSpec {
            clearance_m: 0.01,
            curve: Curve::new(points),
        };
        stop(vec![[0.0, 0.0], [0.01, 1e6]]).validate("s").unwrap();
        let e = stop(vec![[0.0, 0.0], [0.01, 100.0], [0.010001, 1e6]])
            .validate("s")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.curve[1]..[2] slope must be <= 1e8 N/m"),
            "{e}"
        );
        // A slope that overflows to infinity is refused as such.
        let e = stop(vec![[0.0, 0.0], [1e-310, 1e8]])
            .validate("s")
            .unwrap_err()
            .to_string();
        assert!(e.ends_with("got inf N/m"), "{e}");
        // Damper curves: 1e6 N·s/m at most.
        Curve::new(vec![[-0.001, -1000.0], [0.0, 0.0], [0.001, 1000.0]])
            .validate_damper("d")
            .unwrap();
        let e = Curve::new(vec![[-1e-9, -1e8], [0.0, 0.0], [1.0, 100.0]])
            .validate_damper("d")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "d[0]..[1] slope must be <= 1e6 N·s/m (the stiffest damper of the physical ranges), got 1e17 N·s/m"
        );
    }
}
