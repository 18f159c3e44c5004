//! A drive in about ten lines: the paper's car (scenario 1) over an ISO 8608 class C road at
//! 80 km/h, simulated and compared with the frequency-domain expectation.
//! Run: `cargo run --release --example drive`

use ridesim_model::Wheel;
use ridesim_road::Iso8608Class;
use ridesim_sim::{Case, Drive, DriveLength, DriveSettings, RoadSource};

fn main() -> Result<(), ridesim_sim::SimError> {
    let case = Case::paper_scenario(1)?;
    let road = RoadSource::class(Iso8608Class::C);
    let length = DriveLength::Meters(2000.0);
    let drive = Drive::new(case, road, 80.0, length, &DriveSettings::default())?;
    let outcome = drive.simulate()?;
    let spectral = drive.spectral().expect("generated roads have a spectrum");
    println!(
        "{} over {}, {:.0} m at 80 km/h",
        drive.case.name,
        drive.road.label(),
        drive.length_m()
    );
    for w in Wheel::ALL {
        let (sim, exp) = (outcome.summary.wheel(w), spectral.wheel(w));
        println!(
            "{}: DLC {:.4} (spectral {:.4}), lift-off {:.2} %",
            w.key(),
            sim.dlc,
            exp.dlc,
            100.0 * sim.lift_off_fraction
        );
    }
    println!(
        "body: Wk-weighted heave acceleration {:.3} m/s²",
        outcome.summary.body.heave_acc_wk_rms_m_s2
    );
    Ok(())
}
