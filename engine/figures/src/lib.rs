//! Figures of runs and experiments: built as data from records and results ([`build`]), drawn with
//! egui_plot ([`figure::show`], the same code the viewer uses), rendered offscreen through wgpu to
//! PNG ([`render::Offscreen`]), with no window and no display.

pub mod build;
pub mod figure;
pub mod render;

pub use build::{bar_figure, default_figure_spec, metric_figure, series_figure, slug};
pub use figure::{Figure, Panel, Series, Style};
pub use render::{Image, Offscreen, RenderError};

use std::path::Path;

/// Size of a figure's PNG in pixels for its number of panel rows: 1600 px wide, 2 pixels per point.
pub fn png_size(fig: &Figure) -> (u32, u32) {
    let rows = fig.rows().max(1) as u32;
    (1600, 260 + 420 * rows.min(3) + 300 * rows.saturating_sub(3))
}

/// Pixels per egui point in the PNGs (sharp text on a 1600 px image).
pub const PIXELS_PER_POINT: f32 = 2.0;

/// Renders `fig` at its [`png_size`] and writes it to `path` as PNG.
pub fn save_figure(off: &mut Offscreen, fig: &Figure, path: &Path) -> Result<Image, RenderError> {
    let (w, h) = png_size(fig);
    let image = off.render(w, h, PIXELS_PER_POINT, |ui| figure::show(ui, fig))?;
    image.save_png(path)?;
    Ok(image)
}
