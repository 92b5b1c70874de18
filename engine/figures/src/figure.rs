//! A figure as data (panels of named series, units in the labels) and its drawing with egui_plot:
//! the same code draws it in the viewer's window and offscreen into a PNG.

use egui::{Color32, Ui, Vec2};
use egui_plot::{
    AxisHints, Bar, BarChart, GridInput, GridMark, Legend, Line, LineStyle, MarkerShape, Plot,
    PlotPoints, Points,
};

/// One figure: a title over a grid of panels.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub title: String,
    /// A second line under the title (what was run, the units' conventions).
    pub subtitle: String,
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

/// One plot: axes with labels (units spelled out) and its series.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// x on a logarithmic axis (the data stay in their unit; the axis shows decades).
    pub log_x: bool,
    /// y on a logarithmic axis: errors and distortions that span decades.
    pub log_y: bool,
    /// Names of the x positions 0, 1, 2, ... when x is a category (bars), else empty.
    pub x_categories: Vec<String>,
    pub series: Vec<Series>,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Line,
    /// Markers joined by a line: measured points.
    LineMarkers,
    /// A dashed line: a reference (the configured sensor, the paper).
    Dashed,
    /// Bars at category positions, the series of one category side by side.
    Bars,
    /// Bars in the slot of the bar series before it, in their own colour: two series that never
    /// share a category (fitted cells and cells held out) without an empty slot beside each bar.
    BarsSharedSlot,
}

/// A named series of (x, y) points, optionally with error bars (half-widths in y's unit).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<[f64; 2]>,
    /// Empty, or one half-width per point.
    pub error: Vec<f64>,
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

    /// Whether any panel has a point to draw.
    pub fn has_data(&self) -> bool {
        self.panels
            .iter()
            .any(|p| p.series.iter().any(|s| !s.points.is_empty()))
    }
}

/// Marks of a log10 axis: every 1..9 times a power of ten inside the range (the data are already
/// log10 of the value); the step sizes rank them decade > 2 and 5 > the rest.
fn log_marks(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let mut marks = Vec::new();
    if !(lo.is_finite() && hi.is_finite()) || hi - lo > 12.0 {
        return marks;
    }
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
fn linear_marks(input: GridInput, n: f64) -> Vec<GridMark> {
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

/// A number as an axis shows it: few digits, no trailing zeros.
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// Draws `fig` into the space `ui` has (the title, then the panels in a grid).
pub fn show(ui: &mut Ui, fig: &Figure) {
    ui.vertical_centered(|ui| {
        ui.heading(&fig.title);
        if !fig.subtitle.is_empty() {
            ui.label(&fig.subtitle);
        }
    });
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
                        show_panel(ui, panel, (&fig.title, r * columns + c), w, h);
                    });
                });
            }
        });
    }
}

/// A log10 axis's label at mark `m`: only 1, 2 and 5 of each decade.
fn log_label(m: GridMark) -> String {
    let v = 10f64.powf(m.value);
    let lead = v / 10f64.powf(m.value.floor());
    if [1.0, 2.0, 5.0].iter().any(|k| (lead - k).abs() < 1e-6) {
        tick_label(v)
    } else {
        String::new()
    }
}

/// Labels wherever a labelled step is at least this far apart (points); fainter down to the lower
/// end, none below it.
const AXIS_LABEL_SPACING: std::ops::RangeInclusive<f32> = 28.0..=36.0;

fn show_panel(ui: &mut Ui, panel: &Panel, id: (&str, usize), w: f32, h: f32) {
    let log_x = panel.log_x;
    let log_y = panel.log_y;
    let x = |v: f64| if log_x { v.log10() } else { v };
    // A value at or below zero has no place on a log axis: it is left out.
    let y = |v: f64| if log_y { v.log10() } else { v };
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
        x_axis.formatter(|m, _| log_label(m))
    } else {
        x_axis.formatter(|m, _| tick_label(m.value))
    };
    let y_axis = AxisHints::new_y()
        .label(panel.y_label.clone())
        .label_spacing(spacing);
    let y_axis = if log_y {
        y_axis.formatter(|m, _| log_label(m))
    } else {
        y_axis.formatter(|m, _| tick_label(m.value))
    };
    let mut plot = Plot::new(id)
        .width(w)
        .height(h)
        .custom_x_axes(vec![x_axis])
        .custom_y_axes(vec![y_axis])
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false);
    // One legend per figure: on its first panel (the series are the same in every panel).
    if id.1 == 0 {
        plot = plot.legend(Legend::default().position(egui_plot::Corner::RightTop));
    }
    plot = if log_y {
        plot.y_grid_spacer(log_marks)
    } else {
        plot.y_grid_spacer(|g| linear_marks(g, 5.0))
    };
    let bars: Vec<&Series> = panel
        .series
        .iter()
        .filter(|s| matches!(s.style, Style::Bars | Style::BarsSharedSlot))
        .collect();
    // Each bar series' slot in its category: a shared one takes the slot of the series before it.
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
    if !bars.is_empty() {
        // Room above the tallest bar for the legend, which sits at the top of the first panel:
        // about an eighth of the panel's height per entry.
        let values = || bars.iter().flat_map(|s| s.points.iter().map(|p| p[1]));
        let top = values().fold(0.0, f64::max);
        let bottom = values().fold(0.0, f64::min);
        let entries = if id.1 == 0 {
            let mut names: Vec<&str> = panel.series.iter().map(|s| s.name.as_str()).collect();
            names.sort_unstable();
            names.dedup();
            names.len()
        } else {
            2
        };
        let room = (top - bottom) * (0.05 + 0.13 * entries as f64);
        plot = plot.include_y(0.0).include_y(top + room);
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
        plot.x_grid_spacer(log_marks)
    } else {
        plot.x_grid_spacer(|g| linear_marks(g, 4.0))
    };
    plot.show(ui, |plot_ui| {
        for s in &panel.series {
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
                    let k = bars
                        .iter()
                        .position(|b| std::ptr::eq(*b, s))
                        .map_or(0.0, |i| slots[i] as f64);
                    let width = 0.8 / n_slots;
                    let offset = (k - (n_slots - 1.0) / 2.0) * width;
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
                            .shape(MarkerShape::Circle)
                            .filled(true),
                    );
                }
            }
            for (p, e) in pts.iter().zip(&s.error) {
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
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_marks_fall_on_one_to_nine_times_powers_of_ten() {
        let marks = log_marks(GridInput {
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

    #[test]
    fn linear_marks_are_one_two_five_steps_with_minor_marks_between() {
        let marks = linear_marks(
            GridInput {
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
            GridInput {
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

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(10.0), "10");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(1.5e-5), "1.5e-5");
    }
}
