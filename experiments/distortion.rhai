// The paper's Fig. 9: harmonic distortion (eq. 30) of the platform's acceleration, from the laser
// interferometer (harmonics 2-5 of the displacement fit, each times (k w)^2), main axis x, y and z:
// at 1 Hz over several amplitudes, and at 1 mm over several frequencies. The paper measured below 2 %,
// falling with frequency and with amplitude.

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
        name: "distortion",
        title: "Fig. 9: harmonic distortion against amplitude (1 Hz) and frequency (1 mm)",
        motion: #{ axis: "x", amplitude_mm: 1.0, frequency_hz: 1.0, cycles: 4.0, discard_cycles: 1.0 },
        controllers: [
            #{ label: "PID", script: "pid" },
            #{ label: "PID + FF (paper)", script: "feedforward" },
        ],
        sweep: #{ "motion.axis": ["x", "y", "z"] },
        points: [
            at(1.0, 5.0), at(1.0, 10.0), at(1.0, 20.0), at(1.0, 40.0),
            at(2.0, 1.0), at(3.15, 1.0), at(5.0, 1.0),
        ],
        figures: [
            #{ kind: "metric", title: "Fig. 9: harmonic distortion against amplitude at 1 Hz",
               x: "motion.amplitude_mm", y: "harmonic_distortion_ratio", panel: "motion.axis",
               where: #{ "motion.frequency_hz": 1.0 } },
            #{ kind: "metric", title: "Fig. 9: harmonic distortion against frequency at 1 mm",
               x: "motion.frequency_hz", y: "harmonic_distortion_ratio", panel: "motion.axis", log_x: true,
               where: #{ "motion.amplitude_mm": 1.0 } },
            // Where the distortion comes from: the harmonics in the interferometer's and the
            // accelerometer's spectra.
            #{ kind: "series", title: "Spectra on z at 1 Hz and 10 mm", y: "spectrum",
               where: #{ "motion.axis": "z", "motion.frequency_hz": 1.0, "motion.amplitude_mm": 10.0 } },
        ],
    }
}
