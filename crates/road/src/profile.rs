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

    /// The CSV text (written with the `csv` crate): header `s_m,left_m,right_m`, one row per
    /// sample, `\n` line endings; heights are printed in the shortest form that reads back to
    /// the same f64 (Rust's `{}` formatting, no exponent).
    pub fn to_csv(&self) -> String {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::with_capacity(self.len() * 48 + 32));
        let mut fields = [String::new(), String::new(), String::new()];
        // Writing to a Vec<u8> cannot fail (no I/O) and numbers never need quoting.
        let failed = "writing CSV into memory cannot fail";
        w.write_record(["s_m", "left_m", "right_m"]).expect(failed);
        for i in 0..self.len() {
            for (f, v) in fields
                .iter_mut()
                .zip([self.s_m(i), self.left_m[i], self.right_m[i]])
            {
                f.clear();
                let _ = write!(f, "{v}");
            }
            w.write_record(&fields).expect(failed);
        }
        let bytes = w.into_inner().expect(failed);
        String::from_utf8(bytes).expect("CSV of formatted numbers is ASCII")
    }

    /// Reads a CSV (with the `csv` crate) with (at least) the columns `s_m`, `left_m` and
    /// `right_m`, in any order; header names and values may be quoted and surrounded by
    /// spaces, lines may end in `\n` or `\r\n`. Blank lines and lines starting with `#` are
    /// skipped. The spacing must be uniform: every s_m within 1e-6·Δx (+1e-9 m) of s_0 + i·Δx
    /// with Δx = (s_last − s_0)/(rows − 1).
    ///
    /// # Errors
    /// [`RoadError::Profile`] naming `what`, the line and the problem: missing column, wrong
    /// number of fields, malformed CSV, non-numeric or non-finite value, fewer than 2 rows,
    /// decreasing or non-uniform s_m.
    pub fn from_csv(text: &str, what: &str) -> RoadResult<Self> {
        let err = |line: u64, message: String| RoadError::Profile {
            what: what.to_string(),
            line: usize::try_from(line).unwrap_or(usize::MAX),
            message,
        };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut record = csv::StringRecord::new();
        let mut lines = LineIndex::new(text);
        // The next record that is neither blank (whitespace only) nor an indented `#` comment,
        // with its 1-based line number.
        let mut next = |record: &mut csv::StringRecord| -> RoadResult<Option<u64>> {
            loop {
                let more = reader.read_record(record).map_err(|e| {
                    let at = e
                        .position()
                        .map_or(lines.line, |p| lines.record_line(p.byte()));
                    err(at, format!("malformed CSV: {}", csv_message(&e)))
                })?;
                if !more {
                    return Ok(None);
                }
                let blank = record.len() == 1 && record[0].is_empty();
                if !blank && !record.get(0).is_some_and(|f| f.starts_with('#')) {
                    let byte = record.position().map_or(0, csv::Position::byte);
                    return Ok(Some(lines.record_line(byte)));
                }
            }
        };
        let Some(hline) = next(&mut record)? else {
            return Err(err(
                1,
                "empty file: expected a header s_m,left_m,right_m".into(),
            ));
        };
        // Quotes that the csv crate keeps (a quote after a space) are stripped as well.
        let names: Vec<String> = record
            .iter()
            .map(|n| n.trim_matches('"').trim().to_string())
            .collect();
        let col = |name: &str| {
            names.iter().position(|n| n == name).ok_or_else(|| {
                err(
                    hline,
                    format!(
                        "missing column `{name}` (header must contain s_m,left_m,right_m, got `{}`)",
                        names.join(",")
                    ),
                )
            })
        };
        let (cs, cl, cr) = (col("s_m")?, col("left_m")?, col("right_m")?);
        let (mut s, mut left, mut right) = (Vec::new(), Vec::new(), Vec::new());
        let mut row_lines = Vec::new();
        while let Some(ln) = next(&mut record)? {
            if record.len() != names.len() {
                return Err(err(
                    ln,
                    format!(
                        "expected {} fields like the header, got {}",
                        names.len(),
                        record.len()
                    ),
                ));
            }
            let num = |c: usize| -> RoadResult<f64> {
                let f = &record[c];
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
            row_lines.push(ln);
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
                row_lines[n - 1],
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
                    row_lines[i],
                    format!(
                        "non-uniform spacing: s_m = {si} m, expected {expect} m for a uniform dx_m = {dx} m"
                    ),
                ));
            }
        }
        TwoTrackProfile::new(dx, left, right)
    }
}

/// 1-based line numbers of csv records. The csv crate's own record positions start where the
/// previous record ended (before the comment and blank lines it skipped, and its line count
/// misses those lines), so the line of a record is found from that byte: the first line from
/// there that is neither empty nor a `#` comment, the lines the reader skips.
struct LineIndex<'t> {
    text: &'t [u8],
    /// Bytes counted so far.
    byte: usize,
    /// Line number of `byte`.
    line: u64,
}

impl<'t> LineIndex<'t> {
    fn new(text: &'t str) -> Self {
        LineIndex {
            text: text.as_bytes(),
            byte: 0,
            line: 1,
        }
    }

    /// The line of the record whose csv position is `byte` (positions only increase).
    fn record_line(&mut self, byte: u64) -> u64 {
        let b = usize::try_from(byte)
            .unwrap_or(usize::MAX)
            .min(self.text.len());
        if b < self.byte {
            (self.byte, self.line) = (0, 1);
        }
        let newlines = self.text[self.byte..b]
            .iter()
            .filter(|&&c| c == b'\n')
            .count();
        self.line += newlines as u64;
        self.byte = b;
        let mut line = self.line;
        for segment in self.text[b..].split(|&c| c == b'\n') {
            let segment = segment.strip_suffix(b"\r").unwrap_or(segment);
            if !segment.is_empty() && segment[0] != b'#' {
                break;
            }
            line += 1;
        }
        line
    }
}

/// The csv crate's error message without its own position prefix (the line is reported
/// separately), on one line.
fn csv_message(e: &csv::Error) -> String {
    let text = match e.kind() {
        csv::ErrorKind::Utf8 { err, .. } => format!("invalid UTF-8 in field {}", err.field() + 1),
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("expected {expected_len} fields, got {len}"),
        _ => e.to_string(),
    };
    text.replace(['\r', '\n'], " ")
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
    fn quoted_fields_and_crlf_read() {
        let text = "# exported\r\n\r\n\"s_m\", \"left_m\" ,\"right_m\",\"note, quoted\"\r\n\
                    \"0\",\"0.1\",-0.2,\"a, b\"\r\n   \r\n  # indented comment\r\n\
                    0.05, 0.3 ,\"0.4\",\"\"\"x\"\"\"\r\n";
        let p = TwoTrackProfile::from_csv(text, "crlf.csv").unwrap();
        assert_eq!((p.left_m, p.right_m), (vec![0.1, 0.3], vec![-0.2, 0.4]));
        assert!((p.dx_m - 0.05).abs() < 1e-15);
        // Line numbers count CRLF lines once: the bad value is on line 5.
        let e = TwoTrackProfile::from_csv(
            "# c\r\ns_m,left_m,right_m\r\n0,1,2\r\n\r\n0.1,y,2\r\n",
            "w.csv",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("w.csv, line 5: column `left_m`"), "{e}");
    }

    #[test]
    fn wrong_field_count_names_its_line() {
        let text =
            "# comment\n\ns_m,left_m,right_m\n0,1,2\n0.1,1,2\n\n# more\n0.2,1,2,3\n0.3,1,2\n";
        let e = TwoTrackProfile::from_csv(text, "rows.csv").unwrap_err();
        assert!(
            matches!(&e, RoadError::Profile { what, line: 8, .. } if what == "rows.csv"),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "rows.csv, line 8: expected 3 fields like the header, got 4"
        );
        // A quoted field with an embedded comma counts as one field; an unclosed quote runs to
        // the end of the file and is reported as a field-count error on the line it starts.
        let ok = "s_m,left_m,right_m\n0,\"1\",2\n\"0.1\",\"1\",\"2\"\n";
        assert!(TwoTrackProfile::from_csv(ok, "q.csv").is_ok());
        let e =
            TwoTrackProfile::from_csv("s_m,left_m,right_m\n0,1,2\n0.1,\"1,2\n0.2,1,2\n", "q.csv")
                .unwrap_err()
                .to_string();
        assert!(e.starts_with("q.csv, line 3: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn bad_csv_is_one_line_error() {
        let cases = [
            ("", "empty"),
            ("s_m,left_m\n0,1\n", "missing column `right_m`"),
            (
                "# c\r\n\r\ns_m,left_m\r\n0,1\r\n",
                "line 3: missing column `right_m`",
            ),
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
