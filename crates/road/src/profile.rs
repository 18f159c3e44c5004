//! A two-track road profile on a uniform grid, and its CSV form (`s_m,left_m,right_m`).

use crate::error::{RoadError, RoadResult, clip, num, positive};
use std::borrow::Cow;
use std::fmt::Write as _;

/// Most samples per track a profile read from a file (CSV rows, OpenCRG cross sections) may
/// have: 2500 km at 5 cm, as [`crate::MAX_SAMPLES`] for generated roads. Larger files are
/// refused before their samples are allocated.
pub const MAX_READ_SAMPLES: usize = 50_000_000;

/// Smallest sample spacing of a profile, m (1 µm; also the least `dx_m` of a spec).
pub const MIN_DX_M: f64 = 1e-6;

/// Largest sample spacing of a profile, m (also the largest `dx_m` of a spec).
pub const MAX_DX_M: f64 = 100.0;

/// Largest |height| of a profile sample, m: above any road's elevation (a measured profile may
/// carry its altitude), small enough that squares and sums over any profile stay finite.
pub const MAX_ABS_HEIGHT_M: f64 = 1e4;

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
    /// `dx_m` not positive and finite or outside [[`MIN_DX_M`], [`MAX_DX_M`]], tracks of
    /// different or too short length, non-finite heights or heights beyond
    /// ±[`MAX_ABS_HEIGHT_M`].
    pub fn new(dx_m: f64, left_m: Vec<f64>, right_m: Vec<f64>) -> RoadResult<Self> {
        positive("dx_m", dx_m, "m")?;
        if !(MIN_DX_M..=MAX_DX_M).contains(&dx_m) {
            return Err(RoadError::InvalidParameter {
                field: "dx_m".into(),
                value: dx_m,
                unit: "m",
                requirement: format!("in [{MIN_DX_M:e}, {MAX_DX_M}] m"),
            });
        }
        if left_m.len() != right_m.len() || left_m.len() < 2 {
            return Err(RoadError::Inconsistent(format!(
                "a road profile needs two tracks of equal length >= 2 samples, got {} and {}",
                left_m.len(),
                right_m.len()
            )));
        }
        for (side, z) in [("left", &left_m), ("right", &right_m)] {
            if let Some(i) = z
                .iter()
                .position(|v| !(v.is_finite() && v.abs() <= MAX_ABS_HEIGHT_M))
            {
                return Err(RoadError::Inconsistent(format!(
                    "road profile {side} height {i} (s = {} m) must be finite and within ±{MAX_ABS_HEIGHT_M} m, got {} m",
                    num(i as f64 * dx_m),
                    num(z[i])
                )));
            }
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
    /// spaces, lines may end in `\n`, `\r\n` or a lone `\r` (classic Mac OS text; endings may be
    /// mixed), each one line in messages. Blank lines and lines starting with `#` are
    /// skipped. The spacing must be uniform: every s_m within 1e-6·Δx (+1e-9 m) of s_0 + i·Δx
    /// with Δx = (s_last − s_0)/(rows − 1).
    ///
    /// # Errors
    /// [`RoadError::Profile`] naming `what`, the line and the problem: missing column, wrong
    /// number of fields, malformed CSV, non-numeric or non-finite value, a height beyond
    /// ±[`MAX_ABS_HEIGHT_M`], fewer than 2 or more than [`MAX_READ_SAMPLES`] rows (refused
    /// before the rows beyond the limit are stored), s_m not strictly increasing, a spacing
    /// outside [[`MIN_DX_M`], [`MAX_DX_M`]], non-uniform s_m. Never panics.
    pub fn from_csv(text: &str, what: &str) -> RoadResult<Self> {
        Self::from_csv_limited(text, what, MAX_READ_SAMPLES)
    }

    /// [`TwoTrackProfile::from_csv`] with at most `max_rows` data rows.
    fn from_csv_limited(text: &str, what: &str, max_rows: usize) -> RoadResult<Self> {
        // The csv crate ends records at a lone CR but comments only at LF: a file with lone CR
        // endings is read as the same file with LF endings (one copy of the text, in one pass).
        let text = &*lone_cr_as_lf(text);
        let err = |line: u64, message: String| RoadError::Profile {
            what: what.to_string(),
            line: usize::try_from(line).unwrap_or(usize::MAX),
            message,
        };
        let mut reader = csv_reader(text);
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
                        clip(&names.join(","))
                    ),
                )
            })
        };
        let (cs, cl, cr) = (col("s_m")?, col("left_m")?, col("right_m")?);
        let (mut s, mut left, mut right) = (Vec::new(), Vec::new(), Vec::new());
        let mut row_lines = Vec::new();
        while let Some(ln) = next(&mut record)? {
            if s.len() == max_rows {
                return Err(err(
                    ln,
                    format!("more than {max_rows} data rows, the most a profile may have"),
                ));
            }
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
            let num_at = |c: usize, limit: f64| -> RoadResult<f64> {
                let f = &record[c];
                match f.parse::<f64>() {
                    Ok(v) if v.is_finite() && v.abs() <= limit => Ok(v),
                    Ok(v) if v.is_finite() => Err(err(
                        ln,
                        format!(
                            "column `{}` must be within ±{limit} m, got {} m",
                            clip(&names[c]),
                            num(v)
                        ),
                    )),
                    _ => Err(err(
                        ln,
                        format!(
                            "column `{}` is not a finite number: `{}`",
                            clip(&names[c]),
                            clip(f)
                        ),
                    )),
                }
            };
            s.push(num_at(cs, f64::MAX)?);
            left.push(num_at(cl, MAX_ABS_HEIGHT_M)?);
            right.push(num_at(cr, MAX_ABS_HEIGHT_M)?);
            row_lines.push(ln);
        }
        if s.len() < 2 {
            return Err(err(
                hline,
                format!("need at least 2 data rows, got {}", s.len()),
            ));
        }
        if let Some(i) = (1..s.len()).find(|&i| s[i] <= s[i - 1]) {
            return Err(err(
                row_lines[i],
                format!(
                    "s_m must increase, got s_m = {} m after {} m",
                    num(s[i]),
                    num(s[i - 1])
                ),
            ));
        }
        let n = s.len();
        let dx = (s[n - 1] - s[0]) / (n - 1) as f64;
        if !(MIN_DX_M..=MAX_DX_M).contains(&dx) {
            return Err(err(
                row_lines[n - 1],
                format!(
                    "the s_m spacing must be in [{MIN_DX_M:e}, {MAX_DX_M}] m, got dx_m = {} m (s_m = {} to {} m over {n} rows)",
                    num(dx),
                    num(s[0]),
                    num(s[n - 1])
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
                        "non-uniform spacing: s_m = {} m, expected {} m for a uniform dx_m = {} m",
                        num(si),
                        num(expect),
                        num(dx)
                    ),
                ));
            }
        }
        TwoTrackProfile::new(dx, left, right).map_err(|e| err(hline, e.to_string()))
    }
}

/// `text` with every lone CR (one not followed by LF) replaced by LF, so that each line ends in
/// LF or CRLF; borrowed, without a copy, when there is none. Byte offsets and line numbers are
/// unchanged.
fn lone_cr_as_lf(text: &str) -> Cow<'_, str> {
    let b = text.as_bytes();
    let lone = |i: usize| b[i] == b'\r' && b.get(i + 1) != Some(&b'\n');
    if !(0..b.len()).any(lone) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find('\r') {
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        out.push(if after.starts_with('\n') { '\r' } else { '\n' });
        rest = after;
    }
    out.push_str(rest);
    Cow::Owned(out)
}

/// The CSV reader of a profile's text: no header row, rows of any width, `#` comments,
/// fields trimmed.
fn csv_reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes())
}

/// 1-based line numbers of csv records. A line ends at `\n`, `\r\n` or a lone `\r` (the record
/// terminators of the csv crate). The csv crate's own record positions start where the previous
/// record ended (before the comment and blank lines it skipped, and its line count misses those
/// lines), so the line of a record is found from that byte: the first line from there that is
/// neither empty nor a `#` comment, the lines the reader skips.
///
/// The work is linear in the text: each call counts the line ends between the previous
/// position and this one, then looks at the lines the reader skipped and at most the first line
/// of the record, never at the rest of the text.
struct LineIndex<'t> {
    text: &'t [u8],
    /// Bytes counted so far.
    byte: usize,
    /// Line number of `byte`.
    line: u64,
    /// Bytes looked at so far (the tests bound it).
    scanned: u64,
}

impl<'t> LineIndex<'t> {
    fn new(text: &'t str) -> Self {
        LineIndex {
            text: text.as_bytes(),
            byte: 0,
            line: 1,
            scanned: 0,
        }
    }

    /// Whether the byte at `i` ends a line: a `\n`, or a `\r` not followed by `\n` (the `\n`
    /// of a `\r\n` ends it).
    fn ends_line(&self, i: usize) -> bool {
        match self.text[i] {
            b'\n' => true,
            b'\r' => self.text.get(i + 1) != Some(&b'\n'),
            _ => false,
        }
    }

    /// The line starting at `from`: its end (the first `\r` or `\n`, or the end of the text)
    /// and where the next line starts.
    fn line_at(&mut self, from: usize) -> (usize, usize) {
        let rest = &self.text[from..];
        match rest.iter().position(|&c| c == b'\n' || c == b'\r') {
            Some(k) => {
                self.scanned += k as u64 + 1;
                let end = from + k;
                let crlf = self.text[end] == b'\r' && self.text.get(end + 1) == Some(&b'\n');
                (end, end + 1 + usize::from(crlf))
            }
            None => {
                self.scanned += rest.len() as u64;
                (self.text.len(), self.text.len())
            }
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
        let ends = (self.byte..b).filter(|&i| self.ends_line(i)).count();
        self.scanned += (b - self.byte) as u64;
        self.line += ends as u64;
        self.byte = b;
        let mut line = self.line;
        let mut at = b;
        loop {
            let (end, next) = self.line_at(at);
            if end > at && self.text[at] != b'#' {
                break;
            }
            line += 1;
            if end == self.text.len() {
                break;
            }
            at = next;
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

    /// `rows` data rows of a uniform profile, with a comment and a blank line after the header,
    /// every line ending in `end`.
    fn profile_text(rows: usize, end: &str) -> String {
        let mut t = format!("# made by a test{end}s_m,left_m,right_m{end}{end}");
        for i in 0..rows {
            t.push_str(&format!(
                "{},{},{}{end}",
                i as f64 * 0.05,
                i % 7,
                -((i % 3) as f64)
            ));
        }
        t
    }

    #[test]
    fn lone_cr_line_endings_read_like_lf() {
        // Classic Mac OS text: every line ends in a lone CR. The rows, the spacing and the line
        // numbers of messages are those of the same file with LF or CRLF.
        let lf = TwoTrackProfile::from_csv(&profile_text(2000, "\n"), "lf.csv").unwrap();
        for end in ["\r", "\r\n"] {
            let p = TwoTrackProfile::from_csv(&profile_text(2000, end), "cr.csv").unwrap();
            assert_eq!(p, lf, "{end:?}");
        }
        assert_eq!(lf.len(), 2000);
        assert_eq!((lf.left_m[8], lf.right_m[8]), (1.0, -2.0));
        // A bad value on the last row: line 4 + 1999 in every convention, and in a file that
        // mixes them.
        for end in ["\n", "\r", "\r\n"] {
            let text = profile_text(2000, end) + &format!("100,x,0{end}");
            let e = TwoTrackProfile::from_csv(&text, "p.csv")
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("p.csv, line 2004: column `left_m`"),
                "{end:?}: {e}"
            );
        }
        let mixed = "# c\rs_m,left_m,right_m\r\n\r0,1,2\n\n# d\r0.1,1,2\r\n0.2,y,2\r";
        let e = TwoTrackProfile::from_csv(mixed, "m.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("m.csv, line 8: column `left_m`"), "{e}");
    }

    #[test]
    fn line_numbers_cost_linear_work() {
        // Every record's line is found by looking at each byte of the text a bounded number of
        // times, whatever the line endings (a lone CR once made every lookup scan to the end of
        // the file: quadratic time).
        for end in ["\n", "\r", "\r\n"] {
            // Without the comment line: the csv crate ends comments at LF only (`from_csv`
            // reads lone CRs as LF for that).
            let text = profile_text(20_000, end).replacen("# made by a test", "", 1);
            let mut reader = csv_reader(&text);
            let mut lines = LineIndex::new(&text);
            let mut record = csv::StringRecord::new();
            let mut last = 0;
            while reader.read_record(&mut record).unwrap() {
                last = lines.record_line(record.position().unwrap().byte());
            }
            assert_eq!(last, 20_003, "{end:?}");
            assert!(
                lines.scanned <= 3 * text.len() as u64,
                "{end:?}: {} bytes looked at for {} bytes of text",
                lines.scanned,
                text.len()
            );
        }
    }

    #[test]
    fn lone_crs_become_lf_and_nothing_else_changes() {
        assert!(matches!(lone_cr_as_lf("a\r\nb\n"), Cow::Borrowed(_)));
        assert_eq!(lone_cr_as_lf("a\rb\r\n\r\rc\rä\r"), "a\nb\r\n\n\nc\nä\n");
        assert_eq!(lone_cr_as_lf("\r"), "\n");
    }

    #[test]
    fn a_large_lone_cr_file_reads_every_row() {
        let text = profile_text(200_000, "\r");
        let p = TwoTrackProfile::from_csv(&text, "big.csv").unwrap();
        assert_eq!(p.len(), 200_000);
        assert_eq!(p.left_m[199_999], (199_999 % 7) as f64);
        assert!((p.dx_m - 0.05).abs() < 1e-12);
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
            (
                "s_m,left_m,right_m\n0,1,2\n1,1,2\n1,1,2\n",
                "line 4: s_m must increase, got s_m = 1 m after 1 m",
            ),
            (
                "s_m,left_m,right_m\n0,1,2\nNaN,1,2\n",
                "line 3: column `s_m` is not a finite number: `NaN`",
            ),
            (
                "s_m,left_m,right_m\n0,1,2\n0.1,1e308,2\n",
                "line 3: column `left_m` must be within ±10000 m, got 1e308 m",
            ),
            (
                "s_m,left_m,right_m\n0,1,2\n1e308,1,2\n",
                "line 3: the s_m spacing must be in [1e-6, 100] m, got dx_m = 1e308 m",
            ),
            ("s_m,left_m,right_m\n0,1,2\n1e-9,1,2\n", "got dx_m = 1e-9 m"),
            (
                "s_m,left_m,right_m\n-1e308,1,2\n1e308,1,2\n",
                "got dx_m = inf m",
            ),
            (
                "s_m,left_m,right_m\n0,1,2\n0.1,\u{1b}[31mred,2\n",
                "`\\u{1b}[31mred`",
            ),
        ];
        for (text, needle) in cases {
            let e = TwoTrackProfile::from_csv(text, "p.csv")
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle) && e.starts_with("p.csv"), "{e}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn rows_are_bounded_before_they_are_stored() {
        let text = "s_m,left_m,right_m\n0,0,0\n0.1,0,0\n0.2,0,0\n0.3,0,0\n";
        let e = TwoTrackProfile::from_csv_limited(text, "big.csv", 3)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "big.csv, line 5: more than 3 data rows, the most a profile may have"
        );
        assert!(TwoTrackProfile::from_csv_limited(text, "big.csv", 4).is_ok());
    }

    #[test]
    fn control_characters_in_names_are_escaped() {
        let e = TwoTrackProfile::from_csv("", "road\nfile\u{7}.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("road\\nfile\\u{7}.csv, line 1: empty"), "{e}");
        let long = format!("s_m,left_m,right_m\n0,1,2\n0.1,{},2\n", "x".repeat(500));
        let e = TwoTrackProfile::from_csv(&long, "p.csv")
            .unwrap_err()
            .to_string();
        assert!(e.len() < 200 && e.ends_with("x…`"), "{e}");
    }

    #[test]
    fn profile_limits() {
        let z = vec![0.0; 3];
        for dx in [0.0, 1e-7, 101.0, f64::NAN] {
            assert!(
                TwoTrackProfile::new(dx, z.clone(), z.clone()).is_err(),
                "{dx}"
            );
        }
        let e = TwoTrackProfile::new(0.1, vec![0.0, 2e4], vec![0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("left height 1") && e.contains("20000 m"), "{e}");
    }
}
