//! `sim view`: the interactive viewer, or (with --screenshot) one frame of it rendered offscreen.

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use sim_view::Viewer;

use crate::options::PlatformArgs;
use crate::units::{Kind, Measure};

/// Opens the viewer: pick the controller and motion, run, drag parameters while it runs, browse an
/// experiment's results.
///
/// Example: sim view --results out/feedforward/results.json
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub platform: PlatformArgs,
    /// The controller to start with: a shipped script by name, a .rhai file or native:NAME.
    #[arg(long, default_value = "feedforward")]
    pub controller: String,
    /// Open an experiment's results.json on the results page.
    #[arg(long, value_name = "FILE")]
    pub results: Option<PathBuf>,
    /// Render no window: run the platform for --run-for, draw one frame offscreen to this PNG and stop.
    #[arg(long, value_name = "PNG")]
    pub screenshot: Option<PathBuf>,
    /// Simulated time to run before the screenshot, e.g. 2s.
    #[arg(long, default_value = "2s")]
    pub run_for: Measure,
}

pub fn run(args: Args) -> Result<()> {
    let platform = args.platform.load()?;
    let mut viewer = Viewer::new(platform, args.results.as_deref());
    viewer.setup.controller = args.controller.clone();
    if let Some(m) = &viewer.message {
        return Err(anyhow!("{m}"));
    }
    let Some(png) = args.screenshot else {
        return Ok(sim_view::run_window(viewer)?);
    };
    let run_for = args
        .run_for
        .expect(Kind::Time, "--run-for")
        .map_err(anyhow::Error::msg)?;
    if args.results.is_none() {
        viewer.camera.exaggeration = 5.0;
        viewer.start();
        if let Some(m) = &viewer.message {
            return Err(anyhow!("{m}"));
        }
        if let Some(live) = viewer.live.as_mut() {
            let until = live.time_s() + run_for;
            while live.time_s() < until - 1e-9 && live.status == sim_view::Status::Running {
                live.advance(until - live.time_s(), std::time::Duration::from_secs(600));
            }
        }
    }
    let mut off = sim_figures::Offscreen::new()?;
    let img = sim_view::screenshot(&mut viewer, &mut off, 1280, 800)?;
    img.save_png(&png)?;
    say!(
        "wrote {} ({}x{}, {})",
        png.display(),
        img.width,
        img.height,
        off.adapter
    );
    Ok(())
}
