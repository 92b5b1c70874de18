//! What a script reads each tick: the `Observation` (`obs` in step), the planned `Reference` and
//! the `Command` a step returns, as read-only properties.

use rhai::Engine;
use sim_control::{Command, Observation, Reference};

use super::{doc, getter};
use crate::types::Vec6;

pub(super) fn register(engine: &mut Engine) {
    observation(engine);
    reference(engine);
    command(engine);
}

/// Registers `Observation`, what a step reads at a tick, and its properties.
fn observation(engine: &mut Engine) {
    engine.register_type_with_name::<Observation>("Observation");
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "time_s",
        "float",
        "Time of this tick (s), from the start of the run.",
        |o| o.time_s
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "dt_s",
        "float",
        "The servo period (s).",
        |o| o.dt_s
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "force_limit_n",
        "float",
        "The largest force the drive chain in use can command per slider (N).",
        |o| o.chain.force_limit_n
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "force_step_n",
        "float",
        "One step of the drive chain's command (N): a DAC count, or one per mille on EtherCAT.",
        |o| o.chain.force_step_n
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "q_m",
        "Vec6",
        "Slider positions measured by the encoders (m).",
        |o| Vec6(o.q_m)
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "q_dot_m_per_s",
        "Vec6",
        "The servo's velocity estimates of the sliders (m/s).",
        |o| Vec6(o.q_dot_m_per_s)
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "reference",
        "Reference",
        "The planned motion at this tick.",
        |o| o.reference
    );
    getter!(
        engine,
        Observation,
        "obs: Observation",
        "previous",
        "Command",
        "The command returned at the previous tick.",
        |o| o.previous
    );
}

/// Registers `Reference`, the planned motion at a time, and its properties.
fn reference(engine: &mut Engine) {
    engine.register_type_with_name::<Reference>("Reference");
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "time_s",
        "float",
        "The time this reference belongs to (s).",
        |r| r.time_s
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "pose",
        "Vec6",
        "Planned pose [x, y, z (m); alpha, beta, gamma (rad)].",
        |r| Vec6(r.pose)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "pose_rate",
        "Vec6",
        "Its time derivative (m/s; rad/s of the Euler angles).",
        |r| Vec6(r.pose_rate)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "pose_acc",
        "Vec6",
        "Its second time derivative.",
        |r| Vec6(r.pose_acc)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "twist",
        "Vec6",
        "Planned twist [v (m/s); omega (rad/s)], base frame.",
        |r| Vec6(r.twist)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "accel",
        "Vec6",
        "Planned [a (m/s^2); omega_dot (rad/s^2)], base frame.",
        |r| Vec6(r.accel)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "q_m",
        "Vec6",
        "Planned slider positions (m).",
        |r| Vec6(r.q_m)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "q_dot_m_per_s",
        "Vec6",
        "Planned slider speeds J twist (m/s).",
        |r| Vec6(r.q_dot_m_per_s)
    );
    getter!(
        engine,
        Reference,
        "reference: Reference",
        "q_ddot_m_per_s2",
        "Vec6",
        "Planned slider accelerations (m/s^2), eq. (12).",
        |r| Vec6(r.q_ddot_m_per_s2)
    );
}

/// Registers `Command`, the slider forces a step returns: its constructor and properties.
fn command(engine: &mut Engine) {
    engine.register_type_with_name::<Command>("Command");
    doc!(
        engine,
        "command",
        ["feedback_n: Vec6", "feedforward_n: Vec6", "Command"],
        "Six slider forces (N) split into the servo law's feedback and the model's feedforward.",
        |fb: Vec6, ff: Vec6| Command {
            feedback_n: fb.0,
            feedforward_n: ff.0
        }
    );
    getter!(
        engine,
        Command,
        "command: Command",
        "feedback_n",
        "Vec6",
        "The servo law's forces (N).",
        |c| Vec6(c.feedback_n)
    );
    getter!(
        engine,
        Command,
        "command: Command",
        "feedforward_n",
        "Vec6",
        "The model's feedforward forces (N).",
        |c| Vec6(c.feedforward_n)
    );
}
