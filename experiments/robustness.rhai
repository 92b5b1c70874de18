// Beyond the paper: torque feedforward when the controller's model is wrong. Every mass of the
// model (plate, payload, legs, sliders) off by -20 % to +20 %, both feedforward modes, z = 40 mm
// cos(pi t). PID alone is the reference the feedforward must still beat.

fn experiment() {
    #{
        name: "robustness",
        title: "Feedforward with model masses wrong by -20 % to +20 %",
        motion: #{ axis: "z", amplitude_mm: 40.0, frequency_hz: 0.5, cycles: 2.0, discard_cycles: 1.0 },
        controllers: [
            #{ label: "PID", script: "pid" },
            #{ label: "PID + FF (paper)", script: "feedforward" },
            #{ label: "PID + FF (full rate)", script: "feedforward", params: #{ mode: "full_rate" } },
        ],
        // Only the feedforward controllers declare model_mass_error; PID runs once per value,
        // unchanged, as the reference at each row.
        sweep: #{ "params.model_mass_error": [-0.2, -0.1, 0.0, 0.1, 0.2] },
        figures: [
            #{ kind: "metric", title: "RMS following error against the model's mass error",
               x: "params.model_mass_error", y: "rms_error_max_m" },
        ],
    }
}
