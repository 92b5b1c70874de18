// What each imperfection of the paper's machine contributes to its following error, with and
// without the torque feedforward: the rig zhai2024 with each of its imperfections switched off in
// turn, and each alone on the drawing, under the PMAC servo of experiments/feedforward.rhai at
// z = 60 mm cos(pi t). On the reduced plant, which carries every imperfection as rapier does
// (engine/lab/tests/as_built.rs holds the two together).
//
//   sim exp experiments/ablation.rhai

fn variants() {
    // The imperfections zhai2024 has (assets/rigs/zhai2024.toml; friction, command chain and encoder
    // are as drawn there).
    let kinds = ["moving_mass", "force_constant", "feedforward_path", "cogging", "cable", "geometry"];
    let points = [#{ rig_off: [] }, #{ rig_only: [] }];
    for k in kinds {
        points.push(#{ rig_off: [k] });
    }
    for k in kinds {
        points.push(#{ rig_only: [k] });
    }
    points
}

fn experiment() {
    let pmac = #{ ix30: 1650.0, ix31: 9700.0, ix32: 9572.0 };
    #{
        name: "ablation",
        title: "Each imperfection of the paper's machine switched off in turn, and alone on the drawing",
        hold_s: 1.0,
        plant: "reduced",
        rig: "zhai2024",
        trajectory: "spline1",
        servo_period_s: 0.442e-3,
        motion: #{ axis: "z", amplitude_mm: 60.0, frequency_hz: 0.5, cycles: 2.0, discard_cycles: 1.0 },
        controllers: [
            #{ label: "PMAC", script: "native:pmac", params: pmac },
            #{ label: "PMAC + FF (paper)", script: "native:pmac", params: pmac + #{ feedforward: "paper" } },
        ],
        points: variants(),
        report: #{ kind: "ablation" },
        figures: [
            #{ kind: "bars", title: "Imperfections switched off in turn: mean RMS following error",
               x: "rig_off", y: "rms_error_mean_m", where: #{} },
            #{ kind: "bars", title: "Imperfections alone on the drawing: mean RMS following error",
               x: "rig_only", y: "rms_error_mean_m" },
        ],
    }
}
