//! The road crate's error type: every message is one line naming the field, the value and its
//! unit.

use thiserror::Error;

/// Errors from specifying, generating, reading or analysing road profiles.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RoadError {
    /// A numeric parameter is out of its valid range (or not finite).
    #[error("{field} must be {requirement}, got {} {unit}", num(*.value))]
    InvalidParameter {
        /// Field name as written in the JSON file or on the command line (e.g. `dx_m`).
        field: String,
        /// The offending value.
        value: f64,
        /// The unit of the value (e.g. `m`).
        unit: &'static str,
        /// What the value must satisfy (e.g. `> 0 m`).
        requirement: String,
    },
    /// Two fields contradict each other or a required choice is missing.
    #[error("{}", clean(.0))]
    Inconsistent(String),
    /// A JSON document could not be parsed into a road specification.
    #[error("{}: {}", clean(.what), clean(.message))]
    Parse {
        /// What was being parsed (a file name or "road JSON").
        what: String,
        /// serde_json's message (names the field, line and column).
        message: String,
    },
    /// A road file (named by `what`) parsed but holds an invalid value.
    #[error("{}: {error}", clean(.what))]
    Invalid {
        /// The file or document (as given to [`crate::RoadSpec::from_json`]).
        what: String,
        /// What is wrong, naming the field, value and unit.
        #[source]
        error: Box<RoadError>,
    },
    /// An unknown ISO 8608 class name.
    #[error(
        "unknown ISO 8608 road class `{}` (expected one of A, B, C, D, E, F, G, H)",
        clip(.0)
    )]
    UnknownClass(String),
    /// An unknown coherence model name.
    #[error(
        "unknown coherence model `{}` (expected isotropic, ammon, full or independent)",
        clip(.0)
    )]
    UnknownCoherence(String),
    /// An unknown amplitude mode name.
    #[error("unknown amplitude mode `{}` (expected rayleigh or deterministic)", clip(.0))]
    UnknownAmplitudes(String),
    /// The profile does not cover the requested drive.
    #[error(
        "road profile is too short: the drive needs {} m (start + wheelbase + distance), the profile covers {} m",
        num(*.needed_m),
        num(*.available_m)
    )]
    ProfileTooShort {
        /// Distance the front axle reaches, m.
        needed_m: f64,
        /// Last sample position of the profile, m.
        available_m: f64,
    },
    /// A profile file (CSV) is malformed.
    #[error("{}, line {line}: {}", clean(.what), clean(.message))]
    Profile {
        /// The file being read.
        what: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Writing a file format failed (e.g. a value does not fit the format).
    #[error("{}", clean(.0))]
    Format(String),
}

/// Result alias for the road crate.
pub type RoadResult<T> = Result<T, RoadError>;

/// A number for an error message: `{}` (shortest round-trip form) for ordinary magnitudes and
/// zero, `{:e}` (e.g. `1e308`, `5e-324`) below 1e-5 or from 1e9 on, so that an absurd value
/// prints in a few characters instead of 309 digits.
pub(crate) fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-5..1e9).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Text for an error message with every control character escaped as `{:?}` would escape it
/// (`\n`, `\u{1b}`, ...), so that an untrusted name, path or field cannot break the one-line
/// message or emit terminal escape sequences. Printable text, quotes included, is unchanged.
pub(crate) fn clean(s: &str) -> String {
    if !s.chars().any(char::is_control) {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

/// Longest untrusted field echoed in an error, characters.
const MAX_ECHO_CHARS: usize = 64;

/// An untrusted value for an error message: [`clean`]ed and cut to 64 characters (`…` marks
/// the cut).
pub(crate) fn clip(s: &str) -> String {
    let mut chars = s.chars();
    let head: String = chars.by_ref().take(MAX_ECHO_CHARS).collect();
    if chars.next().is_some() {
        format!("{}…", clean(&head))
    } else {
        clean(&head)
    }
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(field: &str, value: f64, unit: &'static str) -> RoadResult<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(RoadError::InvalidParameter {
            field: field.into(),
            value,
            unit,
            requirement: format!("> 0 {unit} and finite"),
        })
    }
}

/// Checks that `value` is finite and >= 0.
pub(crate) fn non_negative(field: &str, value: f64, unit: &'static str) -> RoadResult<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(RoadError::InvalidParameter {
            field: field.into(),
            value,
            unit,
            requirement: format!(">= 0 {unit} and finite"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_readably() {
        assert_eq!(num(0.05), "0.05");
        assert_eq!(num(2000.0), "2000");
        assert_eq!(num(-0.0), "-0");
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-1.5e-300), "-1.5e-300");
        assert_eq!(num(1e9), "1e9");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::INFINITY), "inf");
        let e = RoadError::InvalidParameter {
            field: "gd_n0_m3".into(),
            value: f64::MAX,
            unit: "m^3",
            requirement: "<= 1 m^3".into(),
        };
        assert_eq!(
            e.to_string(),
            "gd_n0_m3 must be <= 1 m^3, got 1.7976931348623157e308 m^3"
        );
    }

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(clean("a\nb\u{1b}[0m\t\"q\""), "a\\nb\\u{1b}[0m\\t\"q\"");
        assert_eq!(clip(&"é".repeat(70)), format!("{}…", "é".repeat(64)));
        let e = RoadError::UnknownClass("Z\r\n".into());
        assert!(
            e.to_string()
                .starts_with("unknown ISO 8608 road class `Z\\r\\n`")
        );
        let e = RoadError::Parse {
            what: "x\n.json".into(),
            message: "unknown field `a\nb`".into(),
        };
        assert_eq!(e.to_string(), "x\\n.json: unknown field `a\\nb`");
    }
}
