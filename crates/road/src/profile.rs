//! A two-track road profile on a uniform grid, and its CSV form (`s_m,left_m,right_m`).

use crate::error::{RoadError, RoadResult, positive};
use std::fmt::Write as _;

/// Left and right wheel-path heights on a uniform grid: sample i is at s = i·dx_m.
#[derive(Clone, Debug, PartialEq)]
pub struct TwoTrackProfile {
    /// Sample spacing Δx, m.
    pub dx_m: f64,
    /// Left wheel-path height z_L(i·Δx), m (z up).
    pub left_m: Vec<f64>,
    /// Right wheel-path height z_R(i·Δx), m (z up).
    pub right_m: Vec<f64>,
}

impl TwoTrackProfile {
    /// Builds a profile, checking the spacing and that both tracks have the same length ≥ 2.
    ///
    /// # Errors
    /// `dx_m` not positive and finite, tracks of different or too short length, non-finite
    /// heights.
    pub fn new(dx_m: f64, left_m: Vec<f64>, right_m: Vec<f64>) -> RoadResult<Self> {
        positive("dx_m", dx_m, "m")?;
        if left_m.len() != right_m.len() || left_m.len() < 2 {
            return Err(RoadError::Inconsistent(format!(
                "a road profile needs two tracks of equal length >= 2 samples, got {} and {}",
                left_m.len(),
                right_m.len()
            )));
        }
        if let Some(i) = left_m.iter().chain(&right_m).position(|v| !v.is_finite()) {
            return Err(RoadError::Inconsistent(format!(
                "road profile height {i} is not finite"
            )));
        }
        Ok(TwoTrackProfile {
            dx_m,
            left_m,
            right_m,
        })
    }

    /// Number of samples per track.
    pub fn len(&self) -> usize {
        self.left_m.len()
    }

    /// Whether the profile has no samples.
    pub fn is_empty(&self) -> bool {
        self.left_m.is_empty()
    }

    /// Position of the last sample, m: (len − 1)·Δx.
    pub fn length_m(&self) -> f64 {
        self.len().saturating_sub(1) as f64 * self.dx_m
    }

    /// Position of sample `i`, m, rounded to 1 nm for printing.
    pub fn s_m(&self, i: usize) -> f64 {
        (i as f64 * self.dx_m * 1e9).round() / 1e9
    }

    /// The CSV text: header `s_m,left_m,right_m`, one row per sample; heights are printed in
    /// the shortest form that reads back to the same f64.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(self.len() * 48 + 32);
        s.push_str("s_m,left_m,right_m\n");
        for i in 0..self.len() {
            let _ = writeln!(s, "{},{},{}", self.s_m(i), self.left_m[i], self.right_m[i]);
        }
        s
    }

    /// Reads a CSV with (at least) the columns `s_m`, `left_m` and `right_m`, in any order.
    /// Blank lines and lines starting with `#` are skipped. The spacing must be uniform: every
    /// s_m within 1e-6·Δx (+1e-9 m) of s_0 + i·Δx with Δx = (s_last − s_0)/(rows − 1).
    ///
    /// # Errors
    /// [`RoadError::Profile`] naming `what`, the line and the problem: missing column, wrong
    /// number of fields, non-numeric or non-finite value, fewer than 2 rows, decreasing or
    /// non-uniform s_m.
    pub fn from_csv(text: &str, what: &str) -> RoadResult<Self> {
        let err = |line: usize, message: String| RoadError::Profile {
            what: what.to_string(),
            line,
            message,
        };
        let mut rows = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let (hline, header) = rows
            .next()
            .ok_or_else(|| err(1, "empty file: expected a header s_m,left_m,right_m".into()))?;
        let names: Vec<&str> = header
            .split(',')
            .map(|f| f.trim().trim_matches('"'))
            .collect();
        let col = |name: &str| {
            names.iter().position(|n| *n == name).ok_or_else(|| {
                err(
                    hline,
                    format!("missing column `{name}` (header must contain s_m,left_m,right_m, got `{header}`)"),
                )
            })
        };
        let (cs, cl, cr) = (col("s_m")?, col("left_m")?, col("right_m")?);
        let (mut s, mut left, mut right) = (Vec::new(), Vec::new(), Vec::new());
        let mut lines = Vec::new();
        for (ln, row) in rows {
            let fields: Vec<&str> = row.split(',').map(str::trim).collect();
            if fields.len() != names.len() {
                return Err(err(
                    ln,
                    format!(
                        "expected {} fields like the header, got {}",
                        names.len(),
                        fields.len()
                    ),
                ));
            }
            let num = |c: usize| -> RoadResult<f64> {
                let f = fields[c];
                match f.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(err(
                        ln,
                        format!("column `{}` is not a finite number: `{f}`", names[c]),
                    )),
                }
            };
            s.push(num(cs)?);
            left.push(num(cl)?);
            right.push(num(cr)?);
            lines.push(ln);
        }
        if s.len() < 2 {
            return Err(err(
                hline,
                format!("need at least 2 data rows, got {}", s.len()),
            ));
        }
        let n = s.len();
        let dx = (s[n - 1] - s[0]) / (n - 1) as f64;
        if dx.is_nan() || dx <= 0.0 {
            return Err(err(
                lines[n - 1],
                format!(
                    "s_m must increase, got s_m = {} m after {} m at the first row",
                    s[n - 1],
                    s[0]
                ),
            ));
        }
        let tol = 1e-6 * dx + 1e-9;
        for (i, &si) in s.iter().enumerate() {
            let expect = s[0] + i as f64 * dx;
            if (si - expect).abs() > tol {
                return Err(err(
                    lines[i],
                    format!(
                        "non-uniform spacing: s_m = {si} m, expected {expect} m for a uniform dx_m = {dx} m"
                    ),
                ));
            }
        }
        TwoTrackProfile::new(dx, left, right)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_is_exact() {
        let p = TwoTrackProfile::new(0.05, vec![0.1, -2e-3, 1.0 / 3.0], vec![0.0, 5e-7, -0.25])
            .unwrap();
        let text = p.to_csv();
        assert!(text.starts_with("s_m,left_m,right_m\n0,0.1,0\n0.05,"));
        let q = TwoTrackProfile::from_csv(&text, "t.csv").unwrap();
        assert_eq!(p.left_m, q.left_m);
        assert_eq!(p.right_m, q.right_m);
        assert!((q.dx_m - 0.05).abs() < 1e-15);
        // Columns in another order plus an extra column.
        let q = TwoTrackProfile::from_csv("# c\nright_m,x,s_m,left_m\n1,9,10,2\n3,9,10.5,4\n", "t")
            .unwrap();
        assert_eq!(
            (q.left_m, q.right_m, q.dx_m),
            (vec![2.0, 4.0], vec![1.0, 3.0], 0.5)
        );
    }

    #[test]
    fn bad_csv_is_one_line_error() {
        let cases = [
            ("", "empty"),
            ("s_m,left_m\n0,1\n", "missing column `right_m`"),
            (
                "s_m,left_m,right_m\n0,1,2\n0.1,x,2\n",
                "line 3: column `left_m` is not a finite number: `x`",
            ),
            ("s_m,left_m,right_m\n0,1,2\n0.1,1\n", "expected 3 fields"),
            ("s_m,left_m,right_m\n0,1,2\n", "at least 2"),
            (
                "s_m,left_m,right_m\n0,1,2\n0.1,1,2\n0.3,1,2\n",
                "non-uniform spacing",
            ),
            ("s_m,left_m,right_m\n1,1,2\n0,1,2\n", "must increase"),
        ];
        for (text, needle) in cases {
            let e = TwoTrackProfile::from_csv(text, "p.csv")
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle) && e.starts_with("p.csv"), "{e}");
            assert!(!e.contains('\n'));
        }
    }
}
