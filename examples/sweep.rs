//! A tire sweep as a library call: three of the paper's tire sets on ISO classes B and C at two
//! speeds over three road realisations (common random numbers), in the headline model form
//! `realistic`, ranked by front-axle dynamic load coefficient, with the paired difference of the
//! best and worst set.
//! Run: `cargo run --release --example sweep`

use ridesim_road::Iso8608Class;
use ridesim_sim::stats::paired_relative_difference_pct;
use ridesim_sim::{Case, Study, StudyCase, StudyOptions, StudyRoad, find_model};

fn main() -> Result<(), ridesim_sim::SimError> {
    let mut study = Study::paper_default();
    study.models = vec![find_model("realistic")?];
    study.cases = [1, 4, 9]
        .into_iter()
        .map(|n| {
            Ok(StudyCase {
                label: format!("S{n}"),
                case: Case::paper_scenario(n)?,
            })
        })
        .collect::<Result<_, ridesim_sim::SimError>>()?;
    study.roads = vec![
        StudyRoad::class(Iso8608Class::B),
        StudyRoad::class(Iso8608Class::C),
    ];
    study.speeds_kmh = vec![50.0, 80.0];
    study.length_m = 1000.0;
    let result = study.run(&StudyOptions::default())?;
    println!(
        "{} runs in {:.2} s on {} threads",
        result.runs.len(),
        result.elapsed_s,
        result.threads
    );
    for road in &study.roads {
        let mut rows: Vec<_> = result
            .aggregates
            .iter()
            .filter(|a| a.road == road.label && a.speed_kmh == 80.0)
            .collect();
        rows.sort_by(|a, b| a.front("dlc").0.total_cmp(&b.front("dlc").0));
        print!("{} at 80 km/h, front DLC:", road.label);
        for a in &rows {
            let (m, ci) = a.front("dlc");
            print!("  {} {m:.4} ± {ci:.4}", a.tire_set);
        }
        println!();
        // Paired over the same roads: worst vs best, seed by seed.
        let front = |set: &str| -> Vec<f64> {
            result
                .runs
                .iter()
                .filter(|r| r.tire_set == set && r.road == road.label && r.speed_kmh == 80.0)
                .map(|r| {
                    0.5 * (r.simulated.wheel(ridesim_model::Wheel::FL).dlc
                        + r.simulated.wheel(ridesim_model::Wheel::FR).dlc)
                })
                .collect()
        };
        let (best, worst) = (&rows[0].tire_set, &rows[rows.len() - 1].tire_set);
        let (_, (m, ci)) = paired_relative_difference_pct(&front(worst), &front(best));
        println!("  {worst} vs {best}: +{m:.2} % ± {ci:.2} % (paired)");
    }
    Ok(())
}
