//! `sim check [PLATFORM]`: validate a description and print what a user needs to know about it.

use std::path::PathBuf;

use anyhow::Result;
use nalgebra::Vector6;
use sim_model::dynamics::static_forces;
use sim_model::kinematics::{check_pose, condition_number, inverse_kinematics, jacobian};
use sim_model::motion::reachable_extent;
use sim_model::{Axis, Platform};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Platform description (TOML); assets/platform.toml (here, else built in) when omitted.
    #[arg(value_name = "PLATFORM", conflicts_with = "platform_flag")]
    pub platform: Option<PathBuf>,
    /// The same, as the other commands take it.
    #[arg(long = "platform", value_name = "FILE")]
    pub platform_flag: Option<PathBuf>,
    /// Also check a rig (a shipped one, ideal or zhai2024, or a rig file) and print how the
    /// machine as built differs from the drawing.
    #[arg(long)]
    pub rig: Option<String>,
}

/// The machine as built against its drawing: per slider, and the home pose it takes at the
/// drawing's home slider positions.
fn print_rig(name: &str, platform: Option<&std::path::Path>) -> Result<()> {
    let m = sim_lab::machine::RigSelection::named(name).machine()?;
    let drawing = sim_lab::machine::drawing(platform, &m, None)?;
    let built = m.true_platform(&drawing)?;
    say!("rig: {} (valid): {}", m.source, m.title);
    say!("drawing: {}", drawing.source());
    let kf = drawing.actuation().force_constant_n_per_a;
    say!(
        "{:<6} {:>10} {:>9} {:>9} {:>9} {:>10} {:>9} {:>9} {:>9} {:>9}",
        "slider",
        "mass kg",
        "Kf N/A",
        "F_c N",
        "b N s/m",
        "cogging N",
        "cable N",
        "gain",
        "ff gain",
        "ff bias N"
    );
    for (i, s) in m.sliders.iter().enumerate() {
        let cogging: f64 = s.cogging.harmonics.iter().map(|h| h.amplitude_n).sum();
        say!(
            "{:<6} {:>10.3} {:>9.2} {:>9.3} {:>9.2} {:>10.3} {:>9.3} {:>9.4} {:>9.4} {:>9.3}",
            i + 1,
            built.joints()[i].slider_mass_kg,
            s.force_constant_n_per_a.unwrap_or(kf),
            s.friction.coulomb_n,
            s.friction.viscous_n_s_per_m,
            cogging,
            s.cable.drag_n,
            s.chain.gain,
            s.chain.feedforward_gain,
            s.chain.feedforward_offset_n
        );
    }
    let pose =
        sim_model::kinematics::forward_kinematics(&built, &drawing.home_q_m(), &drawing.home())?;
    let d = pose - drawing.home();
    say!(
        "home as built, at the drawing's home slider positions: dx {:.1} um, dy {:.1} um, dz {:.1} um, dalpha {:.1} urad, dbeta {:.1} urad, dgamma {:.1} urad",
        d[0] * 1e6,
        d[1] * 1e6,
        d[2] * 1e6,
        d[3] * 1e6,
        d[4] * 1e6,
        d[5] * 1e6
    );
    let lab = &m.measurement;
    let stated: Vec<String> = lab
        .quantities()
        .into_iter()
        .filter(|(_, q)| q.u > 0.0)
        .map(|(name, q)| format!("{name} {} (u {})", q.value, q.u))
        .collect();
    say!(
        "calibration laboratory ([measurement]): {}; frame {}; floor {}",
        if stated.is_empty() {
            "no uncertain source (the budget holds only the noise)".to_string()
        } else {
            format!(
                "{} sources with an uncertainty: {}",
                stated.len(),
                stated.join(", ")
            )
        },
        if lab.frame.is_some() {
            "modelled"
        } else {
            "rigid"
        },
        lab.ground_noise_level
            .map_or("still".to_string(), |l| format!(
                "noise level {l} (Peterson)"
            ))
    );
    Ok(())
}

/// Search spans for the reachable range: well beyond any 6-PSS of this size.
const SEARCH_SPAN_M: f64 = 0.6;
const SEARCH_SPAN_RAD: f64 = 0.8;

fn fmt6(v: &Vector6<f64>, scale: f64, prec: usize) -> String {
    v.iter()
        .map(|x| format!("{:>9.prec$}", x * scale))
        .collect::<Vec<_>>()
        .join("")
}

/// Why a pose just past the reachable edge fails, in words.
fn edge_reason(p: &Platform, axis: Axis, offset: f64) -> String {
    let mut pose = p.home();
    pose[axis.index()] += offset;
    match inverse_kinematics(p, &pose) {
        Err(e) => e.to_string(),
        Ok(cfg) => match check_pose(p, &cfg) {
            Err(e) => e.to_string(),
            Ok(_) => "no limit within the search span".to_string(),
        },
    }
}

pub fn run(mut args: Args) -> Result<()> {
    if args.platform.is_none() {
        args.platform = args.platform_flag.take();
    }
    let p = crate::options::load_platform(args.platform.as_deref(), None)?;
    // A bad rig is refused before anything is printed.
    if let Some(rig) = &args.rig {
        sim_lab::machine::RigSelection::named(rig).machine()?;
    }
    let a = &p.actuation();
    let mut json = serde_json::json!({
        "platform": p.source(),
        "force_limit_n": a.force_limit_n(),
        "current_limit_a": a.current_limit_a(),
        "home_pose": v6(&p.home()),
        "home_q_m": v6(&p.home_q_m()),
    });
    print_platform(&p);
    say!("");
    say!(
        "reachable range from home (stroke, reach, |n.e| >= {}, condition number <= {}):",
        p.limits().min_leg_rail_cos,
        p.limits().max_condition_number
    );
    say!(
        "{:<6} {:>11} {:>11} {:>10} {:>10} {:>9}  limited by (minus side | plus side)",
        "axis",
        "minus",
        "plus",
        "Table 1",
        "min |n.e|",
        "max cond"
    );
    let mut ranges = Vec::new();
    let mut worst_cos = f64::INFINITY;
    let mut worst_cond: f64 = 0.0;
    for axis in Axis::ALL {
        let (range, min_cos, max_cond) = axis_range(&p, axis);
        worst_cos = worst_cos.min(min_cos);
        worst_cond = worst_cond.max(max_cond);
        ranges.push(range);
    }
    say!(
        "over all single-axis ranges: min |n.e| {worst_cos:.3}, max condition number {worst_cond:.3}"
    );
    say!("");
    json["ranges"] = ranges.into();
    json["min_leg_rail_cos"] = worst_cos.into();
    json["max_condition_number"] = worst_cond.into();
    json["static_forces_n"] = static_forces_at_home(&p)?;
    if let Some(rig) = &args.rig {
        say!("");
        print_rig(rig, args.platform.as_deref())?;
        json["rig"] = rig.as_str().into();
    }
    crate::emit_json(&json);
    Ok(())
}

/// A vector's six values as a list, for the JSON output.
fn v6(v: &Vector6<f64>) -> Vec<f64> {
    v.iter().copied().collect()
}

/// The platform's masses, force limit and home, as `sim check` prints them first.
fn print_platform(p: &Platform) {
    let a = &p.actuation();
    say!("platform: {} (valid)", p.source());
    say!(
        "moving bodies: plate {:.3} kg, payload {:.3} kg, 6 sliders x {:.3} kg, 6 legs x {:.3} kg ({:.3} m long)",
        p.plate().mass_kg,
        p.payload().mass_kg,
        p.joints()[0].slider_mass_kg,
        p.leg().mass_kg,
        p.joints()[0].leg_length_m
    );
    say!(
        "force limit per slider: {:.2} N ({:.3} A: lowest of motor peak {:.1} A, drive peak {:.1} A, analogue full scale {:.1} V x {:.3} A/V; {:.1} N/A)",
        a.force_limit_n(),
        a.current_limit_a(),
        a.motor_current_peak_a,
        a.drive_current_peak_a,
        a.analog_full_scale_v,
        a.analog_a_per_v,
        a.force_constant_n_per_a
    );
    let h = p.home();
    say!(
        "home pose: x {:.3} mm, y {:.3} mm, z {:.3} mm, alpha {:.3} deg, beta {:.3} deg, gamma {:.3} deg",
        h[0] * 1e3,
        h[1] * 1e3,
        h[2] * 1e3,
        h[3].to_degrees(),
        h[4].to_degrees(),
        h[5].to_degrees()
    );
    say!("home slider positions [mm]:{}", fmt6(&p.home_q_m(), 1e3, 3));
}

/// One axis's reachable range from home, printed as a row of the table: its JSON entry, and the
/// smallest |n.e| and largest condition number over the range.
fn axis_range(p: &Platform, axis: Axis) -> (serde_json::Value, f64, f64) {
    let span = if axis.is_rotation() {
        SEARCH_SPAN_RAD
    } else {
        SEARCH_SPAN_M
    };
    let lo = reachable_extent(p, axis, -1.0, span);
    let hi = reachable_extent(p, axis, 1.0, span);
    // Extremes of the margins over the range, sampled finely.
    let (mut min_cos, mut max_cond) = (f64::INFINITY, 0.0f64);
    for k in 0..=400 {
        let d = -lo + (lo + hi) * k as f64 / 400.0;
        let mut pose = p.home();
        pose[axis.index()] += d;
        if let Ok(cfg) = inverse_kinematics(p, &pose) {
            min_cos = cfg
                .legs
                .iter()
                .map(|l| l.n_dot_e.abs())
                .fold(min_cos, f64::min);
            max_cond = max_cond.max(condition_number(p, &jacobian(&cfg)));
        }
    }
    let (scale, unit, table) = if axis.is_rotation() {
        (
            180.0 / std::f64::consts::PI,
            "deg",
            p.limits().rotation_range_rad[axis.index() - 3],
        )
    } else {
        (1e3, "mm", p.limits().translation_range_m[axis.index()])
    };
    let mark = if lo >= table && hi >= table {
        ""
    } else {
        "  (short of Table 1)"
    };
    let (minus_why, plus_why) = (
        edge_reason(p, axis, -lo - 1e-4 * span),
        edge_reason(p, axis, hi + 1e-4 * span),
    );
    say!(
        "{:<6} {:>8.1} {unit:<3}{:>8.1} {unit:<3}{:>6.0} {unit:<3} {:>10.3} {:>9.3}  {minus_why} | {plus_why}{mark}",
        axis.name(),
        -lo * scale,
        hi * scale,
        table * scale,
        min_cos,
        max_cond,
    );
    let range = serde_json::json!({
        "axis": axis.name(),
        // m for x, y, z; rad for alpha, beta, gamma.
        "unit": if axis.is_rotation() { "rad" } else { "m" },
        "minus": -lo,
        "plus": hi,
        "table_1": table,
        "min_leg_rail_cos": min_cos,
        "max_condition_number": max_cond,
        "limited_by": [minus_why, plus_why],
    });
    (range, min_cos, max_cond)
}

/// The static slider forces at home with no payload, the rated payload and the file's, printed
/// and as JSON.
fn static_forces_at_home(p: &Platform) -> Result<serde_json::Value> {
    let empty = p.with_payload(sim_model::MassProperties::principal(
        0.0,
        p.payload().com_in_body_m,
        Default::default(),
    ))?;
    let rated_mass = p.rated_payload().mass_kg;
    let rated = p.with_payload(p.rated_payload_scaled(rated_mass))?;
    say!("static slider forces at home [N]:");
    say!(
        "  no payload        {}",
        fmt6(&static_forces(&empty, &empty.home())?, 1.0, 3)
    );
    say!(
        "  rated {rated_mass:>5.2} kg    {}",
        fmt6(&static_forces(&rated, &rated.home())?, 1.0, 3)
    );
    if p.payload().mass_kg > 0.0 && p.payload().mass_kg != rated_mass {
        say!(
            "  file's {:>5.2} kg   {}",
            p.payload().mass_kg,
            fmt6(&static_forces(p, &p.home())?, 1.0, 3)
        );
    }
    Ok(serde_json::json!({
        "no_payload": v6(&static_forces(&empty, &empty.home())?),
        "rated_payload_kg": rated_mass,
        "rated_payload": v6(&static_forces(&rated, &rated.home())?),
        "file_payload_kg": p.payload().mass_kg,
        "file_payload": v6(&static_forces(p, &p.home())?),
    }))
}
