//! Crafted OpenCRG files: sizes the header declares are checked before the `opencrg` reader
//! allocates from them (the 80 kB binary file claiming `REFERENCE_LINE_END_U = 1e15` used to
//! abort with "memory allocation of 160000000000000008 bytes failed"), and a text file cut
//! short is refused instead of read as a shorter road.

use ridesim_road::{CrgFormat, Iso8608Class, RoadSpec, TwoTrackProfile, generate};

fn profile(length_m: f64) -> TwoTrackProfile {
    let spec = RoadSpec {
        length_m,
        seed: 3,
        ..RoadSpec::class_preset(Iso8608Class::C)
    };
    generate(&spec, 1.5).unwrap()
}

/// `crg` with the header line starting with `key` replaced by `key = value`.
fn with_header(crg: &[u8], key: &str, value: &str) -> Vec<u8> {
    let at = crg
        .windows(key.len())
        .position(|w| w == key.as_bytes())
        .unwrap();
    let end = at + crg[at..].iter().position(|&b| b == b'\n').unwrap();
    let mut out = crg[..at].to_vec();
    out.extend_from_slice(format!("{key} = {value}").as_bytes());
    out.extend_from_slice(&crg[end..]);
    out
}

fn error(bytes: &[u8]) -> String {
    let e = TwoTrackProfile::from_opencrg(bytes, "road file x.crg", None)
        .unwrap_err()
        .to_string();
    assert!(
        !e.contains('\n') && e.starts_with("road file x.crg: "),
        "{e}"
    );
    e
}

#[test]
fn binary_claiming_1e15_m_is_refused_before_allocating() {
    // 500 m at 5 cm: 10001 cross sections × 8 bytes, about 80 kB.
    let crg = profile(500.0)
        .to_opencrg(1.5, CrgFormat::Binary, &[])
        .unwrap();
    assert!((80_000..81_000).contains(&crg.len()), "{}", crg.len());
    let bad = with_header(&crg, "REFERENCE_LINE_END_U", "1e15");
    let e = error(&bad);
    assert!(
        e.contains("REFERENCE_LINE_END_U = 1e15 m")
            && e.contains("declares 2e16 cross sections")
            && e.contains("limit 50000000"),
        "{e}"
    );
    // Within the limit but beyond the data: refused with what the data holds (the last
    // 80-byte block is NaN padding, read as 9 more records).
    let bad = with_header(&crg, "REFERENCE_LINE_END_U", "600");
    let e = error(&bad);
    assert!(
        e.contains("OpenCRG data ends after 10010 of 12001 cross sections")
            && e.contains("80080 of 96008 bytes"),
        "{e}"
    );
    // A longer increment: fewer cross sections than the data, still fine (binary reads
    // exactly what the header declares) and the spacing comes from the header.
    let p = TwoTrackProfile::from_opencrg(
        &with_header(&crg, "REFERENCE_LINE_INCREMENT", "0.1"),
        "x",
        None,
    )
    .unwrap();
    assert_eq!(p.len(), 5001);
    // Absurd increments, negative and NaN-like lengths.
    let e = error(&with_header(&crg, "REFERENCE_LINE_INCREMENT", "1e-300"));
    assert!(
        e.contains("REFERENCE_LINE_INCREMENT must be in [1e-6, 100] m, got 1e-300 m"),
        "{e}"
    );
    let e = error(&with_header(&crg, "REFERENCE_LINE_END_U", "-5"));
    assert!(e.contains("OpenCRG"), "{e}");
    // The untouched file still reads.
    assert_eq!(
        TwoTrackProfile::from_opencrg(&crg, "x", None)
            .unwrap()
            .len(),
        10001
    );
}

#[test]
fn too_many_grid_values_are_refused() {
    // 4e7 cross sections within the limit, but 3 long sections: 1.2e8 values.
    let crg = b"$ROAD_CRG\nREFERENCE_LINE_END_U = 399999.99\nREFERENCE_LINE_INCREMENT = 0.01\n$\n\
                $KD_Definition\n#:KRBI\nD:long section 1,m\nD:long section 2,m\nD:long section 3,m\n$\n$$$$\n\
                0000000000000000";
    let e = error(crg);
    assert!(
        e.contains("40000000 cross sections")
            && e.contains("× 3 long sections")
            && e.contains("120000000 values, more than the limit 100000000"),
        "{e}"
    );
}

#[test]
fn text_cut_short_is_refused() {
    let p = profile(100.0);
    let crg = p.to_opencrg(1.5, CrgFormat::Text, &[]).unwrap();
    let data_at = crg.windows(5).position(|w| w == b"$$$$\n").unwrap() + 5;
    // Cut in the middle of the data, at a line end and in the middle of a record.
    let rows = (crg.len() - data_at) / 21;
    assert_eq!(rows, 2001);
    for cut in [data_at + 1000 * 21, data_at + 1000 * 21 + 7] {
        let e = error(&crg[..cut]);
        assert!(
            e.contains("OpenCRG data ends after 1000 of 2001 cross sections")
                && e.contains("REFERENCE_LINE_END_U = 100 m"),
            "{e}"
        );
    }
    // Cut in the header or right after it.
    assert!(error(&crg[..data_at]).contains("OpenCRG"));
    assert!(error(&crg[..data_at / 2]).contains("OpenCRG"));
    // The whole file reads back.
    assert_eq!(
        TwoTrackProfile::from_opencrg(&crg, "x", None)
            .unwrap()
            .len(),
        2001
    );
    // A text header claiming 1e15 m is refused by the limit, not by reading.
    let e = error(&with_header(&crg, "REFERENCE_LINE_END_U", "1e15"));
    assert!(e.contains("more than the limit 50000000"), "{e}");
}

#[test]
fn non_finite_and_huge_heights_are_refused() {
    let p = profile(10.0);
    let crg = p.to_opencrg(1.5, CrgFormat::Binary, &[]).unwrap();
    let data_at = crg.windows(5).position(|w| w == b"$$$$\n").unwrap() + 5;
    for (v, needle) in [
        (f32::INFINITY, "no OpenCRG height"),
        (3e5, "must be finite and within ±10000 m, got 300000 m"),
        (f32::NAN, "NaN hole"),
    ] {
        let mut bad = crg.clone();
        bad[data_at + 8 * 5..data_at + 8 * 5 + 4].copy_from_slice(&v.to_be_bytes());
        let e = error(&bad);
        assert!(e.contains(needle), "{v}: {e}");
    }
    // A z scale modifier that overflows f32 is caught the same way.
    let text = String::from_utf8_lossy(&crg).replace(
        "* no modifiers: heights are used as written",
        "SCALE_Z_GRID = 1e300",
    );
    let e = error(text.as_bytes());
    assert!(e.contains("OpenCRG"), "{e}");
}

#[test]
fn control_characters_in_the_name_are_escaped() {
    let e = TwoTrackProfile::from_opencrg(b"junk", "road file a\nb\x1b.crg", None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("road file a\\nb\\u{1b}.crg: OpenCRG"), "{e}");
}

#[test]
fn binary_data_cut_in_its_padding_is_refused() {
    // 500 m at 5 cm: 10001 records of 8 bytes, 80008 bytes in 1001 blocks of 80 (72 bytes of
    // NaN padding). Every cut, even one byte into the padding, is a file cut short.
    let crg = profile(500.0)
        .to_opencrg(1.5, CrgFormat::Binary, &[])
        .unwrap();
    let data_at = crg.windows(5).position(|w| w == b"$$$$\n").unwrap() + 5;
    assert_eq!(crg.len() - data_at, 80_080);
    for cut in [1, 2, 71] {
        let e = error(&crg[..crg.len() - cut]);
        assert!(
            e.contains(&format!(
                "OpenCRG binary data is cut short: {} bytes, not a whole number of 80-byte blocks (1001 blocks hold the 10001 cross sections, 80008 bytes",
                80_080 - cut
            )) && e.contains("REFERENCE_LINE_END_U = 500 m"),
            "{cut}: {e}"
        );
    }
    // Into the records themselves: the count of what is left.
    let e = error(&crg[..crg.len() - 73]);
    assert!(
        e.contains("data ends after 10000 of 10001 cross sections"),
        "{e}"
    );
    // Exactly the records (72 bytes cut: a writer that does not pad) reads; so does the
    // padded file and one with an extra block.
    assert_eq!(
        TwoTrackProfile::from_opencrg(&crg[..data_at + 80_008], "x", None)
            .unwrap()
            .len(),
        10001
    );
    let mut longer = crg.clone();
    longer.extend_from_slice(&[0x7f, 0xc0, 0, 0].repeat(20));
    assert_eq!(
        TwoTrackProfile::from_opencrg(&longer, "x", None)
            .unwrap()
            .len(),
        10001
    );
}

#[test]
fn a_reference_line_that_ends_before_it_starts_is_refused() {
    let p = profile(100.0);
    for format in [CrgFormat::Text, CrgFormat::Binary] {
        let crg = p.to_opencrg(1.5, format, &[]).unwrap();
        for (start, end) in [("600", "100"), ("0", "-5"), ("1e308", "-1e308")] {
            let bad = with_header(
                &with_header(&crg, "REFERENCE_LINE_START_U", start),
                "REFERENCE_LINE_END_U",
                end,
            );
            let e = error(&bad);
            assert!(
                e.contains(&format!(
                    "OpenCRG REFERENCE_LINE_END_U = {end} m is before REFERENCE_LINE_START_U = {start} m"
                )),
                "{format:?} {start} {end}: {e}"
            );
        }
        // A line too long to count is beyond the limit.
        let bad = with_header(
            &with_header(&crg, "REFERENCE_LINE_START_U", "-1e308"),
            "REFERENCE_LINE_END_U",
            "1e308",
        );
        let e = error(&bad);
        assert!(
            e.contains("declares inf cross sections, more than the limit"),
            "{e}"
        );
        // Start and end moved together still read.
        let moved = with_header(
            &with_header(&crg, "REFERENCE_LINE_START_U", "600"),
            "REFERENCE_LINE_END_U",
            "700",
        );
        assert_eq!(
            TwoTrackProfile::from_opencrg(&moved, "x", None)
                .unwrap()
                .len(),
            2001
        );
    }
}

#[test]
fn the_track_width_is_checked_where_it_picks_the_wheel_paths() {
    let p = profile(10.0);
    let crg = p.to_opencrg(1.5, CrgFormat::Binary, &[]).unwrap();
    for b in [1e308, f64::INFINITY, f64::NAN, 0.0, -1.5, 0.05, 10.5] {
        let e = TwoTrackProfile::from_opencrg(&crg, "x.crg", Some(b))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("track_m must be in [0.1, 10] m (a vehicle's track), got "),
            "{b}: {e}"
        );
        assert!(p.to_opencrg(b, CrgFormat::Text, &[]).is_err(), "{b}");
        let spec = RoadSpec {
            length_m: 10.0,
            ..RoadSpec::class_preset(Iso8608Class::C)
        };
        let e = generate(&spec, b).unwrap_err().to_string();
        assert!(e.starts_with("track_m must be in [0.1, 10] m"), "{b}: {e}");
    }
    assert!(TwoTrackProfile::from_opencrg(&crg, "x", Some(1.5)).is_ok());
}
