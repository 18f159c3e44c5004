//! Robustness of a study's findings across the model ladder: for each rung, the findings of one
//! cell (road × speed) — the front and rear DLC rankings of the tire sets, the comfort ranking,
//! the paired best-vs-worst difference and the lift-off — and whether each holds, changes size,
//! reorders or flips against the headline rung, with Kendall's τ of the rankings; and over all
//! cells that no rung flags, the mean τ per rung.
//!
//! Verdicts (docs/compare.md): a ranking *flips* when τ < 0; it *reorders* when 0 ≤ τ < 0.6 or
//! its best or worst set differs from the headline's; otherwise it *holds*, or *changes size*
//! when its spread (worst/best − 1) differs from the headline's by more than a factor of 2. The
//! paired difference flips when its sign does and changes size outside a factor of 2. Lift-off
//! holds while both are below 0.1 % or within a factor of 2. A flagged cell (a run outside the
//! model's validity, [`crate::study::run_flags`]) gives no verdict.

use crate::stats::{kendall_tau_b, paired_relative_difference_pct};
use crate::study::{AggRow, Study, StudyResult};
use ridesim_model::Wheel;
use serde::Serialize;

/// Kendall τ at or above which a ranking counts as the same order.
pub const TAU_HOLDS: f64 = 0.6;
/// A spread or difference within this factor of the headline's is the same size.
pub const SIZE_FACTOR: f64 = 2.0;
/// Lift-off fractions below this are negligible (Gaussian DLC ≈ 1/3).
pub const NEGLIGIBLE_LIFT_OFF: f64 = 1e-3;

/// A ranking of tire sets by one metric, best (lowest) first.
#[derive(Clone, Debug, Serialize)]
pub struct Ranking {
    /// Tire-set labels, best first.
    pub sets: Vec<String>,
    /// The metric per set, in the same order.
    pub values: Vec<f64>,
}

impl Ranking {
    fn new(rows: &[&AggRow], metric: impl Fn(&AggRow) -> f64) -> Ranking {
        let mut v: Vec<(String, f64)> = rows
            .iter()
            .map(|a| (a.tire_set.clone(), metric(a)))
            .collect();
        v.sort_by(|a, b| a.1.total_cmp(&b.1));
        Ranking {
            sets: v.iter().map(|x| x.0.clone()).collect(),
            values: v.iter().map(|x| x.1).collect(),
        }
    }

    /// The best set.
    pub fn best(&self) -> &str {
        self.sets.first().map_or("", String::as_str)
    }

    /// The worst set.
    pub fn worst(&self) -> &str {
        self.sets.last().map_or("", String::as_str)
    }

    /// Worst/best − 1.
    pub fn spread(&self) -> f64 {
        match (self.values.first(), self.values.last()) {
            (Some(a), Some(b)) => b / a - 1.0,
            _ => f64::NAN,
        }
    }

    fn value_of(&self, set: &str) -> f64 {
        self.sets
            .iter()
            .position(|s| s == set)
            .map_or(f64::NAN, |i| self.values[i])
    }

    /// Kendall τ-b between this ranking and `other` over the sets they share.
    pub fn tau(&self, other: &Ranking) -> f64 {
        let (a, b): (Vec<f64>, Vec<f64>) = self
            .sets
            .iter()
            .filter(|s| other.sets.contains(s))
            .map(|s| (self.value_of(s), other.value_of(s)))
            .unzip();
        kendall_tau_b(&a, &b)
    }
}

/// The findings of one rung at one cell.
#[derive(Clone, Debug, Serialize)]
pub struct CellFindings {
    /// Model form.
    pub model: String,
    /// Front-axle DLC ranking.
    pub front: Ranking,
    /// Rear-axle DLC ranking.
    pub rear: Ranking,
    /// Comfort ranking (ISO 2631-1 Wk RMS heave acceleration).
    pub comfort: Ranking,
    /// Largest mean lift-off fraction of any wheel and set.
    pub max_lift_off: f64,
    /// Whether any aggregate of the cell is flagged.
    pub flagged: bool,
    /// The flags of the cell's aggregates (union).
    pub flags: Vec<String>,
}

/// The aggregates of one (model, road, speed) cell.
pub fn cell_rows<'a>(
    sweep: &'a StudyResult,
    model: &str,
    road: &str,
    speed_kmh: f64,
) -> Vec<&'a AggRow> {
    sweep
        .aggregates
        .iter()
        .filter(|a| a.model == model && a.road == road && a.speed_kmh == speed_kmh)
        .collect()
}

/// The findings of `model` at (road, speed); `None` with fewer than two tire sets.
pub fn cell_findings(
    sweep: &StudyResult,
    model: &str,
    road: &str,
    speed_kmh: f64,
) -> Option<CellFindings> {
    let rows = cell_rows(sweep, model, road, speed_kmh);
    if rows.len() < 2 {
        return None;
    }
    let mut flags: Vec<String> = rows.iter().flat_map(|a| a.flags.iter().cloned()).collect();
    flags.sort();
    flags.dedup();
    Some(CellFindings {
        model: model.to_string(),
        front: Ranking::new(&rows, |a| a.front("dlc").0),
        rear: Ranking::new(&rows, |a| a.rear("dlc").0),
        comfort: Ranking::new(&rows, |a| {
            a.mean
                .get("heave_acc_wk_rms_m_s2")
                .copied()
                .unwrap_or(f64::NAN)
        }),
        max_lift_off: rows.iter().map(|a| a.max_lift_off()).fold(0.0, f64::max),
        flagged: !flags.is_empty(),
        flags,
    })
}

/// The paired relative difference (percent, mean ± 95 % CI over seeds) of the front-axle DLC
/// of set `a` against set `b` in `model` at (road, speed).
pub fn paired_front_dlc(
    sweep: &StudyResult,
    model: &str,
    road: &str,
    speed_kmh: f64,
    a: &str,
    b: &str,
) -> (f64, f64) {
    let front = |r: &crate::study::RunRow| {
        0.5 * (r.simulated.wheel(Wheel::FL).dlc + r.simulated.wheel(Wheel::FR).dlc)
    };
    let (xa, xb): (Vec<f64>, Vec<f64>) = sweep
        .runs
        .iter()
        .filter(|r| {
            r.model == model && r.tire_set == a && r.road == road && r.speed_kmh == speed_kmh
        })
        .filter_map(|ra| {
            sweep
                .runs
                .iter()
                .find(|rb| {
                    rb.model == model
                        && rb.tire_set == b
                        && rb.road == road
                        && rb.speed_kmh == speed_kmh
                        && rb.seed == ra.seed
                })
                .map(|rb| (front(ra), front(rb)))
        })
        .unzip();
    paired_relative_difference_pct(&xa, &xb).1
}

/// How a finding compares with the headline rung's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// This is the headline rung.
    Headline,
    /// Same order (or sign) and size.
    Holds,
    /// Same order, a size more than a factor of 2 away.
    ChangesSize,
    /// A different best or worst set, or 0 ≤ τ < 0.6.
    Reorders,
    /// The opposite order (τ < 0) or sign.
    Flips,
    /// The cell is flagged in this rung or the headline: no verdict.
    Flagged,
}

impl Verdict {
    /// The word used in reports.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Headline => "headline",
            Verdict::Holds => "holds",
            Verdict::ChangesSize => "changes size",
            Verdict::Reorders => "reorders",
            Verdict::Flips => "flips",
            Verdict::Flagged => "flagged",
        }
    }
}

fn same_size(a: f64, b: f64) -> bool {
    let r = a / b;
    r.is_finite() && r > 0.0 && (1.0 / SIZE_FACTOR..=SIZE_FACTOR).contains(&r)
}

/// The verdict of a ranking against the headline's.
pub fn ranking_verdict(r: &Ranking, headline: &Ranking) -> (f64, Verdict) {
    let tau = r.tau(headline);
    let v = if tau < 0.0 {
        Verdict::Flips
    } else if tau.is_nan()
        || tau < TAU_HOLDS
        || r.best() != headline.best()
        || r.worst() != headline.worst()
    {
        Verdict::Reorders
    } else if same_size(r.spread(), headline.spread()) {
        Verdict::Holds
    } else {
        Verdict::ChangesSize
    };
    (tau, v)
}

/// The verdict of a signed difference against the headline's.
pub fn difference_verdict(x: f64, headline: f64) -> Verdict {
    if x.signum() != headline.signum() {
        Verdict::Flips
    } else if same_size(x.abs(), headline.abs()) {
        Verdict::Holds
    } else {
        Verdict::ChangesSize
    }
}

/// The verdict of a lift-off fraction against the headline's.
pub fn lift_off_verdict(x: f64, headline: f64) -> Verdict {
    if (x <= NEGLIGIBLE_LIFT_OFF && headline <= NEGLIGIBLE_LIFT_OFF) || same_size(x, headline) {
        Verdict::Holds
    } else {
        Verdict::ChangesSize
    }
}

/// One rung's row of the robustness table at the reference cell.
#[derive(Clone, Debug, Serialize)]
pub struct RungRow {
    /// The findings.
    pub findings: CellFindings,
    /// τ and verdict of the front DLC ranking.
    pub front: (f64, Verdict),
    /// τ and verdict of the rear DLC ranking.
    pub rear: (f64, Verdict),
    /// τ and verdict of the comfort ranking.
    pub comfort: (f64, Verdict),
    /// Paired front-DLC difference of the headline's worst vs best set, percent (mean, CI).
    pub paired_pct: (f64, f64),
    /// Its verdict.
    pub paired: Verdict,
    /// Verdict of the lift-off.
    pub lift_off: Verdict,
}

/// Mean τ of a rung against the headline over the cells no rung flags.
#[derive(Clone, Debug, Serialize)]
pub struct RungSummary {
    /// Model form.
    pub model: String,
    /// Cells compared (unflagged in this rung and the headline).
    pub cells: usize,
    /// Mean τ of the front DLC ranking.
    pub front_tau: f64,
    /// Mean τ of the rear DLC ranking.
    pub rear_tau: f64,
    /// Mean τ of the comfort ranking.
    pub comfort_tau: f64,
    /// Cells flagged in this rung.
    pub flagged_cells: usize,
}

/// The robustness analysis of a study.
#[derive(Clone, Debug, Serialize)]
pub struct Robustness {
    /// The headline rung.
    pub headline: String,
    /// The reference cell: road label.
    pub road: String,
    /// The reference cell: speed, km/h.
    pub speed_kmh: f64,
    /// The headline's worst and best front sets at the reference cell (the pair of the paired
    /// difference).
    pub pair: (String, String),
    /// One row per rung, headline included.
    pub rows: Vec<RungRow>,
    /// Over all cells.
    pub summary: Vec<RungSummary>,
}

/// The reference cell of a study: class C at 80 km/h if swept, else the middle road and speed.
pub fn reference_cell(study: &Study) -> (String, f64) {
    let road = study
        .roads
        .iter()
        .find(|r| r.label == "class C")
        .or_else(|| study.roads.get(study.roads.len() / 2))
        .map_or(String::new(), |r| r.label.clone());
    let speed = if study.speeds_kmh.contains(&80.0) {
        80.0
    } else {
        study
            .speeds_kmh
            .get(study.speeds_kmh.len() / 2)
            .copied()
            .unwrap_or(f64::NAN)
    };
    (road, speed)
}

/// The robustness analysis; `None` with fewer than two tire sets.
pub fn robustness(study: &Study, sweep: &StudyResult) -> Option<Robustness> {
    let headline = study.headline_model().to_string();
    let (road, speed) = reference_cell(study);
    let h = cell_findings(sweep, &headline, &road, speed)?;
    let pair = (h.front.worst().to_string(), h.front.best().to_string());
    let h_paired = paired_front_dlc(sweep, &headline, &road, speed, &pair.0, &pair.1);
    let rows = study
        .models
        .iter()
        .filter_map(|m| {
            let f = cell_findings(sweep, &m.name, &road, speed)?;
            let paired_pct = paired_front_dlc(sweep, &m.name, &road, speed, &pair.0, &pair.1);
            let is_headline = m.name == headline;
            let flagged = f.flagged || h.flagged;
            let pick = |v: Verdict| {
                if is_headline {
                    Verdict::Headline
                } else if flagged {
                    Verdict::Flagged
                } else {
                    v
                }
            };
            let rv = |r: &Ranking, hr: &Ranking| {
                let (t, v) = ranking_verdict(r, hr);
                (t, pick(v))
            };
            Some(RungRow {
                front: rv(&f.front, &h.front),
                rear: rv(&f.rear, &h.rear),
                comfort: rv(&f.comfort, &h.comfort),
                paired: pick(difference_verdict(paired_pct.0, h_paired.0)),
                lift_off: pick(lift_off_verdict(f.max_lift_off, h.max_lift_off)),
                paired_pct,
                findings: f,
            })
        })
        .collect();
    let summary = study
        .models
        .iter()
        .map(|m| {
            let (mut n, mut flagged, mut ft, mut rt, mut ct) = (0, 0, 0.0, 0.0, 0.0);
            for r in &study.roads {
                for &v in &study.speeds_kmh {
                    let (Some(a), Some(b)) = (
                        cell_findings(sweep, &m.name, &r.label, v),
                        cell_findings(sweep, &headline, &r.label, v),
                    ) else {
                        continue;
                    };
                    if a.flagged {
                        flagged += 1;
                    }
                    if a.flagged || b.flagged {
                        continue;
                    }
                    n += 1;
                    ft += a.front.tau(&b.front);
                    rt += a.rear.tau(&b.rear);
                    ct += a.comfort.tau(&b.comfort);
                }
            }
            let mean = |x: f64| if n > 0 { x / n as f64 } else { f64::NAN };
            RungSummary {
                model: m.name.clone(),
                cells: n,
                front_tau: mean(ft),
                rear_tau: mean(rt),
                comfort_tau: mean(ct),
                flagged_cells: flagged,
            }
        })
        .collect();
    Some(Robustness {
        headline,
        road,
        speed_kmh: speed,
        pair,
        rows,
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(sets: &[&str], values: &[f64]) -> Ranking {
        Ranking {
            sets: sets.iter().map(|s| s.to_string()).collect(),
            values: values.to_vec(),
        }
    }

    #[test]
    fn verdicts_follow_the_documented_rules() {
        let h = r(&["S9", "S1", "S4"], &[0.23, 0.25, 0.33]);
        // Same order, similar spread.
        assert_eq!(
            ranking_verdict(&r(&["S9", "S1", "S4"], &[0.40, 0.44, 0.52]), &h).1,
            Verdict::Holds
        );
        // Same order, spread 0.06 vs 0.43: changes size.
        assert_eq!(
            ranking_verdict(&r(&["S9", "S1", "S4"], &[0.445, 0.45, 0.472]), &h).1,
            Verdict::ChangesSize
        );
        // Reversed.
        let (t, v) = ranking_verdict(&r(&["S4", "S1", "S9"], &[0.2, 0.3, 0.4]), &h);
        assert_eq!((t, v), (-1.0, Verdict::Flips));
        // Best and middle swapped: τ = 1/3.
        assert_eq!(
            ranking_verdict(&r(&["S1", "S9", "S4"], &[0.2, 0.3, 0.4]), &h).1,
            Verdict::Reorders
        );
        assert_eq!(difference_verdict(-3.0, 40.0), Verdict::Flips);
        assert_eq!(difference_verdict(6.0, 44.0), Verdict::ChangesSize);
        assert_eq!(difference_verdict(30.0, 44.0), Verdict::Holds);
        assert_eq!(lift_off_verdict(1e-4, 0.0), Verdict::Holds);
        assert_eq!(lift_off_verdict(0.02, 0.0), Verdict::ChangesSize);
    }
}
