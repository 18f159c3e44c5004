//! A minimal JSON writer into a reused `Vec<u8>`: no allocation per message once the buffer has
//! grown, shortest round-trip number formatting (`zmij`, the Schubfach/yy successor of ryu that
//! serde_json itself uses: about twice as fast as ryu, same shortest digits), integers with
//! `itoa`, and a hard refusal of NaN and ±Inf, which `serde_json` would silently write as `null`.

use crate::error::{RecordError, RecordResult};

/// A JSON object key, stored with its quotes and colon (`"hop_m":`) so that writing it is one
/// copy. Make one with [`key!`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Key(pub(crate) &'static str);

impl Key {
    /// The key's name (`hop_m`).
    pub(crate) fn name(self) -> &'static str {
        &self.0[1..self.0.len() - 2]
    }
}

/// `key!("hop_m")`: the [`Key`] `"hop_m":` (names need no escaping: letters, digits, `_`).
macro_rules! key {
    ($name:literal) => {
        $crate::json::Key(concat!("\"", $name, "\":"))
    };
}
pub(crate) use key;

/// Writes one JSON document into `out`. Keys are `&'static str` known to need no escaping.
pub(crate) struct Json<'a> {
    out: &'a mut Vec<u8>,
    /// Whether the next value in the current object/array needs a leading comma.
    comma: bool,
    topic: &'static str,
    log_time_ns: u64,
    num: zmij::Buffer,
    int: itoa::Buffer,
}

impl<'a> Json<'a> {
    /// Starts a document (clears `out`).
    pub(crate) fn new(out: &'a mut Vec<u8>, topic: &'static str, log_time_ns: u64) -> Self {
        out.clear();
        Json {
            out,
            comma: false,
            topic,
            log_time_ns,
            num: zmij::Buffer::new(),
            int: itoa::Buffer::new(),
        }
    }

    fn sep(&mut self) {
        if self.comma {
            self.out.push(b',');
        }
        self.comma = true;
    }

    fn key(&mut self, key: Key) {
        debug_assert!(
            key.name()
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_')
        );
        self.sep();
        self.out.extend_from_slice(key.0.as_bytes());
    }

    /// `{`
    pub(crate) fn begin_object(&mut self) {
        self.out.push(b'{');
        self.comma = false;
    }

    /// `"key":{`
    pub(crate) fn begin_object_field(&mut self, key: Key) {
        self.key(key);
        self.begin_object();
    }

    /// `{` as an array element.
    pub(crate) fn begin_object_item(&mut self) {
        self.sep();
        self.begin_object();
    }

    /// `}`
    pub(crate) fn end_object(&mut self) {
        self.out.push(b'}');
        self.comma = true;
    }

    /// `"key":[`
    pub(crate) fn begin_array_field(&mut self, key: Key) {
        self.key(key);
        self.out.push(b'[');
        self.comma = false;
    }

    /// `]`
    pub(crate) fn end_array(&mut self) {
        self.out.push(b']');
        self.comma = true;
    }

    /// `"key":[]`
    pub(crate) fn empty_array_field(&mut self, key: Key) {
        self.key(key);
        self.out.extend_from_slice(b"[]");
    }

    /// `"key":<finite number>`; `field` names the value in errors.
    pub(crate) fn num(&mut self, key: Key, v: f64) -> RecordResult<()> {
        self.check(key.name(), v)?;
        self.key(key);
        self.write_num(v);
        Ok(())
    }

    fn check(&self, field: &'static str, v: f64) -> RecordResult<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(RecordError::NonFinite {
                topic: self.topic,
                field,
                value: v,
                log_time_ns: self.log_time_ns,
            })
        }
    }

    fn write_num(&mut self, v: f64) {
        // The shortest digits that parse back to the same f64 (integral values may print as
        // "3.0" or "3": both are JSON numbers).
        // Normalise -0.0 to 0.0 so equal states give equal bytes.
        let v = if v == 0.0 { 0.0 } else { v };
        self.out
            .extend_from_slice(self.num.format_finite(v).as_bytes());
    }

    /// `"key":<integer>`
    pub(crate) fn uint(&mut self, key: Key, v: u64) {
        self.key(key);
        self.out.extend_from_slice(self.int.format(v).as_bytes());
    }

    /// `"key":true|false`
    pub(crate) fn bool(&mut self, key: Key, v: bool) {
        self.key(key);
        self.out
            .extend_from_slice(if v { b"true" } else { b"false" });
    }

    /// `"key":"value"` (value must need no escaping: ASCII letters, digits, `_`, `/`, `-`).
    pub(crate) fn str(&mut self, key: Key, v: &str) {
        debug_assert!(
            v.bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'/' | b'-' | b'.'))
        );
        self.key(key);
        self.out.push(b'"');
        self.out.extend_from_slice(v.as_bytes());
        self.out.push(b'"');
    }

    /// `"key":{"sec":..,"nsec":..}` for a time in ns.
    pub(crate) fn time(&mut self, key: Key, ns: u64) {
        self.begin_object_field(key);
        self.uint(key!("sec"), ns / 1_000_000_000);
        self.uint(key!("nsec"), ns % 1_000_000_000);
        self.end_object();
    }

    /// `"key":{"x":..,"y":..,"z":..}`
    pub(crate) fn vec3(&mut self, key: Key, v: [f64; 3]) -> RecordResult<()> {
        self.begin_object_field(key);
        self.num(key!("x"), v[0])?;
        self.num(key!("y"), v[1])?;
        self.num(key!("z"), v[2])?;
        self.end_object();
        Ok(())
    }

    /// `{"x":..,"y":..,"z":..}` as an array element.
    pub(crate) fn vec3_item(&mut self, v: [f64; 3]) -> RecordResult<()> {
        self.begin_object_item();
        self.num(key!("x"), v[0])?;
        self.num(key!("y"), v[1])?;
        self.num(key!("z"), v[2])?;
        self.end_object();
        Ok(())
    }

    /// `"key":{"x":..,"y":..,"z":..,"w":..}` for a quaternion `[x, y, z, w]`.
    pub(crate) fn quat(&mut self, key: Key, q: [f64; 4]) -> RecordResult<()> {
        self.begin_object_field(key);
        self.num(key!("x"), q[0])?;
        self.num(key!("y"), q[1])?;
        self.num(key!("z"), q[2])?;
        self.num(key!("w"), q[3])?;
        self.end_object();
        Ok(())
    }

    /// `"key":{"r":..,"g":..,"b":..,"a":..}`
    pub(crate) fn color(&mut self, key: Key, c: [f64; 4]) -> RecordResult<()> {
        self.begin_object_field(key);
        self.num(key!("r"), c[0])?;
        self.num(key!("g"), c[1])?;
        self.num(key!("b"), c[2])?;
        self.num(key!("a"), c[3])?;
        self.end_object();
        Ok(())
    }

    /// Ends the document (the root object must have been closed).
    pub(crate) fn finish(self) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_valid_json_and_refuses_nan() {
        let mut buf = Vec::new();
        let mut j = Json::new(&mut buf, "/t", 5);
        j.begin_object();
        j.time(key!("timestamp"), 1_500_000_000);
        j.num(key!("a"), 1.0).unwrap();
        j.num(key!("b"), -0.0).unwrap();
        j.num(key!("c"), 1e-300).unwrap();
        j.bool(key!("d"), true);
        j.begin_array_field(key!("e"));
        j.vec3_item([1.0, 2.0, 3.0]).unwrap();
        j.vec3_item([4.0, 5.0, 6.0]).unwrap();
        j.end_array();
        j.empty_array_field(key!("f"));
        j.str(key!("g"), "wheel_fl");
        j.end_object();
        j.finish();
        let text = std::str::from_utf8(&buf).unwrap();
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        assert_eq!(v["timestamp"]["sec"], 1);
        assert_eq!(v["timestamp"]["nsec"], 500_000_000);
        assert_eq!(v["b"].as_f64(), Some(0.0));
        assert_eq!(v["c"].as_f64(), Some(1e-300));
        assert_eq!(v["e"][1]["y"].as_f64(), Some(5.0));
        assert_eq!(v["g"], "wheel_fl");
        let mut j = Json::new(&mut buf, "/t", 5);
        j.begin_object();
        let err = j.num(key!("x"), f64::NAN).unwrap_err();
        assert!(err.to_string().contains("`x`"), "{err}");
        let err = j.num(key!("y"), f64::INFINITY).unwrap_err();
        assert!(err.to_string().contains("inf"), "{err}");
    }

    /// Every recorded number parses back to the same f64 bits (shortest round-trip digits, not
    /// fewer): across magnitudes, signs, subnormals and the extremes.
    #[test]
    fn numbers_round_trip_exactly() {
        let mut state = 0x9E37_79B9_7F4A_7C15_u64;
        let mut values = vec![
            0.0,
            1.0,
            -1.0,
            0.1,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            1e16,
            123_456_789.0,
            3000.25,
        ];
        for _ in 0..20_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = f64::from_bits(state);
            if v.is_finite() {
                values.push(v);
            }
        }
        let mut buf = Vec::new();
        for v in values {
            let mut j = Json::new(&mut buf, "/t", 5);
            j.write_num(v);
            let text = std::str::from_utf8(&buf).unwrap();
            let back: f64 = text.parse().unwrap();
            let want = if v == 0.0 { 0.0 } else { v };
            assert_eq!(back.to_bits(), want.to_bits(), "{v:e} written as {text}");
            let parsed: serde_json::Value = serde_json::from_str(text).unwrap();
            assert!(parsed.is_number(), "{text}");
        }
    }
}
