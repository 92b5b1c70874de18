//! A wire view of the mechanism drawn with egui's painter: rails, sliders, legs, platform and the
//! accelerometer, projected by a camera the user turns by dragging.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};
use nalgebra::{Matrix3, Vector3, Vector6};
use sim_model::Platform;
use sim_model::kinematics::inverse_kinematics;

/// The camera: azimuth and elevation about the platform's home, orthographic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Turn of the view about the base z axis; dragging sideways changes it.
    pub azimuth_rad: f32,
    /// Tilt of the view above the base x-y plane; dragging up and down changes it, within
    /// -1.5 to 1.5 rad.
    pub elevation_rad: f32,
    /// Exaggeration of the platform's motion about home (a 1 mm motion is invisible at 1x).
    pub exaggeration: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            azimuth_rad: 0.6,
            elevation_rad: 0.45,
            exaggeration: 1.0,
        }
    }
}

/// The segments of the mechanism at `pose` (base frame, m): (from, to, what).
pub fn segments(p: &Platform, pose: &Vector6<f64>) -> Vec<(Vector3<f64>, Vector3<f64>, Part)> {
    let mut out = Vec::new();
    for j in p.joints() {
        let e = j.rail_dir_in_base;
        out.push((
            j.rail_origin_in_base_m + e * j.stroke_m[0],
            j.rail_origin_in_base_m + e * j.stroke_m[1],
            Part::Rail,
        ));
    }
    let Ok(cfg) = inverse_kinematics(p, pose) else {
        return out;
    };
    let origin = Vector3::new(pose[0], pose[1], pose[2]);
    let upper: Vec<Vector3<f64>> = cfg.legs.iter().map(|l| origin + l.joint_offset_m).collect();
    for (l, u) in cfg.legs.iter().zip(&upper) {
        out.push((l.lower_joint_m, *u, Part::Leg));
        // The slider: a short bar across its rail at the lower joint.
        let across =
            l.n.cross(&Vector3::z())
                .try_normalize(1e-9)
                .unwrap_or(Vector3::x())
                * 0.02;
        out.push((
            l.lower_joint_m - across,
            l.lower_joint_m + across,
            Part::Slider,
        ));
    }
    for i in 0..upper.len() {
        out.push((upper[i], upper[(i + 1) % upper.len()], Part::Platform));
    }
    // The accelerometer's axes on the platform (x red, y green, z blue in the painter).
    let r: Matrix3<f64> = cfg.rotation;
    for (k, part) in [Part::AxisX, Part::AxisY, Part::AxisZ]
        .into_iter()
        .enumerate()
    {
        let mut a = Vector3::zeros();
        a[k] = 0.05;
        out.push((origin, origin + r * a, part));
    }
    out
}

/// What a segment is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// A rail over its stroke, from the lower stroke limit to the upper.
    Rail,
    /// A slider: a 40 mm bar through its ball joint, horizontal and across its leg.
    Slider,
    /// A leg, from its slider's ball joint to its platform joint.
    Leg,
    /// An edge of the platform, between two neighbouring platform joints.
    Platform,
    /// The platform frame's x axis, 50 mm long from the platform origin, drawn red.
    AxisX,
    /// The platform frame's y axis, 50 mm long from the platform origin, drawn green.
    AxisY,
    /// The platform frame's z axis, 50 mm long from the platform origin, drawn blue.
    AxisZ,
}

fn style(part: Part) -> Stroke {
    match part {
        Part::Rail => Stroke::new(3.0, Color32::from_gray(150)),
        Part::Slider => Stroke::new(6.0, Color32::from_rgb(0, 114, 178)),
        Part::Leg => Stroke::new(2.0, Color32::from_gray(40)),
        Part::Platform => Stroke::new(2.5, Color32::from_rgb(213, 94, 0)),
        Part::AxisX => Stroke::new(2.0, Color32::RED),
        Part::AxisY => Stroke::new(2.0, Color32::from_rgb(0, 160, 0)),
        Part::AxisZ => Stroke::new(2.0, Color32::BLUE),
    }
}

/// Draws the mechanism at `pose` into a `size` region; dragging turns the camera.
pub fn show(ui: &mut Ui, p: &Platform, pose: &Vector6<f64>, camera: &mut Camera, size: Vec2) {
    let (rect, response) = ui.allocate_exact_size(size, Sense::drag());
    if response.dragged() {
        let d = response.drag_delta();
        camera.azimuth_rad += d.x * 0.01;
        camera.elevation_rad = (camera.elevation_rad + d.y * 0.01).clamp(-1.5, 1.5);
    }
    let home = p.home();
    let shown = home + (pose - home) * camera.exaggeration;
    let segs = segments(p, &shown);
    let (ca, sa) = (
        camera.azimuth_rad.cos() as f64,
        camera.azimuth_rad.sin() as f64,
    );
    let (ce, se) = (
        camera.elevation_rad.cos() as f64,
        camera.elevation_rad.sin() as f64,
    );
    let centre = Vector3::new(home[0], home[1], home[2] * 0.5);
    // Screen x along the azimuth's right, y up along the elevated z.
    let project = |v: &Vector3<f64>| {
        let d = v - centre;
        let x = ca * d.x + sa * d.y;
        let depth = -sa * d.x + ca * d.y;
        let y = ce * d.z - se * depth;
        (x, y)
    };
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
    for (a, b, _) in &segs {
        for v in [a, b] {
            let (x, y) = project(v);
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-6);
    let scale = 0.9 * rect.width().min(rect.height()) as f64 / span;
    let mid = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
    let to_screen = |v: &Vector3<f64>| {
        let (x, y) = project(v);
        Pos2::new(
            rect.center().x + ((x - mid.0) * scale) as f32,
            rect.center().y - ((y - mid.1) * scale) as f32,
        )
    };
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, Color32::from_gray(250));
    for (a, b, part) in &segs {
        painter.line_segment([to_screen(a), to_screen(b)], style(*part));
    }
    let note = if camera.exaggeration > 1.0 {
        format!(
            "motion about home x{:.0}; drag to turn",
            camera.exaggeration
        )
    } else {
        "drag to turn".into()
    };
    painter.text(
        Rect::from_min_size(rect.min, Vec2::ZERO).min + Vec2::new(6.0, 6.0),
        egui::Align2::LEFT_TOP,
        note,
        egui::FontId::proportional(12.0),
        Color32::from_gray(90),
    );
}
