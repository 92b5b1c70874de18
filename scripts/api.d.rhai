module static;

op *(Mat6, Mat6) -> Mat6;

op *(Mat6, Vec6) -> Vec6;

op *(Vec6, float) -> Vec6;

op *(Vec6, int) -> Vec6;

op *(float, Vec6) -> Vec6;

op *(int, Vec6) -> Vec6;

/// Element by element product.
op *(Vec6, Vec6) -> Vec6;

op +(Vec6, Vec6) -> Vec6;

op -(Vec6) -> Vec6;

op -(Vec6, Vec6) -> Vec6;

op /(Vec6, float) -> Vec6;

op /(Vec6, int) -> Vec6;

/// Element by element quotient.
op /(Vec6, Vec6) -> Vec6;

op ==(Vec6, Vec6) -> bool;

/// |v| element by element.
fn abs(v: Vec6) -> Vec6;

/// The acceleration [a; omega_dot] (base frame) from the pose, its rate and its second derivative.
fn accel_from_pose_rates(pose: Vec6, pose_rate: Vec6, pose_acc: Vec6) -> Vec6;

/// Each value clamped to [lo, hi].
fn clamp(v: Vec6, lo: float, hi: float) -> Vec6;

/// Six slider forces (N) split into the servo law's feedback and the model's feedforward.
fn command(feedback_n: Vec6, feedforward_n: Vec6) -> Command;

/// The dot product.
fn dot(a: Vec6, b: Vec6) -> float;

/// Six copies of x.
fn fill(x: float) -> Vec6;

/// The largest force a drive can deliver (N): the analogue full scale.
fn force_limit_n(model: Model) -> float;

/// The pose whose sliders are at q_m, by Newton-Raphson from start_pose (1e-12 m).
fn forward_kinematics(model: Model, q_m: Vec6, start_pose: Vec6) -> Vec6;

/// A 5x5 rule table: rules[i][j] is the output for input x in set i and y in set j
/// (sets NB, NS, ZE, PS, PB). Checked once here.
fn fuzzy_table(rules: array) -> FuzzyTable;

/// The entry at (row, column), 0-5.
fn get(m: Mat6, row: int, column: int) -> float;

/// Planned [a (m/s^2); omega_dot (rad/s^2)], base frame.
fn get accel(_: Reference) -> Vec6;

/// The servo period (s).
fn get dt_s(_: Observation) -> float;

/// The servo law's forces (N).
fn get feedback_n(_: Command) -> Vec6;

/// The model's feedforward forces (N).
fn get feedforward_n(_: Command) -> Vec6;

/// The largest force the drive chain in use can command per slider (N).
fn get force_limit_n(_: Observation) -> float;

/// One step of the drive chain's command (N): a DAC count, or one per mille on EtherCAT.
fn get force_step_n(_: Observation) -> float;

/// Planned pose [x, y, z (m); alpha, beta, gamma (rad)].
fn get pose(_: Reference) -> Vec6;

/// Its second time derivative.
fn get pose_acc(_: Reference) -> Vec6;

/// Its time derivative (m/s; rad/s of the Euler angles).
fn get pose_rate(_: Reference) -> Vec6;

/// The command returned at the previous tick.
fn get previous(_: Observation) -> Command;

/// Planned slider accelerations (m/s^2), eq. (12).
fn get q_ddot_m_per_s2(_: Reference) -> Vec6;

/// The servo's velocity estimates of the sliders (m/s).
fn get q_dot_m_per_s(_: Observation) -> Vec6;

/// Planned slider speeds J twist (m/s).
fn get q_dot_m_per_s(_: Reference) -> Vec6;

/// Slider positions measured by the encoders (m).
fn get q_m(_: Observation) -> Vec6;

/// Planned slider positions (m).
fn get q_m(_: Reference) -> Vec6;

/// The planned motion at this tick.
fn get reference(_: Observation) -> Reference;

/// Time of this tick (s), from the start of the run.
fn get time_s(_: Observation) -> float;

/// The time this reference belongs to (s).
fn get time_s(_: Reference) -> float;

/// Planned twist [v (m/s); omega (rad/s)], base frame.
fn get twist(_: Reference) -> Vec6;

/// The 6x6 identity.
fn identity6() -> Mat6;

fn index$get$(_: Vec6, _: int) -> EvalAltResult>>;

fn index$set$(_: Vec6, _: int, _: float) -> EvalAltResult>>;

fn index$set$(_: Vec6, _: int, _: int) -> EvalAltResult>>;

/// Fuzzy inference for each of six (x, y) pairs.
fn infer(table: FuzzyTable, x: Vec6, y: Vec6) -> Vec6;

/// Fuzzy inference: product of the memberships, weighted average of the rules.
fn infer(table: FuzzyTable, x: float, y: float) -> float;

/// The inverse; an error if the matrix is singular.
fn inverse(m: Mat6) -> Mat6;

/// The six slider forces (N) that move the platform along pose, twist [v; omega] and accel
/// [a; omega_dot] (base frame): the virtual-work inverse dynamics, eqs. (21)-(25).
fn inverse_dynamics(model: Model, pose: Vec6, twist: Vec6, accel: Vec6) -> Vec6;

/// Joint-space inverse dynamics: the forces (N) for slider positions, speeds and accelerations
/// (the pose by forward kinematics from start_pose).
fn inverse_dynamics_joint(model: Model, q_m: Vec6, q_dot_m_per_s: Vec6, q_ddot_m_per_s2: Vec6, start_pose: Vec6) -> Vec6;

/// The slider positions (m) of a pose (closed form).
fn inverse_kinematics(model: Model, pose: Vec6) -> Vec6;

/// The Jacobian J of eq. (4) at pose: slider speeds = J twist.
fn jacobian(model: Model, pose: Vec6) -> Mat6;

fn len(_: Vec6) -> int;

/// Update factor of a first-order low-pass sampled every dt_s: 1 - exp(-2 pi f dt).
/// Use as y = y + (x - y) * alpha.
fn lowpass_alpha(cutoff_hz: float, dt_s: float) -> float;

/// The largest |v_i|.
fn max_abs(v: Vec6) -> float;

/// Memberships of x (normalised to [-1, 1]) in NB, NS, ZE, PS, PB: triangles centred on
/// -1, -0.5, 0, 0.5, 1, the outer two held at 1 beyond the ends; they sum to 1.
fn memberships5(x: float) -> array;

/// The controller's model: the run's platform, exactly.
fn model() -> Model;

/// The run's platform with relative mass errors, e.g. #{ payload: 0.1, leg: -0.05 }
/// (keys plate, payload, leg, slider; +0.1 = 10 % heavy; inertias scale with mass).
fn model(mass_errors: map) -> Model;

/// The Euclidean norm.
fn norm(v: Vec6) -> float;

/// The programmed pose at run time time_s (s): the motion's, held during the hold. A host's
/// feedforward starts from these points; the servo's reference may be a spline through them.
fn programmed_pose_at(time_s: float) -> Vec6;

/// The planned motion at run time time_s (s), known in advance as on a motion controller's host.
fn reference_at(time_s: float) -> Reference;

/// The boundary-layer switching function: each value clamped to [-1, 1] (x = s / phi).
fn sat(x: Vec6) -> Vec6;

/// x clamped to [-1, 1].
fn sat(x: float) -> float;

/// Saturation: each value clamped to [-limit, limit].
fn sat(v: Vec6, limit: float) -> Vec6;

/// x clamped to [-limit, limit].
fn sat(x: float, limit: float) -> float;

/// -1, 0 or +1 for each value.
fn sign(v: Vec6) -> Vec6;

/// x with m x = b (LU); an error if m is singular.
fn solve(m: Mat6, b: Vec6) -> Vec6;

/// The slider forces (N) that hold the platform still at pose against gravity.
fn static_forces(model: Model, pose: Vec6) -> Vec6;

/// The sum of the six values.
fn sum(v: Vec6) -> float;

/// The six values as an array of numbers.
fn to_array(v: Vec6) -> array;

fn to_debug(_: Vec6) -> string;

fn to_string(_: Vec6) -> string;

/// The transpose.
fn transpose(m: Mat6) -> Mat6;

/// The twist [v; omega] (base frame) of a pose moving at pose_rate (Euler-angle rates).
fn twist_from_pose_rates(pose: Vec6, pose_rate: Vec6) -> Vec6;

/// A Vec6 from an array of six numbers.
fn vec6(values: array) -> Vec6;

/// Six numbers: slider 1-6 values (index 0-5), or a pose, twist or acceleration.
fn vec6(a: float, b: float, c: float, d: float, e: float, f: float) -> Vec6;

/// Six zeros.
fn zeros() -> Vec6;


