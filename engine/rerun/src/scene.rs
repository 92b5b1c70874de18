//! The 3D scene: the base with its rails and the interferometer, the sliders and legs, the platform
//! with its accelerometer. Entity paths follow the frames; distances in metres (NOTATION.md).

use nalgebra::{Matrix3, Vector3, Vector6};
use rerun::components::{Color, Radius};
use rerun::datatypes::{Mat3x3, Quaternion};
use rerun::{
    Arrows3D, Boxes3D, LineStrips3D, Points3D, RecordingStream, TimeColumn, Transform3D,
    ViewCoordinates,
};
use sim_lab::Sample;
use sim_model::Platform;
use sim_model::kinematics::rotation;
use sim_plant::instruments::InstrumentsConfig;

use crate::SIM_TIME;
use crate::error::{RerunError, at};

/// Half sizes of a slider's box along its rail, across it and up (m): the carriage of
/// assets/platform.toml, 0.20 x 0.15 x 0.05 m. The ball joint sits on the box's top face.
const SLIDER_HALF_SIZE_M: [f32; 3] = [0.10, 0.075, 0.025];
/// Radius of a leg as drawn (m): the 30 mm carbon tube of assets/platform.toml.
const LEG_RADIUS_M: f32 = 0.015;
/// Radius of a rail's line (m).
const RAIL_RADIUS_M: f32 = 0.008;
/// Radius of the base outline and the platform outline (m).
const OUTLINE_RADIUS_M: f32 = 0.004;
/// Radius of a platform joint's point (m).
const JOINT_RADIUS_M: f32 = 0.012;
/// How far from its reflector the laser head is drawn, along the beam (m). Only the axis enters the
/// measurement; the head's distance is for the picture.
const BEAM_LENGTH_M: f64 = 0.3;
/// Length of the arrow marking the interferometer's +s direction at the reflector (m).
const PLUS_S_ARROW_M: f64 = 0.08;
/// Half size of the accelerometer's cube (m), and the length of its axis arrows (m).
const ACCELEROMETER_HALF_SIZE_M: f32 = 0.015;
const ACCELEROMETER_AXIS_M: f32 = 0.06;
/// The base outline is a circle this far outside the outermost rail end (m).
const BASE_MARGIN_M: f64 = 0.05;
/// Segments of the base circle.
const BASE_SEGMENTS: usize = 72;

/// One colour per slider and leg, 1..6.
const LEG_COLORS: [[u8; 3]; 6] = [
    [230, 25, 75],
    [245, 130, 48],
    [255, 200, 25],
    [60, 180, 75],
    [0, 130, 200],
    [145, 30, 180],
];

fn color(rgb: [u8; 3]) -> Color {
    Color::from_rgb(rgb[0], rgb[1], rgb[2])
}

/// A point or vector as rerun stores it (f32).
fn f32s(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A 3x3 matrix in rerun's column-major f32 layout (nalgebra's storage is column-major too).
fn mat3(r: &Matrix3<f64>) -> Mat3x3 {
    let mut m = [0f32; 9];
    for (dst, src) in m.iter_mut().zip(r.as_slice()) {
        *dst = *src as f32;
    }
    Mat3x3(m)
}

/// The platform's position (m) and rotation R = Rz(gamma) Ry(beta) Rx(alpha) (platform to base) of
/// a pose, exactly as sim-model's kinematics computes them.
fn position_rotation(pose: &Vector6<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let position = pose.fixed_rows::<3>(0).into_owned();
    let euler = pose.fixed_rows::<3>(3).into_owned();
    (position, rotation(&euler))
}

/// Slider i's ball-joint centre b_i = rail_origin_i + q_i e_i (base frame, m).
fn slider_joint_in_base(p: &Platform, i: usize, q_m: f64) -> Vector3<f64> {
    let j = &p.joints()[i];
    j.rail_origin_in_base_m + j.rail_dir_in_base * q_m
}

/// The centre of slider i's box: under its ball joint by half the box's height (base frame, m).
fn slider_box_center_in_base(p: &Platform, i: usize, q_m: f64) -> Vector3<f64> {
    slider_joint_in_base(p, i, q_m) - Vector3::z() * f64::from(SLIDER_HALF_SIZE_M[2])
}

fn log_static(
    rec: &RecordingStream,
    entity: &str,
    data: &impl rerun::AsComponents,
) -> Result<String, RerunError> {
    at(entity, rec.log_static(entity, data))?;
    Ok(entity.to_string())
}

/// Logs the parts that do not move: view coordinates, base outline, rails, interferometer, the
/// sliders' and legs' looks, the platform's outline and joints, the accelerometer. Returns the
/// entity paths.
pub(crate) fn log_static_scene(
    rec: &RecordingStream,
    root: &str,
    p: &Platform,
    instruments: &InstrumentsConfig,
) -> Result<Vec<String>, RerunError> {
    let base = format!("{root}/world/base");
    let mut entities = vec![log_static(
        rec,
        &format!("{root}/world"),
        &ViewCoordinates::RIGHT_HAND_Z_UP(),
    )?];

    // Rails through their stroke, and a circle around their outer ends for the base.
    let rail_ends: Vec<[Vector3<f64>; 2]> = p
        .joints()
        .iter()
        .map(|j| {
            j.stroke_m
                .map(|s| j.rail_origin_in_base_m + j.rail_dir_in_base * s)
        })
        .collect();
    let radius_m = rail_ends
        .iter()
        .flatten()
        .map(|e| e.xy().norm())
        .fold(0.0, f64::max)
        + BASE_MARGIN_M;
    let circle: Vec<[f32; 3]> = (0..=BASE_SEGMENTS)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / BASE_SEGMENTS as f64;
            f32s(&Vector3::new(radius_m * a.cos(), radius_m * a.sin(), 0.0))
        })
        .collect();
    entities.push(log_static(
        rec,
        &format!("{base}/outline"),
        &LineStrips3D::new([circle])
            .with_radii([Radius::new_scene_units(OUTLINE_RADIUS_M)])
            .with_colors([color([128, 128, 128])]),
    )?);
    entities.push(log_static(
        rec,
        &format!("{base}/rails"),
        &LineStrips3D::new(rail_ends.iter().map(|[a, b]| vec![f32s(a), f32s(b)]))
            .with_radii([Radius::new_scene_units(RAIL_RADIUS_M)])
            .with_colors(LEG_COLORS.map(color))
            .with_labels((1..=6).map(|i| format!("rail {i}"))),
    )?);
    entities.push(log_interferometer(rec, &base, p, instruments)?);
    entities.extend(log_slider_and_leg_looks(rec, &base, p)?);
    entities.extend(log_platform_parts(
        rec,
        &format!("{base}/platform"),
        p,
        instruments,
    )?);
    Ok(entities)
}

/// The interferometer, fixed to the base: its beam from the laser head down onto the reflector (at
/// the home pose), and the direction in which its reading s grows.
fn log_interferometer(
    rec: &RecordingStream,
    base: &str,
    p: &Platform,
    instruments: &InstrumentsConfig,
) -> Result<String, RerunError> {
    let cfg = &instruments.interferometer;
    let axis = Vector3::from(cfg.axis_in_base).normalize();
    let (position, r) = position_rotation(&p.home());
    let reflector = position + r * Vector3::from(cfg.mount_in_platform_m);
    let head = reflector + axis * BEAM_LENGTH_M;
    log_static(
        rec,
        &format!("{base}/interferometer"),
        &Arrows3D::from_vectors([f32s(&(reflector - head)), f32s(&(axis * PLUS_S_ARROW_M))])
            .with_origins([f32s(&head), f32s(&reflector)])
            .with_colors([color([255, 40, 40]), color([255, 150, 150])])
            .with_labels(["interferometer beam", "+s"]),
    )
}

/// The static looks of the sliders (box size, orientation along the rail, colour, label) and the
/// legs (radius, colour, label); their positions are logged per tick by [`log_motion`].
fn log_slider_and_leg_looks(
    rec: &RecordingStream,
    base: &str,
    p: &Platform,
) -> Result<Vec<String>, RerunError> {
    let mut entities = Vec::new();
    for (i, joint) in p.joints().iter().enumerate() {
        let n = i + 1;
        let e = joint.rail_dir_in_base;
        // The box's long axis along the rail: a rotation about z (the rails lie in the base plane).
        let half_angle = 0.5 * e.y.atan2(e.x);
        let along_rail =
            Quaternion::from_xyzw([0.0, 0.0, half_angle.sin() as f32, half_angle.cos() as f32]);
        entities.push(log_static(
            rec,
            &format!("{base}/sliders/{n}"),
            &Boxes3D::update_fields()
                .with_half_sizes([SLIDER_HALF_SIZE_M])
                .with_quaternions([along_rail])
                .with_colors([color(LEG_COLORS[i])])
                .with_labels([format!("slider {n}")]),
        )?);
        entities.push(log_static(
            rec,
            &format!("{base}/legs/{n}"),
            &LineStrips3D::update_fields()
                .with_radii([Radius::new_scene_units(LEG_RADIUS_M)])
                .with_colors([color(LEG_COLORS[i])])
                .with_labels([format!("leg {n}")]),
        )?);
    }
    Ok(entities)
}

/// The platform's parts in its own frame: the outline through its six joints, the joints, and the
/// accelerometer (a cube with its x, y, z axes) at its mount.
fn log_platform_parts(
    rec: &RecordingStream,
    platform: &str,
    p: &Platform,
    instruments: &InstrumentsConfig,
) -> Result<Vec<String>, RerunError> {
    let joints: Vec<Vector3<f64>> = p.joints().iter().map(|j| j.joint_in_platform_m).collect();
    let mut around: Vec<&Vector3<f64>> = joints.iter().collect();
    around.sort_by(|a, b| a.y.atan2(a.x).total_cmp(&b.y.atan2(b.x)));
    let mut outline: Vec<[f32; 3]> = around.iter().map(|v| f32s(v)).collect();
    if let Some(&first) = outline.first() {
        outline.push(first); // closed
    }
    let mut entities = vec![log_static(
        rec,
        &format!("{platform}/outline"),
        &LineStrips3D::new([outline])
            .with_radii([Radius::new_scene_units(OUTLINE_RADIUS_M)])
            .with_colors([color([200, 200, 220])]),
    )?];
    entities.push(log_static(
        rec,
        &format!("{platform}/joints"),
        &Points3D::new(joints.iter().map(f32s))
            .with_radii([Radius::new_scene_units(JOINT_RADIUS_M)])
            .with_colors(LEG_COLORS.map(color))
            .with_labels((1..=6).map(|i| format!("S{i}"))),
    )?);

    let cfg = &instruments.accelerometer;
    let accelerometer = format!("{platform}/accelerometer");
    // The sensor frame in the platform frame: R_ps = Rz Ry Rx of its orientation, as in the model.
    let sensor_in_platform = rotation(&Vector3::from(cfg.orientation_in_platform_rad));
    log_static(
        rec,
        &accelerometer,
        &Transform3D::from_translation_mat3x3(
            f32s(&Vector3::from(cfg.mount_in_platform_m)),
            mat3(&sensor_in_platform),
        ),
    )?;
    log_static(
        rec,
        &accelerometer,
        &Boxes3D::from_half_sizes([[ACCELEROMETER_HALF_SIZE_M; 3]])
            .with_colors([color([90, 90, 90])])
            .with_labels(["accelerometer"]),
    )?;
    let l = ACCELEROMETER_AXIS_M;
    entities.push(log_static(
        rec,
        &accelerometer,
        &Arrows3D::from_vectors([[l, 0.0, 0.0], [0.0, l, 0.0], [0.0, 0.0, l]])
            .with_colors([color([255, 0, 0]), color([0, 200, 0]), color([0, 80, 255])])
            .with_labels(["x", "y", "z"]),
    )?);
    Ok(entities)
}

/// Logs the motion at the decimated `ticks`: the platform's pose (its transform from the platform
/// frame to the base frame, from the true pose `Sample.pose`), each slider's box at its encoder
/// position `Sample.q_m`, and each leg from the slider's ball joint to the platform's (base frame).
/// Returns the entity paths.
pub(crate) fn log_motion(
    rec: &RecordingStream,
    root: &str,
    p: &Platform,
    samples: &[Sample],
    ticks: &[usize],
) -> Result<Vec<String>, RerunError> {
    if ticks.is_empty() {
        return Ok(Vec::new());
    }
    let base = format!("{root}/world/base");
    let time = || TimeColumn::new_duration_secs(SIM_TIME, ticks.iter().map(|&k| samples[k].time_s));
    let poses: Vec<(Vector3<f64>, Matrix3<f64>)> = ticks
        .iter()
        .map(|&k| position_rotation(&samples[k].pose))
        .collect();

    let platform = format!("{base}/platform");
    let columns = at(
        &platform,
        Transform3D::update_fields()
            .with_many_translation(poses.iter().map(|(t, _)| f32s(t)))
            .with_many_mat3x3(poses.iter().map(|(_, r)| mat3(r)))
            .columns_of_unit_batches(),
    )?;
    at(
        &platform,
        rec.send_columns(platform.as_str(), [time()], columns),
    )?;
    let mut entities = vec![platform];

    for (i, joint) in p.joints().iter().enumerate() {
        let n = i + 1;
        let q = |k: usize| samples[k].q_m[i];
        let slider = format!("{base}/sliders/{n}");
        let columns = at(
            &slider,
            Boxes3D::update_fields()
                .with_centers(
                    ticks
                        .iter()
                        .map(|&k| f32s(&slider_box_center_in_base(p, i, q(k)))),
                )
                .columns_of_unit_batches(),
        )?;
        at(
            &slider,
            rec.send_columns(slider.as_str(), [time()], columns),
        )?;

        let leg = format!("{base}/legs/{n}");
        let strips = ticks.iter().zip(&poses).map(|(&k, (position, r))| {
            let upper = position + r * joint.joint_in_platform_m;
            vec![f32s(&slider_joint_in_base(p, i, q(k))), f32s(&upper)]
        });
        let columns = at(
            &leg,
            LineStrips3D::update_fields()
                .with_strips(strips)
                .columns_of_unit_batches(),
        )?;
        at(&leg, rec.send_columns(leg.as_str(), [time()], columns))?;
        entities.extend([slider, leg]);
    }
    Ok(entities)
}
