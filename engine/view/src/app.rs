//! The viewer's window: a setup panel (platform, controller, motion, payload, live parameters), the
//! live run (wire view, following errors, accelerometer) and a results browser for an experiment's
//! `results.json`. [`Viewer::ui`] is all of it and needs no window, so tests run it headless.

use std::path::Path;
use std::time::Duration;

use egui::{Color32, RichText, Ui};
use egui_plot::{Legend, Line, Plot, PlotPoints};
use sim_control::Param;
use sim_figures::figure::color;
use sim_lab::experiment::{Results, describe, read_results};
use sim_model::{Axis, Platform};

use crate::live::{Live, Setup, Status};
use crate::wire::{self, Camera};

/// The controllers offered in the setup list (any .rhai path can be typed instead).
pub const CONTROLLERS: &[&str] = &[
    "pid",
    "feedforward",
    "fuzzy_smc",
    "computed_torque",
    "pmac",
    "native:pid",
    "native:feedforward",
    "native:fuzzy_smc",
    "native:computed_torque",
    "native:pmac",
];

/// Which page the central area shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Page {
    /// The live run: its status line, the wire view, the following errors and the accelerometer.
    Live,
    /// The results browser: an experiment's `results.json`, its points and their metrics.
    Results,
}

/// The viewer's whole state.
pub struct Viewer {
    /// What the next start runs: platform, rig, controller, motion and payload.
    pub setup: Setup,
    /// The run going on or stopped; `None` until a start succeeds.
    pub live: Option<Live>,
    /// The live run is held: frames do not advance it.
    pub paused: bool,
    /// Simulated seconds per wall-clock second.
    pub speed: f64,
    /// The wire view's camera and exaggeration of the motion.
    pub camera: Camera,
    /// The page the central area shows.
    pub page: Page,
    /// The last problem to show (a motion out of reach, a bad parameter, a file that won't load).
    pub message: Option<String>,
    /// The results file path as typed.
    pub results_path: String,
    /// The results last opened from `results_path`; `None` before one opens.
    pub results: Option<Results>,
    /// The point (its `index` in the results) whose metrics are shown; `None` when none is
    /// picked.
    pub selected_point: Option<usize>,
    /// The platform file path as typed (empty: the built-in platform).
    pub platform_path: String,
}

impl Viewer {
    /// A viewer on `platform` with the paper's motion (z, 10 mm, 0.5 Hz) under feedforward, not
    /// started yet; `results` opens an experiment's results.json at once.
    pub fn new(platform: Platform, results: Option<&Path>) -> Viewer {
        let payload_kg = platform.payload().mass_kg;
        let mut v = Viewer {
            setup: Setup {
                platform,
                controller: "feedforward".into(),
                axis: Axis::Z,
                amplitude: 10.0,
                frequency_hz: 0.5,
                payload_kg,
                hold_s: 0.5,
                rig: "ideal".into(),
            },
            live: None,
            paused: false,
            speed: 1.0,
            camera: Camera::default(),
            page: Page::Live,
            message: None,
            results_path: results.map(|p| p.display().to_string()).unwrap_or_default(),
            results: None,
            selected_point: None,
            platform_path: String::new(),
        };
        if results.is_some() {
            v.open_results();
            v.page = Page::Results;
        }
        v
    }

    /// Starts (or restarts) the run from the setup; a problem goes to `message`.
    pub fn start(&mut self) {
        match Live::start(&self.setup, None) {
            Ok(l) => {
                self.live = Some(l);
                self.paused = false;
                self.message = None;
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// Advances the live run by a frame of `wall_s` (times the speed), spending at most 30 ms.
    pub fn advance(&mut self, wall_s: f64) {
        if self.paused {
            return;
        }
        if let Some(l) = &mut self.live {
            l.advance(wall_s * self.speed, Duration::from_millis(30));
        }
    }

    /// Loads `platform_path` (the default platform, `assets/platform.toml` here or built in, when empty) for the next start; its payload
    /// becomes the setup's. A bad file goes to `message` with its field or line.
    pub fn load_platform(&mut self) {
        let path = self.platform_path.trim();
        let loaded = if path.is_empty() {
            Platform::shipped()
        } else {
            Platform::load(Path::new(path))
        };
        match loaded {
            Ok(p) => {
                self.setup.payload_kg = p.payload().mass_kg;
                self.setup.platform = p;
                self.message =
                    Some("platform loaded: press Start (or Restart) to run on it".into());
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// Loads `results_path`.
    pub fn open_results(&mut self) {
        match read_results(Path::new(self.results_path.trim())) {
            Ok(r) => {
                self.results = Some(r);
                self.selected_point = None;
                self.message = None;
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// The whole UI, into `ui` (a window's root or a test's headless context).
    pub fn ui(&mut self, ui: &mut Ui) {
        egui::Panel::left("setup")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.setup_ui(ui));
            });
        egui::CentralPanel::default().show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.page, Page::Live, "Live run");
                ui.selectable_value(&mut self.page, Page::Results, "Experiment results");
            });
            if let Some(m) = &self.message {
                ui.colored_label(Color32::from_rgb(180, 0, 0), m);
            }
            ui.separator();
            match self.page {
                Page::Live => self.live_ui(ui),
                Page::Results => self.results_ui(ui),
            }
        });
    }

    /// The setup panel: the platform, controller and motion of the next start, the run's controls,
    /// and the live parameters of the run going on.
    fn setup_ui(&mut self, ui: &mut Ui) {
        ui.heading("Setup");
        self.machine_ui(ui);
        self.controller_ui(ui);
        self.motion_ui(ui);
        self.run_controls_ui(ui);
        ui.separator();
        ui.heading("Parameters");
        self.params_ui(ui);
    }

    /// The platform file and the rig (the machine as built) the next start runs on.
    fn machine_ui(&mut self, ui: &mut Ui) {
        ui.label(format!("platform: {}", self.setup.platform.source()));
        ui.horizontal(|ui| {
            ui.text_edit_singleline(&mut self.platform_path)
                .on_hover_text("a platform description (.toml); empty for the built-in one");
            if ui.button("Load").clicked() {
                self.load_platform();
            }
        });
        ui.horizontal(|ui| {
            ui.label("rig:");
            ui.text_edit_singleline(&mut self.setup.rig).on_hover_text(
                "the machine as built: ideal, zhai2024 (the paper's prototype) or a rig file; \
                 the next Start runs on it",
            );
        });
    }

    /// The controller of the next start: one from the list, or a script file's path.
    fn controller_ui(&mut self, ui: &mut Ui) {
        egui::ComboBox::from_label("controller")
            .selected_text(self.setup.controller.clone())
            .show_ui(ui, |ui| {
                for c in CONTROLLERS {
                    ui.selectable_value(&mut self.setup.controller, (*c).to_string(), *c);
                }
            });
        ui.horizontal(|ui| {
            ui.label("or a script file:");
            ui.text_edit_singleline(&mut self.setup.controller);
        });
    }

    /// The motion of the next start: its axis, amplitude (mm or degrees) and frequency (Hz), and
    /// the payload (kg).
    fn motion_ui(&mut self, ui: &mut Ui) {
        egui::ComboBox::from_label("axis")
            .selected_text(self.setup.axis.name())
            .show_ui(ui, |ui| {
                for a in Axis::ALL {
                    ui.selectable_value(&mut self.setup.axis, a, a.name());
                }
            });
        let unit = if self.setup.axis.is_rotation() {
            " deg"
        } else {
            " mm"
        };
        ui.add(
            egui::DragValue::new(&mut self.setup.amplitude)
                .range(0.0..=100.0)
                .speed(0.1)
                .prefix("amplitude ")
                .suffix(unit),
        );
        ui.add(
            egui::DragValue::new(&mut self.setup.frequency_hz)
                .range(0.0..=20.0)
                .speed(0.01)
                .prefix("frequency ")
                .suffix(" Hz"),
        );
        ui.add(
            egui::DragValue::new(&mut self.setup.payload_kg)
                .range(0.0..=10.0)
                .speed(0.05)
                .prefix("payload ")
                .suffix(" kg"),
        );
    }

    /// The run's controls: start or restart, pause or resume, the simulation speed and the wire
    /// view's motion exaggeration.
    fn run_controls_ui(&mut self, ui: &mut Ui) {
        let running = self.live.is_some();
        ui.horizontal(|ui| {
            if ui
                .button(if running { "Restart" } else { "Start" })
                .on_hover_text("Starts the run from this setup (a payload change needs a restart)")
                .clicked()
            {
                self.start();
            }
            if running
                && ui
                    .button(if self.paused { "Resume" } else { "Pause" })
                    .clicked()
            {
                self.paused = !self.paused;
            }
        });
        ui.add(
            egui::Slider::new(&mut self.speed, 0.05..=2.0)
                .logarithmic(true)
                .text("speed (simulated s per s)"),
        );
        ui.add(
            egui::Slider::new(&mut self.camera.exaggeration, 1.0..=100.0)
                .logarithmic(true)
                .text("motion exaggeration"),
        );
    }

    /// The running controller's parameters, each changed in place at the next tick; a refused
    /// value goes to `message`.
    fn params_ui(&mut self, ui: &mut Ui) {
        let Some(live) = &mut self.live else {
            ui.label("Start a run to change its parameters while it runs.");
            return;
        };
        ui.label(format!(
            "{} (changes apply at the next tick)",
            live.setup.controller
        ));
        let names: Vec<(String, Param)> = live
            .params
            .0
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        for (name, value) in names {
            let changed = match value {
                Param::Number(mut x) => {
                    let speed = (x.abs() * 0.01).max(1e-3);
                    let r = ui.add(
                        egui::DragValue::new(&mut x)
                            .speed(speed)
                            .prefix(format!("{name} ")),
                    );
                    r.changed().then_some(Param::Number(x))
                }
                Param::Bool(mut b) => ui
                    .checkbox(&mut b, name.as_str())
                    .changed()
                    .then_some(Param::Bool(b)),
                Param::Text(mut t) => {
                    let r = ui.horizontal(|ui| {
                        ui.label(name.as_str());
                        ui.text_edit_singleline(&mut t)
                    });
                    r.inner.lost_focus().then_some(Param::Text(t))
                }
            };
            if let Some(v) = changed
                && let Err(e) = live.set_param(&name, v)
            {
                self.message = Some(e.to_string());
            }
        }
        if let Some(n) = &live.note {
            ui.label(RichText::new(n).italics());
        }
    }

    fn live_ui(&mut self, ui: &mut Ui) {
        let Some(live) = &self.live else {
            ui.label("Press Start to run the platform.");
            return;
        };
        let t = live.time_s();
        let status = match &live.status {
            Status::Running if self.paused => "paused".to_string(),
            Status::Running => "running".to_string(),
            Status::Stopped(e) => format!("stopped: {e}"),
        };
        ui.label(format!(
            "{} on {}, {} {}{} {} Hz   t = {:.2} s   {status}",
            live.setup.controller,
            live.platform.source(),
            live.setup.axis.name(),
            live.setup.amplitude,
            if live.setup.axis.is_rotation() {
                " deg"
            } else {
                " mm"
            },
            live.setup.frequency_hz,
            t
        ));
        let avail = ui.available_size();
        let pose = live
            .latest()
            .map(|s| s.pose)
            .unwrap_or(live.platform.home());
        ui.horizontal(|ui| {
            let side = (avail.x * 0.42).min(avail.y - 30.0).max(120.0);
            wire::show(
                ui,
                &live.platform,
                &pose,
                &mut self.camera,
                egui::vec2(side, side),
            );
            ui.vertical(|ui| {
                let w = (avail.x - side - 20.0).max(200.0);
                // Two plots with their titles fill the height.
                let h = ((avail.y - 30.0) / 2.0 - 40.0).max(80.0);
                let sliders: Vec<String> = (1..=6).map(|i| format!("slider {i}")).collect();
                live_plot(
                    ui,
                    "following error per slider (µm)",
                    (w, h),
                    live,
                    &sliders,
                    |s, i| s.error_m[i] * 1e6,
                );
                // The accelerometer reads gravity (about 1 V on z) under millivolts of
                // vibration: drawn less its mean over the plotted window (as an oscilloscope's
                // AC coupling), so that the autoscaled axis shows the vibration, not the offset.
                let channels = ["x", "y", "z"].map(String::from);
                let mean = accelerometer_mean_v(live);
                live_plot(
                    ui,
                    "accelerometer less its mean over the plot (mV)",
                    (w, h),
                    live,
                    &channels,
                    |s, c| (s.accelerometer_v[c] - mean[c]) * 1e3,
                );
            });
        });
    }

    fn results_ui(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            ui.label("results.json:");
            ui.text_edit_singleline(&mut self.results_path);
            if ui.button("Open").clicked() {
                self.open_results();
            }
        });
        let Some(r) = &self.results else {
            ui.label("Open the results.json of a `sim exp` run to browse its points.");
            return;
        };
        ui.label(format!(
            "{}: {} ({} of {} points, declaration {})",
            r.experiment,
            r.title,
            r.points.len(),
            r.points_total,
            r.declaration_hash
        ));
        ui.horizontal(|ui| {
            let list_w = (ui.available_width() * 0.45).max(200.0);
            ui.allocate_ui(egui::vec2(list_w, ui.available_height()), |ui| {
                // Both ways: a point's values make a long row, which is scrolled to, not cut.
                egui::ScrollArea::both().id_salt("points").show(ui, |ui| {
                    for p in &r.points {
                        let text = format!(
                            "{:>4}  {}  {}",
                            p.index,
                            if p.status.is_completed() {
                                "ok    "
                            } else {
                                "FAILED"
                            },
                            describe(&p.values)
                        );
                        let selected = self.selected_point == Some(p.index);
                        if ui
                            .selectable_label(selected, RichText::new(text).monospace())
                            .clicked()
                        {
                            self.selected_point = Some(p.index);
                        }
                    }
                });
            });
            ui.vertical(|ui| {
                if let Some(p) = self
                    .selected_point
                    .and_then(|i| r.points.iter().find(|p| p.index == i))
                {
                    ui.strong(format!("point {}", p.index));
                    if let Some(e) = &p.error {
                        ui.colored_label(Color32::from_rgb(180, 0, 0), e);
                    }
                    egui::Grid::new("metrics").striped(true).show(ui, |ui| {
                        for (k, v) in &p.metrics {
                            // A name this version does not know (a file of another
                            // version) is shown as it is, in SI.
                            let (label, scale) = match k.parse() {
                                Ok(q) => sim_figures::build::metric_axis(q),
                                Err(_) => (k.clone(), 1.0),
                            };
                            ui.label(label);
                            ui.label(format!("{:.6}", v * scale));
                            ui.end_row();
                        }
                        for s in &p.sliders {
                            ui.label(format!("slider {} peak / RMS error (µm)", s.slider));
                            ui.label(format!(
                                "{:.3} / {:.3}",
                                s.peak_error_m * 1e6,
                                s.rms_error_m * 1e6
                            ));
                            ui.end_row();
                        }
                    });
                } else if let Some(spec) = sim_figures::default_figure_spec(r) {
                    let fig = sim_figures::metric_figure(&spec, r);
                    ui.allocate_ui(ui.available_size(), |ui| {
                        sim_figures::figure::show(ui, &fig)
                    });
                }
            });
        });
    }
}

/// The accelerometer's mean reading (V, x, y, z) over the run's kept history: gravity and the
/// sensor's bias, which its live plot takes off.
pub fn accelerometer_mean_v(live: &Live) -> [f64; 3] {
    let n = live.history.len().max(1) as f64;
    let mut mean = [0.0; 3];
    for s in &live.history {
        for (m, v) in mean.iter_mut().zip(s.accelerometer_v) {
            *m += v / n;
        }
    }
    mean
}

/// A titled plot of the run's kept history over time: one line per name, `value(sample, line)`.
fn live_plot(
    ui: &mut Ui,
    title: &str,
    (w, h): (f32, f32),
    live: &Live,
    names: &[String],
    value: impl Fn(&crate::live::LiveSample, usize) -> f64,
) {
    ui.strong(title);
    Plot::new(title)
        .width(w)
        .height(h)
        .x_axis_label("time (s)")
        // Top left: the newest samples come in on the right, where a legend would hide them.
        .legend(Legend::default().position(egui_plot::Corner::LeftTop))
        .show(ui, |p| {
            for (i, name) in names.iter().enumerate() {
                let points: Vec<[f64; 2]> = live
                    .history
                    .iter()
                    .map(|s| [s.time_s, value(s, i)])
                    .collect();
                p.line(Line::new(name.clone(), PlotPoints::from(points)).color(color(i)));
            }
        });
}

/// The window: eframe around [`Viewer::ui`], advancing the run every frame.
struct App(Viewer);

impl eframe::App for App {
    fn ui(&mut self, ui: &mut Ui, _frame: &mut eframe::Frame) {
        let dt = ui.input(|i| i.stable_dt).min(0.1) as f64;
        self.0.advance(dt);
        self.0.ui(ui);
        if self
            .0
            .live
            .as_ref()
            .is_some_and(|l| l.status == Status::Running)
            && !self.0.paused
        {
            ui.ctx().request_repaint();
        }
    }
}

/// The viewer's window could not open (no display, no GPU driver): eframe's error.
#[derive(Debug, thiserror::Error)]
#[error(
    "cannot open the viewer's window: {0} (it needs a display; figures and recordings need none)"
)]
pub struct WindowError(#[source] pub eframe::Error);

/// Opens the viewer's window (needs a display: X11).
pub fn run_window(viewer: Viewer) -> Result<(), WindowError> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("sim view: 6-PSS platform"),
        ..Default::default()
    };
    eframe::run_native(
        "sim view",
        options,
        Box::new(|_cc| Ok(Box::new(App(viewer)))),
    )
    .map_err(WindowError)
}
