// The script API: every function, operator, property and indexer a controller script can use.
// Generated from the engine's registrations (SIM_UPDATE_API=1 cargo test -p sim-script --test
// api_definitions); never edit it by hand. scripts/README.md walks through a controller.
//
//   fn f(a: A, b: B) -> R;        a function; a.f(b) is the same call as f(a, b)
//   op +(A, B) -> R;              an operator
//   property T.name: R;           read as value.name
//   index T[i: int] -> R;         read as value[i]
//   index T[i: int] = x: X;       written as value[i] = x
//
// Types: float, int, bool, string, array, map, and the API's own Vec6, Mat6, Observation,
// Reference, Command, Model, FuzzyTable and Choice. Rhai's standard functions on numbers, strings,
// arrays and maps (abs, floor, round, PI, len, push, ...) are there too and not listed here.

op *(Mat6, Mat6) -> Mat6;

op *(Mat6, Vec6) -> Vec6;

/// Element by element product.
op *(Vec6, Vec6) -> Vec6;

op *(Vec6, float) -> Vec6;

op *(Vec6, int) -> Vec6;

op *(float, Vec6) -> Vec6;

op *(int, Vec6) -> Vec6;

op +(Vec6, Vec6) -> Vec6;

op -(Vec6) -> Vec6;

op -(Vec6, Vec6) -> Vec6;

/// Element by element quotient.
op /(Vec6, Vec6) -> Vec6;

op /(Vec6, float) -> Vec6;

op /(Vec6, int) -> Vec6;

op ==(Vec6, Vec6) -> bool;

/// |v| element by element.
fn abs(v: Vec6) -> Vec6;

/// The acceleration [a; omega_dot] (base frame) from the pose, its rate and its second derivative.
fn accel_from_pose_rates(pose: Vec6, pose_rate: Vec6, pose_acc: Vec6) -> Vec6;

/// A text parameter with its allowed values, for params(): choice("paper", ["paper", "full_rate"]).
/// The host checks the default, every override and every change against them.
fn choice(default: string, allowed: array) -> Choice;

/// Each value clamped to [lo, hi]; an error if lo > hi or a bound is NaN.
fn clamp(v: Vec6, lo: float, hi: float) -> Vec6;

/// Six slider forces (N) split into the servo law's feedback and the model's feedforward.
fn command(feedback_n: Vec6, feedforward_n: Vec6) -> Command;

/// One count of the motion controller's 16-bit DAC over the analogue full scale, as a force
/// (N): the unit of a PMAC's servo output, whatever chain the run models (obs.force_step_n
/// is the chain's own step: the same count on the analogue chain, one per mille on EtherCAT).
fn dac_count_n(model: Model) -> float;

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

/// The 6x6 identity.
fn identity6() -> Mat6;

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

fn len(v: Vec6) -> int;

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

/// Saturation: each value clamped to [-limit, limit]; an error if limit < 0 or NaN.
fn sat(v: Vec6, limit: float) -> Vec6;

/// The boundary-layer switching function: each value clamped to [-1, 1] (x = s / phi).
fn sat(x: Vec6) -> Vec6;

/// x clamped to [-1, 1].
fn sat(x: float) -> float;

/// x clamped to [-limit, limit]; an error if limit < 0 or NaN.
fn sat(x: float, limit: float) -> float;

/// The servo period (s): in init, the period the run will tick at (design a filter there);
/// in step, this tick's obs.dt_s.
fn servo_period_s() -> float;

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

fn to_debug(v: Vec6) -> string;

fn to_string(v: Vec6) -> string;

/// The transpose.
fn transpose(m: Mat6) -> Mat6;

/// The twist [v; omega] (base frame) of a pose moving at pose_rate (Euler-angle rates).
fn twist_from_pose_rates(pose: Vec6, pose_rate: Vec6) -> Vec6;

/// Six numbers: slider 1-6 values (index 0-5), or a pose, twist or acceleration.
fn vec6(a: float, b: float, c: float, d: float, e: float, f: float) -> Vec6;

/// A Vec6 from an array of six numbers.
fn vec6(values: array) -> Vec6;

/// Six zeros.
fn zeros() -> Vec6;

/// The servo law's forces (N).
property Command.feedback_n: Vec6;

/// The model's feedforward forces (N).
property Command.feedforward_n: Vec6;

/// The servo period (s).
property Observation.dt_s: float;

/// The largest force the drive chain in use can command per slider (N).
property Observation.force_limit_n: float;

/// One step of the drive chain's command (N): a DAC count, or one per mille on EtherCAT.
property Observation.force_step_n: float;

/// The command returned at the previous tick.
property Observation.previous: Command;

/// The servo's velocity estimates of the sliders (m/s).
property Observation.q_dot_m_per_s: Vec6;

/// Slider positions measured by the encoders (m).
property Observation.q_m: Vec6;

/// The planned motion at this tick.
property Observation.reference: Reference;

/// Time of this tick (s), from the start of the run.
property Observation.time_s: float;

/// Planned [a (m/s^2); omega_dot (rad/s^2)], base frame.
property Reference.accel: Vec6;

/// Planned pose [x, y, z (m); alpha, beta, gamma (rad)].
property Reference.pose: Vec6;

/// Its second time derivative.
property Reference.pose_acc: Vec6;

/// Its time derivative (m/s; rad/s of the Euler angles).
property Reference.pose_rate: Vec6;

/// Planned slider accelerations (m/s^2), eq. (12).
property Reference.q_ddot_m_per_s2: Vec6;

/// Planned slider speeds J twist (m/s).
property Reference.q_dot_m_per_s: Vec6;

/// Planned slider positions (m).
property Reference.q_m: Vec6;

/// The time this reference belongs to (s).
property Reference.time_s: float;

/// Planned twist [v (m/s); omega (rad/s)], base frame.
property Reference.twist: Vec6;

/// v[i]: the value of slider i + 1 (i = 0-5); any other index is an error.
index Vec6[i: int] -> float;

/// v[i] = x: sets the value at index i (0-5).
index Vec6[i: int] = x: float;

index Vec6[i: int] = x: int;
