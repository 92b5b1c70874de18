// Beyond the paper: every shipped controller across frequencies 0.5-10 Hz, without payload and with
// the rated 5 kg, on z. The amplitude falls with frequency to stay inside the drives' force and the
// platform's acceleration limit (Table 1: 10 m/s^2).

fn at(f, amplitude_mm) {
    #{
        "motion.frequency_hz": f,
        "motion.amplitude_mm": amplitude_mm,
        "motion.cycles": max(2.0, ceiling(1.0 * f)),
        "motion.discard_cycles": max(1.0, ceiling(0.5 * f)),
    }
}

fn experiment() {
    #{
        name: "controllers",
        title: "Controllers against frequency and payload",
        motion: #{ axis: "z", amplitude_mm: 10.0, frequency_hz: 0.5, cycles: 2.0, discard_cycles: 1.0 },
        controllers: [
            #{ label: "PID", script: "pid" },
            #{ label: "PID + FF (paper)", script: "feedforward" },
            #{ label: "PID + FF (full rate)", script: "feedforward", params: #{ mode: "full_rate" } },
            #{ label: "fuzzy SMC", script: "fuzzy_smc" },
            #{ label: "computed torque", script: "computed_torque" },
        ],
        sweep: #{ payload_kg: [0.0, 5.0] },
        points: [ at(0.5, 10.0), at(1.0, 10.0), at(2.0, 5.0), at(5.0, 2.0), at(10.0, 0.5) ],
        figures: [
            #{ kind: "metric", title: "RMS following error of every controller against frequency",
               x: "motion.frequency_hz", y: "rms_error_max_m", panel: "payload_kg", log_x: true },
            #{ kind: "metric", title: "Peak following error of every controller against frequency",
               x: "motion.frequency_hz", y: "peak_error_max_m", panel: "payload_kg", log_x: true },
        ],
    }
}
