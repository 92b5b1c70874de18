//! Options shared by several subcommands: the platform description, the payload, the motion.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use sim_model::{Axis, Motion, Platform};

use crate::units::{Kind, Measure};

/// Which platform to load and what payload to mount on it.
#[derive(clap::Args, Debug, Clone)]
pub struct PlatformArgs {
    /// Platform description (TOML); the built-in assets/platform.toml when omitted.
    #[arg(long, value_name = "FILE")]
    pub platform: Option<PathBuf>,
    /// Payload mass with unit (e.g. 5kg), replacing the file's payload. Its inertia is the rated
    /// payload block's scaled by mass (same shape and density).
    #[arg(long, value_name = "MASS", allow_hyphen_values = true)]
    pub payload_mass: Option<Measure>,
    /// Principal moments of the payload about its centre of mass in kg m^2, as IXX,IYY,IZZ (with
    /// --payload-mass; replaces the scaled rated inertia).
    #[arg(
        long,
        value_name = "IXX,IYY,IZZ",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub payload_inertia_kg_m2: Option<Vec<f64>>,
}

impl PlatformArgs {
    pub fn load(&self) -> Result<Platform> {
        self.load_for(&sim_plant::MachineAsBuilt::ideal())
    }

    /// The drawing `machine` was built to: the platform given (which must be the rig's, if the rig
    /// names one), else the rig's, with the payload of the options.
    pub fn load_for(&self, machine: &sim_plant::MachineAsBuilt) -> Result<Platform> {
        let kg = match self.payload_mass {
            Some(m) => Some(
                m.expect(Kind::Mass, "--payload-mass")
                    .map_err(anyhow::Error::msg)?,
            ),
            None => None,
        };
        let platform = sim_lab::machine::drawing(self.platform.as_deref(), machine, kg)?;
        match &self.payload_inertia_kg_m2 {
            None => Ok(platform),
            Some(moments) => {
                if self.payload_mass.is_none() {
                    bail!("--payload-inertia-kg-m2 needs --payload-mass");
                }
                if moments.len() != 3 {
                    bail!(
                        "--payload-inertia-kg-m2: expected three moments IXX,IYY,IZZ, found {}",
                        moments.len()
                    );
                }
                let mut payload = platform.payload().clone();
                payload.inertia_about_com_kg_m2 = nalgebra::Matrix3::from_diagonal(
                    &nalgebra::Vector3::new(moments[0], moments[1], moments[2]),
                );
                Ok(platform
                    .with_payload(payload)
                    .context("--payload-inertia-kg-m2")?)
            }
        }
    }
}

pub fn load_platform(
    path: Option<&std::path::Path>,
    payload_mass: Option<Measure>,
) -> Result<Platform> {
    let platform = match path {
        Some(path) => Platform::load(path)?,
        None => Platform::shipped()?,
    };
    match payload_mass {
        None => Ok(platform),
        Some(m) => {
            let kg = m
                .expect(Kind::Mass, "--payload-mass")
                .map_err(anyhow::Error::msg)?;
            let payload = platform.rated_payload_scaled(kg);
            Ok(platform.with_payload(payload).context("--payload-mass")?)
        }
    }
}

/// A sinusoid on one axis about home: `home + A cos(2 pi f t + phase)`.
#[derive(clap::Args, Debug, Clone)]
pub struct MotionArgs {
    /// Axis of the motion: x, y, z (amplitude a length) or alpha, beta, gamma (amplitude an angle).
    #[arg(long, default_value = "z", value_parser = parse_axis)]
    pub axis: Axis,
    /// Amplitude with unit: 10mm, 0.01m, 50um for x/y/z; 2deg, 0.03rad for alpha/beta/gamma.
    #[arg(long, default_value = "10mm")]
    pub amplitude: Measure,
    /// Frequency with unit, e.g. 0.5Hz.
    #[arg(long, default_value = "0.5Hz")]
    pub frequency: Measure,
    /// Phase of the cosine with unit, e.g. 0deg (start at +A, at rest) or -90deg (start at home).
    #[arg(long, default_value = "0deg", allow_hyphen_values = true)]
    pub phase: Measure,
    /// Duration with unit, e.g. 2s.
    #[arg(long, default_value = "2s")]
    pub duration: Measure,
}

fn parse_axis(s: &str) -> Result<Axis, String> {
    Axis::parse(s)
        .ok_or_else(|| format!("expected one of x, y, z, alpha, beta, gamma, found `{s}`"))
}

impl MotionArgs {
    /// The motion about the platform's home pose, and its duration in seconds.
    pub fn motion(&self, platform: &Platform) -> Result<(Motion, f64)> {
        let amp_kind = if self.axis.is_rotation() {
            Kind::Angle
        } else {
            Kind::Length
        };
        let amplitude = self
            .amplitude
            .expect(amp_kind, "--amplitude")
            .map_err(anyhow::Error::msg)?;
        let freq_hz = self
            .frequency
            .expect(Kind::Frequency, "--frequency")
            .map_err(anyhow::Error::msg)?;
        let phase = self
            .phase
            .expect(Kind::Angle, "--phase")
            .map_err(anyhow::Error::msg)?;
        let duration_s = self
            .duration
            .expect(Kind::Time, "--duration")
            .map_err(anyhow::Error::msg)?;
        if duration_s <= 0.0 {
            bail!("--duration: expected a positive time, found {duration_s} s");
        }
        Ok((
            Motion::sine(platform.home(), self.axis, amplitude, freq_hz, phase),
            duration_s,
        ))
    }
}

impl MotionArgs {
    /// The motion in words with units at the edge, e.g. `z 10 mm 0.5 Hz phase 0 deg`.
    pub fn label(&self) -> String {
        let amplitude = if self.axis.is_rotation() {
            format!("{} deg", self.amplitude.si.to_degrees())
        } else {
            format!("{} mm", self.amplitude.si * 1e3)
        };
        format!(
            "{} {amplitude} {} Hz phase {} deg",
            self.axis.name(),
            self.frequency.si,
            self.phase.si.to_degrees()
        )
    }
}

/// A sample rate with unit, checked positive.
pub fn rate_hz(m: &Measure, option: &str) -> Result<f64> {
    let r = m
        .expect(Kind::Frequency, option)
        .map_err(anyhow::Error::msg)?;
    if r <= 0.0 {
        bail!("{option}: expected a positive rate, found {r} Hz");
    }
    Ok(r)
}
