//! Renders figures offscreen and checks the pixels: the size asked for, not blank, and the plotted
//! line where its data put it. Needs a wgpu adapter; on a machine without a GPU that is Mesa's
//! lavapipe (mesa-vulkan-drivers) or llvmpipe through EGL, which `.ci/run` installs. Without one
//! these tests fail with the renderer's message rather than pass without looking.

use sim_figures::figure::{PALETTE, color};
use sim_figures::{Figure, Image, Offscreen, Panel, Series, Style};

fn offscreen() -> Offscreen {
    match Offscreen::new() {
        Ok(o) => o,
        Err(e) => panic!("{e}"),
    }
}

fn one_line(points: Vec<[f64; 2]>, log_x: bool) -> Figure {
    Figure {
        title: "test figure".into(),
        subtitle: String::new(),
        panels: vec![Panel {
            title: "panel".into(),
            x_label: "x (mm)".into(),
            y_label: "y (µm)".into(),
            log_x,
            log_y: false,
            x_categories: Vec::new(),
            series: vec![Series {
                // No name, so no legend entry: every pixel of the series' colour is the line's.
                name: String::new(),
                points,
                error: Vec::new(),
                style: Style::Line,
                color: 0,
            }],
        }],
        columns: 1,
    }
}

/// Pixels within a small distance of `c` (antialiased edges blend towards white).
fn pixels_of(img: &Image, c: egui::Color32) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for y in 0..img.height {
        for x in 0..img.width {
            let p = img.pixel(x, y);
            let d = (i32::from(p[0]) - i32::from(c.r())).abs()
                + (i32::from(p[1]) - i32::from(c.g())).abs()
                + (i32::from(p[2]) - i32::from(c.b())).abs();
            if d < 40 {
                out.push((f64::from(x), f64::from(y)));
            }
        }
    }
    out
}

/// Least-squares slope and correlation of y on x.
fn fit(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    (sxy / sxx, sxy / (sxx * syy).sqrt())
}

#[test]
fn a_rendered_line_has_the_size_asked_and_rises_where_its_data_rise() {
    let mut off = offscreen();
    let fig = one_line(
        (0..=100)
            .map(|i| [f64::from(i), f64::from(i) * 2.0])
            .collect(),
        false,
    );
    let img = off
        .render(800, 600, 1.0, |ui| sim_figures::figure::show(ui, &fig))
        .expect("rendered");
    if let Some(dir) = std::env::var_os("SIM_FIGURE_TEST_DIR") {
        img.save_png(&std::path::Path::new(&dir).join("rising.png"))
            .expect("saved");
    }
    assert_eq!((img.width, img.height), (800, 600));
    assert_eq!(img.rgba.len(), 800 * 600 * 4);
    let white = img
        .rgba
        .chunks(4)
        .filter(|p| p[0] > 250 && p[1] > 250 && p[2] > 250)
        .count();
    let total = (img.width * img.height) as usize;
    assert!(white < total, "the image is blank");
    assert!(
        white > total / 2,
        "a figure is mostly white background: {white} of {total}"
    );
    let line = pixels_of(&img, color(0));
    assert!(
        line.len() > 300,
        "the line has {} pixels of its colour",
        line.len()
    );
    // Screen y grows downwards: a rising line has a negative slope, and its pixels lie on a
    // straight line (correlation near -1), spread over most of the plot's width.
    let (slope, r) = fit(&line);
    assert!(slope < -0.1, "slope {slope}");
    assert!(r < -0.99, "correlation {r}");
    let (lo, hi) = line.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        (lo.min(p.0), hi.max(p.0))
    });
    assert!(hi - lo > 0.6 * 800.0, "the line spans {lo}..{hi} of 800 px");
    // No other series colour is drawn.
    assert!(pixels_of(&img, PALETTE[1]).len() < 5);
}

#[test]
fn a_falling_line_on_a_log_axis_falls_and_is_straight_in_log_x() {
    let mut off = offscreen();
    // y = -log10(x): a straight falling line on a log x axis.
    let fig = one_line(
        (0..=100)
            .map(|i| {
                let x = 10f64.powf(-1.0 + 2.0 * f64::from(i) / 100.0);
                [x, -x.log10()]
            })
            .collect(),
        true,
    );
    let img = off
        .render(800, 600, 1.0, |ui| sim_figures::figure::show(ui, &fig))
        .expect("rendered");
    let line = pixels_of(&img, color(0));
    assert!(line.len() > 300, "{} pixels", line.len());
    let (slope, r) = fit(&line);
    assert!(
        slope > 0.1,
        "a falling line goes down the screen: slope {slope}"
    );
    assert!(r > 0.99, "straight on the log axis: correlation {r}");
}

#[test]
fn the_same_figure_renders_the_same_pixels_twice() {
    let mut off = offscreen();
    let fig = one_line(
        (0..50)
            .map(|i| [f64::from(i), f64::from(i).sin()])
            .collect(),
        false,
    );
    let a = off
        .render(400, 300, 1.0, |ui| sim_figures::figure::show(ui, &fig))
        .expect("rendered");
    let b = off
        .render(400, 300, 1.0, |ui| sim_figures::figure::show(ui, &fig))
        .expect("rendered");
    assert!(a == b, "two renders of one figure differ");
}

#[test]
fn a_png_is_written_and_reads_back_at_its_size() {
    let mut off = offscreen();
    let fig = one_line(vec![[0.0, 0.0], [1.0, 1.0]], false);
    let dir = std::env::temp_dir().join(format!("sim-figures-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("f.png");
    let img = sim_figures::save_figure(&mut off, &fig, &path).expect("saved");
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&path).expect("open"),
    ));
    let reader = decoder.read_info().expect("a PNG");
    assert_eq!(
        (reader.info().width, reader.info().height),
        (img.width, img.height)
    );
    assert_eq!(sim_figures::png_size(&fig), (img.width, img.height));
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn the_legend_stands_outside_the_data() {
    // A line rising into the top right corner, where a legend inside the plot would sit over it.
    let mut off = offscreen();
    let mut named = one_line(
        (0..=20).map(|i| [f64::from(i), f64::from(i)]).collect(),
        false,
    );
    let unnamed = named.clone();
    named.panels[0].series[0].name = "rising".into();
    let c = PALETTE[0];
    let render = |off: &mut Offscreen, fig: &Figure| {
        off.render(600, 400, 1.0, |ui| sim_figures::figure::show(ui, fig))
            .expect("rendered")
    };
    let bare = pixels_of(&render(&mut off, &unnamed), c);
    let with_legend = pixels_of(&render(&mut off, &named), c);
    let right = |px: &[(f64, f64)]| px.iter().map(|p| p.0).fold(f64::MIN, f64::max);
    // The line still reaches as far right: nothing covers its end.
    assert!(
        (right(&bare) - right(&with_legend)).abs() <= 2.0,
        "the line ends at x = {} without a legend and at x = {} with one",
        right(&bare),
        right(&with_legend)
    );
    // And the legend is there: its swatch, above every pixel of the line.
    let line_top = with_legend
        .iter()
        .filter(|p| p.0 > right(&with_legend) - 20.0)
        .map(|p| p.1)
        .fold(f64::MAX, f64::min);
    let swatch = with_legend.iter().filter(|p| p.1 < line_top - 10.0).count();
    assert!(
        swatch > 10,
        "no legend swatch above the plot ({swatch} pixels)"
    );
}
