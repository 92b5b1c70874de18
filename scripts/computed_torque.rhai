// Task-space computed torque: the model linearises the platform, a PD places its error dynamics.
//
//   X from forward kinematics of the encoders, X_dot = J^-1 q_dot
//   a_cmd = a_ref + kd (twist_ref - twist) + kp e_X
//   F = inverse_dynamics(X, X_dot, a_cmd)
//
// e_X is the pose error as a twist-like vector: the position error, and the Euler-angle error mapped
// to an angular displacement (E(X) applied to the angle differences, small angles). With an exact
// model every direction of the platform then follows e_ddot + kd e_dot + kp e = 0, whatever the pose.
// The command is split into the model's force for the reference acceleration (feedforward) and
// the rest (feedback).

/// Parameter defaults; override any with `--set name=value`.
fn params() {
    let w = 2.0 * PI() * 25.0;    // 25 Hz error dynamics in every task-space direction
    #{
        kp_per_s2: w * w,
        kd_per_s: 2.0 * 0.8 * w,
        model_mass_error: 0.0,    // relative error of every mass in the model
    }
}

fn init(p) {
    let a = p.model_mass_error;
    #{
        model: model(#{ plate: a, payload: a, leg: a, slider: a }),
        pose: reference_at(0.0).pose,   // forward kinematics starts from the last pose found
    }
}

fn step(obs, p) {
    let r = obs.reference;
    let pose = this.model.forward_kinematics(obs.q_m, this.pose);
    this.pose = pose;
    let twist = solve(this.model.jacobian(pose), obs.q_dot_m_per_s);
    let e_x = twist_from_pose_rates(pose, r.pose - pose);
    let a_cmd = r.accel + (r.twist - twist) * p.kd_per_s + e_x * p.kp_per_s2;
    let total = this.model.inverse_dynamics(pose, twist, a_cmd);
    let feedforward = this.model.inverse_dynamics(pose, twist, r.accel);
    command(total - feedforward, feedforward)
}
