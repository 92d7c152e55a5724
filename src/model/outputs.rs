//! The simulation's outputs and the continuous-time maximum search over the dense output.

use std::sync::OnceLock;

use serde::Serialize;

use super::params::ArmParams;

/// Outputs of one simulation, SI units.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ArmOutputs {
    /// Vibration energy: integral over [0, T + Ts] of |d|^2 dt, m^2 s.
    pub ve: f64,
    /// Maximum deflection: max |d| over [0, T + Ts], m.
    pub md: f64,
    /// Residual vibration: max |d| over [T, T + Ts], m.
    pub residual: f64,
    /// [max |tau1|, max |tau2|], N m: continuous-time maxima, both one-sided values at
    /// acceleration jumps.
    pub peak_torque: [f64; 2],
    /// [max sigma_1, max sigma_2], Pa: peak bending stress at each link's root over the run,
    /// |root moment| / (W_i T_i^2 / 6) from the link's equilibrium (`ModalArm::root_stress`;
    /// continuous-time maxima).
    pub peak_stress: [f64; 2],
    /// Arm mass (links + lumped masses), kg.
    pub mass: f64,
    /// First joint-locked natural frequency, Hz ([`super::frequency`]).
    pub first_frequency: f64,
    /// md > 5% of (L1 + L2): outside small-deflection theory (information, not an error).
    pub small_deflection_exceeded: bool,
    /// A peak root stress exceeds `yield_strength`: the link would yield (information).
    pub above_yield: bool,
    /// Elastic joints only: max |motor angle - link angle| of joint 1 and 2 over [0, T + Ts],
    /// rad (continuous-time maxima), and the larger of the two over the settle time [T, T + Ts].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_deflection1: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_deflection2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_residual: Option<f64>,
    /// With gravity only ([`super::gravity`]): |d| of the arm at rest at the end pose, m, and
    /// the integral of |d - d_static(theta(t))|^2, the vibration about the quasi-static shape,
    /// m^2 s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub static_sag: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ve_dynamic: Option<f64>,
    /// With a wall only ([`super::contact`]): the largest normal force of the wall on the end
    /// effector (N, a continuous-time maximum), the time in contact (s) and the number of onsets.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_contact_force: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_time: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub impacts: Option<usize>,
}

/// One output of the arm, stated once: its name (in studies, stores and reports), its SI unit,
/// what it is, and how it is read from a simulation's [`ArmOutputs`]. The study's output names
/// and units, the store's columns and the README's output table come from [`RIGID_OUTPUTS`] and
/// [`JOINT_OUTPUTS`].
pub struct OutputField {
    pub name: &'static str,
    pub unit: &'static str,
    pub doc: &'static str,
    /// A property of the design (mass, first frequency), the same whatever the run's
    /// discretisation: the discretisation check leaves it out. The design properties come last
    /// among [`RIGID_OUTPUTS`].
    pub of_design: bool,
    read: fn(&ArmOutputs) -> f64,
}

const fn output(
    name: &'static str,
    unit: &'static str,
    doc: &'static str,
    read: fn(&ArmOutputs) -> f64,
) -> OutputField {
    OutputField {
        name,
        unit,
        doc,
        of_design: false,
        read,
    }
}

/// `field`, marked a property of the design.
const fn of_design(field: OutputField) -> OutputField {
    OutputField {
        of_design: true,
        ..field
    }
}

/// Every arm's outputs, in column order.
pub const RIGID_OUTPUTS: [OutputField; 9] = [
    output(
        "ve",
        "m^2 s",
        "vibration energy: the integral of |d|^2 over the move and the settle time, d the end \
         effector's deviation from the rigid arm's end at the same joint angles",
        |o| o.ve,
    ),
    output(
        "md",
        "m",
        "maximum deflection: max |d| over the move and the settle time",
        |o| o.md,
    ),
    output(
        "residual",
        "m",
        "residual vibration: max |d| over the settle time",
        |o| o.residual,
    ),
    output("peak_torque1", "N m", "peak joint torque of joint 1", |o| {
        o.peak_torque[0]
    }),
    output("peak_torque2", "N m", "peak joint torque of joint 2", |o| {
        o.peak_torque[1]
    }),
    output(
        "peak_stress1",
        "Pa",
        "peak bending stress at the root of link 1",
        |o| o.peak_stress[0],
    ),
    output(
        "peak_stress2",
        "Pa",
        "peak bending stress at the root of link 2",
        |o| o.peak_stress[1],
    ),
    of_design(output(
        "mass",
        "kg",
        "arm mass: both links plus `joint2_mass` and `payload_mass`",
        |o| o.mass,
    )),
    of_design(output(
        "first_frequency",
        "Hz",
        "first natural frequency of the joint-locked straight arm (both joint angles held): the \
         links' bending with motor 2 and the payload",
        |o| o.first_frequency,
    )),
];

/// The outputs an arm with elastic joints adds after [`RIGID_OUTPUTS`] (NaN without them).
pub const JOINT_OUTPUTS: [OutputField; 3] = [
    output(
        "joint_deflection1",
        "rad",
        "elastic joints only: max |motor angle - link angle| of joint 1",
        |o| o.joint_deflection1.unwrap_or(f64::NAN),
    ),
    output(
        "joint_deflection2",
        "rad",
        "elastic joints only: max |motor angle - link angle| of joint 2",
        |o| o.joint_deflection2.unwrap_or(f64::NAN),
    ),
    output(
        "joint_residual",
        "rad",
        "elastic joints only: the larger of the two over the settle time",
        |o| o.joint_residual.unwrap_or(f64::NAN),
    ),
];

/// The outputs an arm in a vertical plane (`gravity` not 0) adds after the others (NaN without
/// gravity).
pub const GRAVITY_OUTPUTS: [OutputField; 2] = [
    output(
        "static_sag",
        "m",
        "with gravity only: |d| of the arm at rest under its weight at the end pose",
        |o| o.static_sag.unwrap_or(f64::NAN),
    ),
    output(
        "ve_dynamic",
        "m^2 s",
        "with gravity only: the integral of |d - d_static|^2, the vibration about the \
         quasi-static shape along the path",
        |o| o.ve_dynamic.unwrap_or(f64::NAN),
    ),
];

/// The outputs an arm with a wall (`contact_stiffness` > 0) adds after the others (NaN
/// without one).
pub const CONTACT_OUTPUTS: [OutputField; 3] = [
    output(
        "peak_contact_force",
        "N",
        "with a wall only: the largest normal force of the wall on the end effector",
        |o| o.peak_contact_force.unwrap_or(f64::NAN),
    ),
    output(
        "contact_time",
        "s",
        "with a wall only: the time the end effector is in contact with the wall",
        |o| o.contact_time.unwrap_or(f64::NAN),
    ),
    output(
        "impacts",
        "1",
        "with a wall only: the number of times the end effector comes into contact",
        |o| o.impacts.map_or(f64::NAN, |n| n as f64),
    ),
];

/// The SI unit of the arm output `name` (of any group), `None` for another name.
pub fn output_unit(name: &str) -> Option<&'static str> {
    OutputGroups::ALL
        .fields()
        .find(|o| o.name == name)
        .map(|o| o.unit)
}

/// Which output groups an arm has besides [`RIGID_OUTPUTS`]: [`JOINT_OUTPUTS`] with elastic
/// joints, [`GRAVITY_OUTPUTS`] with gravity, [`CONTACT_OUTPUTS`] with a wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputGroups {
    pub elastic_joints: bool,
    pub gravity: bool,
    pub contact: bool,
}

impl OutputGroups {
    /// Every group.
    pub const ALL: OutputGroups = OutputGroups {
        elastic_joints: true,
        gravity: true,
        contact: true,
    };

    /// The groups of an arm's settings.
    pub fn of(params: &ArmParams) -> OutputGroups {
        OutputGroups {
            elastic_joints: params.joints.is_elastic(),
            gravity: params.gravity != 0.0,
            contact: params.contact_stiffness > 0.0,
        }
    }

    /// The output fields, in column order: [`RIGID_OUTPUTS`], then the groups', in the order
    /// above.
    pub fn fields(self) -> impl Iterator<Item = &'static OutputField> {
        RIGID_OUTPUTS
            .iter()
            .chain(JOINT_OUTPUTS.iter().filter(move |_| self.elastic_joints))
            .chain(GRAVITY_OUTPUTS.iter().filter(move |_| self.gravity))
            .chain(CONTACT_OUTPUTS.iter().filter(move |_| self.contact))
    }

    /// Their names, in column order (one list per combination, made once).
    pub fn names(self) -> &'static [&'static str] {
        static NAMES: OnceLock<Vec<Vec<&'static str>>> = OnceLock::new();
        let lists = NAMES.get_or_init(|| {
            (0..8)
                .map(|bits| {
                    Self::from_bits(bits)
                        .fields()
                        .map(|field| field.name)
                        .collect()
                })
                .collect()
        });
        &lists[self.bits()]
    }

    fn bits(self) -> usize {
        usize::from(self.elastic_joints)
            | usize::from(self.gravity) << 1
            | usize::from(self.contact) << 2
    }

    fn from_bits(bits: usize) -> OutputGroups {
        OutputGroups {
            elastic_joints: bits & 1 != 0,
            gravity: bits & 2 != 0,
            contact: bits & 4 != 0,
        }
    }
}

/// The names of the output groups `groups`, in order, as one array of length L (their total).
pub const fn output_names<const L: usize>(groups: &[&[OutputField]]) -> [&'static str; L] {
    let mut names = [""; L];
    let (mut group, mut at) = (0, 0);
    while group < groups.len() {
        let mut i = 0;
        while i < groups[group].len() {
            names[at] = groups[group][i].name;
            at += 1;
            i += 1;
        }
        group += 1;
    }
    assert!(at == L, "L is the groups' total length");
    names
}

impl OutputField {
    /// This output's value in `outputs`.
    pub fn read(&self, outputs: &ArmOutputs) -> f64 {
        (self.read)(outputs)
    }
}

impl ArmOutputs {
    /// The rigid-joint outputs as columns, in [`RIGID_OUTPUTS`] order.
    pub fn columns(&self) -> [f64; RIGID_OUTPUTS.len()] {
        std::array::from_fn(|i| RIGID_OUTPUTS[i].read(self))
    }
}

/// Fraction of the running maximum above which a step's samples trigger a refined search.
/// Samples half a step apart miss an interior peak of |d|^2 by at most sin^2(w h / 4) for an
/// oscillation of frequency w; the error control keeps w h well below 1 for the modes that carry
/// the deflection, so the miss is < 10% and a new maximum cannot hide below this threshold
/// (checked against brute force in tests/model_simulation.rs).
const REFINE_THRESHOLD: f64 = 0.9;
/// Successive parabolic interpolation: iterations and the theta resolution that ends them.
const PARABOLIC_ITERATIONS: usize = 10;
const THETA_RESOLUTION: f64 = 1e-9;

/// The maximum of g(theta) (|d|^2 or tau^2) over one step, theta in [0, 1]. g at 0, 1/2, 1 (given) decide whether the step can hold a new interior maximum (best sample within
/// REFINE_THRESHOLD of `running_max`, and the parabola through them peaks inside the step); if
/// so, g at 1/4 and 3/4 too, then successive parabolic interpolation around the best of the five.
pub fn step_maximum(g0: f64, g_mid: f64, g1: f64, running_max: f64, g: impl Fn(f64) -> f64) -> f64 {
    let screen = g0.max(g_mid).max(g1);
    if screen < REFINE_THRESHOLD * running_max || screen <= 0.0 {
        return screen;
    }
    // The parabola through the three samples: a step that rises or falls throughout (vertex well
    // outside the step, or convex) has its maximum at an end point, which is already exact.
    let curvature = 2.0 * (g1 - 2.0 * g_mid + g0);
    let slope = g1 - g0 - curvature;
    let vertex = -slope / (2.0 * curvature);
    if curvature >= 0.0 || !(-0.25..=1.25).contains(&vertex) {
        return screen;
    }
    let theta = [0.0, 0.25, 0.5, 0.75, 1.0];
    let value = [g0, g(0.25), g_mid, g(0.75), g1];
    let best_index = (0..5).fold(0, |b, i| if value[i] > value[b] { i } else { b });
    let mut best = value[best_index];
    // Bracket (a, b, c) around the best sample (next to it when it is an end point).
    let centre = best_index.clamp(1, 3);
    let (mut a, mut b, mut c) = (theta[centre - 1], theta[centre], theta[centre + 1]);
    let (mut ga, mut gb, mut gc) = (value[centre - 1], value[centre], value[centre + 1]);
    for _ in 0..PARABOLIC_ITERATIONS {
        let denominator = (b - a) * (gb - gc) - (b - c) * (gb - ga);
        if denominator.abs() < f64::MIN_POSITIVE {
            break;
        }
        let numerator = (b - a).powi(2) * (gb - gc) - (b - c).powi(2) * (gb - ga);
        let v = b - 0.5 * numerator / denominator;
        // A non-finite g (a diverging state) gives no usable vertex: keep the best sample.
        if !v.is_finite() {
            break;
        }
        let v = v.clamp(a, c);
        if (v - b).abs() < THETA_RESOLUTION {
            break;
        }
        let gv = g(v);
        best = best.max(gv);
        // Keep the three points around the larger value.
        if v > b {
            if gv >= gb {
                (a, ga, b, gb) = (b, gb, v, gv);
            } else {
                (c, gc) = (v, gv);
            }
        } else if gv >= gb {
            (c, gc, b, gb) = (b, gb, v, gv);
        } else {
            (a, ga) = (v, gv);
        }
    }
    best
}
