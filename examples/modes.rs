//! The paper's modal analysis as a library call: undamped natural frequencies of the 7-DOF
//! model for the 12 tire scenarios, one row per scenario.
//! Run: `cargo run --release --example modes`

use ridesim_model::ModelOptions;
use ridesim_sim::{modal::analyse, select_cases};

fn main() -> Result<(), ridesim_sim::SimError> {
    let cases = select_cases(&[], None, None, true)?;
    // The paper's damping matrix leaves the tire damping out; it does not change these
    // undamped frequencies anyway.
    let results = analyse(&cases, ModelOptions::with_tire_damping(false))?;
    print!("{:<4}", "S");
    for m in &results[0].modes {
        print!(" {:>22}", m.label.describe());
    }
    println!();
    for r in &results {
        print!("S{:<3}", r.scenario.unwrap_or(0));
        for label in results[0].modes.iter().map(|m| m.label) {
            let f = r
                .modes
                .iter()
                .find(|m| m.label == label)
                .map_or(f64::NAN, |m| m.undamped_hz);
            print!(" {f:>19.3} Hz");
        }
        println!();
    }
    Ok(())
}
