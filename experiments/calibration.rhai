// The paper's Table 3: sensitivity of the triaxial accelerometer by laser interferometry (ISO 16063-11
// method 3), sine motion along x, y and z at the one-third-octave frequencies 0.5-5 Hz with the
// paper's amplitudes, and beyond the paper: the full 3x3 sensitivity matrix from the three
// excitations in one mounting, and an expanded uncertainty (k = 2) for every figure.
//
// The interferometer's beam is aimed along the excitation axis at every point. The true values
// are the configured sensor's (assets/instruments.toml) through its own frequency response; set
// another sensor with, e.g.,
//   --set 'instruments={"accelerometer":{"sensitivity_mv_per_m_s2":[[100,1,0],[0,100,0],[0,0,100]]}}'
// Switch the noise off with --set noise=false to see what the method itself resolves.
//
// Each point is evaluated as a laboratory would (engine/lab/src/calibration): the rig's
// `[measurement]` sources (assets/rigs/ideal.toml lists them; zhai2024 states a laboratory's)
// applied to the readings, the known effects corrected (the tilt from the encoders, the frame's
// motion), and a budget by GUM and by Monte Carlo (report.trials per point). `sim exp` writes
// certificate.md (ISO/IEC 17025, 7.8) and budget.csv beside report.md. Try --set rig=zhai2024.

/// Each frequency's record: at least 4 cycles and 2 s measured, at least 1 cycle and 1 s discarded
/// first (the start transient), so every fit covers whole periods of steady motion.
fn point(f, amplitude_mm) {
    #{
        "motion.frequency_hz": f,
        "motion.amplitude_mm": amplitude_mm,
        "motion.cycles": max(4.0, ceiling(2.0 * f)),
        "motion.discard_cycles": max(1.0, ceiling(1.0 * f)),
    }
}

fn experiment() {
    #{
        name: "calibration",
        title: "Table 3: accelerometer sensitivity by ISO 16063-11 method 3, with the 3x3 matrix",
        hold_s: 1.0,
        motion: #{ axis: "x", amplitude_mm: 10.0, frequency_hz: 1.0, cycles: 4.0, discard_cycles: 1.0 },
        controllers: [
            #{ label: "PID + FF (full rate)", script: "feedforward", params: #{ mode: "full_rate" } },
        ],
        sweep: #{ "motion.axis": ["x", "y", "z"] },
        // Table 3's frequencies and displacement amplitudes.
        points: [
            point(0.5, 100.0), point(0.63, 100.0), point(0.8, 60.0), point(1.0, 50.0),
            point(1.25, 30.0), point(1.6, 20.0), point(2.0, 15.0), point(2.5, 10.0),
            point(3.15, 5.0), point(4.0, 3.0), point(5.0, 1.0),
        ],
        // The conditions of ISO 16063-11 each point is checked against (fractions); a point
        // outside them is flagged and left out of the certificate's results.
        report: #{ kind: "calibration", trials: 1000,
                   conditions: #{ max_distortion: 0.02, max_transverse: 0.10, max_noise: 0.05 } },
        figures: [
            #{ kind: "metric", title: "Table 3: sensitivity magnitude against frequency",
               x: "motion.frequency_hz", y: "corrected_sensitivity_v_per_m_s2", panel: "motion.axis", log_x: true,
               error: "sensitivity_expanded_uncertainty_v_per_m_s2",
               reference: "true_sensitivity_v_per_m_s2", paper: "table3_sensitivity" },
            // The calibration's own error: what the laboratory reports against what the simulation
            // configured, with its expanded uncertainty, in ppm.
            #{ kind: "metric", title: "Sensitivity's deviation from the configured sensor",
               x: "motion.frequency_hz", y: "sensitivity_deviation_relative", panel: "motion.axis",
               log_x: true, error: "sensitivity_expanded_uncertainty_relative" },
            // The matrix's cross terms: each channel's response to the excited axis over that
            // axis's own (the sensor's cross-axis sensitivity, and the platform's transverse motion).
            #{ kind: "metric", title: "3x3 matrix: cross-axis sensitivity |S_cj| / |S_jj| per excited axis j",
               x: "motion.frequency_hz", y: "cross_axis_<c>_ratio", panel: "motion.axis",
               log_x: true, error: "cross_axis_<c>_expanded_uncertainty_ratio",
               reference: "true_cross_axis_<c>_ratio" },
            #{ kind: "metric", title: "Table 3: sensitivity phase against frequency",
               x: "motion.frequency_hz", y: "corrected_phase_rad", panel: "motion.axis", log_x: true,
               error: "sensitivity_phase_expanded_uncertainty_rad", reference: "true_phase_rad" },
        ],
    }
}
