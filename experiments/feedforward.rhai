// The paper's Table 2 and Fig. 7 on the paper's machine: slider following error without and with
// inverse-dynamics torque feedforward, z = A cos(pi t) at four amplitudes.
//
// The prototype is the rig zhai2024 (assets/rigs/zhai2024.toml): the machine as built, under the
// Turbo PMAC servo of scripts/pmac.rhai with its reference a SPLINE1 move of 50 ms segments, at the
// PMAC's default servo clock (0.442 ms; the paper says "about 0.4 ms"). For contrast, the ideal rig
// (the drawing, exactly) under the stiff 40 Hz PID of scripts/pid.rhai, with the paper-mode and the
// full-rate feedforward: what the same feedforward does when nothing but the modelled physics is left.
//
//   sim exp experiments/feedforward.rhai
//   sim exp experiments/feedforward.rhai --set motion.cycles=1 --set sweep.motion.amplitude_mm=[10,60]

fn experiment() {
    // The prototype's servo: Ix30 = 1650 is 10.0 N/mm with a 0.1 um count (the static load of 9.46 N
    // then stands 0.95 mm off), Ix31 = 9700 damps it (0.34 kN s/m), Ix32 = Ix31 - 128 leaves one servo
    // cycle of velocity lag, Ix33 = 0: no integral action (the manual's default).
    let pmac = #{ ix30: 1650.0, ix31: 9700.0, ix32: 9572.0 };
    let pmac_ff = pmac + #{ feedforward: "paper" };
    let ideal = #{ rig: "ideal", trajectory: "exact", servo_period_s: 0.4e-3 };
    #{
        name: "feedforward",
        title: "Table 2 and Fig. 7: the PMAC servo against the PMAC servo with torque feedforward, on the paper's machine",
        hold_s: 1.0,                       // the start pose is held first, for the servo to settle
        rig: "zhai2024",
        trajectory: "spline1",             // the PMAC's SPLINE1 move through the programmed points
        segment_ms: 50.0,
        servo_period_s: 0.442e-3,          // the Turbo PMAC's default servo clock
        motion: #{
            axis: "z",
            amplitude_mm: 10.0,
            frequency_hz: 0.5,             // z = A cos(pi t)
            cycles: 2.0,                   // two periods measured, in steady state:
            discard_cycles: 1.0,           // the first period (the start transient) is left out
        },
        controllers: [
            #{ label: "PMAC", script: "pmac", params: pmac, set: #{ rig: "zhai2024" } },
            #{ label: "PMAC + FF (paper)", script: "pmac", params: pmac_ff, set: #{ rig: "zhai2024" } },
            #{ label: "PID (ideal rig)", script: "pid", set: ideal },
            #{ label: "PID + FF (paper, ideal rig)", script: "feedforward", set: ideal },
            #{ label: "PID + FF (full rate, ideal rig)", script: "feedforward",
               params: #{ mode: "full_rate" }, set: ideal },
        ],
        sweep: #{ "motion.amplitude_mm": [10.0, 20.0, 40.0, 60.0] },
        report: #{
            kind: "paper_table2",
            baseline: "PMAC",
            compare: ["PMAC + FF (paper)"],
            contrast: #{
                baseline: "PID (ideal rig)",
                compare: ["PID + FF (paper, ideal rig)", "PID + FF (full rate, ideal rig)"],
            },
        },
        // Drawn into out/feedforward/figures/ after the run.
        figures: [
            #{ kind: "metric", title: "Table 2: peak following error against amplitude",
               x: "motion.amplitude_mm", y: "peak_error_mean_m", log_y: true, paper: "table2_peak" },
            #{ kind: "metric", title: "Fig. 7: RMS following error of slider 1 against amplitude",
               x: "motion.amplitude_mm", y: "rms_error_1_m", log_y: true, paper: "fig7_rms_slider1" },
            #{ kind: "series", title: "Fig. 7: following error per slider at 60 mm",
               y: "following_error", where: #{ "motion.amplitude_mm": 60.0, "rig": "zhai2024" } },
            #{ kind: "series", title: "Fig. 6: force command and its feedforward part at 60 mm",
               y: "command", where: #{ "motion.amplitude_mm": 60.0, "rig": "zhai2024" } },
        ],
    }
}
