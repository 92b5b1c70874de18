//! The interactive viewer, `sim view`: pick the platform's controller and motion, run and pause,
//! drag parameters while it runs, watch the following errors, the accelerometer and a wire view of
//! the mechanism; browse a finished experiment's `results.json`.
//!
//! [`Viewer::ui`] is the whole interface and needs no window: the tests run frames of it headless,
//! and [`screenshot`] renders one offscreen (the README's picture).

pub mod app;
pub mod live;
pub mod wire;

pub use app::{Page, Viewer, WindowError, run_window};
pub use live::{Live, LiveError, LiveSample, Setup, Status};

use sim_figures::{Image, Offscreen, RenderError};

/// Renders the viewer as it is now into a `width` x `height` image (two passes, as a window would
/// have drawn before).
pub fn screenshot(
    viewer: &mut Viewer,
    off: &mut Offscreen,
    width: u32,
    height: u32,
) -> Result<Image, RenderError> {
    off.render(width, height, 1.0, |ui| viewer.ui(ui))
}
