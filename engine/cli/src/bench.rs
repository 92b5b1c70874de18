//! `sim bench`: steps per second of each plant and the cost of the model's hot paths, measured here.
//! (The criterion benches, `cargo bench`, give the same with confidence intervals.)

use std::hint::black_box;
use std::time::Instant;

use anyhow::Result;
use nalgebra::Vector6;
use sim_model::dynamics::{inverse_dynamics, task_space_terms};
use sim_model::kinematics::inverse_kinematics;
use sim_plant::validate::{paper_motion, planned};
use sim_plant::{PlantKind, PlantSettings, build_plant};

use sim_control::run::ClosedLoop;
use sim_control::{Command, Observation, Plan};
use sim_lab::{ControllerChoice, SimBackend};
use sim_plant::{Rig, RigConfig};
use std::sync::Arc;

use crate::options::PlatformArgs;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub platform: PlatformArgs,
    /// Simulated seconds per plant measurement.
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
}

/// Median of `rounds` timings of `n` calls, in seconds per call.
fn per_call(rounds: usize, n: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..rounds)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..n {
                f();
            }
            t.elapsed().as_secs_f64() / n as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[rounds / 2]
}

pub fn run(args: &Args) -> Result<()> {
    let p = args.platform.load()?;
    let s = PlantSettings::default();
    let m = paper_motion(&p, 0.01);
    let sample = m.sample(0.37);
    say!("model (median of 11 rounds):");
    let ik = per_call(11, 20_000, || {
        let _configuration = black_box(inverse_kinematics(black_box(&p), black_box(&sample.pose)));
    });
    say!(
        "  inverse kinematics, six legs   {:>8.3} us   (target <= 0.2 us)",
        ik * 1e6
    );
    let mut json = vec![measure(
        "inverse_kinematics",
        ik,
        "s_per_call",
        Some(0.2e-6),
    )];
    let id = per_call(11, 20_000, || {
        let _forces = black_box(inverse_dynamics(
            black_box(&p),
            &sample.pose,
            &sample.twist,
            &sample.accel,
        ));
    });
    say!(
        "  inverse dynamics               {:>8.3} us   (target <= 2 us)",
        id * 1e6
    );
    json.push(measure("inverse_dynamics", id, "s_per_call", Some(2e-6)));
    let ts = per_call(11, 20_000, || {
        let _terms = black_box(task_space_terms(black_box(&p), &sample.pose, &sample.twist));
    });
    say!("  M_X, V_X X_dot, G_X assembled  {:>8.3} us", ts * 1e6);
    json.push(measure("task_space_terms", ts, "s_per_call", None));
    // Open loop over 0.5 s windows (the mechanism is unstable; the model keeps it on its path that long),
    // forces precomputed so only set_forces + step are timed.
    let window = (0.5 / s.rapier.dt_s).round() as usize;
    let forces: Vec<Vector6<f64>> = (0..window)
        .map(|k| planned(&p, &m, (k as f64 + 0.5) * s.rapier.dt_s).map(|x| x.force_n))
        .collect::<Result<_, _>>()?;
    let windows = (args.seconds / 0.5).ceil().max(1.0) as usize;
    let s0 = m.sample(0.0);
    say!("plants, open loop on z = 10 mm cos(pi t) with the model's forces, {windows} x 0.5 s:");
    for (kind, target) in [
        (PlantKind::Rapier, 20_000.0),
        (PlantKind::Reduced, 200_000.0),
    ] {
        let mut elapsed = 0.0;
        for _ in 0..windows {
            let mut plant = build_plant(kind, &p, &s, &s0.pose, &s0.twist)?;
            let t = Instant::now();
            for f in &forces {
                plant.set_forces(f)?;
                plant.step()?;
            }
            elapsed += t.elapsed().as_secs_f64();
        }
        let per_step = elapsed / (windows * window) as f64;
        say!(
            "  {:<8} {:>10.0} steps/s  ({:.2} us per step, {:.0} x real time; target >= {target:.0})",
            kind.name(),
            1.0 / per_step,
            per_step * 1e6,
            s.rapier.dt_s / per_step
        );
        json.push(measure(
            &format!("plant_{}", kind.name()),
            1.0 / per_step,
            "steps_per_s",
            Some(target),
        ));
    }
    json.extend(closed_loop(&p, &m, args.seconds)?);
    crate::emit_json(&serde_json::json!({ "measurements": json }));
    Ok(())
}

/// One measurement for `--json`: what, the value in `unit`, and the target it is held to (a
/// most for a time, a least for a rate).
fn measure(name: &str, value: f64, unit: &str, target: Option<f64>) -> serde_json::Value {
    serde_json::json!({ "name": name, "value": value, "unit": unit, "target": target })
}

/// The whole loop on the rapier plant (read, controller, write: drives, plant, instruments) for each
/// controller, and the controller's own cost per tick on recorded observations.
fn closed_loop(
    p: &sim_model::Platform,
    m: &sim_model::Motion,
    seconds: f64,
) -> Result<Vec<serde_json::Value>> {
    let mut json = Vec::new();
    let plan = Arc::new(Plan::new(p.clone(), m.clone(), 0.0));
    let dt = PlantSettings::default().rapier.dt_s;
    let ticks = (seconds / dt).round().max(1.0) as usize;
    // The platform's analogue chain, as the controller sees it on the simulated rig.
    let (force_limit_n, force_step_n) =
        sim_plant::drive::DriveConfig::from_platform(p).chain_limits();
    let chain = sim_control::ChainLimits {
        force_limit_n,
        force_step_n,
    };
    let observations: Vec<Observation> = (0..ticks.min(5000))
        .map(|k| {
            let reference = plan.at(k as f64 * dt)?;
            Ok(Observation {
                time_s: k as f64 * dt,
                dt_s: dt,
                chain,
                q_m: reference.q_m,
                q_dot_m_per_s: reference.q_dot_m_per_s,
                reference,
                previous: Command::default(),
            })
        })
        .collect::<Result<_, sim_model::KinematicsError>>()?;
    say!("closed loop on the rapier plant, z = 10 mm cos(pi t), {seconds} s each:");
    // Every shipped script beside its native twin, the names in one column.
    let names = ControllerChoice::shipped_with_twins();
    let width = names.iter().map(String::len).max().unwrap_or(0);
    for name in names {
        let choice = ControllerChoice::parse(&name)?;
        let params = choice.defaults()?;
        let rig = Rig::new(
            p,
            &RigConfig::default_for(p)?,
            &plan.start_pose(),
            &Vector6::zeros(),
        )?;
        let mut backend = SimBackend::new(rig, "rapier");
        let mut controller = choice.build(&params, &plan, dt)?;
        let mut lp = ClosedLoop::new(&plan);
        lp.start(&mut backend)?;
        let t = Instant::now();
        for _ in 0..ticks {
            lp.tick(&mut backend, controller.as_mut())?;
        }
        let per_tick = t.elapsed().as_secs_f64() / ticks as f64;
        let mut alone = choice.build(&params, &plan, dt)?;
        let t = Instant::now();
        for o in &observations {
            black_box(alone.step(o)?);
        }
        let law = t.elapsed().as_secs_f64() / observations.len() as f64;
        say!(
            "  {name:<width$} {:>8.0} steps/s ({:.1} x real time; target >= 10000 with a Rhai law); the law alone {:>7.2} us per tick",
            1.0 / per_tick,
            dt / per_tick,
            law * 1e6
        );
        json.push(measure(
            &format!("closed_loop_{name}"),
            1.0 / per_tick,
            "steps_per_s",
            Some(10_000.0),
        ));
        json.push(measure(&format!("law_{name}"), law, "s_per_tick", None));
    }
    Ok(json)
}
