//! `ridesim modes` end to end through the built binary: the JSON contract, formats, heatmap
//! files and bad input.

use crate::util::{assert_bad_input, ridesim, scratch};

#[test]
fn json_follows_the_contract() {
    let run = ridesim(&["modes", "--format", "json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 12);
    for (i, sc) in arr.iter().enumerate() {
        assert_eq!(sc["scenario"].as_u64().unwrap() as usize, i + 1);
        for key in ["name", "front_tire", "rear_tire"] {
            assert!(sc[key].is_string(), "{key}");
        }
        let modes = sc["modes"].as_array().unwrap();
        assert_eq!(modes.len(), 7);
        let mut last = 0.0;
        for m in modes {
            let f = m["undamped_hz"].as_f64().unwrap();
            assert!(f >= last);
            last = f;
            assert!(m["label"].is_string());
            assert!(m["damped_hz"].is_f64() || m["damped_hz"].is_null());
            assert!(m["damping_ratio"].as_f64().unwrap() > 0.0);
            for k in ["heave", "roll", "pitch", "fl", "fr", "rl", "rr"] {
                assert!(m["shape"][k].is_f64(), "shape.{k}");
            }
            if m["damped_hz"].is_null() {
                assert!(m["damping_ratio"].as_f64().unwrap() >= 1.0);
            }
        }
    }
}

#[test]
fn table_csv_and_heatmaps() {
    let dir = scratch("cli_modes_heatmap");
    let svg = dir.join("fig4.svg");
    let png = dir.join("fig4.png");
    let run = ridesim(&["modes", "--heatmap", svg.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("Scenario 12"));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.contains("body bounce") && text.contains("Tire damping"));
    let run = ridesim(&[
        "modes",
        "--scenario",
        "2",
        "--no-tire-damping",
        "--heatmap",
        png.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let run = ridesim(&["modes", "--scenario", "3,4", "--format", "csv"]);
    assert_eq!(run.code, 0);
    let lines: Vec<&str> = run.stdout.lines().collect();
    assert_eq!(lines.len(), 1 + 2 * 7);
    assert!(lines[0].starts_with("scenario,name,front_tire"));
}

#[test]
fn custom_tires_and_vehicle_file() {
    let dir = scratch("cli_modes_custom");
    let run = ridesim(&["preset", "vehicle"]);
    let mut v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    v["front_anti_roll_bar_n_m_per_rad"] = 20000.0.into();
    let path = dir.join("car.json");
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let run = ridesim(&[
        "modes",
        "--vehicle",
        path.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let out: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert!(out[0]["scenario"].is_null());
    let run = ridesim(&[
        "modes",
        "--tires",
        "run-flat-215-45r16-0.25mpa,conventional-255-40r17-0.20mpa",
        "--format",
        "json",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let out: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(out[0]["rear_tire"], "conventional-255-40r17-0.20mpa");
}

#[test]
fn bad_input_exits_2_with_one_line() {
    assert_bad_input(
        &ridesim(&["modes", "--scenario", "13"]),
        &["scenario", "13"],
    );
    assert_bad_input(&ridesim(&["modes", "--scenario", "0"]), &["scenario"]);
    assert_bad_input(
        &ridesim(&["modes", "--tires", "nope,conventional-215-45r16-0.20mpa"]),
        &["unknown tire `nope`"],
    );
    assert_bad_input(
        &ridesim(&["modes", "--vehicle", "/nonexistent/car.json"]),
        &["cannot read", "/nonexistent/car.json"],
    );
    let dir = scratch("cli_modes_bad");
    let run = ridesim(&["preset", "vehicle"]);
    let good: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    let cases: Vec<(&str, serde_json::Value, Vec<&str>)> = vec![
        (
            "neg_mass",
            {
                let mut v = good.clone();
                v["sprung_mass_kg"] = (-1370.0).into();
                v
            },
            vec!["sprung_mass_kg", "-1370", "kg"],
        ),
        (
            "zero_spring",
            {
                let mut v = good.clone();
                v["rear_spring_n_per_m"] = 0.into();
                v
            },
            vec!["rear_spring_n_per_m", "N/m"],
        ),
        (
            "neg_damper",
            {
                let mut v = good.clone();
                v["front_damper_n_s_per_m"] = (-3.0).into();
                v
            },
            vec!["front_damper_n_s_per_m", "-3"],
        ),
        (
            "zero_track",
            {
                let mut v = good.clone();
                v["rear_track_m"] = 0.into();
                v
            },
            vec!["rear_track_m", "m"],
        ),
        (
            "unknown_field",
            {
                let mut v = good.clone();
                v["sprung_mass_lb"] = 1.into();
                v
            },
            vec!["unknown field `sprung_mass_lb`"],
        ),
        (
            "missing_field",
            {
                let mut v = good.clone();
                v.as_object_mut().unwrap().remove("roll_inertia_kg_m2");
                v
            },
            vec!["missing field `roll_inertia_kg_m2`"],
        ),
        (
            "bad_tire",
            {
                let mut v = good.clone();
                v["tires"]["front"]["vertical_stiffness_n_per_m"] = (-1.0).into();
                v
            },
            vec!["tires.front.vertical_stiffness_n_per_m"],
        ),
    ];
    for (name, value, needles) in cases {
        let path = dir.join(format!("{name}.json"));
        std::fs::write(&path, serde_json::to_string(&value).unwrap()).unwrap();
        assert_bad_input(
            &ridesim(&["modes", "--vehicle", path.to_str().unwrap()]),
            &needles,
        );
    }
    let not_json = dir.join("garbage.json");
    std::fs::write(&not_json, "{ this is not json").unwrap();
    assert_bad_input(
        &ridesim(&["modes", "--vehicle", not_json.to_str().unwrap()]),
        &["garbage.json"],
    );
    assert_bad_input(
        &ridesim(&["modes", "--heatmap", "/nonexistent-dir/x.svg"]),
        &["/nonexistent-dir/x.svg"],
    );
    assert_bad_input(
        &ridesim(&["modes", "--heatmap", "x.jpg"]),
        &[".svg or .png"],
    );
}
