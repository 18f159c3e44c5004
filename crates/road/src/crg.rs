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
