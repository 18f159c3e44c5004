//! ASAM OpenCRG output (roads.md §9): a straight reference line along the road, two long
//! sections at v = −B/2 (right wheel path, column 1) and v = +B/2 (left wheel path), written as
//! LRFI text (10-character fields, one record per row) or KRBI binary (big-endian f32,
//! records packed and the last 80-byte block NaN-padded). Readers such as the ASAM C-API
//! (CarMaker, VTD, Chrono's `CRGTerrain`) keep the edge value outside the grid by default, so a
//! wheel slightly outside ±B/2 still sees its track. An empty `$ROAD_CRG_MODS` block keeps the
//! heights as written (the C-API's default modifiers would shift them so that z(0, 0) = 0).

use crate::error::{RoadError, RoadResult, positive};
use crate::profile::TwoTrackProfile;
use std::fmt::Write as _;

/// OpenCRG payload encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrgFormat {
    /// `LRFI`: ASCII, single precision, `%10.7f` fields (0.1 µm resolution, |z| < 10 m).
    Text,
    /// `KRBI`: binary big-endian IEEE f32, about 2.6× smaller than LRFI for two tracks.
    Binary,
}

/// Number of samples [`TwoTrackProfile::from_opencrg`] accepts, at most.
const MAX_READ_SAMPLES: usize = 50_000_000;

/// Longest header record the format allows, characters.
const MAX_HEADER_CHARS: usize = 72;

impl TwoTrackProfile {
    /// The profile as an OpenCRG file, with the wheel paths `track_m` apart and `comment` lines
    /// in the `$CT` block (each cut to 72 characters).
    ///
    /// # Errors
    /// A non-positive track; for [`CrgFormat::Text`], a height with |z| ≥ 10 m (does not fit
    /// the 10-character field; use [`CrgFormat::Binary`]).
    pub fn to_opencrg(
        &self,
        track_m: f64,
        format: CrgFormat,
        comment: &[String],
    ) -> RoadResult<Vec<u8>> {
        positive("track_m", track_m, "m")?;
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
                while !(out.len() - start).is_multiple_of(80) {
                    out.extend_from_slice(&f32::NAN.to_be_bytes());
                }
            }
        }
        Ok(out)
    }
}

impl TwoTrackProfile {
    /// Reads the two wheel paths of an OpenCRG road (any file the ASAM C-API reads, through
    /// the pure-Rust `opencrg` reader): heights at every u node of the grid, on the long lines
    /// v = +B/2 (left) and v = −B/2 (right), including the reference line's height, slope and
    /// banking. With `track_m = None` and exactly two long sections (as ridesim writes), the two
    /// sections are the wheel paths; otherwise `track_m` is required.
    ///
    /// # Errors
    /// An unreadable file ([`RoadError::Parse`] naming `what`), a missing `track_m` for a
    /// multi-section grid, a wheel path outside the grid's v range or through a NaN hole.
    pub fn from_opencrg(bytes: &[u8], what: &str, track_m: Option<f64>) -> RoadResult<Self> {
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
        let (vl, vr) = match track_m {
            Some(b) => {
                positive("track_m", b, "m")?;
                (b / 2.0, -b / 2.0)
            }
            None if nv == 2 => (v1, v0),
            None => {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: OpenCRG grid has {nv} long sections (v = {v0}..{v1} m): give the track width to pick the wheel paths"
                )));
            }
        };
        let tol = 1e-9 * (1.0 + v1.abs().max(v0.abs()));
        for v in [vl, vr] {
            if v < v0 - tol || v > v1 + tol {
                return Err(RoadError::Inconsistent(format!(
                    "{what}: wheel path v = {v} m is outside the OpenCRG grid v = {v0}..{v1} m (readers would repeat the edge)"
                )));
            }
        }
        let du = (u1 - u0) / (nu - 1) as f64;
        let path = |v: f64| -> RoadResult<Vec<f64>> {
            (0..nu)
                .map(|i| {
                    let u = u0 + i as f64 * du;
                    grid.elevation_at_uv(opencrg::Uv { u, v }).ok_or_else(|| {
                        RoadError::Inconsistent(format!(
                            "{what}: no OpenCRG height at u = {u} m, v = {v} m (a NaN hole)"
                        ))
                    })
                })
                .collect()
        };
        TwoTrackProfile::new(du, path(vl)?, path(vr)?)
    }
}
