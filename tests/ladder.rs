//! The model ladder (issue 10): tire footprint and realistic tire damping against closed forms,
//! the footprint's time-domain response against the frequency-domain solution, common random
//! numbers across rungs, the converged road band of the headline rung, and `compare --models`.

use crate::util::{ridesim, scratch};
use ridesim_model::{Footprint, Model, ModelOptions, Wheel, paper_vehicle, radius_from_size_m};
use ridesim_road::{Iso8608Class, RoadSpec, generate, welch};
use ridesim_sim::{Case, Drive, DriveLength, DriveSettings, RoadSource, find_model};
use ridesim_solver::Contact;

#[test]
fn val_unloaded_radius_and_static_deflection_footprint() {
    // 215/45 R16: 16·25.4/2 + 215·0.45 = 203.2 + 96.75 = 299.95 mm.
    assert!((radius_from_size_m("215/45 R16").unwrap() - 0.29995).abs() < 1e-12);
    assert!((radius_from_size_m("255/40 ZR17").unwrap() - (0.2159 + 0.102)).abs() < 1e-12);
    assert!(radius_from_size_m("twenty inch").is_none());
    let v = paper_vehicle();
    let opts = ModelOptions {
        footprint: Footprint::StaticDeflection,
        ..Default::default()
    };
    let m = Model::new(&v, opts).unwrap();
    for w in Wheel::ALL {
        let tire = v.tires.tire(w.axle());
        let r = radius_from_size_m(&tire.size).unwrap();
        let delta = m.static_tire_load_n[w] / tire.vertical_stiffness_n_per_m;
        let want = 2.0 * (2.0 * r * delta).sqrt();
        assert!((m.footprint_length_m[w] - want).abs() < 1e-12, "{w:?}");
        // Passenger-car contact patches are 0.15-0.2 m long (model-form literature).
        assert!(
            (0.14..0.23).contains(&m.footprint_length_m[w]),
            "{w:?} {}",
            m.footprint_length_m[w]
        );
    }
    // A fixed length applies to every wheel; a point contact is zero.
    let fixed = Model::new(
        &v,
        ModelOptions {
            footprint: Footprint::Length { length_m: 0.15 },
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        Wheel::ALL
            .iter()
            .all(|&w| fixed.footprint_length_m[w] == 0.15)
    );
    let point = Model::new(&v, ModelOptions::default()).unwrap();
    assert!(
        Wheel::ALL
            .iter()
            .all(|&w| point.footprint_length_m[w] == 0.0)
    );
}

#[test]
fn val_tire_damping_from_a_damping_ratio() {
    let v = paper_vehicle();
    let m = Model::new(
        &v,
        ModelOptions {
            tire_damping_ratio: Some(0.05),
            ..Default::default()
        },
    )
    .unwrap();
    for w in Wheel::ALL {
        let k = v.tires.tire(w.axle()).vertical_stiffness_n_per_m;
        let mu = v.unsprung_mass_kg(w.axle());
        let want = 2.0 * 0.05 * (k * mu).sqrt();
        assert!(
            (m.corners[w].tire_damping_n_s_per_m - want).abs() < 1e-9,
            "{w:?}"
        );
        // About 300 N·s/m for a passenger-car wheel (a tenth of the paper's 5020 N·s/m).
        assert!((200.0..500.0).contains(&want), "{want}");
    }
}

fn drive(model: &str, seed: u64, contact: Contact, length_m: f64) -> Drive {
    let mut spec = RoadSpec::class_preset(Iso8608Class::C);
    spec.seed = seed;
    let settings = DriveSettings {
        contact,
        ..Default::default()
    };
    Drive::with_model(
        Case::paper_scenario(4).unwrap(),
        RoadSource::generator(spec),
        80.0,
        DriveLength::Meters(length_m),
        &settings,
        &find_model(model).unwrap(),
    )
    .unwrap()
}

#[test]
fn val_footprint_drive_matches_the_spectral_solution() {
    // Linear contact: the time domain is the same linear system the spectral solution solves,
    // with each wheel's input the moving average over its contact length (sinc(nL) filter).
    for model in ["footprint", "realistic"] {
        let (mut sim, mut spec) = ([0.0; 4], [0.0; 4]);
        let seeds = [11, 12, 13, 14];
        for seed in seeds {
            let d = drive(model, seed, Contact::Linear, 4000.0);
            assert!(d.model.footprint_length_m[Wheel::FL] > 0.1);
            let out = d.simulate().unwrap();
            let sp = d.spectral().unwrap();
            for (i, w) in Wheel::ALL.iter().enumerate() {
                sim[i] += out.summary.wheel(*w).dlc / seeds.len() as f64;
                spec[i] += sp.wheel(*w).dlc / seeds.len() as f64;
            }
        }
        for i in 0..4 {
            // 4 × 180 s of a Gaussian load with a ~10 Hz band: RMS scatter ≈ 1 %.
            assert!(
                (sim[i] / spec[i] - 1.0).abs() < 0.02,
                "{model} wheel {i}: {} vs {}",
                sim[i],
                spec[i]
            );
        }
    }
}

#[test]
fn rungs_share_the_road_realisation_in_the_common_band() {
    // A wider band only adds Fourier lines above the common one (drawn after it from the same
    // stream): the difference of the two profiles has no content below 2.83 cycles/m.
    let mut a = RoadSpec::class_preset(Iso8608Class::C);
    a.length_m = 1000.0;
    let mut b = a.clone();
    b.n_max_cycles_per_m = 5.0;
    let (pa, pb) = (generate(&a, 1.5).unwrap(), generate(&b, 1.5).unwrap());
    let diff = ridesim_road::TwoTrackProfile::new(
        pa.dx_m,
        pa.left_m
            .iter()
            .zip(&pb.left_m)
            .map(|(x, y)| y - x)
            .collect(),
        pa.right_m
            .iter()
            .zip(&pb.right_m)
            .map(|(x, y)| y - x)
            .collect(),
    )
    .unwrap();
    let (pd, pp) = (welch(&diff, 4096).unwrap(), welch(&pa, 4096).unwrap());
    let band = |p: &ridesim_road::Psd, lo: f64, hi: f64| -> f64 {
        p.n_cycles_per_m
            .iter()
            .zip(&p.left_m3)
            .filter(|(n, _)| **n > lo && **n < hi)
            .map(|(_, g)| g)
            .sum()
    };
    // Below the common edge (away from the window leakage of the new lines) nothing changed.
    assert!(band(&pd, 0.05, 2.0) < 1e-6 * band(&pp, 0.05, 2.0));
    // Above it the wider band added its lines.
    assert!(band(&pd, 3.0, 4.5) > 0.5 * band(&pp, 1.5, 2.5) * (2.0f64 / 3.75).powi(2) * 0.1);
}

#[test]
fn the_headline_band_has_converged() {
    // Doubling the realistic rung's upper band edge (5 → 10 cycles/m) changes the front DLC by
    // less than 2 % (the footprint removes the short waves the paper's point contact passes).
    let spectral = |n_max: f64| {
        let mut rung = find_model("realistic").unwrap();
        rung.road_n_max_cycles_per_m = Some(n_max);
        let d = Drive::with_model(
            Case::paper_scenario(4).unwrap(),
            RoadSource::class(Iso8608Class::C),
            80.0,
            DriveLength::Meters(2000.0),
            &DriveSettings::default(),
            &rung,
        )
        .unwrap();
        d.spectral().unwrap().wheel(Wheel::FL).dlc
    };
    let (five, ten) = (spectral(5.0), spectral(10.0));
    assert!((ten / five - 1.0).abs() < 0.02, "{five} → {ten}");
    // The paper's point contact does not converge: the same doubling raises it by > 20 %.
    let point = |n_max: f64| {
        let mut rung = find_model("paper").unwrap();
        rung.road_n_max_cycles_per_m = Some(n_max);
        Drive::with_model(
            Case::paper_scenario(4).unwrap(),
            RoadSource::class(Iso8608Class::C),
            80.0,
            DriveLength::Meters(2000.0),
            &DriveSettings::default(),
            &rung,
        )
        .unwrap()
        .spectral()
        .unwrap()
        .wheel(Wheel::FL)
        .dlc
    };
    assert!(point(10.0) / point(5.0) > 1.2);
}

#[test]
fn compare_runs_every_rung_on_the_same_roads_and_reports_robustness() {
    let dir = scratch("ladder_compare");
    let out = dir.join("r");
    let run = ridesim(&[
        "compare",
        "--scenarios",
        "4,9",
        "--classes",
        "C,E",
        "--speeds-kmh",
        "80",
        "--seeds",
        "1,2",
        "--length-m",
        "500",
        "--models",
        "paper,realistic",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let runs = s["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2 * 2 * 2 * 2);
    assert_eq!(s["settings"]["headline_model"], "realistic");
    // Both tire sets see the same road in a rung; the paper rung's class C road is the
    // realistic rung's below 2.83 cycles/m but has another digest (a wider band).
    let digest = |m: &str, set: &str, seed: u64| {
        runs.iter()
            .find(|r| {
                r["model"] == m
                    && r["tire_set"] == set
                    && r["seed"] == seed
                    && r["road"] == "class C"
            })
            .unwrap()["road_digest"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(digest("paper", "S4", 1), digest("paper", "S9", 1));
    assert_eq!(digest("realistic", "S4", 2), digest("realistic", "S9", 2));
    assert_ne!(digest("paper", "S4", 1), digest("realistic", "S4", 1));
    // Class E is far outside the model: flagged in every rung, marked in the report.
    assert!(runs.iter().filter(|r| r["road"] == "class E").all(|r| {
        r["flags"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "airborne")
    }));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let top = md
        .find("## Robustness across the model ladder")
        .expect("robustness section");
    assert!(
        top < md.find("## Findings").unwrap(),
        "robustness comes first"
    );
    assert!(md.contains("class E at 80 km/h** ⚠ flagged"), "{md}");
    assert!(md.contains("| `paper`") && md.contains("Kendall"));
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert!(csv.starts_with("kind,model,tire_set,"));
    // The realistic rung ranks the soft front tire (S9) steadier, by much more than the
    // paper's rung does (its tire damper hides the stiffness).
    let r = &s["robustness"];
    assert_eq!(r["pair"][0], "S4");
    let rows = r["rows"].as_array().unwrap();
    let paired = |m: &str| {
        rows.iter().find(|x| x["findings"]["model"] == m).unwrap()["paired_pct"][0]
            .as_f64()
            .unwrap()
    };
    assert!(paired("realistic") > 3.0 * paired("paper") && paired("paper") > 0.0);
}
