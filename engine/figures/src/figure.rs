//! A figure as data (panels of named series, units in the labels) and its drawing with egui_plot:
//! the same code draws it in the viewer's window and offscreen into a PNG.

use egui::{Color32, Ui, Vec2};
use egui_plot::{
    AxisHints, Bar, BarChart, GridInput, GridMark, Line, LineStyle, MarkerShape, Plot, PlotPoints,
    PlotUi, Points,
};

/// One figure: a title over a grid of panels.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The heading drawn over the figure.
    pub title: String,
    /// A second line under the title (what was run, the units' conventions).
    pub subtitle: String,
    /// The panels, row by row, [`Figure::columns`] to a row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

/// One plot: axes with labels (units spelled out) and its series.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The line drawn above the plot.
    pub title: String,
    /// The x axis's label, with its unit.
    pub x_label: String,
    /// The y axis's label, with its unit; panels with the same y label (and axis kind) share one
    /// y range.
    pub y_label: String,
    /// x on a logarithmic axis (the data stay in their unit; the axis shows decades).
    pub log_x: bool,
    /// y on a logarithmic axis: errors and distortions that span decades.
    pub log_y: bool,
    /// Names of the x positions 0, 1, 2, ... when x is a category (bars), else empty.
    pub x_categories: Vec<String>,
    /// The series drawn in the panel, in drawing order.
    pub series: Vec<Series>,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line through the points.
    Line,
    /// Markers joined by a line: measured points.
    LineMarkers,
    /// A dashed line: a reference (the configured sensor).
    Dashed,
    /// Open markers without a line: published numbers (the paper's) beside simulated ones.
    Markers,
    /// Bars at category positions, the series of one category side by side.
    Bars,
    /// Bars in the slot of the bar series before it, in their own colour: two series that never
    /// share a category (fitted cells and cells held out) without an empty slot beside each bar.
    BarsSharedSlot,
}

/// A named series of (x, y) points, optionally with error bars (half-widths in y's unit).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The name in the legend; an empty name leaves the series out of it.
    pub name: String,
    /// The (x, y) points in the axes' units; x is the category's index when the panel has
    /// categories.
    pub points: Vec<[f64; 2]>,
    /// Empty, or one half-width per point.
    pub error: Vec<f64>,
    /// How the series is drawn.
    pub style: Style,
    /// Index into the palette; series of the same thing share a colour across panels.
    pub color: usize,
}

/// A palette that stays apart in colour and in grey (Okabe-Ito, colour-blind safe).
pub const PALETTE: [Color32; 8] = [
    Color32::from_rgb(0, 114, 178),
    Color32::from_rgb(213, 94, 0),
    Color32::from_rgb(0, 158, 115),
    Color32::from_rgb(204, 121, 167),
    Color32::from_rgb(230, 159, 0),
    Color32::from_rgb(86, 180, 233),
    Color32::from_rgb(100, 100, 100),
    Color32::from_rgb(240, 228, 66),
];

/// The colour of palette entry `i` (cycling).
pub fn color(i: usize) -> Color32 {
    PALETTE[i % PALETTE.len()]
}

impl Figure {
    /// Rows of panels.
    pub fn rows(&self) -> usize {
        self.panels.len().div_ceil(self.columns.max(1))
    }

    /// The figure's data, one row per plotted point in the axes' units (as drawn, before a log
    /// axis takes the logarithm): `panel, series, x_label, y_label, x, y, y_error` (`y_error`
    /// empty without error bars), so that a reader can redraw the figure from it.
    pub fn csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let header = ["panel", "series", "x_label", "y_label", "x", "y", "y_error"];
        let mut rows: Vec<Vec<String>> = vec![header.iter().map(|h| h.to_string()).collect()];
        for p in &self.panels {
            for s in &p.series {
                for (i, pt) in s.points.iter().enumerate() {
                    let x = match p.x_categories.get(pt[0] as usize) {
                        Some(c) => c.clone(),
                        _ => format!("{:?}", pt[0]),
                    };
                    rows.push(vec![
                        p.title.clone(),
                        s.name.clone(),
                        p.x_label.clone(),
                        p.y_label.clone(),
                        x,
                        format!("{:?}", pt[1]),
                        s.error.get(i).map(|e| format!("{e:?}")).unwrap_or_default(),
                    ]);
                }
            }
        }
        for r in rows {
            // Into memory, every row of the header's length: cannot fail.
            w.write_record(&r).expect("a row of seven fields");
        }
        String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8 fields")
    }

    /// Whether any panel has a point to draw.
    pub fn has_data(&self) -> bool {
        self.panels
            .iter()
            .any(|p| p.series.iter().any(|s| !s.points.is_empty()))
    }
}

/// A log axis spanning fewer decades than this labels every mark (1 to 9 times a power of
/// ten), not only 1, 2 and 5: over 2-5 Hz those would be two labels.
const NARROW_LOG_DECADES: f64 = 1.0;

/// Marks of a log10 axis: every 1..9 times a power of ten inside the range (the data are already
/// log10 of the value); the step sizes rank them decade > 2 and 5 > the rest.
fn log_marks(input: &GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let mut marks = Vec::new();
    if !(lo.is_finite() && hi.is_finite()) || hi - lo > 300.0 {
        return marks;
    }
    if hi - lo > 6.0 {
        // Over more than six decades, every k-th decade only, at most six of them: closer
        // decade marks leave their labels no room (egui_plot then draws none).
        let k = ((hi - lo) / 6.0).ceil() as i32;
        let mut d = (lo / f64::from(k)).ceil() as i32 * k;
        while f64::from(d) <= hi {
            marks.push(GridMark {
                value: f64::from(d),
                step_size: f64::from(k),
            });
            d += k;
        }
        return marks;
    }
    // Within a decade or little more (2 to 5 Hz) every mark has room for its label.
    let narrow = hi - lo < NARROW_LOG_DECADES;
    let mut decade = lo.floor() as i32 - 1;
    while f64::from(decade) <= hi {
        for k in 1..10 {
            let v = f64::from(decade) + f64::from(k).log10();
            if v >= lo && v <= hi {
                // The decade is the thickest mark; 2 and 5 carry labels where a decade is wide
                // enough (egui_plot labels a mark by its step's width); the rest are grid lines.
                marks.push(GridMark {
                    value: v,
                    step_size: match k {
                        1 => 1.0,
                        2 | 5 => 0.3,
                        _ if narrow => 0.3,
                        _ => 0.1,
                    },
                });
            }
        }
        decade += 1;
    }
    marks
}

/// The 1-2-5 step nearest to `raw` (on a log scale).
fn nice_step(raw: f64) -> f64 {
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .min_by(|a, b| (a / raw).ln().abs().total_cmp(&(b / raw).ln().abs()))
        .unwrap_or(p)
}

/// The smallest 1-2-5 step at or above `min`.
fn step_at_least(min: f64) -> f64 {
    let p = 10f64.powf(min.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .find(|s| *s >= min * (1.0 - 1e-9))
        .unwrap_or(10.0 * p)
}

/// Labelled steps are at least this far apart (points): wider than `AXIS_LABEL_SPACING`'s top,
/// so that egui_plot draws every one at full strength.
const MAJOR_STEP_POINTS: f64 = 40.0;

/// egui_plot's default grid spacing minimum (points): `GridInput::base_step_size` is this many
/// points in plot units.
const GRID_SPACING_MIN_POINTS: f64 = 8.0;

/// Marks of a linear axis: about `n` labelled 1-2-5 steps over the range, never closer than
/// `MAJOR_STEP_POINTS` on the screen, with five minor marks to each (egui_plot labels a mark only
/// where its step leaves room for the text, and hides every label of a step below its spacing:
/// a short panel would otherwise have no labels at all).
fn linear_marks(input: &GridInput, n: f64) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Vec::new();
    }
    let mut major = nice_step((hi - lo) / n);
    let per_point = input.base_step_size.abs() / GRID_SPACING_MIN_POINTS;
    if per_point.is_finite() && per_point > 0.0 {
        major = major.max(step_at_least(per_point * MAJOR_STEP_POINTS));
    }
    let minor = major / 5.0;
    let first = (lo / minor).ceil() as i64;
    let last = (hi / minor).floor() as i64;
    if last - first > 2000 {
        return Vec::new();
    }
    (first..=last)
        .map(|i| GridMark {
            // Multiples computed from the index, so a mark at zero is exactly zero.
            value: i as f64 * minor,
            step_size: if i % 5 == 0 { major } else { minor },
        })
        .collect()
}

/// A number as an axis shows it: few digits, no trailing zeros; powers of ten outside 1e-3 to
/// 1e5 (`1.5e-5`, `2e-4`).
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    tick_label_as(v, a != 0.0 && !(1e-3..1e5).contains(&a))
}

/// `v` in powers of ten (`8e-4`) or plainly (`0.0014`): one axis shows all its labels one way,
/// chosen from its range ([`axis_in_powers`]), never a mix.
fn tick_label_as(v: f64, powers: bool) -> String {
    if v == 0.0 {
        "0".into()
    } else if powers {
        let s = format!("{v:.1e}");
        // 2.0e-4 -> 2e-4
        s.replacen(".0e", "e", 1)
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// Whether an axis spanning `lo..hi` (values) labels in powers of ten: when its largest
/// magnitude is 1e5 or more, or below 1e-3, or it reaches below 1e-3 on a logarithmic axis.
fn axis_in_powers(lo: f64, hi: f64, log: bool) -> bool {
    let big = lo.abs().max(hi.abs());
    let small = lo.abs().min(hi.abs());
    big >= 1e5 || (big > 0.0 && big < 1e-3) || (log && small > 0.0 && small < 1e-3)
}

/// One entry of a figure's legend: a series' name with how it is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    /// The series' name.
    pub name: String,
    /// The series' palette index ([`color`]).
    pub color: usize,
    /// How the series is drawn, which its swatch shows.
    pub style: Style,
}

impl Figure {
    /// The legend: each named series once (the same name in several panels is one thing), by
    /// colour (a measured line beside its reference of the same colour), then in the order they
    /// first appear.
    pub fn legend(&self) -> Vec<LegendEntry> {
        let mut out: Vec<LegendEntry> = Vec::new();
        for s in self.panels.iter().flat_map(|p| &p.series) {
            if !s.name.is_empty() && !out.iter().any(|e| e.name == s.name) {
                out.push(LegendEntry {
                    name: s.name.clone(),
                    color: s.color,
                    style: s.style,
                });
            }
        }
        out.sort_by_key(|e| e.color);
        out
    }

    /// The y range every panel shows when the panels plot one quantity (the same y label and
    /// axis kind): the panels of a figure compare at a glance only on one scale. None when
    /// there is one panel, or the panels differ.
    fn shared_y(&self) -> Option<(f64, f64)> {
        let first = self.panels.first()?;
        if self.panels.len() < 2
            || self
                .panels
                .iter()
                .any(|p| p.y_label != first.y_label || p.log_y != first.log_y)
        {
            return None;
        }
        let log_y = first.log_y;
        let values = self
            .panels
            .iter()
            .flat_map(|p| &p.series)
            .flat_map(|s| {
                s.points.iter().enumerate().flat_map(move |(i, p)| {
                    let e = s.error.get(i).copied().filter(|e| e.is_finite() && !log_y);
                    let e = e.unwrap_or(0.0).abs();
                    [p[1] - e, p[1] + e]
                })
            })
            .filter(|v| v.is_finite() && (!log_y || *v > 0.0))
            .map(|v| if log_y { v.log10() } else { v });
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        (lo <= hi).then_some((lo, hi))
    }
}

/// The marker of palette entry `i`: a shape of its own as well as a colour, so that two series
/// that coincide stay apart (and apart in grey).
fn marker(i: usize) -> MarkerShape {
    const SHAPES: [MarkerShape; 8] = [
        MarkerShape::Circle,
        MarkerShape::Square,
        MarkerShape::Diamond,
        MarkerShape::Up,
        MarkerShape::Down,
        MarkerShape::Cross,
        MarkerShape::Plus,
        MarkerShape::Asterisk,
    ];
    SHAPES[i % SHAPES.len()]
}

/// Paints `shape` of radius `r` at `c`, as egui_plot draws its markers.
fn paint_marker(painter: &egui::Painter, c: egui::Pos2, r: f32, shape: MarkerShape, col: Color32) {
    let p = |dx: f32, dy: f32| egui::pos2(c.x + dx * r, c.y + dy * r);
    let filled = |pts: Vec<egui::Pos2>| {
        painter.add(egui::Shape::convex_polygon(pts, col, egui::Stroke::NONE));
    };
    let stroke = egui::Stroke::new(1.5, col);
    match shape {
        MarkerShape::Circle => {
            painter.circle_filled(c, r, col);
        }
        MarkerShape::Square => filled(vec![p(-0.8, -0.8), p(0.8, -0.8), p(0.8, 0.8), p(-0.8, 0.8)]),
        MarkerShape::Diamond => filled(vec![p(0.0, -1.0), p(1.0, 0.0), p(0.0, 1.0), p(-1.0, 0.0)]),
        MarkerShape::Up => filled(vec![p(0.0, -1.0), p(0.9, 0.7), p(-0.9, 0.7)]),
        MarkerShape::Down => filled(vec![p(-0.9, -0.7), p(0.9, -0.7), p(0.0, 1.0)]),
        MarkerShape::Plus => {
            painter.line_segment([p(-1.0, 0.0), p(1.0, 0.0)], stroke);
            painter.line_segment([p(0.0, -1.0), p(0.0, 1.0)], stroke);
        }
        _ => {
            painter.line_segment([p(-0.8, -0.8), p(0.8, 0.8)], stroke);
            painter.line_segment([p(-0.8, 0.8), p(0.8, -0.8)], stroke);
            if shape == MarkerShape::Asterisk {
                painter.line_segment([p(0.0, -1.0), p(0.0, 1.0)], stroke);
            }
        }
    }
}

/// The open marker of the `k`-th published series of a panel (they share the paper's grey).
fn open_marker(k: usize) -> MarkerShape {
    [
        MarkerShape::Circle,
        MarkerShape::Square,
        MarkerShape::Diamond,
        MarkerShape::Up,
    ][k % 4]
}

/// Draws the legend as one row under the title, outside every plot, so that no entry covers data.
fn show_legend(ui: &mut Ui, entries: &[LegendEntry]) {
    if entries.is_empty() {
        return;
    }
    let swatch = Vec2::new(26.0, 12.0);
    let gap = ui.spacing().item_spacing.x;
    let font = egui::TextStyle::Body.resolve(ui.style());
    let text_color = ui.visuals().text_color();
    let widths: Vec<f32> = entries
        .iter()
        .map(|e| {
            let galley =
                ui.fonts_mut(|f| f.layout_no_wrap(e.name.clone(), font.clone(), text_color));
            swatch.x + gap + galley.size().x + 3.0 * gap
        })
        .collect();
    // Rows that fit the width (with a margin clear of the axis labels), each centred.
    let avail = ui.available_width();
    let room = avail * 0.9;
    let mut rows: Vec<(usize, usize, f32)> = Vec::new();
    for (i, w) in widths.iter().enumerate() {
        match rows.last_mut() {
            Some((_, end, width)) if *width + w <= room => {
                *end = i + 1;
                *width += w;
            }
            _ => rows.push((i, i + 1, *w)),
        }
    }
    let mut published = 0;
    for (start, end, width) in rows {
        ui.horizontal(|ui| {
            ui.add_space(((avail - width) / 2.0).max(0.0));
            for e in &entries[start..end] {
                let (rect, _) = ui.allocate_exact_size(swatch, egui::Sense::hover());
                let painter = ui.painter_at(rect);
                let col = color(e.color);
                let mid = rect.center();
                let stroke = egui::Stroke::new(2.0, col);
                match e.style {
                    Style::Bars | Style::BarsSharedSlot => {
                        painter.rect_filled(rect.shrink2(Vec2::new(4.0, 1.0)), 1.0, col);
                    }
                    Style::Dashed => {
                        let n = 3;
                        let seg = rect.width() / (2 * n - 1) as f32;
                        for k in 0..n {
                            let x0 = rect.left() + 2.0 * k as f32 * seg;
                            painter.line_segment(
                                [egui::pos2(x0, mid.y), egui::pos2(x0 + seg, mid.y)],
                                stroke,
                            );
                        }
                    }
                    Style::Line | Style::LineMarkers => {
                        painter.line_segment(
                            [
                                egui::pos2(rect.left(), mid.y),
                                egui::pos2(rect.right(), mid.y),
                            ],
                            stroke,
                        );
                        if e.style == Style::LineMarkers {
                            paint_marker(&painter, mid, 4.0, marker(e.color), col);
                        }
                    }
                    Style::Markers => {
                        let shape = open_marker(published);
                        published += 1;
                        paint_marker(&painter, mid, 5.5, shape, col);
                        paint_marker(&painter, mid, 3.5, shape, ui.visuals().extreme_bg_color);
                    }
                }
                ui.label(&e.name);
                ui.add_space(2.0 * gap);
            }
        });
    }
}

/// Draws `fig` into the space `ui` has (the title, the legend, then the panels in a grid).
pub fn show(ui: &mut Ui, fig: &Figure) {
    ui.vertical_centered(|ui| {
        ui.heading(&fig.title);
        if !fig.subtitle.is_empty() {
            ui.label(&fig.subtitle);
        }
    });
    show_legend(ui, &fig.legend());
    let shared_y = fig.shared_y();
    let columns = fig.columns.max(1);
    let rows = fig.rows().max(1);
    let spacing = ui.spacing().item_spacing;
    let avail = ui.available_size();
    // Each panel: its title line above the plot.
    let title_h = ui.text_style_height(&egui::TextStyle::Body) + spacing.y;
    let w = ((avail.x - spacing.x * (columns as f32 - 1.0)) / columns as f32).max(80.0);
    let h = ((avail.y - spacing.y * (rows as f32 - 1.0)) / rows as f32 - title_h).max(60.0);
    for (r, row) in fig.panels.chunks(columns).enumerate() {
        ui.horizontal(|ui| {
            for (c, panel) in row.iter().enumerate() {
                ui.allocate_ui(Vec2::new(w, h + title_h), |ui| {
                    ui.vertical(|ui| {
                        ui.vertical_centered(|ui| ui.strong(&panel.title));
                        show_panel(ui, panel, (&fig.title, r * columns + c), w, h, shared_y);
                    });
                });
            }
        });
    }
}

/// A log10 axis's label at mark `m` on an axis over `range` (log10 units): only 1, 2 and 5 of
/// each decade, all in one format.
fn log_label(m: GridMark, range: &std::ops::RangeInclusive<f64>) -> String {
    let v = 10f64.powf(m.value);
    let lead = v / 10f64.powf(m.value.floor());
    let powers = axis_in_powers(10f64.powf(*range.start()), 10f64.powf(*range.end()), true);
    let narrow = range.end() - range.start() < NARROW_LOG_DECADES;
    let labelled: &[f64] = if narrow {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    if labelled.iter().any(|k| (lead - k).abs() < 1e-6) {
        tick_label_as(v, powers)
    } else {
        String::new()
    }
}

/// A linear axis's label at mark `m` on an axis over `range`, all in one format.
fn linear_label(m: GridMark, range: &std::ops::RangeInclusive<f64>) -> String {
    tick_label_as(m.value, axis_in_powers(*range.start(), *range.end(), false))
}

/// Labels wherever a labelled step is at least this far apart (points); fainter down to the lower
/// end, none below it.
const AXIS_LABEL_SPACING: std::ops::RangeInclusive<f32> = 28.0..=36.0;

/// Draws one panel as a `w` x `h` plot identified by `id`: its axes, grid marks and series, on
/// the figure's shared y range when it has one.
fn show_panel(
    ui: &mut Ui,
    panel: &Panel,
    id: (&str, usize),
    w: f32,
    h: f32,
    shared_y: Option<(f64, f64)>,
) {
    let log_x = panel.log_x;
    let log_y = panel.log_y;
    let (x_axis, y_axis) = panel_axes(panel);
    let mut plot = Plot::new(id)
        .width(w)
        .height(h)
        .custom_x_axes(vec![x_axis])
        .custom_y_axes(vec![y_axis])
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false);
    // The legend is the figure's, drawn above the panels (`show_legend`).
    if let Some((lo, hi)) = shared_y {
        plot = plot.include_y(lo).include_y(hi);
    }
    plot = if log_y {
        plot.y_grid_spacer(|g| log_marks(&g))
    } else {
        plot.y_grid_spacer(|g| linear_marks(&g, 5.0))
    };
    let slots = BarSlots::of(panel);
    if !slots.bars.is_empty() {
        // Bars stand on zero, with a little room above the tallest.
        let values = || {
            slots
                .bars
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p[1]))
        };
        let top = values().fold(0.0, f64::max);
        let bottom = values().fold(0.0, f64::min);
        plot = plot.include_y(0.0).include_y(top + 0.05 * (top - bottom));
    }
    plot = if !panel.x_categories.is_empty() {
        // One labelled mark per category.
        plot.x_grid_spacer(|g| {
            let (lo, hi) = g.bounds;
            (lo.ceil().max(0.0) as i64..=hi.floor() as i64)
                .map(|i| GridMark {
                    value: i as f64,
                    step_size: 1.0,
                })
                .collect()
        })
    } else if log_x {
        plot.x_grid_spacer(|g| log_marks(&g))
    } else {
        plot.x_grid_spacer(|g| linear_marks(&g, 4.0))
    };
    plot.show(ui, |plot_ui| {
        for s in &panel.series {
            show_series(plot_ui, panel, s, &slots);
        }
    });
}

/// A panel's x and y axes: their labels (units spelled out), label spacing, and tick labels as
/// category names, log10 or linear values.
fn panel_axes(panel: &Panel) -> (AxisHints<'static>, AxisHints<'static>) {
    let log_x = panel.log_x;
    let log_y = panel.log_y;
    let categories = panel.x_categories.clone();
    let spacing = AXIS_LABEL_SPACING;
    // Category names are short words, one a line: they need less room than numbers.
    let x_spacing = if categories.is_empty() {
        spacing.clone()
    } else {
        14.0..=18.0
    };
    let x_axis = AxisHints::new_x()
        .label(panel.x_label.clone())
        .label_spacing(x_spacing);
    let x_axis = if !categories.is_empty() {
        x_axis.formatter(move |m, _| {
            let i = m.value.round();
            if (m.value - i).abs() < 1e-6 && i >= 0.0 {
                // One word a line: egui_plot leaves out a label wider than its mark's spacing.
                categories
                    .get(i as usize)
                    .map(|c| c.replace(' ', "\n"))
                    .unwrap_or_default()
            } else {
                String::new()
            }
        })
    } else if log_x {
        x_axis.formatter(log_label)
    } else {
        x_axis.formatter(linear_label)
    };
    let y_axis = AxisHints::new_y()
        .label(panel.y_label.clone())
        .label_spacing(spacing);
    let y_axis = if log_y {
        y_axis.formatter(log_label)
    } else {
        y_axis.formatter(linear_label)
    };
    (x_axis, y_axis)
}

/// A panel's bar series, each with its slot in a category (a shared one takes the slot of the
/// series before it), and how many slots a category has.
struct BarSlots<'a> {
    bars: Vec<&'a Series>,
    slots: Vec<usize>,
    n_slots: f64,
}

impl<'a> BarSlots<'a> {
    /// The bar series of `panel` and their slots.
    fn of(panel: &'a Panel) -> BarSlots<'a> {
        let bars: Vec<&Series> = panel
            .series
            .iter()
            .filter(|s| matches!(s.style, Style::Bars | Style::BarsSharedSlot))
            .collect();
        // Each bar series' slot in its category: a shared one takes the slot of the series
        // before it.
        let mut slots = Vec::with_capacity(bars.len());
        for b in &bars {
            let k = match (b.style, slots.last()) {
                (Style::BarsSharedSlot, Some(&last)) => last,
                (_, Some(&last)) => last + 1,
                (_, None) => 0usize,
            };
            slots.push(k);
        }
        let n_slots = slots.last().map_or(1, |k| k + 1) as f64;
        BarSlots {
            bars,
            slots,
            n_slots,
        }
    }
}

/// Draws series `s` of `panel` in its style (bars in their `slots`), with its error bars; on a
/// log y axis its points at or below zero are left out.
fn show_series(plot_ui: &mut PlotUi<'_>, panel: &Panel, s: &Series, slots: &BarSlots<'_>) {
    let log_x = panel.log_x;
    let log_y = panel.log_y;
    let x = |v: f64| if log_x { v.log10() } else { v };
    // A value at or below zero has no place on a log axis: it is left out.
    let y = |v: f64| if log_y { v.log10() } else { v };
    let col = color(s.color);
    let pts: Vec<[f64; 2]> = s
        .points
        .iter()
        .filter(|p| !log_y || p[1] > 0.0)
        .map(|p| [x(p[0]), y(p[1])])
        .collect();
    match s.style {
        Style::Bars | Style::BarsSharedSlot => {
            // Side by side in each category: 80 % of the category's width shared out.
            let k = slots
                .bars
                .iter()
                .position(|b| std::ptr::eq(*b, s))
                .map_or(0.0, |i| slots.slots[i] as f64);
            let width = 0.8 / slots.n_slots;
            let offset = (k - (slots.n_slots - 1.0) / 2.0) * width;
            let items = pts
                .iter()
                .map(|p| Bar::new(p[0] + offset, p[1]).width(width * 0.95).fill(col))
                .collect();
            plot_ui.bar_chart(BarChart::new(s.name.clone(), items).color(col));
        }
        Style::Line => {
            plot_ui.line(
                Line::new(s.name.clone(), PlotPoints::from(pts.clone()))
                    .color(col)
                    .width(1.5),
            );
        }
        Style::Dashed => {
            plot_ui.line(
                Line::new(s.name.clone(), PlotPoints::from(pts.clone()))
                    .color(col)
                    .width(1.5)
                    .style(LineStyle::dashed_loose()),
            );
        }
        Style::Markers => {
            let k = panel
                .series
                .iter()
                .take_while(|o| !std::ptr::eq(*o, s))
                .filter(|o| o.style == Style::Markers)
                .count();
            plot_ui.points(
                Points::new(s.name.clone(), PlotPoints::from(pts.clone()))
                    .color(col)
                    .radius(6.0)
                    .shape(open_marker(k))
                    .filled(false),
            );
        }
        Style::LineMarkers => {
            plot_ui.line(
                Line::new(s.name.clone(), PlotPoints::from(pts.clone()))
                    .color(col)
                    .width(1.5),
            );
            plot_ui.points(
                Points::new("", PlotPoints::from(pts.clone()))
                    .color(col)
                    .radius(3.5)
                    .shape(marker(s.color))
                    .filled(true),
            );
        }
    }
    show_error_bars(plot_ui, &pts, &s.error, col, log_y);
}

/// Draws the error bars of drawn points `pts` (half-widths `error` in y's unit) as vertical lines
/// in `col`; none on a log y axis.
fn show_error_bars(
    plot_ui: &mut PlotUi<'_>,
    pts: &[[f64; 2]],
    error: &[f64],
    col: Color32,
    log_y: bool,
) {
    for (p, e) in pts.iter().zip(error) {
        if e.is_finite() && *e > 0.0 && !log_y {
            plot_ui.line(
                Line::new(
                    "",
                    PlotPoints::from(vec![[p[0], p[1] - e], [p[0], p[1] + e]]),
                )
                .color(col)
                .width(1.2),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_marks_fall_on_one_to_nine_times_powers_of_ten() {
        let marks = log_marks(&GridInput {
            bounds: (0.5f64.log10(), 5f64.log10()),
            base_step_size: 0.01,
        });
        let values: Vec<f64> = marks.iter().map(|m| 10f64.powf(m.value)).collect();
        let expected = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(values.len(), expected.len(), "{values:?}");
        for (v, e) in values.iter().zip(expected) {
            assert!((v - e).abs() < 1e-9, "{values:?}");
        }
        // The decade mark is the thick one.
        let one = marks
            .iter()
            .find(|m| m.value.abs() < 1e-12)
            .map(|m| m.step_size);
        assert_eq!(one, Some(1.0));
    }

    /// Within a decade (2 to 5 Hz) every mark is labelled; over one (0.5 to 5 Hz) only 1, 2
    /// and 5 times a power of ten, so that labels keep their room.
    #[test]
    fn a_narrow_log_axis_labels_every_mark() {
        let label = |lo: f64, hi: f64| -> Vec<String> {
            let bounds = (lo.log10(), hi.log10());
            log_marks(&GridInput {
                bounds,
                base_step_size: 0.01,
            })
            .into_iter()
            .map(|m| log_label(m, &(bounds.0..=bounds.1)))
            .filter(|l| !l.is_empty())
            .collect()
        };
        assert_eq!(label(1.9, 5.2), ["2", "3", "4", "5"]);
        assert_eq!(label(0.45, 5.2), ["0.5", "1", "2", "5"]);
    }

    #[test]
    fn linear_marks_are_one_two_five_steps_with_minor_marks_between() {
        let marks = linear_marks(
            &GridInput {
                bounds: (-0.13, 1.27),
                base_step_size: 0.01,
            },
            5.0,
        );
        let major: Vec<f64> = marks
            .iter()
            .filter(|m| m.step_size > 0.1)
            .map(|m| m.value)
            .collect();
        let expected = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2];
        assert_eq!(major.len(), expected.len(), "{major:?}");
        assert!(
            major
                .iter()
                .zip(expected)
                .all(|(a, b)| (a - b).abs() < 1e-12),
            "{major:?}"
        );
        assert!(
            marks
                .iter()
                .any(|m| (m.value - 0.04).abs() < 1e-12 && m.step_size < 0.1)
        );
        // A short panel: 13 points per unit. A step of 2 would be 26 points, too close for
        // egui_plot to label; the labelled step widens to 5 (65 points).
        let short = linear_marks(
            &GridInput {
                bounds: (-6.0, 6.0),
                base_step_size: GRID_SPACING_MIN_POINTS / 13.0,
            },
            5.0,
        );
        let labelled: Vec<f64> = short
            .iter()
            .filter(|m| m.step_size > 1.5)
            .map(|m| m.value)
            .collect();
        assert_eq!(labelled, [-5.0, 0.0, 5.0], "{short:?}");
        assert_eq!(step_at_least(3.08), 5.0);
        assert_eq!(step_at_least(2.0), 2.0);
        assert_eq!(nice_step(0.33), 0.5);
        assert_eq!(nice_step(7.0), 5.0);
        assert_eq!(nice_step(8.0), 10.0);
    }

    fn panel(y_label: &str, name: &str, ys: &[f64]) -> Panel {
        Panel {
            title: String::new(),
            x_label: "x".into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            x_categories: Vec::new(),
            series: vec![Series {
                name: name.into(),
                points: ys.iter().enumerate().map(|(i, y)| [i as f64, *y]).collect(),
                error: Vec::new(),
                style: Style::Line,
                color: 0,
            }],
        }
    }

    #[test]
    fn panels_of_one_quantity_share_their_scale_and_the_legend_names_each_series_once() {
        let mut fig = Figure {
            title: "t".into(),
            subtitle: String::new(),
            panels: vec![
                panel("e (µm)", "a", &[1.0, 2.0]),
                panel("e (µm)", "a", &[-3.0, 0.5]),
            ],
            columns: 2,
        };
        assert_eq!(fig.shared_y(), Some((-3.0, 2.0)));
        assert_eq!(fig.legend().len(), 1, "one name in two panels is one entry");
        fig.panels[1].y_label = "F (N)".into();
        assert_eq!(fig.shared_y(), None, "two quantities keep their own scales");
        fig.panels.truncate(1);
        assert_eq!(fig.shared_y(), None);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(10.0), "10");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(1.5e-5), "1.5e-5");
        assert_eq!(tick_label(2e-4), "2e-4");
        // One axis, one format: 8e-4 and 0.0014 on one axis are both in powers of ten.
        assert!(axis_in_powers(8e-4, 1.4e-3, true));
        assert_eq!(tick_label_as(1.4e-3, true), "1.4e-3");
        assert!(!axis_in_powers(0.0, 120.0, false) && axis_in_powers(0.0, 2e5, false));
    }
}
