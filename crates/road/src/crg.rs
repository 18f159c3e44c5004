//! ASAM OpenCRG output (roads.md §9): a straight reference line along the road, two long
//! sections at v = −B/2 (right wheel path, column 1) and v = +B/2 (left wheel path), written as
//! LRFI text (10-character fields, one record per row) or KRBI binary (big-endian f32,
//! records packed and the last 80-byte block NaN-padded). Readers such as the ASAM C-API
//! (CarMaker, VTD, Chrono's `CRGTerrain`) keep the edge value outside the grid by default, so a
//! wheel slightly outside ±B/2 still sees its track. An empty `$ROAD_CRG_MODS` block keeps the
//! heights as written (the C-API's default modifiers would shift them so that z(0, 0) = 0).

use crate::error::{RoadError, RoadResult, num};
use crate::profile::{MAX_DX_M, MAX_READ_SAMPLES, MIN_DX_M, TwoTrackProfile};
use std::fmt::Write as _;

/// OpenCRG payload encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrgFormat {
    /// `LRFI`: ASCII, single precision, `%10.7f` fields (0.1 µm resolution, |z| < 10 m).
    Text,
    /// `KRBI`: binary big-endian IEEE f32, about 2.6× smaller than LRFI for two tracks.
    Binary,
}

/// Most grid values (cross sections × long sections) an OpenCRG file may declare for
/// [`TwoTrackProfile::from_opencrg`]: 1e8, 400 MB of f32 in the reader.
pub const MAX_GRID_VALUES: usize = 100_000_000;

/// Binary OpenCRG data is written in blocks of this many bytes, the last one NaN-padded.
const BINARY_BLOCK_BYTES: usize = 80;

/// Longest header record the format allows, characters.
const MAX_HEADER_CHARS: usize = 72;

impl TwoTrackProfile {
    /// The profile as an OpenCRG file, with the wheel paths `track_m` apart and `comment` lines
    /// in the `$CT` block (each cut to 72 characters).
    ///
    /// # Errors
    /// A track outside [`crate::check_track_m`]; for [`CrgFormat::Text`], a height with |z| ≥ 10 m (does not fit
    /// the 10-character field; use [`CrgFormat::Binary`]).
    pub fn to_opencrg(
        &self,
        track_m: f64,
        format: CrgFormat,
        comment: &[String],
    ) -> RoadResult<Vec<u8>> {
        crate::check_track_m(track_m)?;
        let mut h = String::new();
        h.push_str("$CT\n");
        for line in comment {
            let clean: String = line
                .chars()
                .filter(|c| c.is_ascii() && !c.is_ascii_control())
                .take(MAX_HEADER_CHARS)
                .collect();
            let clean = clean.trim_start_matches(['$', '*']);
            let _ = writeln!(h, "{clean}");
        }
        h.push_str("$\n$ROAD_CRG\n");
        let half = track_m / 2.0;
        let _ = writeln!(h, "REFERENCE_LINE_START_U   = 0.0");
        let _ = writeln!(h, "REFERENCE_LINE_END_U     = {}", self.s_m(self.len() - 1));
        let _ = writeln!(h, "REFERENCE_LINE_INCREMENT = {}", self.dx_m);
        let _ = writeln!(h, "LONG_SECTION_V_RIGHT     = {}", -half);
        let _ = writeln!(h, "LONG_SECTION_V_LEFT      = {half}");
        let _ = writeln!(h, "LONG_SECTION_V_INCREMENT = {track_m}");
        h.push_str("$\n$KD_Definition\n");
        h.push_str(match format {
            CrgFormat::Text => "#:LRFI\n",
            CrgFormat::Binary => "#:KRBI\n",
        });
        h.push_str("D:long section 1,m\nD:long section 2,m\n$\n");
        // A modifier block, even an empty one, replaces the C-API's default modifiers, which
        // would move the reference point (u = 0, v = 0) to z = 0 and so shift every height.
        h.push_str("$ROAD_CRG_MODS\n* no modifiers: heights are used as written\n$\n$$$$\n");
        let mut out = h.into_bytes();
        match format {
            CrgFormat::Text => {
                let mut body = String::with_capacity(self.len() * 21);
                for (i, (r, l)) in self.right_m.iter().zip(&self.left_m).enumerate() {
                    for z in [r, l] {
                        if z.abs() >= 9.999_999_9 {
                            return Err(RoadError::Format(format!(
                                "OpenCRG text (LRFI) fields hold |z| < 10 m, got {z} m at s = {} m: write binary (crg-binary)",
                                self.s_m(i)
                            )));
                        }
                        let _ = write!(body, "{z:10.7}");
                    }
                    body.push('\n');
                }
                out.extend_from_slice(body.as_bytes());
            }
            CrgFormat::Binary => {
                let start = out.len();
                for (r, l) in self.right_m.iter().zip(&self.left_m) {
                    out.extend_from_slice(&(*r as f32).to_be_bytes());
                    out.extend_from_slice(&(*l as f32).to_be_bytes());
                }
                while !(out.len() - start).is_multiple_of(BINARY_BLOCK_BYTES) {
                    out.extend_from_slice(&f32::NAN.to_be_bytes());
                }
            }
        }
        Ok(out)
    }
}

/// The header values the `opencrg` reader sizes its arrays from, read the way it reads them
/// (its `parse` module, after the ASAM C-API's `crgLoader.c`): the top-level file's `$ROAD_CRG`
/// keys, the `$KD_Definition` format and channels, and where the `$$$$` data section starts.
#[derive(Debug, Default)]
struct CrgHeader {
    start_u: Option<f64>,
    end_u: Option<f64>,
    u_increment: Option<f64>,
    /// The `#:` code: (records padded to 80 bytes `L`, double `D`, ASCII `F`).
    format: Option<(bool, bool, bool)>,
    /// `D:` lines: every one is a column of a record.
    channels: usize,
    /// `D:` lines naming a long section: the grid's v nodes.
    long_sections: usize,
    /// Byte offset of the data section, after the `$$$$` line.
    data_at: Option<usize>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum HeaderSection {
    None,
    Comment,
    Road,
    DataDef,
    Other,
}

/// The line at `pos` without its terminator (`\r\n`, `\n` or `\r`) and the offset after it.
fn split_line(data: &[u8], pos: usize) -> (&[u8], usize) {
    let rest = &data[pos..];
    let Some(end) = rest.iter().position(|&b| b == b'\n' || b == b'\r') else {
        return (rest, data.len());
    };
    let skip = if rest[end] == b'\r' && rest.get(end + 1) == Some(&b'\n') {
        2
    } else {
        1
    };
    (&rest[..end], pos + end + skip)
}

/// C `atof` on the longest numeric prefix (as the reader parses header values); `None` without
/// a digit.
fn c_atof(s: &str) -> Option<f64> {
    let b = s.as_bytes();
    let start = b
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(b.len());
    let mut i = start;
    let digits = |i: &mut usize| {
        let from = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - from
    };
    if i < b.len() && matches!(b[i], b'+' | b'-') {
        i += 1;
    }
    let mut mantissa = digits(&mut i);
    if i < b.len() && b[i] == b'.' {
        i += 1;
        mantissa += digits(&mut i);
    }
    if mantissa == 0 {
        return None;
    }
    if i < b.len() && matches!(b[i], b'e' | b'E') {
        let mut j = i + 1;
        if j < b.len() && matches!(b[j], b'+' | b'-') {
            j += 1;
        }
        if digits(&mut j) > 0 {
            i = j;
        }
    }
    s[start..i].parse().ok()
}

impl CrgHeader {
    /// Scans the header up to the data section. Lines the reader would reject are skipped:
    /// it reports them itself.
    fn scan(bytes: &[u8]) -> CrgHeader {
        let mut h = CrgHeader::default();
        let mut section = HeaderSection::None;
        let mut pos = 0;
        while pos < bytes.len() {
            let (raw, next) = split_line(bytes, pos);
            pos = next;
            let text = String::from_utf8_lossy(raw);
            let line = text.as_ref();
            if section == HeaderSection::Comment {
                if line.starts_with('$') {
                    section = HeaderSection::None;
                }
                continue;
            }
            let tag = line.trim_start_matches(' ');
            if tag.is_empty() || tag.starts_with('*') {
                continue;
            }
            if tag.starts_with('$') {
                if section != HeaderSection::None {
                    section = HeaderSection::None;
                    continue;
                }
                let up = tag.to_ascii_uppercase();
                section = if up.starts_with("$ROAD_CRG_FILE") {
                    // Includes: the reader refuses them (no include loader); nothing to size.
                    return CrgHeader::default();
                } else if ["$ROAD_CRG_MODS", "$ROAD_CRG_OPTS", "$ROAD_CRG_MPRO"]
                    .iter()
                    .any(|t| up.starts_with(t))
                {
                    HeaderSection::Other
                } else if up.starts_with("$ROAD_CRG") {
                    HeaderSection::Road
                } else if up.starts_with("$CT") {
                    HeaderSection::Comment
                } else if up.starts_with("$KD_DEFINITION") {
                    HeaderSection::DataDef
                } else if up.starts_with("$$$$") {
                    h.data_at = Some(pos);
                    return h;
                } else {
                    HeaderSection::None
                };
                continue;
            }
            match section {
                HeaderSection::Road => {
                    let Some((key, value)) = line.split_once('=') else {
                        continue;
                    };
                    let slot = match key.trim().to_ascii_lowercase().as_str() {
                        "reference_line_start_u" => &mut h.start_u,
                        "reference_line_end_u" => &mut h.end_u,
                        "reference_line_increment" => &mut h.u_increment,
                        _ => continue,
                    };
                    if let Some(v) = c_atof(value) {
                        *slot = Some(v);
                    }
                }
                HeaderSection::DataDef => {
                    let head = tag.get(..2).unwrap_or("").to_ascii_uppercase();
                    let body = &tag[head.len()..];
                    if head == "#:" {
                        let code: String = body.chars().take(4).collect();
                        h.format =
                            Some((code.contains('L'), code.contains('D'), code.contains('F')));
                    } else if head == "D:" {
                        h.channels += 1;
                        let def = body.split('!').next().unwrap_or("");
                        if def.to_ascii_lowercase().contains("long section") {
                            h.long_sections += 1;
                        }
                    }
                }
                _ => {}
            }
        }
        h
    }

    /// The number of cross sections the header declares (`REFERENCE_LINE_END_U`, `_START_U`
    /// and `_INCREMENT`, with the reader's defaults 0 and 0.01 m and its rounding), if it
    /// declares one the reader accepts (infinite for a line too long to count); as f64, since it
    /// may exceed every integer type.
    fn declared_cross_sections(&self) -> Option<f64> {
        let end = self.end_u?;
        let steps = (end - self.start_u.unwrap_or(0.0)) / self.u_increment.unwrap_or(0.01) + 0.5;
        (steps >= 0.0).then(|| steps.floor() + 1.0)
    }

    /// `REFERENCE_LINE_END_U = …` with the start and increment it is counted from, for
    /// messages.
    fn declaration(&self) -> String {
        format!(
            "REFERENCE_LINE_END_U = {} m (START_U {} m, INCREMENT {} m)",
            num(self.end_u.unwrap_or(f64::NAN)),
            num(self.start_u.unwrap_or(0.0)),
            num(self.u_increment.unwrap_or(0.01))
        )
    }

    /// Refuses, before the reader allocates anything, a grid larger than the limits
    /// ([`MAX_READ_SAMPLES`] cross sections, [`MAX_GRID_VALUES`] values) or than the binary
    /// data section holds, and an increment outside [`MIN_DX_M`]..=[`MAX_DX_M`].
    fn check(&self, bytes: &[u8], what: &str) -> RoadResult<()> {
        let (Some(data_at), Some((long, double, ascii))) = (self.data_at, self.format) else {
            return Ok(()); // No data or no format: the reader refuses the file.
        };
        if let Some(inc) = self.u_increment
            && !(MIN_DX_M..=MAX_DX_M).contains(&inc)
        {
            return Err(RoadError::Inconsistent(format!(
                "{what}: OpenCRG REFERENCE_LINE_INCREMENT must be in [{MIN_DX_M:e}, {MAX_DX_M}] m, got {} m",
                num(inc)
            )));
        }
        if let Some(end) = self.end_u {
            // The reader refuses binary data that ends before it starts, but would read text
            // data as a road of its own length.
            let start = self.start_u.unwrap_or(0.0);
            if end < start {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: OpenCRG REFERENCE_LINE_END_U = {} m is before REFERENCE_LINE_START_U = {} m: the reference line must not run backwards",
                    num(end),
                    num(start)
                )));
            }
        }
        let Some(records) = self.declared_cross_sections() else {
            return Ok(()); // No END_U: binary data then fails in the reader before it allocates.
        };
        if records > MAX_READ_SAMPLES as f64 {
            return Err(RoadError::Inconsistent(format!(
                "{what}: OpenCRG {} declares {} cross sections, more than the limit {MAX_READ_SAMPLES}",
                self.declaration(),
                num(records)
            )));
        }
        let records = records as usize;
        let nv = self.long_sections;
        let values = records.saturating_mul(nv);
        if values > MAX_GRID_VALUES {
            return Err(RoadError::Inconsistent(format!(
                "{what}: OpenCRG grid of {records} cross sections ({}) × {nv} long sections ($KD_Definition) = {values} values, more than the limit {MAX_GRID_VALUES}",
                self.declaration()
            )));
        }
        if !ascii {
            let width = if double { 8 } else { 4 };
            let packed = width * self.channels;
            let record = if long {
                packed.div_ceil(80) * 80
            } else {
                packed
            };
            let have = bytes.len() - data_at;
            let need = records.saturating_mul(record);
            if have < need {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: OpenCRG data ends after {} of {records} cross sections ({have} of {need} bytes; {})",
                    have / record.max(1),
                    self.declaration()
                )));
            }
            // Binary data comes in 80-byte blocks, the last one NaN-padded (as ridesim and the
            // ASAM tools write it); a partial block is a file cut short, even where the cut
            // falls in the padding. Data of exactly the declared records (no padding) is read
            // too.
            if have != need && !have.is_multiple_of(BINARY_BLOCK_BYTES) {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: OpenCRG binary data is cut short: {have} bytes, not a whole number of {BINARY_BLOCK_BYTES}-byte blocks ({} blocks hold the {records} cross sections, {need} bytes, of {})",
                    need.div_ceil(BINARY_BLOCK_BYTES),
                    self.declaration()
                )));
            }
        }
        Ok(())
    }
}

impl TwoTrackProfile {
    /// Reads the two wheel paths of an OpenCRG road (any file the ASAM C-API reads, through
    /// the pure-Rust `opencrg` reader): heights at every u node of the grid, on the long lines
    /// v = +B/2 (left) and v = −B/2 (right), including the reference line's height, slope and
    /// banking. With `track_m = None` and exactly two long sections (as ridesim writes), the two
    /// sections are the wheel paths; otherwise `track_m` is required.
    ///
    /// The header is checked before the reader allocates anything: the grid it declares
    /// (`REFERENCE_LINE_START_U`, `_END_U`, `_INCREMENT` and the `$KD_Definition` channels)
    /// must have at most [`MAX_READ_SAMPLES`] cross sections and [`MAX_GRID_VALUES`] values,
    /// and binary data must hold all of it; text data must hold every cross section the
    /// header declares (a file cut short is refused, not read as a shorter road).
    ///
    /// # Errors
    /// An unreadable file ([`RoadError::Parse`] naming `what`), a grid beyond the limits or
    /// beyond its data, a spacing outside [[`MIN_DX_M`], [`MAX_DX_M`]], a missing `track_m` (or one outside [`crate::check_track_m`])
    /// for a multi-section grid, a wheel path outside the grid's v range or through a NaN
    /// hole, heights that are not finite or beyond ±[`crate::MAX_ABS_HEIGHT_M`].
    pub fn from_opencrg(bytes: &[u8], what: &str, track_m: Option<f64>) -> RoadResult<Self> {
        let header = CrgHeader::scan(bytes);
        header.check(bytes, what)?;
        let grid = opencrg::CrgGrid::from_bytes(bytes).map_err(|e| RoadError::Parse {
            what: what.to_string(),
            message: format!("OpenCRG: {e}"),
        })?;
        let (nu, nv) = grid.dims();
        let (u0, u1) = grid.u_range();
        let (v0, v1) = grid.v_range();
        if !(2..=MAX_READ_SAMPLES).contains(&nu) {
            return Err(RoadError::Inconsistent(format!(
                "{what}: OpenCRG grid has {nu} cross sections, need 2..={MAX_READ_SAMPLES}"
            )));
        }
        if let Some(declared) = header.declared_cross_sections()
            && (nu as f64) < declared
        {
            return Err(RoadError::Inconsistent(format!(
                "{what}: OpenCRG data ends after {nu} of {} cross sections ({})",
                num(declared),
                header.declaration()
            )));
        }
        let (vl, vr) = match track_m {
            Some(b) => {
                crate::check_track_m(b)?;
                (b / 2.0, -b / 2.0)
            }
            None if nv == 2 => (v1, v0),
            None => {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: OpenCRG grid has {nv} long sections (v = {}..{} m): give the track width to pick the wheel paths",
                    num(v0),
                    num(v1)
                )));
            }
        };
        let tol = 1e-9 * (1.0 + v1.abs().max(v0.abs()));
        for v in [vl, vr] {
            if v < v0 - tol || v > v1 + tol {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: wheel path v = {} m is outside the OpenCRG grid v = {}..{} m (readers would repeat the edge)",
                    num(v),
                    num(v0),
                    num(v1)
                )));
            }
        }
        let du = (u1 - u0) / (nu - 1) as f64;
        if !(MIN_DX_M..=MAX_DX_M).contains(&du) {
            return Err(RoadError::Inconsistent(format!(
                "{what}: OpenCRG cross-section spacing (REFERENCE_LINE_INCREMENT with modifiers) must be in [{MIN_DX_M:e}, {MAX_DX_M}] m, got {} m",
                num(du)
            )));
        }
        let path = |v: f64| -> RoadResult<Vec<f64>> {
            (0..nu)
                .map(|i| {
                    let u = u0 + i as f64 * du;
                    grid.elevation_at_uv(opencrg::Uv { u, v }).ok_or_else(|| {
                        RoadError::Inconsistent(format!(
                            "{what}: no OpenCRG height at u = {} m, v = {} m (a NaN hole)",
                            num(u),
                            num(v)
                        ))
                    })
                })
                .collect()
        };
        TwoTrackProfile::new(du, path(vl)?, path(vr)?)
            .map_err(|e| RoadError::Inconsistent(format!("{what}: OpenCRG {e}")))
    }
}
