//! Design and manoeuvre parameters of one arm, with parsing and validation.

use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use super::contact::Wall;
use super::modes::MAX_MODES;
use crate::units::{parse_quantity, Quantity};

/// Fewest functions per link `basis=joint_loads` accepts (a tip force and a tip moment).
pub const MIN_JOINT_LOADS_FUNCTIONS: usize = 2;

/// Joint-motion profile of the rest-to-rest manoeuvre.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ProfileKind {
    /// Trapezoidal velocity: constant acceleration on [0, aT], cruise, constant deceleration on [(1-a)T, T].
    Trapezoidal,
    /// Cycloidal: s(tau) = tau - sin(2 pi tau)/(2 pi); acceleration continuous, zero at both ends.
    Cycloidal,
    /// Quintic polynomial 10 tau^3 - 15 tau^4 + 6 tau^5; acceleration continuous, zero at both ends.
    Quintic,
}

/// How the joints are driven.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DriveKind {
    /// Ideal servo: the joint angles follow the profile exactly; the torques follow from the joint rows.
    Prescribed,
    /// Full forward dynamics; tau = rigid-arm inverse-dynamics feed-forward + PD on the joint angles.
    Pd,
    /// Full forward dynamics under an open-loop bang-bang torque: +torque_i on [0, ts), -torque_i on
    /// [ts, 2 ts), zero afterwards (ts = torque_switch).
    Torque,
}

/// How the links' deflection is kinematically described: a second formulation is a second
/// implementation of the arm behind the same interface, chosen here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Formulation {
    /// Linear (small-deflection) kinematics: lateral deflection v(x) in each link's frame,
    /// no foreshortening (the source paper's model; only the weight's potential keeps its
    /// second-order term, `assumed_modes::gravity`).
    AssumedModes,
    /// Exact planar kinematics of inextensible Euler-Bernoulli links: the cross-section angle is
    /// the field, positions are integrals of (cos, sin) of it along the link.
    GeometricallyExact,
}

/// The time integrator of the equations of motion (`model::integrators`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Dormand-Prince 5(4), error control on every state component (`model::integrators::dopri5`).
    Dopri5,
    /// Velocity Verlet with the Zienkiewicz-Xie position error estimate (`model::integrators::verlet`): one
    /// right-hand side per step and twice Dormand-Prince's stability interval per evaluation.
    VelocityVerlet,
    /// The implicit generalized-alpha method with the same error estimate
    /// (`model::integrators::generalized_alpha`): its step is set by accuracy, not by the
    /// stiffest mode.
    GeneralizedAlpha,
}

impl Integrator {
    pub const ALL: [Integrator; 3] = [
        Integrator::Dopri5,
        Integrator::VelocityVerlet,
        Integrator::GeneralizedAlpha,
    ];

    /// The smallest rtol the integrator meets: tightening it below this leaves its results as
    /// they are. Dormand-Prince controls every state component, down to the field's 1e-13. The
    /// second-order methods control the positions alone against atol + rtol |q|, so their
    /// error stops following rtol once atol dominates: measured with `flexsa simulate` against
    /// Dormand-Prince at rtol 1e-13 on the mid design, the stiff corner and the floppy corner
    /// (geometrically exact, default atol 1e-12 m), ve and md moved by less than 2.5x from rtol
    /// 1e-10 to 1e-13 (mid: ve error 8.5e-8 -> 3.8e-8 under velocity Verlet; floppy 2.4e-9 ->
    /// 1.1e-9), and on the stiff corner not at all below 1e-8 (6.4e-5 under velocity Verlet,
    /// 4.4e-4 under generalized-alpha).
    pub const fn lowest_rtol(self) -> f64 {
        match self {
            Integrator::Dopri5 => 1e-13,
            Integrator::VelocityVerlet | Integrator::GeneralizedAlpha => 1e-10,
        }
    }

    /// Its name in a study or `--set integrator=`.
    pub const fn name(self) -> &'static str {
        match self {
            Integrator::Dopri5 => "dopri5",
            Integrator::VelocityVerlet => "velocity_verlet",
            Integrator::GeneralizedAlpha => "generalized_alpha",
        }
    }
}

/// Which shape functions span each link's deflection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Basis {
    /// Clamped-free (cantilever) modes on both links: the source paper's model; link 1's tip
    /// can carry neither force nor moment.
    ClampedFree,
    /// Shapes that carry the joint loads (see `model::basis`): the default.
    JointLoads,
}

/// How the links' internal damping is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingModel {
    /// Each link's own modes (of its clamped basis) get the damping ratio zeta.
    Modal,
    /// Stiffness-proportional (Rayleigh beta) bending damping D_i = beta_i K_i with
    /// beta_i = 2 zeta / omega_i1, omega_i1 the link's clamped-free first frequency: the first
    /// mode gets zeta, higher modes more (zeta omega_j / omega_1). Exudyn's natural choice.
    StiffnessProportional,
}

/// Shape functions per link a drive gets unless `modes` is set, by measurement against the
/// Exudyn peer (tests/fixtures/exudyn_drives_reference.json, damped cases, geometrically exact,
/// joint-load basis; tests/model_peer.rs asserts it):
/// - prescribed and pd: 2. Within 1.0 % on ve, 0.5 % on md of the peer on every prescribed
///   design, and within 0.6 % on ve, md and 1.4 % on root stresses under pd (3 functions would
///   cost 4-5x the right-hand sides there: pd is bound by the stability of its stiffest mode).
/// - torque: 3. With 2, md is +7 to +13 % off on free-hub designs (the hub turns with the link,
///   whose clamped shapes then converge slowly), final joint angles up to 11 % of their travel;
///   with 3, ve within 0.1 %, md within 0.9 %, root stresses within 1.8 % and final angles within
///   1 % of their travel, for 1.1-1.4x the right-hand sides (the torque drive is
///   accuracy-bound at its rtol).
pub const fn default_modes(drive: DriveKind) -> usize {
    match drive {
        DriveKind::Torque => 3,
        DriveKind::Prescribed | DriveKind::Pd => 2,
    }
}

/// The end-effector deviation md / (L1 + L2) above which a prescribed-drive design on its default
/// number of functions is simulated again with one more function per link (`ArmParams::curl_refinement`): rigid
/// joints, and elastic joints (where md also carries the gears' twist).
///
/// Why: on links that curl, 2 functions per link follow the deflection (ve, md within 1.5 %) but
/// not where the links' inertia sits, so the root moment taken from their equilibrium is off.
/// Measured under the shipped studies' settings (geometrically exact, joint-load basis) against
/// 4 functions at rtol 1e-5, largest root-stress error with 2 functions:
/// - rigid joints (about 1,100 korayem2013 designs, velocity Verlet at rtol 2e-3): 4.9 % up to
///   md / (L1 + L2) = 0.5, 7.2 % from 0.5 to 0.6, 16 % from 0.6 to 1.0, 34 % beyond;
/// - elastic joints (190 elastic-joints designs, Dormand-Prince at rtol 1e-3): 2.1 % up to 0.75,
///   then 6.8 % at 0.78 and 12 % beyond 1.0.
///
/// With 3 functions every one was within 1.7 % (rigid) and 1.3 % (elastic). Each threshold sits
/// below the first design measured above 5 %. Under pd and torque one more function does not
/// help in the same way (pd root stresses: 12 % with 2, 9.5 % with 3 on curled designs), so the
/// rule is the prescribed drive's; the model check reports what is left (`batch::model_check`).
/// The cost is the refined designs' second run: 1.5x for the korayem2013 study (26 % of its
/// designs refined), 1.75x for elastic-joints (34 %) and 1.18x for harmonic-drive, side by side
/// with the build without the rule (docs/performance.md).
pub const CURL_REFINEMENT_REACH: f64 = 0.5;
/// [`CURL_REFINEMENT_REACH`] with elastic joints.
pub const CURL_REFINEMENT_REACH_ELASTIC_JOINTS: f64 = 0.7;

/// One design of the two-link flexible arm plus its manoeuvre and integration settings. SI units
/// throughout (m, kg, s, rad, N m). Serialised with the command-line names.
///
/// What each numeric field is, its unit (SI) and its range: its row of [`NUMERIC`] (the
/// `kp`, `kd`, `torque`, `theta_*` pairs are the rows `kp1`, `kp2`, ...); the defaults:
/// [`ArmParams::default`].
#[derive(Clone, Debug, Serialize)]
pub struct ArmParams {
    #[serde(rename = "L1")]
    pub length1: f64,
    #[serde(rename = "T1")]
    pub thickness1: f64,
    #[serde(rename = "W1")]
    pub width1: f64,
    #[serde(rename = "L2")]
    pub length2: f64,
    #[serde(rename = "T2")]
    pub thickness2: f64,
    #[serde(rename = "W2")]
    pub width2: f64,
    pub density: f64,
    pub youngs_modulus: f64,
    pub modes: usize,
    /// Whether `modes` was set (then a later `drive` leaves it as it is).
    #[serde(skip)]
    pub modes_given: bool,
    pub zeta: f64,
    pub damping_model: DampingModel,
    pub yield_strength: f64,
    pub formulation: Formulation,
    pub basis: Basis,
    pub integrator: Integrator,
    pub hub1_inertia: f64,
    pub joint2_mass: f64,
    pub joint2_inertia: f64,
    pub payload_mass: f64,
    pub payload_inertia: f64,
    pub duration: f64,
    pub accel_fraction: f64,
    pub settle: f64,
    pub profile: ProfileKind,
    pub drive: DriveKind,
    pub theta_start: [f64; 2],
    pub theta_end: [f64; 2],
    pub rtol: f64,
    pub atol: f64,
    pub kp: [f64; 2],
    pub kd: [f64; 2],
    pub torque: [f64; 2],
    pub torque_switch: f64,
    /// Gravitational acceleration along -y of the base frame, m/s^2 (0: the horizontal plane;
    /// [`super::gravity`]). Serialised only when not 0, so horizontal definitions are unchanged.
    #[serde(skip_serializing_if = "is_zero")]
    pub gravity: f64,
    /// The wall ([`super::contact`]): its stiffness (N/m; 0, the default, no wall), damping
    /// (N s/m) and Coulomb coefficient, a point of it (m) and the angle of its normal into the
    /// free side (rad). Serialised only when not 0, so definitions without a wall are unchanged.
    #[serde(skip_serializing_if = "is_zero")]
    pub contact_stiffness: f64,
    #[serde(skip_serializing_if = "is_zero")]
    pub contact_damping: f64,
    #[serde(skip_serializing_if = "is_zero")]
    pub contact_friction: f64,
    #[serde(skip_serializing_if = "is_zero")]
    pub wall_x: f64,
    #[serde(skip_serializing_if = "is_zero")]
    pub wall_y: f64,
    #[serde(skip_serializing_if = "is_zero")]
    pub wall_normal: f64,
    /// Elastic-joint settings ([`super::joint`]); all absent: rigid joints. Serialised only
    /// when given (joint1_stiffness, ...), so rigid-joint definitions are unchanged.
    #[serde(flatten)]
    pub joints: JointParams,
}

impl Default for ArmParams {
    /// The named settings' defaults, and every numeric field's from its row of [`NUMERIC`]
    /// (the geometry is the centre of the paper's study ranges: L = 80 cm, T = 2.5 mm,
    /// W = 5.5 cm for both links; 2 joint-loads functions per link, the fewest that meet issue
    /// 8's targets, `model::basis`).
    fn default() -> Self {
        let mut p = ArmParams {
            length1: 0.0,
            thickness1: 0.0,
            width1: 0.0,
            length2: 0.0,
            thickness2: 0.0,
            width2: 0.0,
            density: 0.0,
            youngs_modulus: 0.0,
            modes: 0,
            modes_given: false,
            zeta: 0.0,
            damping_model: DampingModel::Modal,
            yield_strength: 0.0,
            formulation: Formulation::AssumedModes,
            basis: Basis::JointLoads,
            integrator: Integrator::Dopri5,
            hub1_inertia: 0.0,
            joint2_mass: 0.0,
            joint2_inertia: 0.0,
            payload_mass: 0.0,
            payload_inertia: 0.0,
            duration: 0.0,
            accel_fraction: 0.0,
            settle: 0.0,
            profile: ProfileKind::Trapezoidal,
            drive: DriveKind::Prescribed,
            theta_start: [0.0; 2],
            theta_end: [0.0; 2],
            rtol: 0.0,
            atol: 0.0,
            kp: [0.0; 2],
            kd: [0.0; 2],
            torque: [0.0; 2],
            torque_switch: 0.0,
            gravity: 0.0,
            contact_stiffness: 0.0,
            contact_damping: 0.0,
            contact_friction: 0.0,
            wall_x: 0.0,
            wall_y: 0.0,
            wall_normal: 0.0,
            joints: JointParams::default(),
        };
        for field in &NUMERIC {
            (field.set)(&mut p, field.default);
        }
        // Through its row `modes` counts as given; its default is the drive's (`default_modes`).
        p.modes_given = false;
        p
    }
}

fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

/// Default yield strength, Pa: aluminium 6061-T6.
pub const DEFAULT_YIELD_STRENGTH: f64 = 270e6;

/// Default relative tolerance (chosen so that tightening it 100x moves ve and md by < 1e-6 relative).
pub const DEFAULT_RTOL: f64 = 1e-6;
/// Default absolute tolerance on the elastic coordinates, m.
pub const DEFAULT_ATOL: f64 = 1e-12;

/// Why a parameter was rejected. Display names the field, the value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter `{name}`; allowed names: {}", ArmParams::field_names().join(" "))]
    UnknownField { name: String },
    #[error("parameter `{field}`: `{value}` is not a number; allowed: {allowed}")]
    NotANumber {
        field: String,
        value: String,
        allowed: String,
    },
    #[error("parameter `{field}`: value {value} is out of range; allowed: {allowed}")]
    OutOfRange {
        field: String,
        value: String,
        allowed: String,
    },
}

impl ArmParams {
    /// The names `set` accepts besides the numeric ones: names (`profile`, `drive`) and the
    /// joint-angle pairs in degrees (`theta_end`, `theta_start`, "90,90").
    pub const TEXT_FIELDS: &'static [&'static str] = &[
        "profile",
        "drive",
        "formulation",
        "basis",
        "integrator",
        "damping_model",
        "theta_end",
        "theta_start",
    ];

    /// Every name `set` accepts: [`Self::NUMERIC_FIELDS`] then [`Self::TEXT_FIELDS`].
    /// torque1/torque2 are the bang-bang amplitudes (N m), torque_switch the switching time (s):
    /// +torque on [0, ts), -torque on [ts, 2 ts), 0 afterwards. Defaults: torque 1.0 and 0.3 N m,
    /// ts = 1 s; PD gains kp = 100 N m/rad, kd = 10 N m s/rad on both joints.
    pub fn field_names() -> Vec<&'static str> {
        Self::NUMERIC_FIELDS
            .iter()
            .chain(JointParams::FIELDS)
            .chain(Self::TEXT_FIELDS)
            .copied()
            .collect()
    }

    /// Names that `set_value` accepts (all numeric fields, SI; "modes" as a number; joint angles
    /// in rad), in [`NUMERIC`] order.
    pub const NUMERIC_FIELDS: [&'static str; NUMERIC_ROWS.len()] = {
        let mut names = [""; NUMERIC_ROWS.len()];
        let mut i = 0;
        while i < NUMERIC_ROWS.len() {
            names[i] = NUMERIC_ROWS[i].name;
            i += 1;
        }
        names
    };

    /// Sets a field from command-line text: a number in SI, or with a unit of its quantity
    /// (`80cm`, `2.5 mm`, `70 GPa`, `45 deg`; see [`crate::units`]); `theta_end`/`theta_start` are
    /// two angles in degrees, "90,90"; `profile` and `drive` are names.
    pub fn set(&mut self, name: &str, value: &str) -> Result<(), ParamError> {
        let text = value.trim();
        match name {
            "profile" => {
                self.profile = match text {
                    "trapezoidal" => ProfileKind::Trapezoidal,
                    "cycloidal" => ProfileKind::Cycloidal,
                    "quintic" => ProfileKind::Quintic,
                    _ => {
                        return Err(out_of_range(
                            name,
                            text,
                            "trapezoidal, cycloidal or quintic",
                        ))
                    }
                };
                Ok(())
            }
            "drive" => {
                self.drive = match text {
                    "prescribed" => DriveKind::Prescribed,
                    "pd" => DriveKind::Pd,
                    "torque" => DriveKind::Torque,
                    _ => return Err(out_of_range(name, text, "prescribed, pd or torque")),
                };
                if !self.modes_given {
                    self.modes = default_modes(self.drive);
                }
                Ok(())
            }
            "formulation" => {
                self.formulation = match text {
                    "assumed_modes" => Formulation::AssumedModes,
                    "geometrically_exact" => Formulation::GeometricallyExact,
                    _ => {
                        return Err(out_of_range(
                            name,
                            text,
                            "assumed_modes or geometrically_exact",
                        ))
                    }
                };
                Ok(())
            }
            "integrator" => {
                self.integrator = Integrator::ALL
                    .into_iter()
                    .find(|i| i.name() == text)
                    .ok_or_else(|| {
                        out_of_range(name, text, "dopri5, velocity_verlet or generalized_alpha")
                    })?;
                Ok(())
            }
            "basis" => {
                self.basis = match text {
                    "clamped_free" => Basis::ClampedFree,
                    "joint_loads" => Basis::JointLoads,
                    _ => return Err(out_of_range(name, text, "joint_loads or clamped_free")),
                };
                Ok(())
            }
            "damping_model" => {
                self.damping_model = match text {
                    "modal" => DampingModel::Modal,
                    "stiffness_proportional" => DampingModel::StiffnessProportional,
                    _ => return Err(out_of_range(name, text, "modal or stiffness_proportional")),
                };
                Ok(())
            }
            "theta_end" | "theta_start" => {
                let allowed = "two finite angles in degrees separated by a comma, e.g. 90,90";
                let parts: Vec<&str> = text.split(',').map(str::trim).collect();
                if parts.len() != 2 {
                    return Err(out_of_range(name, text, allowed));
                }
                let mut angles = [0.0; 2];
                for (angle, part) in angles.iter_mut().zip(&parts) {
                    *angle = parse_number(name, part, allowed)?.to_radians();
                }
                let (first, second) = if name == "theta_end" {
                    ("theta_end1", "theta_end2")
                } else {
                    ("theta_start1", "theta_start2")
                };
                self.set_value(first, angles[0])?;
                self.set_value(second, angles[1])
            }
            // Single joint angles (theta_end1, ...) are SI (rad) unless a unit says otherwise.
            _ if Self::NUMERIC_FIELDS.contains(&name) || JointParams::FIELDS.contains(&name) => {
                let quantity = Self::quantity(name);
                let value = parse_quantity(text, quantity).map_err(|e| ParamError::NotANumber {
                    field: name.to_string(),
                    value: text.to_string(),
                    allowed: format!("{} ({e})", allowed_for(name)),
                })?;
                // Report the value as the user wrote it, unit included.
                self.set_value(name, value).map_err(|e| match e {
                    ParamError::OutOfRange { field, allowed, .. } => ParamError::OutOfRange {
                        field,
                        value: text.to_string(),
                        allowed,
                    },
                    other => other,
                })
            }
            _ => Err(
                JointParams::absent_joint(name).unwrap_or(ParamError::UnknownField {
                    name: name.to_string(),
                }),
            ),
        }
    }

    /// The physical kind of a numeric field, which fixes the units `set` and studies accept.
    pub fn quantity(name: &str) -> Quantity {
        numeric(name)
            .map(|f| f.quantity)
            .or_else(|| JointParams::quantity(name))
            .unwrap_or(Quantity::Dimensionless)
    }

    /// Sets a numeric field from an SI value, checking its own range (cross-field checks: `validate`).
    pub fn set_value(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        if let Some(result) = self.joints.set_value(name, value) {
            return result;
        }
        if let Some(absent) = JointParams::absent_joint(name) {
            return Err(absent);
        }
        let field = numeric(name).ok_or_else(|| ParamError::UnknownField {
            name: name.to_string(),
        })?;
        field.range.check(name, value)?;
        (field.set)(self, value);
        Ok(())
    }

    /// The SI value of a numeric field (`NUMERIC_FIELDS`, or a joint field that is given), None
    /// for an unknown name or an absent joint field.
    pub fn get_value(&self, name: &str) -> Option<f64> {
        if let Some(joint) = self.joints.get(name) {
            return joint;
        }
        numeric(name).map(|f| (f.get)(self))
    }

    /// Checks every field's range (fields are public, so they are re-checked here) and the
    /// cross-field conditions.
    pub fn validate(&self) -> Result<(), ParamError> {
        for field in &NUMERIC {
            field.range.check(field.name, (field.get)(self))?;
        }
        self.validate_relations()
    }

    /// The conditions of [`ArmParams::validate`] between fields, without its range check of
    /// every field: enough for parameters that passed `validate` and were then changed only by
    /// [`ArmParams::set_value`], which checks the field it sets (a sampled design, where the
    /// range checks by field name of every field would cost more than the rest of the check).
    pub fn validate_relations(&self) -> Result<(), ParamError> {
        if self.basis == Basis::JointLoads && self.modes < MIN_JOINT_LOADS_FUNCTIONS {
            return Err(out_of_range(
                "modes",
                &self.modes.to_string(),
                &format!(
                    "an integer from {MIN_JOINT_LOADS_FUNCTIONS} to 6 with basis=joint_loads (a tip \
                     force and a tip moment need two shapes per link); 1 to 6 with \
                     basis=clamped_free"
                ),
            ));
        }
        self.joints.validate(self.drive)?;
        if self.rtol < self.integrator.lowest_rtol() {
            return Err(out_of_range(
                "rtol",
                &format!("{:e}", self.rtol),
                &format!(
                    "at least {:e} with integrator={} (its error control holds the positions \
                     alone, and below that its results no longer follow rtol); down to 1e-13 \
                     with integrator=dopri5",
                    self.integrator.lowest_rtol(),
                    self.integrator.name()
                ),
            ));
        }
        if self.basis == Basis::JointLoads {
            for link in 0..2 {
                let (length, mass_per_length) = self.link_length_and_mass_per_length(link);
                let (mu, _, iota) =
                    TipBody::of_link(self, link).dimensionless(mass_per_length, length);
                if mu.max(iota) > MAX_TIP_RATIO {
                    let field = if link == 0 { "T1" } else { "T2" };
                    return Err(out_of_range(
                        field,
                        &(if link == 0 { self.thickness1 } else { self.thickness2 }).to_string(),
                        &format!(
                            "a link {} whose tip body is at most {MAX_TIP_RATIO:e} times its own mass (and rotary \
                             inertia); here {:.3e}: a heavier link (L, T, W, density), a lighter \
                             tip body, or basis=clamped_free",
                            link + 1,
                            mu.max(iota)
                        ),
                    ));
                }
            }
        }
        self.validate_wall()?;
        // The manoeuvre must fit in the simulated span (all breakpoints positive and ordered).
        if !(self.duration + self.settle).is_finite() {
            return Err(out_of_range(
                "settle",
                &self.settle.to_string(),
                "duration + settle finite",
            ));
        }
        Ok(())
    }

    /// The wall the end effector can touch ([`super::contact`]), None without one
    /// (`contact_stiffness` = 0).
    pub fn wall(&self) -> Option<Wall> {
        (self.contact_stiffness > 0.0).then(|| {
            Wall::new(
                [self.wall_x, self.wall_y],
                self.wall_normal,
                self.contact_stiffness,
                self.contact_damping,
                self.contact_friction,
            )
        })
    }

    /// The wall's rules ([`super::contact`]): its other settings only with a stiffness (a wall
    /// without one would be ignored), and a start pose clear of it (the rigid arm's end
    /// effector at `theta_start` outside the wall).
    fn validate_wall(&self) -> Result<(), ParamError> {
        let Some(wall) = self.wall() else {
            let given = [
                ("contact_damping", self.contact_damping),
                ("contact_friction", self.contact_friction),
                ("wall_x", self.wall_x),
                ("wall_y", self.wall_y),
                ("wall_normal", self.wall_normal),
            ];
            return match given.iter().find(|(_, v)| *v != 0.0) {
                Some((name, value)) => Err(out_of_range(
                    name,
                    &value.to_string(),
                    "0 without a wall: set contact_stiffness > 0 (N/m) for a wall, or leave the \
                     wall's settings out",
                )),
                None => Ok(()),
            };
        };
        let [t1, t2] = self.theta_start;
        let tip = [
            self.length1 * t1.cos() + self.length2 * (t1 + t2).cos(),
            self.length1 * t1.sin() + self.length2 * (t1 + t2).sin(),
        ];
        let penetration = wall.penetration(tip);
        if penetration >= 0.0 {
            return Err(out_of_range(
                "wall_x, wall_y, wall_normal",
                &format!(
                    "{}, {}, {} (the end effector at theta_start, ({:.4}, {:.4}) m, is {:.4e} m \
                     inside the wall)",
                    self.wall_x, self.wall_y, self.wall_normal, tip[0], tip[1], penetration
                ),
                "a wall the start pose does not touch: the end effector at theta_start on the side \
                 the wall's normal points to",
            ));
        }
        Ok(())
    }

    /// Link `link`'s (0 or 1) length (m) and mass per length rho W T (kg/m).
    pub fn link_length_and_mass_per_length(&self, link: usize) -> (f64, f64) {
        if link == 0 {
            (self.length1, self.density * self.width1 * self.thickness1)
        } else {
            (self.length2, self.density * self.width2 * self.thickness2)
        }
    }

    /// Mass of the arm, kg: both links plus the lumped masses (motor 2 and payload).
    pub fn arm_mass(&self) -> f64 {
        let link1 = self.density * self.width1 * self.thickness1 * self.length1;
        let link2 = self.density * self.width2 * self.thickness2 * self.length2;
        link1 + link2 + self.joint2_mass + self.payload_mass
    }

    /// The settings to simulate again with when a run of these reached `md` (m): one more
    /// function per link when the prescribed drive's geometrically exact links, on the drive's
    /// default number of functions, curled past [`CURL_REFINEMENT_REACH`] (or its elastic-joint
    /// value); None otherwise (a `modes` the study set is kept as it is).
    pub fn curl_refinement(&self, md: f64) -> Option<ArmParams> {
        let reach_fraction = if self.joints.is_elastic() {
            CURL_REFINEMENT_REACH_ELASTIC_JOINTS
        } else {
            CURL_REFINEMENT_REACH
        };
        let curled = md > reach_fraction * (self.length1 + self.length2);
        let applies = self.drive == DriveKind::Prescribed
            && self.formulation == Formulation::GeometricallyExact
            && !self.modes_given
            && self.modes < MAX_MODES;
        (curled && applies).then(|| ArmParams {
            modes: self.modes + 1,
            ..self.clone()
        })
    }

    /// One-line summary of the design's values, for error messages.
    pub fn summary(&self) -> String {
        let mut parts: Vec<String> = NUMERIC
            .iter()
            .filter(|f| f.is_given(self))
            .map(|f| format!("{}={}", f.name, (f.get)(self)))
            .chain(self.joints.present().map(|(name, v)| format!("{name}={v}")))
            .collect();
        parts.push(format!(
            "profile={} drive={} formulation={} basis={} damping_model={} integrator={}",
            text_name(&self.profile),
            text_name(&self.drive),
            text_name(&self.formulation),
            text_name(&self.basis),
            text_name(&self.damping_model),
            text_name(&self.integrator)
        ));
        parts.join(" ")
    }
}

/// The study/command-line name of an enum value (its serde name).
pub fn text_name<T: Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn out_of_range(field: &str, value: &str, allowed: &str) -> ParamError {
    ParamError::OutOfRange {
        field: field.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

fn parse_number(field: &str, text: &str, allowed: &str) -> Result<f64, ParamError> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ParamError::NotANumber {
            field: field.to_string(),
            value: text.to_string(),
            allowed: allowed.to_string(),
        }),
    }
}

/// What a numeric field allows: the lowest value (and whether it is allowed), the highest,
/// whether only integers, and the words the messages quote.
#[derive(Clone, Copy, Debug)]
pub struct FieldRange {
    pub lowest: f64,
    pub lowest_allowed: bool,
    pub highest: f64,
    pub integer: bool,
    pub words: &'static str,
}

impl FieldRange {
    const fn new(lowest: f64, lowest_allowed: bool, highest: f64, words: &'static str) -> Self {
        FieldRange {
            lowest,
            lowest_allowed,
            highest,
            integer: false,
            words,
        }
    }

    /// `value` for field `name`, or the error naming the field, the value and these words.
    pub fn check(&self, name: &str, value: f64) -> Result<(), ParamError> {
        let ok = value.is_finite()
            && (value > self.lowest || (self.lowest_allowed && value == self.lowest))
            && value <= self.highest
            && (!self.integer || value.fract() == 0.0);
        if ok {
            Ok(())
        } else {
            Err(out_of_range(name, &value.to_string(), self.words))
        }
    }
}

/// One numeric field of the arm, stated once: its name (the `--set` and study name), its
/// quantity (SI unit and the units it takes), its range, what it is, and where it lives in
/// [`ArmParams`]. Parsing, validation, `simulate --help`, the study format, the resolved
/// definitions and [`ArmParams::default`] all read it from [`NUMERIC`].
pub struct NumericField {
    pub name: &'static str,
    pub quantity: Quantity,
    pub range: FieldRange,
    pub doc: &'static str,
    /// Its value in [`ArmParams::default`], SI.
    pub default: f64,
    /// A setting of the arm's surroundings (`gravity`): written into definitions and summaries
    /// only when not at its default, so that the definitions of arms without it (their
    /// fingerprints, their reports) stay as they were.
    pub omitted_at_default: bool,
    get: fn(&ArmParams) -> f64,
    set: fn(&mut ArmParams, f64),
}

impl NumericField {
    /// Whether `params` states this field in its definition: always, or where it is not at its
    /// default when [`Self::omitted_at_default`].
    pub fn is_given(&self, params: &ArmParams) -> bool {
        !self.omitted_at_default || (self.get)(params) != self.default
    }

    /// The field's SI value in `params`.
    pub fn value(&self, params: &ArmParams) -> f64 {
        (self.get)(params)
    }
}

/// The accessors of a place in [`ArmParams`] (`length1`, `kp[0]`).
macro_rules! place {
    ($($path:tt)+) => {
        (|p: &ArmParams| p.$($path)+, |p: &mut ArmParams, v: f64| p.$($path)+ = v)
    };
}

const fn field(
    name: &'static str,
    quantity: Quantity,
    range: FieldRange,
    doc: &'static str,
    default: f64,
    (get, set): (fn(&ArmParams) -> f64, fn(&mut ArmParams, f64)),
) -> NumericField {
    NumericField {
        name,
        quantity,
        range,
        doc,
        default,
        omitted_at_default: false,
        get,
        set,
    }
}

/// `row`, a setting of the surroundings ([`NumericField::omitted_at_default`]).
const fn surroundings(row: NumericField) -> NumericField {
    NumericField {
        omitted_at_default: true,
        ..row
    }
}

// The ranges are wide of any arm the model is meant for (a link of 1 mm to 100 m, a manoeuvre
// of up to 10000 s), so that what passes can be simulated; sections go down to 1e-12 m, where a
// link is massless to the model (tests use such a link to isolate the other), and a link too
// light for its tip body is refused by its own rule ([`ArmParams::validate_relations`]).
const LENGTH: FieldRange = FieldRange::new(1e-3, true, 100.0, "a length from 1 mm to 100 m");
const THICKNESS: FieldRange = FieldRange::new(1e-12, true, 1.0, "a thickness from 1e-12 m to 1 m");
const WIDTH: FieldRange = FieldRange::new(1e-12, true, 10.0, "a width from 1e-12 m to 10 m");
const INERTIA: FieldRange = FieldRange::new(0.0, true, 1e6, "an inertia from 0 to 1e6 kg m^2");
const MASS: FieldRange = FieldRange::new(0.0, true, 1e6, "a mass from 0 to 1e6 kg");
const POSITIVE_TIME: FieldRange = FieldRange::new(0.0, false, 1e4, "a positive time up to 10000 s");
const P_GAIN: FieldRange = FieldRange::new(0.0, true, 1e9, "a gain from 0 to 1e9 N m/rad");
const D_GAIN: FieldRange = FieldRange::new(0.0, true, 1e9, "a gain from 0 to 1e9 N m s/rad");
const TORQUE: FieldRange = FieldRange::new(-1e6, true, 1e6, "a torque from -1e6 to 1e6 N m");
const ANGLE: FieldRange = FieldRange::new(
    -4.0 * std::f64::consts::PI,
    true,
    4.0 * std::f64::consts::PI,
    "an angle from -720 to 720 deg (two turns either way)",
);

use Quantity::{
    Acceleration, Angle, AngularDamping, Density, Dimensionless, Inertia, Length, LinearDamping,
    LinearStiffness, Mass, Pressure, Stiffness, Time, Torque,
};

/// Every numeric field of the arm, in the order `simulate --help` and the resolved
/// definitions list them. The elastic-joint fields, absent unless given, are
/// [`JointParams::FIELDS`].
pub static NUMERIC: [NumericField; 39] = NUMERIC_ROWS;

/// [`NUMERIC`] as a constant, for the names derived at compile time ([`ArmParams::NUMERIC_FIELDS`]);
/// every other use reads the static (a constant this size would be copied at every use).
const NUMERIC_ROWS: [NumericField; 39] = [
    field("L1", Length, LENGTH, "link 1 length", 0.8, place!(length1)),
    field(
        "T1",
        Length,
        THICKNESS,
        "link 1 thickness (the bending direction)",
        0.0025,
        place!(thickness1),
    ),
    field("W1", Length, WIDTH, "link 1 width", 0.055, place!(width1)),
    field("L2", Length, LENGTH, "link 2 length", 0.8, place!(length2)),
    field(
        "T2",
        Length,
        THICKNESS,
        "link 2 thickness (the bending direction)",
        0.0025,
        place!(thickness2),
    ),
    field("W2", Length, WIDTH, "link 2 width", 0.055, place!(width2)),
    field(
        "density",
        Density,
        FieldRange::new(1.0, true, 1e5, "a density from 1 to 1e5 kg/m^3"),
        "material density",
        2700.0,
        place!(density),
    ),
    field(
        "youngs_modulus",
        Pressure,
        FieldRange::new(
            1e3,
            true,
            1e18,
            "a modulus from 1 kPa to 1e18 Pa (far above any material: the rigid limit)",
        ),
        "Young's modulus",
        70e9,
        place!(youngs_modulus),
    ),
    field(
        "modes",
        Dimensionless,
        FieldRange {
            integer: true,
            ..FieldRange::new(1.0, true, MAX_MODES as f64, "an integer from 1 to 6")
        },
        "shape functions per link (at least 2 with basis=joint_loads; unless set, 2 under the \
         prescribed and pd drives, 3 under torque)",
        default_modes(DriveKind::Prescribed) as f64,
        (
            |p| p.modes as f64,
            |p, v| {
                p.modes = v as usize;
                p.modes_given = true;
            },
        ),
    ),
    field(
        "zeta",
        Dimensionless,
        FieldRange::new(0.0, true, 10.0, "a damping ratio from 0 to 10"),
        "damping ratio of every mode (of the first under damping_model=stiffness_proportional)",
        0.01,
        place!(zeta),
    ),
    field(
        "yield_strength",
        Pressure,
        FieldRange::new(
            0.0,
            false,
            1e12,
            "a positive stress up to 1e12 Pa (e.g. 270MPa)",
        ),
        "yield strength: a design whose peak root stress exceeds it is flagged above_yield",
        DEFAULT_YIELD_STRENGTH,
        place!(yield_strength),
    ),
    field(
        "hub1_inertia",
        Inertia,
        INERTIA,
        "hub-1 rotor inertia",
        0.0,
        place!(hub1_inertia),
    ),
    field(
        "joint2_mass",
        Mass,
        MASS,
        "motor-2 mass at joint 2",
        0.0,
        place!(joint2_mass),
    ),
    field(
        "joint2_inertia",
        Inertia,
        INERTIA,
        "motor-2 inertia at joint 2",
        0.0,
        place!(joint2_inertia),
    ),
    field(
        "payload_mass",
        Mass,
        MASS,
        "payload mass at the tip",
        0.0,
        place!(payload_mass),
    ),
    field(
        "payload_inertia",
        Inertia,
        INERTIA,
        "payload inertia at the tip",
        0.0,
        place!(payload_inertia),
    ),
    field(
        "duration",
        Time,
        POSITIVE_TIME,
        "motion time T",
        2.0,
        place!(duration),
    ),
    field(
        "accel_fraction",
        Dimensionless,
        FieldRange::new(0.0, false, 0.5, "a fraction 0 < a <= 0.5"),
        "trapezoidal profile's acceleration fraction a",
        0.2,
        place!(accel_fraction),
    ),
    field(
        "settle",
        Time,
        FieldRange::new(0.0, true, 1e4, "a time from 0 to 10000 s"),
        "settle time after the motion, holding the end angles",
        1.0,
        place!(settle),
    ),
    field(
        "rtol",
        Dimensionless,
        FieldRange::new(1e-13, true, 0.1, "a relative tolerance from 1e-13 to 0.1"),
        "relative tolerance of the adaptive integrator",
        DEFAULT_RTOL,
        place!(rtol),
    ),
    field(
        "atol",
        Dimensionless,
        FieldRange::new(
            0.0,
            false,
            1e-3,
            "a positive absolute tolerance in m, at most 1e-3",
        ),
        "absolute tolerance on the elastic coordinates, m",
        DEFAULT_ATOL,
        place!(atol),
    ),
    field(
        "kp1",
        Stiffness,
        P_GAIN,
        "PD proportional gain, joint 1",
        100.0,
        place!(kp[0]),
    ),
    field(
        "kp2",
        Stiffness,
        P_GAIN,
        "PD proportional gain, joint 2",
        100.0,
        place!(kp[1]),
    ),
    field(
        "kd1",
        AngularDamping,
        D_GAIN,
        "PD derivative gain, joint 1",
        10.0,
        place!(kd[0]),
    ),
    field(
        "kd2",
        AngularDamping,
        D_GAIN,
        "PD derivative gain, joint 2",
        10.0,
        place!(kd[1]),
    ),
    field(
        "torque1",
        Torque,
        TORQUE,
        "bang-bang torque amplitude, joint 1",
        1.0,
        place!(torque[0]),
    ),
    field(
        "torque2",
        Torque,
        TORQUE,
        "bang-bang torque amplitude, joint 2",
        0.3,
        place!(torque[1]),
    ),
    field(
        "torque_switch",
        Time,
        POSITIVE_TIME,
        "bang-bang switching time ts: +torque on [0, ts), -torque on [ts, 2 ts), then zero",
        1.0,
        place!(torque_switch),
    ),
    field(
        "theta_end1",
        Angle,
        ANGLE,
        "joint 1 angle at t = T",
        std::f64::consts::FRAC_PI_2,
        place!(theta_end[0]),
    ),
    field(
        "theta_end2",
        Angle,
        ANGLE,
        "joint 2 angle at t = T",
        std::f64::consts::FRAC_PI_2,
        place!(theta_end[1]),
    ),
    field(
        "theta_start1",
        Angle,
        ANGLE,
        "joint 1 angle at t = 0",
        0.0,
        place!(theta_start[0]),
    ),
    field(
        "theta_start2",
        Angle,
        ANGLE,
        "joint 2 angle at t = 0",
        0.0,
        place!(theta_start[1]),
    ),
    surroundings(field(
        "gravity",
        Acceleration,
        FieldRange::new(
            -1e3,
            true,
            1e3,
            "a finite acceleration from -1000 to 1000 m/s^2 (9.81: a vertical plane on Earth, \
             gravity along -y; 0: a horizontal plane; negative: along +y)",
        ),
        "gravitational acceleration along -y of the base frame (0: the arm moves in a \
         horizontal plane)",
        0.0,
        place!(gravity),
    )),
    surroundings(field(
        "contact_stiffness",
        LinearStiffness,
        FieldRange::new(0.0, true, 1e9, "a stiffness from 0 to 1e9 N/m (0: no wall)"),
        "stiffness of the wall the end effector can touch (0: no wall)",
        0.0,
        place!(contact_stiffness),
    )),
    surroundings(field(
        "contact_damping",
        LinearDamping,
        FieldRange::new(0.0, true, 1e7, "a damping from 0 to 1e7 N s/m"),
        "damping of the wall, in parallel with its stiffness (the wall never pulls)",
        0.0,
        place!(contact_damping),
    )),
    surroundings(field(
        "contact_friction",
        Dimensionless,
        FieldRange::new(0.0, true, 10.0, "a Coulomb coefficient from 0 to 10"),
        "Coulomb friction coefficient between the end effector and the wall",
        0.0,
        place!(contact_friction),
    )),
    surroundings(field(
        "wall_x",
        Length,
        WALL_POSITION,
        "x of a point of the wall, base frame",
        0.0,
        place!(wall_x),
    )),
    surroundings(field(
        "wall_y",
        Length,
        WALL_POSITION,
        "y of a point of the wall, base frame",
        0.0,
        place!(wall_y),
    )),
    surroundings(field(
        "wall_normal",
        Angle,
        ANGLE,
        "direction of the wall's normal, pointing out of the wall towards the arm (0: along +x)",
        0.0,
        place!(wall_normal),
    )),
];

const WALL_POSITION: FieldRange =
    FieldRange::new(-1e3, true, 1e3, "a coordinate from -1000 to 1000 m");

/// The row of numeric field `name`.
fn numeric(name: &str) -> Option<&'static NumericField> {
    NUMERIC.iter().find(|f| f.name == name)
}

impl ArmParams {
    /// The allowed range of numeric field `name` (SI; ends included or not as its words say):
    /// the lowest and highest value, infinite where the field has no bound; `None` for a name
    /// that is not a numeric field.
    pub fn range(name: &str) -> Option<(f64, f64)> {
        if let Some(range) = JointParams::range(name) {
            return Some((range.lowest, range.highest));
        }
        numeric(name).map(|f| (f.range.lowest, f.range.highest))
    }
}

fn allowed_for(name: &str) -> &'static str {
    if let Some(range) = JointParams::range(name) {
        return range.words;
    }
    numeric(name).map_or("a finite number", |f| f.range.words)
}

/// The `simulate --help` table: every parameter `--set` accepts, with its SI unit (and the
/// other units it takes), its default and what it is, from [`NUMERIC`], [`JointParams::FIELDS`],
/// [`ArmParams::TEXT_FIELDS`] and [`ArmParams::default`].
pub fn parameter_help() -> String {
    let defaults = ArmParams::default();
    let serialised = serde_json::to_value(&defaults).unwrap_or_default();
    let mut s = String::from("Parameters (--set NAME=VALUE; SI unless a unit is given):\n");
    let mut line = |name: &str, unit: &str, default: &str, doc: &str| {
        s.push_str(&format!("  {name:<16} {unit:<10} default {default}{doc}\n"));
    };
    for f in &NUMERIC {
        let units: Vec<&str> = f.quantity.units().iter().map(|(u, _)| *u).collect();
        let also = if units.len() > 1 {
            format!("  (also {})", units[1..].join(", "))
        } else {
            String::new()
        };
        let default = (f.get)(&defaults).to_string();
        line(
            f.name,
            f.quantity.si_unit(),
            &default,
            &format!("{also}: {}", f.doc),
        );
    }
    for name in JointParams::FIELDS {
        let (quantity, _, default, doc) = JointParams::kind(name).expect("a joint field");
        line(name, quantity.si_unit(), default, &format!(": {doc}"));
    }
    for name in ArmParams::TEXT_FIELDS {
        let (unit, value) = match serialised.get(*name) {
            Some(serde_json::Value::String(v)) => ("name", v.clone()),
            // The joint-angle pairs: both angles in degrees.
            Some(serde_json::Value::Array(a)) => (
                "deg,deg",
                a.iter()
                    .filter_map(|v| v.as_f64())
                    .map(|v| format!("{}", (v.to_degrees() * 1e9).round() / 1e9))
                    .collect::<Vec<_>>()
                    .join(","),
            ),
            _ => ("", "?".into()),
        };
        line(name, unit, &value, "");
    }
    s
}

/// The joints' gear settings; every entry absent means a rigid joint (the model as before).
/// Absent entries are not serialised, so rigid-joint studies keep their definition (fingerprint).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointParams {
    /// `joint{i}_stiffness`, N m/rad (> 0).
    pub stiffness: [Option<f64>; 2],
    /// `joint{i}_damping`, N m s/rad (>= 0; absent: 0).
    pub damping: [Option<f64>; 2],
    /// `motor{i}_inertia`, rotor inertia reflected to the link side, kg m^2 (>= 0; absent: 0;
    /// > 0 needed under the pd and torque drives).
    pub motor_inertia: [Option<f64>; 2],
}

impl JointParams {
    /// The field names, SI: joint{i}_stiffness (N m/rad), joint{i}_damping (N m s/rad),
    /// motor{i}_inertia (kg m^2).
    pub const FIELDS: &'static [&'static str] = &[
        "joint1_stiffness",
        "joint2_stiffness",
        "joint1_damping",
        "joint2_damping",
        "motor1_inertia",
        "motor2_inertia",
    ];

    /// Whether any joint is elastic (has a stiffness).
    pub fn is_elastic(&self) -> bool {
        self.stiffness.iter().any(Option::is_some)
    }

    /// The joint (0 or 1) a joint field belongs to.
    pub fn joint_of(name: &str) -> Option<usize> {
        let index = Self::FIELDS.iter().position(|f| *f == name)?;
        Some(index % 2)
    }

    /// A name shaped like a joint field but for a joint the arm does not have (joint3_stiffness,
    /// motor0_inertia): the error that says so.
    pub fn absent_joint(name: &str) -> Option<ParamError> {
        let (prefix, rest, suffix) = if let Some(rest) = name.strip_prefix("joint") {
            let (digits, suffix) = rest.split_at(rest.find('_')?);
            ("joint", digits, suffix)
        } else {
            let rest = name.strip_prefix("motor")?;
            let (digits, suffix) = rest.split_at(rest.find('_')?);
            ("motor", digits, suffix)
        };
        let known = Self::FIELDS
            .iter()
            .any(|f| f.starts_with(prefix) && f.ends_with(suffix));
        if rest.is_empty() || !rest.bytes().all(|b| b.is_ascii_digit()) || !known {
            return None;
        }
        if rest == "1" || rest == "2" {
            return None;
        }
        Some(ParamError::OutOfRange {
            field: name.to_string(),
            value: format!("joint {rest}"),
            allowed: format!(
                "the arm has two joints: {prefix}1{suffix} or {prefix}2{suffix} (joint 1 at the \
                 hub, joint 2 between the links)"
            ),
        })
    }

    fn slot(&mut self, name: &str) -> Option<&mut Option<f64>> {
        let index = Self::FIELDS.iter().position(|f| *f == name)?;
        let joint = index % 2;
        Some(match index / 2 {
            0 => &mut self.stiffness[joint],
            1 => &mut self.damping[joint],
            _ => &mut self.motor_inertia[joint],
        })
    }

    /// The value of a joint field: None for a name that is not one, Some(None) when absent.
    pub fn get(&self, name: &str) -> Option<Option<f64>> {
        let index = Self::FIELDS.iter().position(|f| *f == name)?;
        let joint = index % 2;
        Some(match index / 2 {
            0 => self.stiffness[joint],
            1 => self.damping[joint],
            _ => self.motor_inertia[joint],
        })
    }

    /// Sets a joint field (SI), checking its own range; None for a name that is not one.
    pub fn set_value(&mut self, name: &str, value: f64) -> Option<Result<(), ParamError>> {
        // Not a joint field: None before anything is built (an arm field is set on the hot
        // path of a batch, which must not allocate).
        let checked = Self::range(name)?.check(name, value);
        let slot = self.slot(name)?;
        Some(checked.map(|_| *slot = Some(value)))
    }

    /// The fields that are present, in `FIELDS` order.
    pub fn present(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        Self::FIELDS
            .iter()
            .filter_map(|name| self.get(name).flatten().map(|v| (*name, v)))
    }

    /// Range checks (fields are public) and the cross-field conditions.
    pub fn validate(&self, drive: DriveKind) -> Result<(), ParamError> {
        for (name, value) in self.present() {
            check(name, value)?;
        }
        for i in 0..2 {
            if self.stiffness[i].is_none() {
                for (name, given) in [
                    (Self::FIELDS[2 + i], self.damping[i]),
                    (Self::FIELDS[4 + i], self.motor_inertia[i]),
                ] {
                    if let Some(v) = given {
                        return Err(ParamError::OutOfRange {
                            field: name.to_string(),
                            value: v.to_string(),
                            allowed: format!(
                                "only with joint{}_stiffness: without a stiffness joint {} is \
                                 rigid and has no gear",
                                i + 1,
                                i + 1
                            ),
                        });
                    }
                }
            } else if drive != DriveKind::Prescribed && self.motor_inertia[i].unwrap_or(0.0) <= 0.0
            {
                return Err(ParamError::OutOfRange {
                    field: Self::FIELDS[4 + i].to_string(),
                    value: self.motor_inertia[i].unwrap_or(0.0).to_string(),
                    allowed: format!(
                        "an inertia > 0 in kg m^2 with an elastic joint {} under the pd or torque \
                         drive (the motor equation J_m theta_m'' = tau_m - tau_spring is singular \
                         at J_m = 0)",
                        i + 1
                    ),
                });
            }
        }
        Ok(())
    }

    /// A joint field's quantity, range, default in words and what it is, by kind (stiffness,
    /// damping, motor inertia); None for a name that is not a joint field.
    pub fn kind(name: &str) -> Option<(Quantity, FieldRange, &'static str, &'static str)> {
        let index = Self::FIELDS.iter().position(|f| *f == name)?;
        Some(
            [
                (
                    Quantity::Stiffness,
                    FieldRange::new(
                        0.0,
                        false,
                        f64::INFINITY,
                        "a stiffness > 0 in N m/rad (absent: a rigid joint)",
                    ),
                    "none (a rigid joint; a value makes it elastic)",
                    "gear stiffness between motor and link (Spong's model)",
                ),
                (
                    Quantity::AngularDamping,
                    FieldRange::new(0.0, true, f64::INFINITY, "a damping >= 0 in N m s/rad"),
                    "0 (only with that joint's stiffness)",
                    "gear damping",
                ),
                (
                    Quantity::Inertia,
                    FieldRange::new(0.0, true, f64::INFINITY, "an inertia >= 0 in kg m^2"),
                    "0 (only with that joint's stiffness)",
                    "motor rotor inertia reflected to the link side (> 0 under pd and torque)",
                ),
            ][index / 2],
        )
    }

    /// A joint field's quantity.
    pub fn quantity(name: &str) -> Option<Quantity> {
        Self::kind(name).map(|k| k.0)
    }

    /// A joint field's range.
    pub fn range(name: &str) -> Option<FieldRange> {
        Self::kind(name).map(|k| k.1)
    }
}

fn check(name: &str, value: f64) -> Result<(), ParamError> {
    JointParams::range(name)
        .ok_or_else(|| ParamError::UnknownField {
            name: name.to_string(),
        })?
        .check(name, value)
}

impl Serialize for JointParams {
    /// Only the fields given (flattened into the arm's parameters).
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(None)?;
        for (name, value) in self.present() {
            map.serialize_entry(name, &value)?;
        }
        map.end()
    }
}

/// A rigid body at a link's tip, about the tip: mass (kg), first moment (kg m) and second moment
/// (kg m^2) along the link's axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipBody {
    pub mass: f64,
    pub first_moment: f64,
    pub second_moment: f64,
}

impl TipBody {
    /// What link `link` (0 or 1) carries at its tip: link 0, link 2 as a straight rigid rod with
    /// the joint-2 motor and the payload; link 1, the payload.
    pub fn of_link(params: &ArmParams, link: usize) -> TipBody {
        let (m_p, j_p) = (params.payload_mass, params.payload_inertia);
        if link == 0 {
            let l2 = params.length2;
            let m2 = params.density * params.width2 * params.thickness2;
            TipBody {
                mass: m2 * l2 + m_p + params.joint2_mass,
                first_moment: m2 * l2 * l2 / 2.0 + m_p * l2,
                second_moment: m2 * l2.powi(3) / 3.0 + m_p * l2 * l2 + params.joint2_inertia + j_p,
            }
        } else {
            TipBody {
                mass: m_p,
                first_moment: 0.0,
                second_moment: j_p,
            }
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.mass == 0.0 && self.first_moment == 0.0 && self.second_moment == 0.0
    }

    /// Dimensionless tip body of a link of `mass_per_length` (kg/m) and `length` (m):
    /// mu = M/(m L), sigma = S/(m L^2), iota = J/(m L^3).
    pub fn dimensionless(&self, mass_per_length: f64, length: f64) -> (f64, f64, f64) {
        let link_mass = mass_per_length * length;
        (
            self.mass / link_mass,
            self.first_moment / (link_mass * length),
            self.second_moment / (link_mass * length * length),
        )
    }
}

/// Largest tip body, as mu = M/(m L) and iota = J/(m L^3), for which the joint-loads basis is
/// built: the clamped-mass roots are found by a scan from 0, and the first root falls as
/// (3/mu)^(1/4) (0.074 at 1e8, where the scan's step is 0.02); beyond, a link is a massless
/// spring under its tip body, which the clamped-free basis describes.
pub const MAX_TIP_RATIO: f64 = 1e8;
