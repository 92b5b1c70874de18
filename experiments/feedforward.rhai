// The paper's Table 2 and Fig. 7: slider following error without and with inverse-dynamics torque
// feedforward, z = A cos(pi t) at four amplitudes. A third column runs the feedforward at the full
// servo rate, which the paper's PMAC could not.
//
//   sim exp experiments/feedforward.rhai
//   sim exp experiments/feedforward.rhai --set motion.cycles=1 --set sweep.motion.amplitude_mm=[10,60]

fn experiment() {
    #{
        name: "feedforward",
        title: "Table 2 and Fig. 7: PID against PID with torque feedforward",
        hold_s: 1.0,                       // the start pose is held first, for the servo to settle
        motion: #{
            axis: "z",
            amplitude_mm: 10.0,
            frequency_hz: 0.5,             // z = A cos(pi t)
            cycles: 2.0,                   // two periods measured, in steady state:
            discard_cycles: 1.0,           // the first period (the start transient) is left out
        },
        controllers: [
            #{ label: "PID", script: "pid" },
            #{ label: "PID + FF (paper)", script: "feedforward" },
            #{ label: "PID + FF (full rate)", script: "feedforward", params: #{ mode: "full_rate" } },
        ],
        sweep: #{ "motion.amplitude_mm": [10.0, 20.0, 40.0, 60.0] },
        report: #{
            kind: "paper_table2",
            baseline: "PID",
            compare: ["PID + FF (paper)", "PID + FF (full rate)"],
        },
        // Drawn into out/feedforward/figures/ after the run.
        figures: [
            #{ kind: "metric", title: "Table 2: peak following error against amplitude",
               x: "motion.amplitude_mm", y: "peak_error_max_m" },
            #{ kind: "metric", title: "Table 2: RMS following error against amplitude",
               x: "motion.amplitude_mm", y: "rms_error_max_m" },
            #{ kind: "series", title: "Fig. 7: following error per slider at 60 mm",
               y: "following_error", where: #{ "motion.amplitude_mm": 60.0 } },
            #{ kind: "series", title: "Fig. 6: force command and its feedforward part at 60 mm",
               y: "command", where: #{ "motion.amplitude_mm": 60.0 } },
        ],
    }
}
