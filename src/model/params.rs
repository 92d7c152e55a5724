//! Design and manoeuvre parameters of one arm, with parsing and validation.

use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

/// Fewest functions per link `basis=joint_loads` accepts (a tip force and a tip moment).
pub const MIN_JOINT_LOADS_FUNCTIONS: usize = 2;

use crate::units::{parse_quantity, Quantity};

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
    /// no foreshortening (the source paper's model).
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

/// One design of the two-link flexible arm plus its manoeuvre and integration settings. SI units
/// throughout (m, kg, s, rad, N m). Serialised with the command-line names.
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
pub fn default_modes(drive: DriveKind) -> usize {
    match drive {
        DriveKind::Torque => 3,
        DriveKind::Prescribed | DriveKind::Pd => 2,
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ArmParams {
    /// Link 1 length, m.
    #[serde(rename = "L1")]
    pub length1: f64,
    /// Link 1 thickness (bending direction), m.
    #[serde(rename = "T1")]
    pub thickness1: f64,
    /// Link 1 width, m.
    #[serde(rename = "W1")]
    pub width1: f64,
    /// Link 2 length, m.
    #[serde(rename = "L2")]
    pub length2: f64,
    /// Link 2 thickness (bending direction), m.
    #[serde(rename = "T2")]
    pub thickness2: f64,
    /// Link 2 width, m.
    #[serde(rename = "W2")]
    pub width2: f64,
    /// Material density, kg/m^3.
    pub density: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// Shape functions per link: 2..=6 with `basis=joint_loads`, 1..=6 with `clamped_free`;
    /// unless set, [`default_modes`] of the drive.
    pub modes: usize,
    /// Whether `modes` was set (then a later `drive` leaves it as it is).
    #[serde(skip)]
    pub modes_given: bool,
    /// Damping ratio zeta (of every mode, or of the first under stiffness-proportional damping).
    pub zeta: f64,
    pub damping_model: DampingModel,
    /// Yield strength of the link material, Pa (flags designs whose root stress exceeds it).
    pub yield_strength: f64,
    pub formulation: Formulation,
    pub basis: Basis,
    pub integrator: Integrator,
    /// Hub-1 rotor inertia, kg m^2.
    pub hub1_inertia: f64,
    /// Motor-2 mass at joint 2, kg.
    pub joint2_mass: f64,
    /// Motor-2 inertia at joint 2, kg m^2.
    pub joint2_inertia: f64,
    /// Payload mass at the tip, kg.
    pub payload_mass: f64,
    /// Payload inertia at the tip, kg m^2.
    pub payload_inertia: f64,
    /// Motion time T, s.
    pub duration: f64,
    /// Trapezoidal acceleration fraction a, 0 < a <= 0.5.
    pub accel_fraction: f64,
    /// Settle time Ts after the motion, s.
    pub settle: f64,
    pub profile: ProfileKind,
    pub drive: DriveKind,
    /// Joint angles at t = 0, rad.
    pub theta_start: [f64; 2],
    /// Joint angles at t = T, rad.
    pub theta_end: [f64; 2],
    /// Relative tolerance of the adaptive integrator.
    pub rtol: f64,
    /// Absolute tolerance for the elastic coordinates, m (scaled per state component, see the model docs).
    pub atol: f64,
    /// PD proportional gains, N m/rad.
    pub kp: [f64; 2],
    /// PD derivative gains, N m s/rad.
    pub kd: [f64; 2],
    /// Bang-bang torque amplitudes, N m.
    pub torque: [f64; 2],
    /// Bang-bang switching time, s.
    pub torque_switch: f64,
    /// Elastic-joint settings ([`super::joint`]); all absent: rigid joints. Serialised only
    /// when given (joint1_stiffness, ...), so rigid-joint definitions are unchanged.
    #[serde(flatten)]
    pub joints: JointParams,
}

impl Default for ArmParams {
    /// The defaults; the geometry is the centre of the paper's study ranges
    /// (L = 80 cm, T = 2.5 mm, W = 5.5 cm for both links).
    fn default() -> Self {
        ArmParams {
            length1: 0.8,
            thickness1: 0.0025,
            width1: 0.055,
            length2: 0.8,
            thickness2: 0.0025,
            width2: 0.055,
            density: 2700.0,
            youngs_modulus: 70e9,
            // The fewest joint-loads functions that meet issue 8's targets (see `model::basis`).
            modes: default_modes(DriveKind::Prescribed),
            modes_given: false,
            zeta: 0.01,
            damping_model: DampingModel::Modal,
            yield_strength: DEFAULT_YIELD_STRENGTH,
            formulation: Formulation::AssumedModes,
            basis: Basis::JointLoads,
            integrator: Integrator::Dopri5,
            hub1_inertia: 0.0,
            joint2_mass: 0.0,
            joint2_inertia: 0.0,
            payload_mass: 0.0,
            payload_inertia: 0.0,
            duration: 2.0,
            accel_fraction: 0.2,
            settle: 1.0,
            profile: ProfileKind::Trapezoidal,
            drive: DriveKind::Prescribed,
            theta_start: [0.0, 0.0],
            theta_end: [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2],
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            kp: [100.0, 100.0],
            kd: [10.0, 10.0],
            torque: [1.0, 0.3],
            torque_switch: 1.0,
            joints: JointParams::default(),
        }
    }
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

    /// Names that `set_value` accepts (all numeric fields, SI; "modes" as a number; joint angles in rad).
    pub const NUMERIC_FIELDS: &'static [&'static str] = &[
        "L1",
        "T1",
        "W1",
        "L2",
        "T2",
        "W2",
        "density",
        "youngs_modulus",
        "modes",
        "zeta",
        "yield_strength",
        "hub1_inertia",
        "joint2_mass",
        "joint2_inertia",
        "payload_mass",
        "payload_inertia",
        "duration",
        "accel_fraction",
        "settle",
        "rtol",
        "atol",
        "kp1",
        "kp2",
        "kd1",
        "kd2",
        "torque1",
        "torque2",
        "torque_switch",
        "theta_end1",
        "theta_end2",
        "theta_start1",
        "theta_start2",
    ];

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
                self.integrator = match text {
                    "dopri5" => Integrator::Dopri5,
                    "velocity_verlet" => Integrator::VelocityVerlet,
                    _ => return Err(out_of_range(name, text, "dopri5 or velocity_verlet")),
                };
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
        match name {
            "L1" | "T1" | "W1" | "L2" | "T2" | "W2" => Quantity::Length,
            "theta_end1" | "theta_end2" | "theta_start1" | "theta_start2" => Quantity::Angle,
            "density" => Quantity::Density,
            "youngs_modulus" | "yield_strength" => Quantity::Pressure,
            "joint2_mass" | "payload_mass" => Quantity::Mass,
            "hub1_inertia" | "joint2_inertia" | "payload_inertia" => Quantity::Inertia,
            "duration" | "settle" | "torque_switch" => Quantity::Time,
            "torque1" | "torque2" => Quantity::Torque,
            "kp1" | "kp2" => Quantity::Stiffness,
            "kd1" | "kd2" => Quantity::AngularDamping,
            "joint1_stiffness" | "joint2_stiffness" => Quantity::Stiffness,
            "joint1_damping" | "joint2_damping" => Quantity::AngularDamping,
            "motor1_inertia" | "motor2_inertia" => Quantity::Inertia,
            _ => Quantity::Dimensionless,
        }
    }

    /// Sets a numeric field from an SI value, checking its own range (cross-field checks: `validate`).
    pub fn set_value(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        if let Some(result) = self.joints.set_value(name, value) {
            return result;
        }
        if let Some(absent) = JointParams::absent_joint(name) {
            return Err(absent);
        }
        check_field(name, value)?;
        let slot: &mut f64 = match name {
            "L1" => &mut self.length1,
            "T1" => &mut self.thickness1,
            "W1" => &mut self.width1,
            "L2" => &mut self.length2,
            "T2" => &mut self.thickness2,
            "W2" => &mut self.width2,
            "density" => &mut self.density,
            "youngs_modulus" => &mut self.youngs_modulus,
            "modes" => {
                self.modes = value as usize;
                self.modes_given = true;
                return Ok(());
            }
            "zeta" => &mut self.zeta,
            "yield_strength" => &mut self.yield_strength,
            "hub1_inertia" => &mut self.hub1_inertia,
            "joint2_mass" => &mut self.joint2_mass,
            "joint2_inertia" => &mut self.joint2_inertia,
            "payload_mass" => &mut self.payload_mass,
            "payload_inertia" => &mut self.payload_inertia,
            "duration" => &mut self.duration,
            "accel_fraction" => &mut self.accel_fraction,
            "settle" => &mut self.settle,
            "rtol" => &mut self.rtol,
            "atol" => &mut self.atol,
            "kp1" => &mut self.kp[0],
            "kp2" => &mut self.kp[1],
            "kd1" => &mut self.kd[0],
            "kd2" => &mut self.kd[1],
            "torque1" => &mut self.torque[0],
            "torque2" => &mut self.torque[1],
            "torque_switch" => &mut self.torque_switch,
            "theta_end1" => &mut self.theta_end[0],
            "theta_end2" => &mut self.theta_end[1],
            "theta_start1" => &mut self.theta_start[0],
            "theta_start2" => &mut self.theta_start[1],
            _ => {
                return Err(ParamError::UnknownField {
                    name: name.to_string(),
                })
            }
        };
        *slot = value;
        Ok(())
    }

    /// The SI value of a numeric field (`NUMERIC_FIELDS`, or a joint field that is given), None
    /// for an unknown name or an absent joint field.
    pub fn get_value(&self, name: &str) -> Option<f64> {
        if let Some(joint) = self.joints.get(name) {
            return joint;
        }
        Some(match name {
            "L1" => self.length1,
            "T1" => self.thickness1,
            "W1" => self.width1,
            "L2" => self.length2,
            "T2" => self.thickness2,
            "W2" => self.width2,
            "density" => self.density,
            "youngs_modulus" => self.youngs_modulus,
            "modes" => self.modes as f64,
            "zeta" => self.zeta,
            "yield_strength" => self.yield_strength,
            "hub1_inertia" => self.hub1_inertia,
            "joint2_mass" => self.joint2_mass,
            "joint2_inertia" => self.joint2_inertia,
            "payload_mass" => self.payload_mass,
            "payload_inertia" => self.payload_inertia,
            "duration" => self.duration,
            "accel_fraction" => self.accel_fraction,
            "settle" => self.settle,
            "rtol" => self.rtol,
            "atol" => self.atol,
            "kp1" => self.kp[0],
            "kp2" => self.kp[1],
            "kd1" => self.kd[0],
            "kd2" => self.kd[1],
            "torque1" => self.torque[0],
            "torque2" => self.torque[1],
            "torque_switch" => self.torque_switch,
            "theta_end1" => self.theta_end[0],
            "theta_end2" => self.theta_end[1],
            "theta_start1" => self.theta_start[0],
            "theta_start2" => self.theta_start[1],
            _ => return None,
        })
    }

    /// Checks every field's range (fields are public, so they are re-checked here) and the
    /// cross-field conditions.
    pub fn validate(&self) -> Result<(), ParamError> {
        for name in Self::NUMERIC_FIELDS {
            let value = self
                .get_value(name)
                .expect("every numeric field has a getter");
            check_field(name, value)?;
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

    /// One-line summary of the design's values, for error messages.
    pub fn summary(&self) -> String {
        let mut parts: Vec<String> = Self::NUMERIC_FIELDS
            .iter()
            .map(|name| format!("{name}={}", self.get_value(name).unwrap_or(f64::NAN)))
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

/// What each numeric field allows, in words (used in messages).
/// The physical range of each numeric field: (names, lowest, whether the lowest is allowed,
/// highest, whether integer, what is allowed in words). The one statement of every range:
/// [`check_field`] tests it and its messages quote it. The bounds are wide of any arm the model
/// is meant for (a link of 1 mm to 100 m, a manoeuvre of up to 10000 s), so that what passes
/// can be simulated; sections go down to 1e-12 m, where a link is massless to the model (tests
/// use such a link to isolate the other), and a link too light for its tip body is refused by
/// its own rule ([`ArmParams::validate_relations`]).
const RANGES: &[(&[&str], f64, bool, f64, bool, &str)] = &[
    (
        &["L1", "L2"],
        1e-3,
        true,
        100.0,
        false,
        "a length from 1 mm to 100 m",
    ),
    (
        &["T1", "T2"],
        1e-12,
        true,
        1.0,
        false,
        "a thickness from 1e-12 m to 1 m",
    ),
    (
        &["W1", "W2"],
        1e-12,
        true,
        10.0,
        false,
        "a width from 1e-12 m to 10 m",
    ),
    (
        &["density"],
        1.0,
        true,
        1e5,
        false,
        "a density from 1 to 1e5 kg/m^3",
    ),
    (
        &["youngs_modulus"],
        1e3,
        true,
        1e18,
        false,
        "a modulus from 1 kPa to 1e18 Pa (far above any material: the rigid limit)",
    ),
    (
        &["yield_strength"],
        0.0,
        false,
        1e12,
        false,
        "a positive stress up to 1e12 Pa (e.g. 270MPa)",
    ),
    (&["modes"], 1.0, true, 6.0, true, "an integer from 1 to 6"),
    (
        &["zeta"],
        0.0,
        true,
        10.0,
        false,
        "a damping ratio from 0 to 10",
    ),
    (
        &["hub1_inertia", "joint2_inertia", "payload_inertia"],
        0.0,
        true,
        1e6,
        false,
        "an inertia from 0 to 1e6 kg m^2",
    ),
    (
        &["joint2_mass", "payload_mass"],
        0.0,
        true,
        1e6,
        false,
        "a mass from 0 to 1e6 kg",
    ),
    (
        &["duration", "torque_switch"],
        0.0,
        false,
        1e4,
        false,
        "a positive time up to 10000 s",
    ),
    (
        &["settle"],
        0.0,
        true,
        1e4,
        false,
        "a time from 0 to 10000 s",
    ),
    (
        &["accel_fraction"],
        0.0,
        false,
        0.5,
        false,
        "a fraction 0 < a <= 0.5",
    ),
    (
        &["rtol"],
        1e-13,
        true,
        0.1,
        false,
        "a relative tolerance from 1e-13 to 0.1",
    ),
    (
        &["atol"],
        0.0,
        false,
        1e-3,
        false,
        "a positive absolute tolerance in m, at most 1e-3",
    ),
    (
        &["kp1", "kp2"],
        0.0,
        true,
        1e9,
        false,
        "a gain from 0 to 1e9 N m/rad",
    ),
    (
        &["kd1", "kd2"],
        0.0,
        true,
        1e9,
        false,
        "a gain from 0 to 1e9 N m s/rad",
    ),
    (
        &["torque1", "torque2"],
        -1e6,
        true,
        1e6,
        false,
        "a torque from -1e6 to 1e6 N m",
    ),
    (
        &["theta_end1", "theta_end2", "theta_start1", "theta_start2"],
        -4.0 * std::f64::consts::PI,
        true,
        4.0 * std::f64::consts::PI,
        false,
        "an angle from -720 to 720 deg (two turns either way)",
    ),
];

/// The range of a numeric field ([`RANGES`]).
fn range_of(
    name: &str,
) -> Option<&'static (&'static [&'static str], f64, bool, f64, bool, &'static str)> {
    RANGES.iter().find(|r| r.0.contains(&name))
}

impl ArmParams {
    /// The allowed range of numeric field `name` (SI; ends included or not as its words say):
    /// the lowest and highest value, infinite where the field has no bound; `None` for a name
    /// that is not a numeric field.
    pub fn range(name: &str) -> Option<(f64, f64)> {
        if JointParams::FIELDS.contains(&name) {
            return Some((0.0, f64::INFINITY));
        }
        range_of(name).map(|r| (r.1, r.3))
    }
}

fn allowed_for(name: &str) -> &'static str {
    if JointParams::FIELDS.contains(&name) {
        return JointParams::allowed(name);
    }
    range_of(name).map_or("a finite number", |r| r.5)
}

fn check_field(name: &str, value: f64) -> Result<(), ParamError> {
    let Some(&(_, lo, lo_allowed, hi, integer, words)) = range_of(name) else {
        return Err(ParamError::UnknownField {
            name: name.to_string(),
        });
    };
    let ok = value.is_finite()
        && (value > lo || (lo_allowed && value == lo))
        && value <= hi
        && (!integer || value.fract() == 0.0);
    if ok {
        Ok(())
    } else {
        Err(out_of_range(name, &value.to_string(), words))
    }
}

/// The `simulate --help` table: every parameter `--set` accepts, with its SI unit (and the
/// other units it takes) and its default, generated from [`ArmParams::NUMERIC_FIELDS`],
/// [`ArmParams::TEXT_FIELDS`], [`ArmParams::quantity`] and [`ArmParams::default`].
pub fn parameter_help() -> String {
    let defaults = ArmParams::default();
    let serialised = serde_json::to_value(&defaults).unwrap_or_default();
    let mut s = String::from("Parameters (--set NAME=VALUE; SI unless a unit is given):\n");
    for name in ArmParams::NUMERIC_FIELDS {
        let q = ArmParams::quantity(name);
        let units: Vec<&str> = q.units().iter().map(|(u, _)| *u).collect();
        let value = defaults
            .get_value(name)
            .map_or("?".into(), |v| v.to_string());
        s.push_str(&format!(
            "  {name:<16} {:<10} default {value}{}\n",
            q.si_unit(),
            if units.len() > 1 {
                format!("  (also {})", units[1..].join(", "))
            } else {
                String::new()
            }
        ));
    }
    // Elastic-joint fields: absent by default (a rigid joint).
    for name in JointParams::FIELDS {
        let default = if name.ends_with("_stiffness") {
            "none (a rigid joint; a value makes it elastic)"
        } else {
            "0 (only with that joint's stiffness)"
        };
        s.push_str(&format!(
            "  {name:<16} {:<10} default {default}\n",
            ArmParams::quantity(name).si_unit()
        ));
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
        s.push_str(&format!("  {name:<16} {unit:<10} default {value}\n"));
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
        let checked = check(name, value);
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

    /// What a joint field allows, in words.
    pub fn allowed(name: &str) -> &'static str {
        match Self::joint_field_kind(name) {
            0 => "a stiffness > 0 in N m/rad (absent: a rigid joint)",
            1 => "a damping >= 0 in N m s/rad",
            _ => "an inertia >= 0 in kg m^2",
        }
    }

    fn joint_field_kind(name: &str) -> usize {
        Self::FIELDS
            .iter()
            .position(|f| *f == name)
            .map_or(2, |i| i / 2)
    }
}

fn check(name: &str, value: f64) -> Result<(), ParamError> {
    let ok = value.is_finite()
        && match JointParams::joint_field_kind(name) {
            0 => value > 0.0,
            _ => value >= 0.0,
        };
    if ok {
        Ok(())
    } else {
        Err(ParamError::OutOfRange {
            field: name.to_string(),
            value: value.to_string(),
            allowed: JointParams::allowed(name).to_string(),
        })
    }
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
