// An exciting trajectory for `sim identify`'s time-series route: a periodic multisine on all six
// axes about home, base frequency 0.25 Hz (a 4 s period), harmonics 1 to 20 (0.25-5 Hz), each
// harmonic on one axis only, so that over a whole period every axis's motion is orthogonal to the
// others'. Amplitudes fall with frequency (the accelerations of the harmonics stay comparable) and
// keep inside the workspace, the speed, acceleration and force limits with a margin
// (`--dry-run` shows them): sliders sweep 150-190 mm (about five pole pitches of an ironcore motor,
// for the cogging), reverse many times per period (Coulomb), and run up to 0.7 m/s (viscous).
//
// The regressor it gives is well conditioned: on the test machine of
// engine/identify/tests/timeseries.rs (68 parameters, 65 base combinations, the other three
// structural) its condition number with unit-norm columns is 26. A single z sine at 1 Hz leaves
// 17 parameters unidentifiable (the platform's inertias and first moments, the cable stiffnesses,
// the legs): 1.1e12 over the same parameters, 76 over the 48 it can identify. The test checks both.
//
//   sim exp experiments/excitation.rhai --series --set plant=reduced
//   sim identify --from out/excitation/points/p0000/timeseries.csv --rig ideal --simulated --out out/id
//
// (--simulated: the simulator holds the slider loads over each servo period.) On the reduced plant
// the ideal rig comes back exactly (masses 2 kg within 4e-6 kg, no viscous friction within 2e-5
// N s/m); on the rapier plant, 0.08-0.12 N s/m of viscous friction and masses 0.03 % light: what
// rapier's joint solver dissipates, which no rig field holds.
//
// Five periods are measured (20 s) after the 1 s hold; every one is recorded. The ideal rig by
// default (`--set rig=zhai2024` for the paper's machine), the shipped 40 Hz PID, and no
// interferometer or accelerometer: the route needs encoders and currents only.

fn experiment() {
    // Harmonic n of the 0.25 Hz base: frequency_hz = 0.25 n. Phases spread the peaks apart.
    #{
        name: "excitation",
        title: "Exciting trajectory for identification: a 0.25-5 Hz multisine on all six axes",
        rig: "ideal",
        calibration_instruments: false,
        motion: #{
            axis: "x", amplitude_mm: 40.0, frequency_hz: 0.25, phase_deg: 0.0,
            cycles: 5.0,
            extra_sines: [
                #{ axis: "x", amplitude_mm: 8.0, frequency_hz: 1.75, phase_deg: 57.0 },
                #{ axis: "x", amplitude_mm: 3.0, frequency_hz: 3.25, phase_deg: 115.0 },
                #{ axis: "x", amplitude_mm: 1.5, frequency_hz: 4.75, phase_deg: 172.0 },
                #{ axis: "y", amplitude_mm: 40.0, frequency_hz: 0.5, phase_deg: 29.0 },
                #{ axis: "y", amplitude_mm: 6.0, frequency_hz: 2.0, phase_deg: 86.0 },
                #{ axis: "y", amplitude_mm: 2.5, frequency_hz: 3.5, phase_deg: 143.0 },
                #{ axis: "y", amplitude_mm: 1.2, frequency_hz: 5.0, phase_deg: 17.0 },
                #{ axis: "z", amplitude_mm: 30.0, frequency_hz: 0.75, phase_deg: 11.0 },
                #{ axis: "z", amplitude_mm: 4.0, frequency_hz: 2.25, phase_deg: 69.0 },
                #{ axis: "z", amplitude_mm: 1.8, frequency_hz: 3.75, phase_deg: 126.0 },
                #{ axis: "alpha", amplitude_deg: 4.0, frequency_hz: 1.0, phase_deg: 6.0 },
                #{ axis: "alpha", amplitude_deg: 1.2, frequency_hz: 2.5, phase_deg: 63.0 },
                #{ axis: "alpha", amplitude_deg: 0.5, frequency_hz: 4.0, phase_deg: 120.0 },
                #{ axis: "beta", amplitude_deg: 4.0, frequency_hz: 1.25, phase_deg: 23.0 },
                #{ axis: "beta", amplitude_deg: 1.0, frequency_hz: 2.75, phase_deg: 80.0 },
                #{ axis: "beta", amplitude_deg: 0.45, frequency_hz: 4.25, phase_deg: 138.0 },
                #{ axis: "gamma", amplitude_deg: 5.0, frequency_hz: 1.5, phase_deg: 40.0 },
                #{ axis: "gamma", amplitude_deg: 1.4, frequency_hz: 3.0, phase_deg: 97.0 },
                #{ axis: "gamma", amplitude_deg: 0.6, frequency_hz: 4.5, phase_deg: 155.0 },
            ],
        },
        controllers: [
            #{ label: "PID", script: "pid" },
        ],
    }
}
