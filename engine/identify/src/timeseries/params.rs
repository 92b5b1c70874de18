//! The parameters theta of the regressor form tau = Y theta, their names, units and values on a
//! machine, and what motion excites each.
//!
//! Per slider i: the moving mass m_s,i; the Coulomb level F_c,i (with the cable chain's drag, which
//! has the same smoothed sign, tanh(v / (v_brk / 10)), and cannot be told apart from it); the
//! viscous coefficient b_i (the drawing's and the rig's together); the cable force f0_i at home and
//! its stiffness k_i; for every cogging harmonic the known rig declares, the coefficients a, b of
//! a sin(2 pi n q / p) + b cos(2 pi n q / p) = A sin(2 pi n q / p + phi).
//! The platform with its payload: its mass m, first moments m c (platform frame) and the inertia
//! tensor about the platform origin (platform frame; the tensor's entries, so I_xy is minus the
//! product of inertia). The six identical S-S legs: m_L, m_L d, m_L d^2 and I_t, with d the centre
//! of mass from the lower joint and I_t the transverse inertia about the centre of mass.
//!
//! Three dependencies hold for every motion (see `regressor` and `Parameter::structural`): m_L
//! enters exactly as each slider's mass, I_t exactly as m_L d^2, and J_L = m_L d^2 + I_t as masses
//! at the legs' ends and a share of m_L d. The order of the list is the order of preference when a base
//! set is chosen: a parameter later in the list is the one expressed through the earlier ones.

use nalgebra::{Matrix3, Vector3};
use sim_model::Platform;
use sim_plant::MachineAsBuilt;
use sim_plant::as_built::FrictionModel;

/// What a parameter is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The slider's moving mass m_s,i (kg).
    SliderMass,
    /// Coulomb level of the bearing and the cable drag together.
    Coulomb,
    /// The viscous coefficient b_i, the drawing's and the rig's together (N s/m).
    Viscous,
    /// The cable chain's force f0_i on the slider at home, along +e (N).
    CableForce,
    /// The change k_i of the cable chain's force per metre from home (N/m).
    CableStiffness,
    /// Cogging harmonic of this order: the sine coefficient.
    CoggingSin(u32),
    /// Cogging harmonic of this order: the cosine coefficient.
    CoggingCos(u32),
    /// The mass m of the platform with its payload (kg).
    PlatformMass,
    /// m c along platform axis 0, 1, 2.
    PlatformMoment(usize),
    /// Inertia tensor entry (row, column) about the platform origin, platform frame.
    PlatformInertia(usize, usize),
    /// One leg's mass m_L (kg); the six are alike.
    LegMass,
    /// m_L d, d the leg's centre of mass from its lower joint (kg m).
    LegMoment,
    /// m_L d^2 (kg m^2).
    LegSecondMoment,
    /// I_t, the leg's transverse inertia about its centre of mass (kg m^2).
    LegTransverseInertia,
}

/// One parameter of theta.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// A short name for tables: `m_s3`, `F_c3`, `platform I_zz`.
    pub name: String,
    /// Its unit, for tables (`kg`, `N`, `N s/m`, `kg m^2`).
    pub unit: &'static str,
    /// The slider (0-based) a per-slider parameter belongs to.
    pub slider: Option<usize>,
    /// What it is.
    pub kind: Kind,
    /// A magnitude typical of it, to judge whether its effect on the forces is there at all.
    pub reference: f64,
    /// Why no motion can identify it alone (it enters only in a fixed combination).
    pub structural: Option<&'static str>,
    /// What motion would identify it.
    pub hint: String,
}

/// The platform-frame inertia entries in parameter order.
pub const INERTIA_ENTRIES: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
const AXES: [&str; 3] = ["x", "y", "z"];

/// Cogging harmonic orders the known rig declares (the same list on every slider).
pub fn cogging_orders(known: &MachineAsBuilt) -> Vec<u32> {
    let mut orders: Vec<u32> = known.sliders[0]
        .cogging
        .harmonics
        .iter()
        .map(|h| h.order)
        .collect();
    orders.sort_unstable();
    orders.dedup();
    orders
}

/// The parameter list for a machine whose known rig declares `orders` of cogging.
pub fn parameter_list(known: &MachineAsBuilt) -> Vec<Parameter> {
    let orders = cogging_orders(known);
    let mut list = Vec::new();
    for i in 0..6 {
        add_slider_parameters(&mut list, known, i, &orders);
    }
    add_platform_parameters(&mut list);
    add_leg_parameters(&mut list);
    for p in &mut list {
        p.structural = structural_dependency(p.kind);
    }
    list
}

/// Appends to `list` a parameter that enters no fixed combination (its `structural` is `None`).
fn add(
    list: &mut Vec<Parameter>,
    name: String,
    unit: &'static str,
    slider: Option<usize>,
    kind: Kind,
    reference: f64,
    hint: String,
) {
    list.push(Parameter {
        name,
        unit,
        slider,
        kind,
        reference,
        structural: None,
        hint,
    });
}

/// Appends to `list` the parameters of slider `i` (0-based): its mass, friction, cable and a sine
/// and a cosine coefficient per cogging harmonic order in `orders`.
fn add_slider_parameters(
    list: &mut Vec<Parameter>,
    known: &MachineAsBuilt,
    i: usize,
    orders: &[u32],
) {
    let s = i + 1;
    let pitch = known.sliders[i].cogging.pitch_m;
    add(
        list,
        format!("m_s{s}"),
        "kg",
        Some(i),
        Kind::SliderMass,
        1.0,
        format!("accelerate slider {s}"),
    );
    add(
        list,
        format!("F_c{s}"),
        "N",
        Some(i),
        Kind::Coulomb,
        1.0,
        format!("reverse slider {s} (its velocity must change sign, at speed)"),
    );
    add(
        list,
        format!("b_{s}"),
        "N s/m",
        Some(i),
        Kind::Viscous,
        10.0,
        format!("move slider {s} at several speeds"),
    );
    add(
        list,
        format!("f0_{s}"),
        "N",
        Some(i),
        Kind::CableForce,
        1.0,
        format!(
            "move the platform vertically (z) so that its weight and slider {s}'s constant force part"
        ),
    );
    add(
        list,
        format!("k_{s}"),
        "N/m",
        Some(i),
        Kind::CableStiffness,
        10.0,
        format!("move slider {s} over a range of positions"),
    );
    for &n in orders {
        let span = format!(
            "move slider {s} over at least one period of the harmonic ({:.1} mm)",
            pitch / f64::from(n) * 1e3
        );
        add(
            list,
            format!("cog{n}_sin{s}"),
            "N",
            Some(i),
            Kind::CoggingSin(n),
            0.1,
            span.clone(),
        );
        add(
            list,
            format!("cog{n}_cos{s}"),
            "N",
            Some(i),
            Kind::CoggingCos(n),
            0.1,
            span,
        );
    }
}

/// Appends to `list` the platform's parameters: its mass, first moments and inertia entries.
fn add_platform_parameters(list: &mut Vec<Parameter>) {
    add(
        list,
        "platform m".into(),
        "kg",
        None,
        Kind::PlatformMass,
        1.0,
        "move the platform vertically (z)".into(),
    );
    let moment_hint = [
        "a beta or gamma motion",
        "an alpha or gamma motion",
        "alpha or beta motions with x or y",
    ];
    for (k, axis) in AXES.iter().enumerate() {
        add(
            list,
            format!("platform m c_{axis}"),
            "kg m",
            None,
            Kind::PlatformMoment(k),
            0.01,
            format!("add {}", moment_hint[k]),
        );
    }
    let rot = ["alpha", "beta", "gamma"];
    for (r, c) in INERTIA_ENTRIES {
        let hint = if r == c {
            format!("add an {} motion", rot[r])
                .replace("an beta", "a beta")
                .replace("an gamma", "a gamma")
        } else {
            format!("add {} and {} motions together", rot[r], rot[c])
        };
        add(
            list,
            format!("platform I_{}{}", AXES[r], AXES[c]),
            "kg m^2",
            None,
            Kind::PlatformInertia(r, c),
            0.01,
            hint,
        );
    }
}

/// Appends to `list` the legs' parameters: m_L, m_L d, m_L d^2 and I_t.
fn add_leg_parameters(list: &mut Vec<Parameter>) {
    add(
        list,
        "leg m_L".into(),
        "kg",
        None,
        Kind::LegMass,
        0.1,
        "no motion: it enters as each slider's mass".into(),
    );
    add(
        list,
        "leg m_L d".into(),
        "kg m",
        None,
        Kind::LegMoment,
        0.05,
        "accelerate the sliders and the platform together, with the legs swinging".into(),
    );
    add(
        list,
        "leg m_L d^2".into(),
        "kg m^2",
        None,
        Kind::LegSecondMoment,
        0.02,
        "no motion: it acts as masses at the legs' ends".into(),
    );
    add(
        list,
        "leg I_t".into(),
        "kg m^2",
        None,
        Kind::LegTransverseInertia,
        0.01,
        "no motion: it enters only with m_L d^2".into(),
    );
}

/// Why no motion can identify a parameter of `kind` alone, for the kinds that enter only in a
/// fixed combination (`None` for the others).
fn structural_dependency(kind: Kind) -> Option<&'static str> {
    match kind {
        Kind::LegMass => Some(
            "m_L enters the inverse dynamics exactly as every slider's moving mass does (with d = 0 a leg's weight and inertia act on its slider alone): only m_s,i + m_L is identifiable",
        ),
        Kind::LegSecondMoment => Some(
            "J_L = m_L d^2 + I_t, the leg's transverse inertia about its lower joint, acts as a mass J_L / L^2 at each platform joint, -J_L / L^2 on each slider and -J_L / L of m_L d (the leg's energy is (m_L - 2 m_L d / L + J_L / L^2) q_dot^2 / 2 + (m_L d / L - J_L / L^2) q_dot e . u_dot + J_L |u_dot|^2 / 2 L^2 with the weight m_L d g . u / L, and the rails are level): of the legs only m_L d - J_L / L is identifiable, the legs' departure from two point masses at their joints",
        ),
        Kind::LegTransverseInertia => Some(
            "I_t enters exactly as m_L d^2 does (its extra I_t n (n . n_ddot) term is a force along the leg at its upper joint with its reaction on the slider, which J^-T maps to exactly the slider's own share): only J_L = m_L d^2 + I_t enters",
        ),
        _ => None,
    }
}

/// The values of the parameters on `machine` built to `drawing` (the truth of a simulated machine,
/// or what the known rig and the drawing say).
pub fn parameter_values(
    params: &[Parameter],
    drawing: &Platform,
    machine: &MachineAsBuilt,
) -> Result<Vec<f64>, sim_model::DescriptionError> {
    let built = machine.true_platform(drawing)?;
    let top = &built.top();
    let c = top.com_in_body_m;
    let origin_inertia: Matrix3<f64> = top.inertia_about_com_kg_m2
        + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * top.mass_kg;
    let moment: Vector3<f64> = c * top.mass_kg;
    let leg = &built.leg();
    Ok(params
        .iter()
        .map(|p| {
            let s = p.slider.map(|i| &machine.sliders[i]);
            match (p.kind, s) {
                (Kind::SliderMass, _) => built.joints()[p.slider.unwrap_or(0)].slider_mass_kg,
                (Kind::Coulomb, Some(s)) => s.friction.coulomb_n + s.cable.drag_n,
                (Kind::Viscous, Some(s)) => {
                    built.slider_viscous_n_s_per_m() + s.friction.viscous_n_s_per_m
                }
                (Kind::CableForce, Some(s)) => s.cable.force_n,
                (Kind::CableStiffness, Some(s)) => s.cable.stiffness_n_per_m,
                (Kind::CoggingSin(n), Some(s)) => cogging_coefficient(s, n).0,
                (Kind::CoggingCos(n), Some(s)) => cogging_coefficient(s, n).1,
                (Kind::PlatformMass, _) => top.mass_kg,
                (Kind::PlatformMoment(k), _) => moment[k],
                (Kind::PlatformInertia(r, c), _) => origin_inertia[(r, c)],
                (Kind::LegMass, _) => leg.mass_kg,
                (Kind::LegMoment, _) => leg.mass_kg * leg.com_from_lower_joint_m,
                (Kind::LegSecondMoment, _) => leg.mass_kg * leg.com_from_lower_joint_m.powi(2),
                (Kind::LegTransverseInertia, _) => leg.inertia_transverse_kg_m2,
                _ => 0.0,
            }
        })
        .collect())
}

/// (a, b) of a sin x + b cos x = sum of A sin(x + phi) over the slider's harmonics of order `n`.
pub fn cogging_coefficient(s: &sim_plant::as_built::SliderAsBuilt, n: u32) -> (f64, f64) {
    s.cogging
        .harmonics
        .iter()
        .filter(|h| h.order == n)
        .fold((0.0, 0.0), |(a, b), h| {
            (
                a + h.amplitude_n * h.phase_rad.cos(),
                b + h.amplitude_n * h.phase_rad.sin(),
            )
        })
}

/// The Stribeck hump's height above the Coulomb level, F_brk - F_C (N), per slider: a known term,
/// not identified (it acts only within a few v_brk of rest, where a periodic record spends a few
/// samples); zero for LuGre, whose bristles the route does not model.
pub fn stribeck_excess(known: &MachineAsBuilt) -> [f64; 6] {
    std::array::from_fn(|i| {
        let f = &known.sliders[i].friction;
        match f.model {
            FrictionModel::Stribeck => (f.breakaway_n - f.coulomb_n).max(0.0),
            FrictionModel::Lugre => 0.0,
        }
    })
}
