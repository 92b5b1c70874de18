//! The simulated rig behind six emulated CiA 402 drives: the hardware path (`sim_drive`) run
//! against the simulation, so a controller goes through the same adapter, per-mille scaling and
//! supervisor it meets on the rig.

use nalgebra::Vector6;
use sim_drive::{AdapterConfig, DriveBackend, EmulatedPlant, EmulatedSegment, PlantError, Scaling};
use sim_model::Platform;
use sim_plant::Rig;

/// The rig as the emulated drives' plant: their forces in, its encoders out. Build it with
/// [`RigPlant::new`], which puts the rig's drives on the fieldbus chain.
pub struct RigPlant(pub Rig);

impl RigPlant {
    /// `rig` behind EtherCAT drives: its drives take the command as a number (per mille of the
    /// rated current), without the analogue chain's DAC, full scale and offset.
    pub fn new(rig: Rig) -> RigPlant {
        RigPlant(rig.with_command_input(sim_plant::drive::CommandInput::Fieldbus))
    }
}

impl EmulatedPlant for RigPlant {
    fn step(&mut self, forces_n: &[f64; 6]) -> Result<([f64; 6], [f64; 6]), PlantError> {
        self.0
            .write(&Vector6::from_row_slice(forces_n))
            .map_err(PlantError::new)?;
        self.0.step().map_err(PlantError::new)?;
        Ok(self.read())
    }

    fn read(&self) -> ([f64; 6], [f64; 6]) {
        let e = &self.0.read().instruments.encoders;
        (e.position_m.into(), e.velocity_m_per_s.into())
    }
}

/// The AKD scaling of a platform: 1000 per mille = the lower of the drive's and the motor's
/// continuous current, the peak current the lower of their peak ratings, the motor's force
/// constant, 0.1 um encoder counts and counts per second.
pub fn akd_scaling(p: &Platform, m_per_count: f64) -> Scaling {
    let a = &p.actuation();
    Scaling {
        force_constant_n_per_a: a.force_constant_n_per_a,
        rated_current_a: a
            .drive_current_continuous_a
            .min(a.motor_current_continuous_a),
        peak_current_a: a.drive_current_peak_a.min(a.motor_current_peak_a),
        m_per_count,
        m_per_s_per_unit: m_per_count,
    }
}

/// Six emulated AKDs (cyclic synchronous torque) moving `rig`, behind the drive adapter.
pub fn emulated_drives(
    rig: Rig,
    p: &Platform,
    m_per_count: f64,
) -> DriveBackend<EmulatedSegment<RigPlant>> {
    let period_s = rig.dt_s();
    let scaling = akd_scaling(p, m_per_count);
    DriveBackend::new(
        EmulatedSegment::new(RigPlant::new(rig), scaling),
        AdapterConfig {
            scaling,
            period_s,
            // 0x6502: cyclic synchronous torque (bit 9) and profile torque (bit 3), as an AKD reports.
            supported_modes: (1 << 9) | (1 << 3),
        },
        "emulated EtherCAT drives",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_plant::{RigConfig, RigError};

    /// A plant that fails keeps its own error: the segment's transport error carries the rig's
    /// error itself (not its text), which a caller can still match.
    #[test]
    fn a_failing_plant_keeps_its_error_as_the_source() {
        let p = Platform::default_platform().expect("platform");
        let cfg = RigConfig::default_for(&p).expect("rig");
        let rig = Rig::new(&p, &cfg, &p.home(), &Vector6::zeros()).expect("rig");
        let mut plant = RigPlant::new(rig);
        let mut forces = [0.0; 6];
        forces[3] = f64::NAN;
        let e = plant.step(&forces).expect_err("a NaN force");
        assert!(
            matches!(
                e.inner().downcast_ref::<RigError>(),
                Some(RigError::NonFiniteCommand { slider: 4, .. })
            ),
            "{e}"
        );
        // The segment reports it as its transport error, with the rig's words.
        let t = sim_drive::TransportError::Plant(e.clone());
        assert_eq!(t.to_string(), format!("segment: {e}"));
        assert!(t.to_string().contains("slider 4"), "{t}");
    }
}
