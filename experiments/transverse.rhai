// The paper's Fig. 8: transverse vibration ratio (eq. 29) of the platform, main axis x, y and z:
// at 1 Hz over several amplitudes, and at 1 mm over several frequencies. The ratio is of the
// platform's motion: the accelerometer's three channels at the excitation frequency by sine fit,
// decoupled through the sensor's nominal matrix (`transverse_ratio`); `raw_transverse_ratio` in
// results.json keeps the sensor's own cross-axis sensitivity in. The paper measured 0.011-0.014 %.

fn at(f, amplitude_mm) {
    #{
        "motion.frequency_hz": f,
        "motion.amplitude_mm": amplitude_mm,
        "motion.cycles": max(4.0, ceiling(2.0 * f)),
        "motion.discard_cycles": max(1.0, ceiling(1.0 * f)),
    }
}

fn experiment() {
    #{
        name: "transverse",
        title: "Fig. 8: transverse vibration ratio against amplitude (1 Hz) and frequency (1 mm)",
        motion: #{ axis: "x", amplitude_mm: 1.0, frequency_hz: 1.0, cycles: 4.0, discard_cycles: 1.0 },
        controllers: [
            #{ label: "PID + FF (full rate)", script: "feedforward", params: #{ mode: "full_rate" } },
        ],
        sweep: #{ "motion.axis": ["x", "y", "z"] },
        points: [
            at(1.0, 5.0), at(1.0, 10.0), at(1.0, 20.0), at(1.0, 40.0),
            at(2.0, 1.0), at(3.15, 1.0), at(5.0, 1.0),
        ],
        figures: [
            #{ kind: "metric", title: "Fig. 8: transverse vibration ratio against amplitude at 1 Hz",
               x: "motion.amplitude_mm", y: "transverse_ratio", panel: "motion.axis",
               where: #{ "motion.frequency_hz": 1.0 } },
            #{ kind: "metric", title: "Fig. 8: transverse vibration ratio against frequency at 1 mm",
               x: "motion.frequency_hz", y: "transverse_ratio", panel: "motion.axis", log_x: true,
               where: #{ "motion.amplitude_mm": 1.0 } },
        ],
    }
}
