//! What figures plot besides the stored metrics: the paper's numbers (`paper: "table2_peak"`,
//! ...), the same values as the shipped tables computed here from the files independently, and a
//! figure that declares them for another quantity refused with the field; a figure's names parsed
//! and checked against its kind (a time series, a quantity, one per channel); and the ratios of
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

/// An experiment of two amplitudes with the one figure `figure` (a Rhai map) loaded: its
/// refusal's message, or none when it loads.
fn load_with_figure(figure: &str) -> Option<String> {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("sim-paper-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let file = dir.join("e.rhai");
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
    let loaded = Experiment::load(&file, &[]);
    std::fs::remove_dir_all(&dir).expect("clean up");
    loaded.err().map(|e| e.to_string())
}

/// The refusal of the figure `figure`; a figure that loads fails the test.
fn refused(figure: &str) -> String {
    load_with_figure(figure).unwrap_or_else(|| panic!("accepted: {figure}"))
}

#[test]
fn a_figure_that_declares_the_paper_for_another_quantity_is_refused() {
    // The quantity Table 2 is of loads.
    assert_eq!(
        load_with_figure(
            r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "peak_error_mean_m", paper: "table2_peak" }"#
        ),
        None
    );
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_mean_m", paper: "table2_peak" }"#,
    );
    assert!(
        e.contains("figures[0].paper")
            && e.contains("peak_error_mean_m against motion.amplitude_mm"),
        "{e}"
    );
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m", paper: "table_2" }"#,
    );
    assert!(
        e.contains("table2_peak") && e.contains("table3_sensitivity"),
        "{e}"
    );
    let e =
        refused(r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_7_m" }"#);
    assert!(e.contains("rms_error_<i>_m"), "{e}");
    // A cross-axis term is relative to the excited axis, which these points do not sweep.
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "cross_axis_<c>_ratio" }"#,
    );
    assert!(
        e.contains("figures[0].y") && e.contains("must sweep `motion.axis`"),
        "{e}"
    );
    let e = refused(
        r#"#{ kind: "bars", title: "t", x: "motion.amplitude_mm", y: "column_<c>_re_v_per_m_s2" }"#,
    );
    assert!(e.contains("series per channel"), "{e}");
    // `<c>` must give a quantity of every channel: there is no slider x.
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_<c>_m" }"#,
    );
    assert!(
        e.contains("figures[0].y") && e.contains("(rms_error_x_m)"),
        "{e}"
    );
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "cross_axis_w_ratio" }"#,
    );
    assert!(e.contains("cross_axis_<c>_ratio"), "{e}");
    // A kind is one of a list, named with its field.
    let e =
        refused(r#"#{ kind: "metrc", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m" }"#);
    assert!(
        e.contains("figures[0].kind") && e.contains("`metric`, `bars`, `series`"),
        "{e}"
    );
    // A metric of an earlier results schema is named with its new name.
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "harmonic_distortion" }"#,
    );
    assert!(
        e.contains("figures[0].y") && e.contains("`harmonic_distortion_ratio`"),
        "{e}"
    );
}

#[test]
fn a_figure_s_y_error_and_reference_fit_its_kind() {
    // A figure's `y` is a time series or a quantity of each point, as its kind draws.
    let e = refused(r#"#{ kind: "series", title: "t", y: "rms_error_1_m" }"#);
    assert!(
        e.contains("figures[0].y") && e.contains("following_error, command"),
        "{e}"
    );
    let e = refused(r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "command" }"#);
    assert!(
        e.contains("figures[0].y") && e.contains("`command` is a time series"),
        "{e}"
    );
    let e = refused(r#"#{ kind: "series", title: "t", y: "forces" }"#);
    assert!(
        e.contains("figures[0].y") && e.contains("spectrum") && e.contains("found `forces`"),
        "{e}"
    );
    // Error bars and reference lines are a metric figure's, named by their field.
    let e = refused(
        r#"#{ kind: "bars", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m", error: "rms_error_2_m" }"#,
    );
    assert!(
        e.contains("figures[0].error") && e.contains("only a \"metric\" figure"),
        "{e}"
    );
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m", reference: "transverse_ratio_raw" }"#,
    );
    assert!(
        e.contains("figures[0].reference") && e.contains("`raw_transverse_ratio`"),
        "{e}"
    );
    // A reference per channel needs a `y` per channel to be drawn against.
    let e = refused(
        r#"#{ kind: "metric", title: "t", x: "motion.amplitude_mm", y: "rms_error_1_m", reference: "true_column_<c>_re_v_per_m_s2" }"#,
    );
    assert!(
        e.contains("figures[0].reference") && e.contains("needs a `y` per channel"),
        "{e}"
    );
}

#[test]
fn a_figure_s_ratios_of_metrics_are_the_metrics_divided() {
    use sim_lab::experiment::{PointResult, Quantity};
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
    let value = |p: &PointResult, name: &str| name.parse::<Quantity>().expect(name).of(p);
    let dev = value(&p, "sensitivity_deviation_relative").expect("both metrics");
    assert!((dev - 2e-5).abs() < 1e-12, "{dev}");
    let u = value(&p, "sensitivity_expanded_uncertainty_relative").expect("both metrics");
    assert!((u - 2.04e-6 / 0.102_002_04).abs() < 1e-15, "{u}");
    // A point without the metrics (a tracking run) has no such value, rather than a zero.
    let none = PointResult {
        metrics: Default::default(),
        ..p
    };
    assert_eq!(value(&none, "sensitivity_deviation_relative"), None);
}
