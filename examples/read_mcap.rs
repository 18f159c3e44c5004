//! Reads a ridesim MCAP file: its channels, the first tire loads of `/wheel/fl` and the result of
//! the file's checks. Without an argument it reads a short synthetic recording made first.
//! Run: `cargo run --release --example read_mcap [-- FILE.mcap]`

use ridesim_model::Corners;
use ridesim_record::*;
use std::path::PathBuf;

const WHEEL_XY_M: [[f64; 2]; 4] = [[1.2, 0.75], [1.2, -0.75], [-1.4, 0.75], [-1.4, -0.75]];

/// One second at 1 kHz, the car standing on a flat road, the tire loads swinging ±200 N at 5 Hz.
fn record_synthetic() -> RecordResult<PathBuf> {
    let path = std::env::temp_dir().join("ridesim-read-mcap.mcap");
    let flat = vec![0.0; 100];
    let road = RoadSurface {
        dx_m: 0.1,
        start_x_m: 0.0,
        left_m: flat.clone(),
        right_m: flat,
        left_y_m: 0.75,
        right_y_m: -0.75,
    };
    let geometry = VehicleGeometry::passenger_car(Corners(WHEEL_XY_M));
    let mut file = FileRecorder::create(&path, true, &RecorderOptions::new(), geometry, road)?;
    for k in 0..1000 {
        let t = BASE_TIME_NS + k * 1_000_000;
        let mut wheel = WheelFrame::default();
        (wheel.tire_load_n, wheel.in_contact) = (3500.0 + 200.0 * (0.0314 * k as f64).sin(), true);
        let rec = file.recorder();
        rec.write_pose(t, &PoseFrame::default())?;
        rec.write_signals(t, &BodyFrame::default(), &Corners([wheel; 4]))?;
    }
    file.finish()?;
    Ok(path)
}

fn main() -> anyhow::Result<()> {
    let path = match std::env::args_os().nth(1) {
        Some(arg) => PathBuf::from(arg),
        None => record_synthetic()?,
    };
    let check = check_file(&path)?;
    println!("{}: {} messages", path.display(), check.message_count);
    for c in &check.channels {
        let (topic, n) = (&c.topic, c.message_count);
        let schema = c.schema_name.as_deref().unwrap_or("-");
        println!("  {topic:<10} {schema:<34} {n:>6} messages");
    }
    // The whole file in memory is fine here (`check_file` streams it).
    let bytes = std::fs::read(&path)?;
    let messages = mcap::MessageStream::new(&bytes)?;
    let wheel_fl = messages.filter(|m| !matches!(m, Ok(m) if m.channel.topic != "/wheel/fl"));
    for m in wheel_fl.take(5) {
        let m = m?;
        // JSON or CDR (the default): decoded into the same object either way.
        let schema = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        let json = decode_message(schema, &m.channel.message_encoding, &m.data)
            .map_err(anyhow::Error::msg)?;
        let load = json["tire_load_n"].as_f64().unwrap_or(f64::NAN);
        println!("  /wheel/fl at {} ns: tire load {load:.1} N", m.log_time);
    }
    let verdict = if check.is_ok() { "OK" } else { "FAILED" };
    let (errors, warnings) = (check.errors.len(), check.warnings.len());
    println!("check: {verdict} ({errors} errors, {warnings} warnings)");
    check.errors.iter().for_each(|e| println!("  error: {e}"));
    Ok(())
}
