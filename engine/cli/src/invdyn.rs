//! `sim invdyn`: slider positions and forces along a sinusoidal motion, as CSV.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use sim_model::dynamics::inverse_dynamics_at;
use sim_model::kinematics::inverse_kinematics;
use sim_model::motion::check_motion;

use crate::options::{MotionArgs, PlatformArgs, rate_hz};
use crate::units::Measure;

/// Inverse dynamics along `home + A cos(2 pi f t + phase)` on one axis.
///
/// Example: sim invdyn --axis z --amplitude 10mm --frequency 0.5Hz --duration 2s --rate 2500Hz --out forces.csv
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub platform: PlatformArgs,
    #[command(flatten)]
    pub motion: MotionArgs,
    /// Sample rate with unit, e.g. 2500Hz (the paper's servo rate).
    #[arg(long, default_value = "2500Hz")]
    pub rate: Measure,
    /// CSV file to write (columns: time_s, q_1_m..q_6_m, force_1_n..force_6_n; docs/outputs.md); standard output if omitted.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<()> {
    let platform = args.platform.load()?;
    let (motion, duration_s) = args.motion.motion(&platform)?;
    let rate = rate_hz(&args.rate, "--rate")?;
    // Refuse before anything is written: reach, stroke, angles, speed, acceleration, force.
    let report = check_motion(&platform, &motion, duration_s, rate)?;
    let mut text = String::with_capacity(report.samples * 200);
    text.push_str(&sim_lab::schema::names(&sim_lab::schema::invdyn()).join(","));
    text.push('\n');
    for k in 0..report.samples {
        let t = k as f64 / rate;
        let s = motion.sample(t);
        let cfg = inverse_kinematics(&platform, &s.pose)?;
        let f = inverse_dynamics_at(&platform, &cfg, &s.twist, &s.accel)?;
        text.push_str(&format!("{t:.6}"));
        for leg in &cfg.legs {
            text.push_str(&format!(",{:.9}", leg.q_m));
        }
        for v in f.iter() {
            text.push_str(&format!(",{v:.6}"));
        }
        text.push('\n');
    }
    match &args.out {
        Some(path) => {
            // Atomic, as every other output: a full disk or a kill leaves no truncated CSV.
            sim_lab::record::write_atomic(path, text.as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
            eprintln!(
                "wrote {} samples to {} (peak force {:.3} N of {:.3} N available, slider travel {:.3} mm)",
                report.samples,
                path.display(),
                report.max_force_n,
                platform.actuation().force_limit_n(),
                1e3 * (report.q_max_m - report.q_min_m).amax()
            );
        }
        None => std::io::stdout()
            .write_all(text.as_bytes())
            .context("writing to standard output")?,
    }
    Ok(())
}
