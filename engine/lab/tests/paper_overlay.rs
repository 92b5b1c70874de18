//! What figures plot besides the stored metrics: the paper's numbers (`paper: "table2_peak"`,
//! ...), the same values as the shipped tables computed here from the files independently, and a
//! figure that declares them for another quantity refused with the field; and the ratios of
//! metrics (a calibration's deviation and relative uncertainty).

use sim_lab::experiment::{Experiment, PaperData, paper_series};

fn rows(file: &str) -> Vec<Vec<f64>> {
    let path = format!(
        "{}/../../experiments/data/{file}",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(path)
        .expect("the paper's data")
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse().expect("number"))
                .collect()
        })
        .collect()
}

#[test]
fn the_overlays_are_the_paper_s_tables_in_si() {
    // Table 2: columns slider, amplitude_mm, without, with (mm); the overlay is the mean of the
    // sliders at each amplitude, in m.
    let t2 = rows("paper_table2_peak_error.csv");
    let s = paper_series(PaperData::Table2Peak);
    assert_eq!(s.len(), 2);
    for (k, col) in [(0, 2), (1, 3)] {
        for p in &s[k].points {
            let v: Vec<f64> = t2.iter().filter(|r| r[1] == p[0]).map(|r| r[col]).collect();
            assert_eq!(v.len(), 6, "six sliders at {} mm", p[0]);
            let mean_m = v.iter().sum::<f64>() / 6.0 * 1e-3;
            assert!((p[1] - mean_m).abs() < 1e-15, "{} against {mean_m}", p[1]);
        }
        assert_eq!(s[k].points.len(), 4, "10, 20, 40 and 60 mm");
    }
    assert!(s[0].name.contains("without") && s[1].name.contains("with feedforward"));
    // Fig. 7: slider 1's RMS (mm).
    let f7 = rows("paper_rms_error_slider1.csv");
    let s = paper_series(PaperData::Fig7RmsSlider1);
    for (r, p) in f7.iter().zip(&s[0].points) {
        assert_eq!(*p, [r[0], r[1] * 1e-3]);
    }
    for (r, p) in f7.iter().zip(&s[1].points) {
        assert_eq!(*p, [r[0], r[2] * 1e-3]);
    }
    // Table 3: mV/(m/s^2) per axis, one series per axis panel.
    let t3 = rows("paper_table3_calibration.csv");
    let s = paper_series(PaperData::Table3Sensitivity);
    for (c, axis) in ["x", "y", "z"].iter().enumerate() {
        let series = s
            .iter()
            .find(|x| x.panel.as_deref() == Some(*axis))
            .expect("a series per axis");
        assert_eq!(series.points.len(), t3.len());
        for (r, p) in t3.iter().zip(&series.points) {
            assert_eq!(*p, [r[0], r[2 + c] * 1e-3]);
        }
    }
}

#[test]
fn a_figure_that_declares_the_paper_for_another_quantity_is_refused() {
    let dir = std::env::temp_dir().join(format!("sim-paper-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let file = dir.join("e.rhai");
    let refused = |what: &str| match Experiment::load(&file, &[]) {
        Ok(_) => panic!("{what}: accepted"),
        Err(e) => e.to_string(),
    };
    let write = |figure: &str| {
        std::fs::write(
            &file,
            format!(
                r#"fn experiment() {{ #{{ name: "e",
                    motion: #{{ axis: "z", amplitude_mm: 10.0, frequency_hz: 0.5, cycles: 1.0 }},
                    controllers: [ #{{ label: "PID", script: "native:pid" }} ],
                    sweep: #{{ "motion.amplitude_mm": [10.0, 20.0] }},
                    figures: [ {figure} ] }} }}"#
            ),
        )
        .expect("write");
    };
    write(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "peak_error_mean_m", paper: "table2_peak" }"#,
    );
    Experiment::load(&file, &[]).expect("the quantity Table 2 is of");
    write(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_mean_m", paper: "table2_peak" }"#,
    );
    let e = refused("RMS is not Table 2");
    assert!(
        e.contains("figures[0].paper")
            && e.contains("peak_error_mean_m against motion.amplitude_mm"),
        "{e}"
    );
    write(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m", paper: "table_2" }"#,
    );
    let e = refused("no such data");
    assert!(
        e.contains("table2_peak") && e.contains("table3_sensitivity"),
        "{e}"
    );
    write(r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_7_m" }"#);
    let e = refused("slider 7");
    assert!(e.contains("rms_error_<i>_m"), "{e}");
    // A cross-axis term is relative to the excited axis, which these points do not sweep.
    write(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "cross_axis_<c>_ratio" }"#,
    );
    let e = refused("no motion.axis");
    assert!(
        e.contains("figures[0].y") && e.contains("must sweep `motion.axis`"),
        "{e}"
    );
    write(r#"#{ kind: "bars", title: "t", x: "motion.amplitude_mm", y: "rms_error_<c>_m" }"#);
    let e = refused("bars per channel");
    assert!(e.contains("series per channel"), "{e}");
    write(r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "cross_axis_w_ratio" }"#);
    let e = refused("channel w");
    assert!(e.contains("cross_axis_<c>_ratio"), "{e}");
    // A kind is one of a list, named with its field.
    write(r#"#{ kind: "metrc", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m" }"#);
    let e = refused("kind");
    assert!(
        e.contains("figures[0].kind") && e.contains("`metric`, `bars`, `series`"),
        "{e}"
    );
    // A metric of an earlier results schema is named with its new name.
    write(r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "harmonic_distortion" }"#);
    let e = refused("renamed");
    assert!(
        e.contains("figures[0].y") && e.contains("`harmonic_distortion_ratio`"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn a_figure_s_ratios_of_metrics_are_the_metrics_divided() {
    use sim_lab::experiment::{PointResult, is_figure_quantity, point_value};
    let metrics = [
        ("corrected_sensitivity_v_per_m_s2", 0.102_002_04),
        ("true_sensitivity_v_per_m_s2", 0.102),
        ("sensitivity_expanded_uncertainty_v_per_m_s2", 2.04e-6),
    ]
    .map(|(k, v)| (k.to_string(), v))
    .into();
    let p = PointResult {
        index: 0,
        values: Default::default(),
        status: sim_lab::RunStatus::Completed,
        error: None,
        window_s: [0.0, 1.0],
        sliders: Vec::new(),
        metrics,
    };
    let dev = point_value(&p, "sensitivity_deviation_relative").expect("both metrics");
    assert!((dev - 2e-5).abs() < 1e-12, "{dev}");
    let u = point_value(&p, "sensitivity_expanded_uncertainty_relative").expect("both metrics");
    assert!((u - 2.04e-6 / 0.102_002_04).abs() < 1e-15, "{u}");
    assert!(is_figure_quantity("sensitivity_deviation_relative"));
    // A point without the metrics (a tracking run) has no such value, rather than a zero.
    let none = PointResult {
        metrics: Default::default(),
        ..p
    };
    assert_eq!(point_value(&none, "sensitivity_deviation_relative"), None);
}
