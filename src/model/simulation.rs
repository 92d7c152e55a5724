//! One simulation of a design: segment by segment (restarted at the breakpoints), collecting the
//! outputs from every accepted step's dense output.

use std::cell::Cell;

use nalgebra::SVector;
use serde::Serialize;

use super::assumed_modes::dynamics::with_modes;
use super::contact::locate_switch;
use super::drive::{ArmSystem, Deviation, ForcedArm, Observation, PrescribedArm, TorqueLaw};
use super::geometrically_exact::{self, ExactArm};
use super::gravity::StaticResponse;
use super::integrals::ModalArm;
use super::integrators::dopri5::integrate_until;
use super::integrators::{generalized_alpha, verlet, IntegrationFailure, Stats, Step, Tolerances};
use super::joint::{self, JointedArm};
use super::outputs::{step_maximum, ArmOutputs};
use super::params::{ArmParams, DriveKind, Formulation, Integrator, ParamError};
use super::profile::{Piece, Profile, Segment};

/// Accepted + rejected steps allowed per segment before `SimError::StepLimit`.
pub const MAX_STEPS_PER_SEGMENT: usize = 2_000_000;

/// Longest state vector: elastic joints with 6 modes, 2 (2 + 12) + 6.
const MAX_STATE: usize = joint::state_len(14);

/// Why a simulation failed. Display includes the design's values.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SimError {
    #[error("invalid design: {0}")]
    InvalidParams(#[from] ParamError),
    #[error("integration failed at t = {t} s: step size underflow (h = {h} s); design: {design}")]
    StepSizeUnderflow { t: f64, h: f64, design: String },
    #[error(
        "integration failed at t = {t} s: step limit of {steps} steps reached; design: {design}"
    )]
    StepLimit {
        t: f64,
        steps: usize,
        design: String,
    },
    #[error("integration failed at t = {t} s: non-finite state (mass matrix singular or overflow); design: {design}")]
    NonFinite { t: f64, design: String },
    #[error("no stable rest under the arm's weight at joint angles {pose:?} rad (gravity = {gravity} m/s^2): a link that buckles under its own weight or a gear too soft to hold it; design: {design}")]
    NoRest {
        pose: [f64; 2],
        gravity: f64,
        design: String,
    },
    #[error("geometrically exact formulation: {nodes} quadrature nodes per link cannot resolve the links' shape (tangent-field tail {tail:e} > {tolerance:e}: the links curl more than the nodes can follow, far past what small strains allow); design: {design}")]
    Unresolved {
        nodes: usize,
        tail: f64,
        tolerance: f64,
        design: String,
    },
}

impl SimError {
    fn from_failure(failure: IntegrationFailure, params: &ArmParams) -> SimError {
        let design = params.summary();
        match failure {
            IntegrationFailure::StepSizeUnderflow { t, h } => {
                SimError::StepSizeUnderflow { t, h, design }
            }
            IntegrationFailure::StepLimit { t, steps } => SimError::StepLimit { t, steps, design },
            IntegrationFailure::NonFinite { t } => SimError::NonFinite { t, design },
        }
    }
}

/// Integration counters summed over the segments.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct SimStats {
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub rhs_evaluations: usize,
    /// Quadrature nodes per link of the geometrically exact run the outputs come from (the
    /// production count, or 2x / 4x where the links curled beyond it); None for assumed modes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nodes_per_link: Option<usize>,
    /// Shape functions per link of the run the outputs come from: `modes`, or one more where
    /// the links curled (`ArmParams::curl_refinement`).
    pub functions_per_link: usize,
}

impl SimStats {
    fn add(&mut self, stats: &Stats) {
        self.accepted_steps += stats.accepted;
        self.rejected_steps += stats.rejected;
        self.rhs_evaluations += stats.evaluations;
    }
}

/// The state at one requested time of `simulate_trajectory`.
#[derive(Clone, Debug, Serialize)]
pub struct TrajectorySample {
    /// s.
    pub t: f64,
    /// Q = [theta1, theta2, q_11..q_1n, q_21..q_2n] (rad, m).
    pub coordinates: Vec<f64>,
    /// d = p_ee - p_rigid, m.
    pub deflection: [f64; 2],
    /// Joint torques, N m.
    pub torque: [f64; 2],
    /// Root bending stresses, Pa.
    pub root_stress: [f64; 2],
    /// Motor angles, rad (elastic joints only; a rigid joint's is its link angle).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motor_angle: Option<[f64; 2]>,
}

/// Final state of `integrate_forced`.
#[derive(Clone, Debug)]
pub struct ForcedMotion {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Integral of |d|^2 dt, m^2 s.
    pub ve: f64,
    /// Energy dissipated, J: the integral of the damping power (the links', the gears', the
    /// wall's damping and friction), and the spring energy the wall's releases kept
    /// ([`super::contact::Wall::spring_energy`]).
    pub dissipated: f64,
    /// The geometrically exact discretisation the state belongs to (see `SimStats`).
    pub nodes_per_link: Option<usize>,
    /// Motor angles and rates (rad, rad/s) with elastic joints, else None.
    pub motor: Option<([f64; 2], [f64; 2])>,
    /// With a wall: the largest normal force (N), the time in contact (s) and the onsets.
    pub peak_contact_force: f64,
    pub contact_time: f64,
    pub impacts: usize,
}

/// Simulates one design under its manoeuvre and drive. Thread-safe (no shared state).
pub fn simulate(params: &ArmParams) -> Result<ArmOutputs, SimError> {
    simulate_with_stats(params).map(|(outputs, _)| outputs)
}

/// One simulation as `flexsa simulate` prints it and the Python package's `simulate` returns it:
/// the outputs, the validity flags, the integration counters and the design.
#[derive(Debug, serde::Serialize)]
pub struct SimulationRecord<'a> {
    #[serde(flatten)]
    pub outputs: ArmOutputs,
    pub stats: SimStats,
    pub params: &'a ArmParams,
}

impl SimulationRecord<'_> {
    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("outputs serialise");
        text.push('\n');
        text
    }
}

/// Whether maximum deflection `md` (m) exceeds 5 % of the reach L1 + L2: outside
/// small-deflection theory (the `outside_small_deflection` flag).
pub fn outside_small_deflection(params: &ArmParams, md: f64) -> bool {
    md > 0.05 * (params.length1 + params.length2)
}

/// Whether either link's peak root stress (Pa) exceeds the yield strength (the `above_yield`
/// flag).
pub fn above_yield(params: &ArmParams, peak_stress: &[f64]) -> bool {
    peak_stress.iter().any(|s| *s > params.yield_strength)
}

/// `simulate` plus the integration counters.
pub fn simulate_with_stats(params: &ArmParams) -> Result<(ArmOutputs, SimStats), SimError> {
    params.validate()?;
    let run = run_design(params, &[])?;
    let md = run.md_squared.sqrt();
    let outputs = ArmOutputs {
        ve: run.ve,
        md,
        residual: run.residual_squared.sqrt(),
        peak_torque: run.peak_torque,
        peak_stress: run.peak_stress,
        mass: params.arm_mass(),
        first_frequency: super::frequency::first_frequency(params)?,
        small_deflection_exceeded: outside_small_deflection(params, md),
        above_yield: above_yield(params, &run.peak_stress),
        joint_deflection1: None,
        joint_deflection2: None,
        joint_residual: None,
        static_sag: None,
        ve_dynamic: None,
        peak_contact_force: None,
        contact_time: None,
        impacts: None,
    };
    let elastic = params.joints.is_elastic();
    let outputs = if elastic {
        ArmOutputs {
            joint_deflection1: Some(run.joint_deflection_squared[0].sqrt()),
            joint_deflection2: Some(run.joint_deflection_squared[1].sqrt()),
            joint_residual: Some(run.joint_residual_squared.sqrt()),
            ..outputs
        }
    } else {
        outputs
    };
    let outputs = if params.gravity != 0.0 {
        ArmOutputs {
            static_sag: Some(run.static_sag),
            ve_dynamic: Some(run.ve_dynamic),
            ..outputs
        }
    } else {
        outputs
    };
    let outputs = if params.contact_stiffness > 0.0 {
        ArmOutputs {
            peak_contact_force: Some(run.contact.peak_force),
            contact_time: Some(run.contact.time),
            impacts: Some(run.contact.impacts),
            ..outputs
        }
    } else {
        outputs
    };
    let values = [
        run.contact.peak_force,
        run.static_sag,
        run.ve_dynamic,
        outputs.ve,
        outputs.md,
        outputs.residual,
        outputs.peak_torque[0],
        outputs.peak_torque[1],
        outputs.peak_stress[0],
        outputs.peak_stress[1],
    ];
    // An overflowing state can stay finite in the integrator's norm yet give infinite outputs:
    // such a design has failed, and must never reach the estimators as a number.
    let joint_values = [
        run.joint_deflection_squared[0],
        run.joint_deflection_squared[1],
        run.joint_residual_squared,
    ];
    if values.iter().chain(&joint_values).any(|v| !v.is_finite()) {
        return Err(SimError::NonFinite {
            t: params.duration + params.settle,
            design: params.summary(),
        });
    }
    Ok((outputs, run.stats))
}

/// The state, deflection and torques at the given times (sorted ascending, within [0, T + Ts]),
/// interpolated from the same integration as `simulate` (dense output, not a re-run per time).
pub fn simulate_trajectory(
    params: &ArmParams,
    times: &[f64],
) -> Result<Vec<TrajectorySample>, SimError> {
    params.validate()?;
    let end = params.duration + params.settle;
    let ordered = times.windows(2).all(|w| w[0] <= w[1]);
    if !ordered || times.iter().any(|t| !(0.0..=end).contains(t)) {
        return Err(SimError::InvalidParams(ParamError::OutOfRange {
            field: "times".into(),
            value: format!("{times:?}"),
            allowed: format!("ascending times within [0, {end}] s"),
        }));
    }
    Ok(run_design(params, times)?.samples)
}

/// Integrates the full forward dynamics (the params' `pd` or `torque` law; zero amplitudes give
/// free motion) from an arbitrary initial state over [0, t_end]. For conservation tests.
pub fn integrate_forced(
    params: &ArmParams,
    q0: &[f64],
    qd0: &[f64],
    t_end: f64,
) -> Result<ForcedMotion, SimError> {
    let motor = (
        [
            q0.first().copied().unwrap_or(0.0),
            q0.get(1).copied().unwrap_or(0.0),
        ],
        [
            qd0.first().copied().unwrap_or(0.0),
            qd0.get(1).copied().unwrap_or(0.0),
        ],
    );
    integrate_forced_with_motors(params, q0, qd0, motor, t_end)
}

/// `integrate_forced` from a given motor state (angles, rates; rad, rad/s), used by arms with
/// elastic joints (rigid joints ignore it; `integrate_forced` starts the motors at the link
/// angles and rates, springs relaxed).
pub fn integrate_forced_with_motors(
    params: &ArmParams,
    q0: &[f64],
    qd0: &[f64],
    motor: ([f64; 2], [f64; 2]),
    t_end: f64,
) -> Result<ForcedMotion, SimError> {
    params.validate()?;
    let n = 2 + 2 * params.modes;
    if params.drive == DriveKind::Prescribed || q0.len() != n || qd0.len() != n || t_end <= 0.0 {
        return Err(SimError::InvalidParams(ParamError::OutOfRange {
            field: "drive".into(),
            value: format!(
                "{:?} with {} coordinates over {t_end} s",
                params.drive,
                q0.len()
            ),
            allowed: format!("pd or torque, {n} coordinates, t_end > 0"),
        }));
    }
    let elastic = params.joints.is_elastic();
    // The jointed state carries the motors between Q' and ve (`joint::state_len`).
    let extra = if elastic { 4 } else { 0 };
    let mut initial = vec![0.0; 2 * n + 2 + extra];
    initial[..n].copy_from_slice(q0);
    initial[n..2 * n].copy_from_slice(qd0);
    if elastic {
        initial[2 * n..2 * n + 2].copy_from_slice(&motor.0);
        initial[2 * n + 2..2 * n + 4].copy_from_slice(&motor.1);
    }
    let run = dispatch_run(params, &[], Some((&initial, t_end)))?;
    let y = run.final_state;
    Ok(ForcedMotion {
        q: y[..n].to_vec(),
        qd: y[n..2 * n].to_vec(),
        ve: y[2 * n + extra],
        dissipated: y[2 * n + 1 + extra] + run.contact.released,
        nodes_per_link: run.stats.nodes_per_link,
        motor: elastic.then(|| ([y[2 * n], y[2 * n + 1]], [y[2 * n + 2], y[2 * n + 3]])),
        peak_contact_force: run.contact.peak_force,
        contact_time: run.contact.time,
        impacts: run.contact.impacts,
    })
}

/// What one run collects.
struct Run {
    ve: f64,
    /// max |d|^2 over [0, T + Ts] and over [T, T + Ts], m^2.
    md_squared: f64,
    residual_squared: f64,
    peak_torque: [f64; 2],
    peak_stress: [f64; 2],
    /// max (motor - link angle)^2 per joint over [0, T + Ts], and over both joints on
    /// [T, T + Ts], rad^2 (zero for rigid joints).
    joint_deflection_squared: [f64; 2],
    joint_residual_squared: f64,
    /// With gravity: |d| at rest at the end pose (m) and the integral of |d - d_static|^2
    /// (m^2 s); zero without.
    static_sag: f64,
    ve_dynamic: f64,
    contact: ContactRecord,
    stats: SimStats,
    samples: Vec<TrajectorySample>,
    /// The state at the end, in the first S entries (fixed size: no heap on the hot path).
    final_state: [f64; MAX_STATE],
}

/// One design's run from rest, simulated again with the refined settings where the first run
/// shows links that its basis does not follow (`ArmParams::curl_refinement`); the outputs and
/// the counters are the last run's.
fn run_design(params: &ArmParams, times: &[f64]) -> Result<Run, SimError> {
    let run = dispatch_run(params, times, None)?;
    match params.curl_refinement(run.md_squared.sqrt()) {
        Some(refined) => dispatch_run(&refined, times, None),
        None => Ok(run),
    }
}

fn dispatch_run(
    params: &ArmParams,
    times: &[f64],
    forced_start: Option<(&[f64], f64)>,
) -> Result<Run, SimError> {
    let profile = Profile::new(params);
    let prescribed = params.drive == DriveKind::Prescribed;
    // One monomorphic instance per (modes, formulation, drive); both formulations share the
    // tolerances, the segments and the segment loop.
    with_modes!(params.modes, |N, NQ, NF, SP, SF| match params.formulation {
        Formulation::AssumedModes => {
            let design = ModalArm::<N>::new(params);
            if params.joints.is_elastic() {
                const SE: usize = joint::state_len(NQ);
                let mut system = JointedArm::<ModalArm<N>, NQ, SE>::new(&design, profile, params);
                run_jointed(
                    &mut system,
                    &design.frequency,
                    &profile,
                    params,
                    times,
                    forced_start,
                    weight(&design, params),
                )
            } else if prescribed {
                let mut system = PrescribedArm::<ModalArm<N>, NQ, NF, SP>::new(&design, profile);
                let gravity = weight(&design, params);
                run_prescribed(
                    &mut system,
                    &design.frequency,
                    &profile,
                    params,
                    times,
                    gravity,
                )
            } else {
                let law = TorqueLaw::new(params);
                let mut system = ForcedArm::<ModalArm<N>, NQ, SF>::new(&design, profile, law);
                run_forced(
                    &mut system,
                    &design.frequency,
                    &profile,
                    params,
                    times,
                    forced_start,
                    weight(&design, params),
                )
            }
        }
        Formulation::GeometricallyExact => {
            // Nodes per link: the production count, doubled while the arm's shape outruns them
            // (see `geometrically_exact::RESOLUTION_TOLERANCE`).
            const K: usize = geometrically_exact::nodes_per_link(N);
            let tolerance = geometrically_exact::RESOLUTION_TOLERANCE;
            let start = forced_start;
            let (run, tail) = run_exact::<N, NQ, NF, SP, SF, { joint::state_len(NQ) }, K>(
                params, &profile, times, start,
            )?;
            if tail <= tolerance {
                return Ok(run);
            }
            let (run, tail) = run_exact::<N, NQ, NF, SP, SF, { joint::state_len(NQ) }, { 2 * K }>(
                params, &profile, times, start,
            )?;
            if tail <= tolerance {
                return Ok(run);
            }
            let (run, tail) = run_exact::<N, NQ, NF, SP, SF, { joint::state_len(NQ) }, { 4 * K }>(
                params, &profile, times, start,
            )?;
            if tail <= tolerance {
                Ok(run)
            } else {
                Err(SimError::Unresolved {
                    nodes: 4 * K,
                    tail,
                    tolerance,
                    design: params.summary(),
                })
            }
        }
    })
}

/// One geometrically exact simulation with K nodes per link, and the largest quadrature tail
/// of the states its outputs come from.
fn run_exact<
    const N: usize,
    const NQ: usize,
    const NF: usize,
    const SP: usize,
    const SF: usize,
    const SE: usize,
    const K: usize,
>(
    params: &ArmParams,
    profile: &Profile,
    times: &[f64],
    forced_start: Option<(&[f64], f64)>,
) -> Result<(Run, f64), SimError> {
    let arm = ExactArm::<N, NQ, K>::new(params);
    let frequency = arm.design.frequency;
    if params.joints.is_elastic() {
        let mut system = JointedArm::<ExactArm<N, NQ, K>, NQ, SE>::new(&arm, *profile, params);
        let mut run = run_jointed(
            &mut system,
            &frequency,
            profile,
            params,
            times,
            forced_start,
            weight(&arm.design, params),
        )?;
        run.stats.nodes_per_link = Some(K);
        Ok((run, system.worst_tail()))
    } else if params.drive == DriveKind::Prescribed {
        let mut system = PrescribedArm::<ExactArm<N, NQ, K>, NQ, NF, SP>::new(&arm, *profile);
        let gravity = weight(&arm.design, params);
        let mut run = run_prescribed(&mut system, &frequency, profile, params, times, gravity)?;
        run.stats.nodes_per_link = Some(K);
        Ok((run, system.worst_tail()))
    } else {
        let law = TorqueLaw::new(params);
        let mut system = ForcedArm::<ExactArm<N, NQ, K>, NQ, SF>::new(&arm, *profile, law);
        let mut run = run_forced(
            &mut system,
            &frequency,
            profile,
            params,
            times,
            forced_start,
            weight(&arm.design, params),
        )?;
        run.stats.nodes_per_link = Some(K);
        Ok((run, system.worst_tail()))
    }
}

/// The prescribed drive of either formulation, state [q_f (2N), q_f' (2N), ve]: elastic
/// coordinates atol (m), their rates atol w_ij (m/s), ve its own scale.
fn run_prescribed<const N: usize, const SP: usize, A: ArmSystem<SP>>(
    system: &mut A,
    frequency: &[SVector<f64, N>; 2],
    profile: &Profile,
    params: &ArmParams,
    times: &[f64],
    gravity: Option<StaticResponse>,
) -> Result<Run, SimError> {
    let nf = 2 * N;
    debug_assert_eq!(SP, 2 * nf + 1);
    let scale = ToleranceScale::new(params);
    let (segments, count) = profile.segments();
    let mut atol = SVector::<f64, SP>::zeros();
    scale.elastic_coordinates(&mut atol, 0, nf, frequency);
    atol[2 * nf] = scale.ve;
    let tol = scale.tolerances(atol);
    let start = Start::of(None, SVector::zeros);
    run_segments(
        system,
        &segments[..count],
        start,
        &tol,
        params,
        times,
        gravity,
    )
}

/// The full-dynamics drives of either formulation, state [Q, Q', ve, dissipated]: joint angles
/// atol/(L1 + L2) (rad), their rates that times w_11, elastic coordinates as in the prescribed
/// drive; the dissipated-energy diagnostic does not steer the step size.
fn run_forced<const N: usize, const SF: usize, A: ArmSystem<SF>>(
    system: &mut A,
    frequency: &[SVector<f64, N>; 2],
    profile: &Profile,
    params: &ArmParams,
    times: &[f64],
    start: Option<(&[f64], f64)>,
    gravity: Option<StaticResponse>,
) -> Result<Run, SimError> {
    let nq = 2 + 2 * N;
    debug_assert_eq!(SF, 2 * nq + 2);
    let scale = ToleranceScale::new(params);
    let (segments, count) = forced_segments(params, profile, start.map(|s| s.1));
    let mut atol = SVector::<f64, SF>::zeros();
    scale.joint_angles(&mut atol, nq, frequency[0][0]);
    scale.elastic_coordinates(&mut atol, 2, nq + 2, frequency);
    atol[2 * nq] = scale.ve;
    atol[2 * nq + 1] = f64::INFINITY;
    let tol = scale.tolerances(atol);
    let start = Start::of(start, || {
        let mut y0 = SVector::<f64, SF>::zeros();
        y0[0] = params.theta_start[0];
        y0[1] = params.theta_start[1];
        y0
    });
    run_segments(
        system,
        &segments[..count],
        start,
        &tol,
        params,
        times,
        gravity,
    )
}

/// Either formulation with elastic joints ([`joint`]), state [Q, Q', theta_m, theta_m', ve,
/// dissipated]: Q and Q' as in the full-dynamics drives, motor angles as joint angles, their
/// rates atol/(L1 + L2) times the faster of w_11 and the motor's own sqrt(k/J_m). Entries a drive
/// does not integrate have zero derivatives and so zero error.
fn run_jointed<const N: usize, const SE: usize, A: ArmSystem<SE>>(
    system: &mut A,
    frequency: &[SVector<f64, N>; 2],
    profile: &Profile,
    params: &ArmParams,
    times: &[f64],
    start: Option<(&[f64], f64)>,
    gravity: Option<StaticResponse>,
) -> Result<Run, SimError> {
    let nq = 2 + 2 * N;
    debug_assert_eq!(SE, joint::state_len(nq));
    let scale = ToleranceScale::new(params);
    let (segments, count) = forced_segments(params, profile, start.map(|s| s.1));
    let mut atol = SVector::<f64, SE>::zeros();
    scale.joint_angles(&mut atol, nq, frequency[0][0]);
    scale.elastic_coordinates(&mut atol, 2, nq + 2, frequency);
    let angle_tol = scale.angle;
    let m0 = joint::motor_offset(nq);
    for r in 0..2 {
        let motor_frequency = match (
            params.joints.stiffness[r],
            params.joints.motor_inertia[r].filter(|j| *j > 0.0),
        ) {
            (Some(k), Some(j)) => (k / j).sqrt(),
            _ => 0.0,
        };
        atol[m0 + r] = angle_tol;
        atol[m0 + 2 + r] = angle_tol * frequency[0][0].max(motor_frequency);
    }
    atol[m0 + 4] = scale.ve;
    atol[m0 + 5] = f64::INFINITY;
    let tol = scale.tolerances(atol);
    let start = Start::of(start, || {
        let mut y0 = SVector::<f64, SE>::zeros();
        for r in 0..2 {
            y0[r] = params.theta_start[r];
            y0[m0 + r] = params.theta_start[r];
        }
        y0
    });
    run_segments(
        system,
        &segments[..count],
        start,
        &tol,
        params,
        times,
        gravity,
    )
}

/// Absolute-tolerance scales, the one statement of every drive's tolerances: elastic
/// coordinates in m (atol); their rates atol * w_ij; joint angles atol / (L1 + L2) (rad), their
/// rates that times w_11; ve atol * (L1 + L2) * (T + Ts) (a deflection error atol on a
/// deflection of order the arm length).
struct ToleranceScale {
    rtol: f64,
    elastic: f64,
    angle: f64,
    ve: f64,
}

impl ToleranceScale {
    fn new(params: &ArmParams) -> ToleranceScale {
        let reach = params.length1 + params.length2;
        ToleranceScale {
            rtol: params.rtol,
            elastic: params.atol,
            angle: params.atol / reach,
            ve: params.atol * reach * (params.duration + params.settle),
        }
    }

    /// The links' elastic coordinates from state index `at`, their rates from `rates_at`.
    fn elastic_coordinates<const N: usize, const S: usize>(
        &self,
        atol: &mut SVector<f64, S>,
        at: usize,
        rates_at: usize,
        frequency: &[SVector<f64, N>; 2],
    ) {
        for i in 0..2 {
            for j in 0..N {
                atol[at + i * N + j] = self.elastic;
                atol[rates_at + i * N + j] = self.elastic * frequency[i][j];
            }
        }
    }

    /// The two joint angles at state indices 0 and 1, their rates from `rates_at`.
    fn joint_angles<const S: usize>(&self, atol: &mut SVector<f64, S>, rates_at: usize, w11: f64) {
        for r in 0..2 {
            atol[r] = self.angle;
            atol[rates_at + r] = self.angle * w11;
        }
    }

    fn tolerances<const S: usize>(&self, atol: SVector<f64, S>) -> Tolerances<S> {
        Tolerances {
            rtol: self.rtol,
            atol,
            max_steps: MAX_STEPS_PER_SEGMENT,
        }
    }
}

/// Segments for the full-dynamics drives: the profile's pieces (the PD reference jumps there), or
/// [0, t_end] for a free run, split further at the bang-bang switching times.
fn forced_segments(
    params: &ArmParams,
    profile: &Profile,
    t_end: Option<f64>,
) -> ([Segment; 8], usize) {
    let mut out = [Segment {
        start: 0.0,
        end: 0.0,
        piece: Piece::Hold,
    }; 8];
    let (pieces, count) = match t_end {
        // A free run: one hold piece (the PD law holds theta_end), split at the switches below.
        Some(t_end) => {
            let mut hold = [Segment {
                start: 0.0,
                end: t_end,
                piece: Piece::Hold,
            }; 4];
            hold[0].end = t_end;
            (hold, 1)
        }
        None => profile.segments(),
    };
    // At most 4 piece starts, the end and 2 switching times (a fixed array: no heap).
    let mut breaks = [0.0; 7];
    let mut len = 0;
    for piece in &pieces[..count] {
        breaks[len] = piece.start;
        len += 1;
    }
    let end = pieces[count - 1].end;
    breaks[len] = end;
    len += 1;
    if params.drive == DriveKind::Torque {
        for t in [params.torque_switch, 2.0 * params.torque_switch] {
            if t > 0.0 && t < end {
                breaks[len] = t;
                len += 1;
            }
        }
    }
    let breaks = &mut breaks[..len];
    breaks.sort_by(f64::total_cmp);
    let mut unique = 1;
    for i in 1..breaks.len() {
        if breaks[i] - breaks[unique - 1] > 1e-12 * end {
            breaks[unique] = breaks[i];
            unique += 1;
        }
    }
    let breaks = &breaks[..unique];
    let mut n = 0;
    for w in breaks.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let piece = pieces[..count]
            .iter()
            .find(|s| mid >= s.start && mid <= s.end)
            .map_or(Piece::Hold, |s| s.piece);
        out[n] = Segment {
            start: w[0],
            end: w[1],
            piece,
        };
        n += 1;
    }
    (out, n)
}

/// Where a run starts: the state, and whether the arm is first brought to rest under its weight
/// there (a run from `theta_start`; not a free run from a given state).
struct Start<const S: usize> {
    y: SVector<f64, S>,
    at_rest: bool,
}

impl<const S: usize> Start<S> {
    /// A free run's given state (`given`: the state and the end time), else the run's own start
    /// at `theta_start`, brought to rest.
    fn of(given: Option<(&[f64], f64)>, at_theta_start: impl FnOnce() -> SVector<f64, S>) -> Self {
        match given {
            Some((initial, _)) => Start {
                y: SVector::from_column_slice(initial),
                at_rest: false,
            },
            None => Start {
                y: at_theta_start(),
                at_rest: true,
            },
        }
    }
}

/// The gravity model of a design: its first-order static response where `gravity` is not 0.
fn weight<const N: usize>(design: &ModalArm<N>, params: &ArmParams) -> Option<StaticResponse> {
    (params.gravity != 0.0).then(|| StaticResponse::new(design, params))
}

/// |d - d_static(pose)|^2 of a deviation, m^2: the integrand of `ve_dynamic`, in link 1's frame
/// (the quasi-static shape is in the pose's, which an elastic joint's twist turns against it).
#[inline]
fn from_static(response: &StaticResponse, deviation: &Deviation) -> f64 {
    let d = deviation.link1_frame;
    let mut quasi_static = response.deflection(deviation.pose);
    let twist = deviation.pose[0] - deviation.link1_angle;
    if twist != 0.0 {
        let (s, c) = twist.sin_cos();
        let [x, y] = quasi_static;
        quasi_static = [c * x - s * y, s * x + c * y];
    }
    (d[0] - quasi_static[0]).powi(2) + (d[1] - quasi_static[1]).powi(2)
}

fn run_segments<const S: usize, A: ArmSystem<S>>(
    system: &mut A,
    segments: &[Segment],
    from: Start<S>,
    tol: &Tolerances<S>,
    params: &ArmParams,
    times: &[f64],
    gravity: Option<StaticResponse>,
) -> Result<Run, SimError> {
    let mut y = from.y;
    // With gravity: the run starts at rest, and the rest at the end pose gives the static sag.
    let mut static_sag = 0.0;
    if gravity.is_some() && from.at_rest {
        let no_rest = |pose: [f64; 2]| SimError::NoRest {
            pose,
            gravity: params.gravity,
            design: params.summary(),
        };
        y = system
            .at_rest(&y)
            .ok_or_else(|| no_rest(params.theta_start))?;
        let d = system
            .rest_deflection(params.theta_end)
            .ok_or_else(|| no_rest(params.theta_end))?;
        static_sag = d[0].hypot(d[1]);
    }
    // With a wall: the mode of the start state ([`super::contact`]).
    let mut contact = ContactRecord::default();
    let start_time = segments.first().map_or(0.0, |s| s.start);
    if system.wall().is_some() {
        let in_contact = system.wall_gap(start_time, &y).switch > 0.0;
        system.set_in_contact(in_contact);
        contact.impacts += usize::from(in_contact);
    }
    let mut ve_dynamic = 0.0;
    let mut md_squared: f64 = 0.0;
    let mut residual_squared: f64 = 0.0;
    // Running maxima of |torque1|, |torque2|, sigma_1, sigma_2 and the contact force.
    let mut peak = [0.0f64; PEAKED];
    let mut stats = SimStats {
        functions_per_link: params.modes,
        ..SimStats::default()
    };
    let mut samples = Vec::with_capacity(times.len());
    let mut next_sample = 0;
    let residual_start = params.duration;
    // |d|^2 at the end of the run: the residual when the settle time is zero.
    let mut g_end = 0.0;
    let mut any_residual = false;
    // Elastic joints only (`A::ELASTIC_JOINTS`): the gear twist, squared.
    let mut joint_squared = [0.0f64; 2];
    let mut joint_residual_squared: f64 = 0.0;
    let mut joint_end = [0.0f64; 2];
    for segment in segments {
        system.set_segment(segment);
        let in_residual = segment.start >= residual_start * (1.0 - 1e-12);
        // Spans between the wall's switches (one span without a wall).
        let mut span_start = segment.start;
        let mut segment_steps = 0;
        loop {
            // Right-sided values at the span start.
            let start = system.observe(span_start, &y);
            let mut g_old = start.deviation.squared();
            let mut dynamic_old = gravity
                .as_ref()
                .map_or(0.0, |r| from_static(r, &start.deviation));
            let mut peaked_old = peaked(&start);
            for k in 0..PEAKED {
                peak[k] = peak[k].max(peaked_old[k]);
            }
            md_squared = md_squared.max(g_old);
            if in_residual {
                residual_squared = residual_squared.max(g_old);
            }
            let mut joint_old = [0.0f64; 2];
            if A::ELASTIC_JOINTS {
                joint_old = system.joint_deflection(span_start, &y);
                for r in 0..2 {
                    let squared = joint_old[r] * joint_old[r];
                    joint_squared[r] = joint_squared[r].max(squared);
                    if in_residual {
                        joint_residual_squared = joint_residual_squared.max(squared);
                    }
                }
            }
            while next_sample < times.len() && times[next_sample] <= span_start {
                samples.push(sample_at(system, span_start, &y));
                next_sample += 1;
            }
            let observer = |step: &Step<S>| {
                // The end stage's by-products (no second evaluation); |d|^2 is the same at `y`.
                let end = system.observe(step.time(1.0), &step.end_stage);
                let peaked_end = peaked(&end);
                // The midpoint's dynamics (torques, stresses, contact force) only where a step
                // could hold a new peak of one of them; its |d|^2 always.
                let holds: [bool; PEAKED] = std::array::from_fn(|k| {
                    // The contact force's only where there is one (no wall, out of contact: 0).
                    let force = k == CONTACT_FORCE;
                    could_hold_peak(peaked_old[k], peaked_end[k], peak[k])
                        && !(force && peaked_old[k].max(peaked_end[k]) == 0.0)
                });
                let mid_state = step.interpolate(0.5);
                let mid = if holds.iter().any(|&h| h) {
                    Some(system.observe(step.time(0.5), &mid_state))
                } else {
                    None
                };
                let (g_mid, mid_deviation) = match mid {
                    Some(mid) => (mid.deviation.squared(), mid.deviation),
                    None => {
                        let deviation = system.observe_deviation(step.time(0.5), &mid_state);
                        (deviation.squared(), deviation)
                    }
                };
                let g_new = end.deviation.squared();
                let g = |theta: f64| {
                    system.deflection_squared(step.time(theta), &step.interpolate(theta))
                };
                let running = if in_residual {
                    residual_squared
                } else {
                    md_squared
                };
                let step_max = step_maximum(g_old, g_mid, g_new, running, g);
                md_squared = md_squared.max(step_max);
                if in_residual {
                    residual_squared = residual_squared.max(step_max);
                }
                g_old = g_new;
                // ve_dynamic: Simpson's rule on the step's ends and midpoint.
                if let Some(response) = &gravity {
                    let mid = from_static(response, &mid_deviation);
                    let new = from_static(response, &end.deviation);
                    ve_dynamic += step.h / 6.0 * (dynamic_old + 4.0 * mid + new);
                    dynamic_old = new;
                }
                // Torques, root stresses and the contact force: the same continuous search, one
                // at a time; each refinement sample serves every search.
                let shared = Cell::new((f64::NAN, Observation::default()));
                let observe_at = |theta: f64| -> Observation {
                    let (cached_theta, cached) = shared.get();
                    if cached_theta == theta {
                        return cached;
                    }
                    let observation = system.observe(step.time(theta), &step.interpolate(theta));
                    shared.set((theta, observation));
                    observation
                };
                if let Some(mid) = mid {
                    let peaked_mid = peaked(&mid);
                    for k in (0..PEAKED).filter(|&k| holds[k]) {
                        let step_peak = step_maximum(
                            peaked_old[k] * peaked_old[k],
                            peaked_mid[k] * peaked_mid[k],
                            peaked_end[k] * peaked_end[k],
                            peak[k] * peak[k],
                            |theta| peaked(&observe_at(theta))[k].powi(2),
                        );
                        peak[k] = peak[k].max(step_peak.sqrt());
                    }
                }
                peaked_old = peaked_end;
                // Gear twists: the same search.
                if A::ELASTIC_JOINTS {
                    let joint_new = system.joint_deflection(step.time(1.0), &step.y);
                    let joint_mid = system.joint_deflection(step.time(0.5), &step.interpolate(0.5));
                    for r in 0..2 {
                        let running = if in_residual {
                            joint_residual_squared
                        } else {
                            joint_squared[r]
                        };
                        let joint_peak = step_maximum(
                            joint_old[r] * joint_old[r],
                            joint_mid[r] * joint_mid[r],
                            joint_new[r] * joint_new[r],
                            running,
                            |theta| {
                                system.joint_deflection(step.time(theta), &step.interpolate(theta))
                                    [r]
                                    .powi(2)
                            },
                        );
                        joint_squared[r] = joint_squared[r].max(joint_peak);
                        if in_residual {
                            joint_residual_squared = joint_residual_squared.max(joint_peak);
                        }
                    }
                    joint_old = joint_new;
                }
                let t_new = step.time(1.0);
                while next_sample < times.len() && times[next_sample] <= t_new {
                    let theta = ((times[next_sample] - step.t_old) / step.h).clamp(0.0, 1.0);
                    let t = step.time(theta);
                    samples.push(sample_at(system, t, &step.interpolate(theta)));
                    next_sample += 1;
                }
            };
            // The wall's switches inside an accepted step end the span there.
            let events = |step: &Step<S>| {
                let wall = system.wall()?;
                locate_switch(wall.in_contact(), |theta| {
                    system
                        .wall_gap(step.time(theta), &step.interpolate(theta))
                        .switch
                })
            };
            let (t0, t1) = (span_start, segment.end);
            let end = match params.integrator {
                Integrator::Dopri5 => integrate_until(&*system, t0, t1, y, tol, observer, events),
                Integrator::VelocityVerlet => {
                    verlet::integrate_until(&*system, t0, t1, y, tol, A::LAYOUT, observer, events)
                }
                Integrator::GeneralizedAlpha => generalized_alpha::integrate_until(
                    &*system,
                    t0,
                    t1,
                    y,
                    tol,
                    A::LAYOUT,
                    observer,
                    events,
                ),
            }
            .map_err(|f| SimError::from_failure(f, params))?;
            stats.add(&end.stats);
            y = end.y;
            g_end = g_old;
            joint_end = joint_old;
            if let Some(wall) = system.wall() {
                if wall.in_contact() {
                    contact.time += end.t - span_start;
                }
                if end.at_event {
                    // The wall's spring energy at the switch: kept by the wall at a release,
                    // given back at an onset inside it.
                    let spring = wall.spring_energy(&system.wall_gap(end.t, &y));
                    let releasing = wall.in_contact();
                    contact.released += if releasing { spring } else { -spring };
                    system.set_in_contact(!releasing);
                    contact.impacts += usize::from(!releasing);
                }
            }
            segment_steps += end.stats.accepted + end.stats.rejected;
            if !end.at_event {
                break;
            }
            if segment_steps >= MAX_STEPS_PER_SEGMENT {
                return Err(SimError::from_failure(
                    IntegrationFailure::StepLimit {
                        t: end.t,
                        steps: segment_steps,
                    },
                    params,
                ));
            }
            span_start = end.t;
        }
        any_residual |= in_residual;
    }
    if !any_residual {
        residual_squared = g_end;
        joint_residual_squared = joint_end[0].powi(2).max(joint_end[1].powi(2));
    }
    contact.peak_force = peak[CONTACT_FORCE];
    Ok(Run {
        ve: y[A::VE],
        md_squared,
        residual_squared,
        peak_torque: [peak[0], peak[1]],
        peak_stress: [peak[2], peak[3]],
        joint_deflection_squared: joint_squared,
        joint_residual_squared,
        static_sag,
        ve_dynamic,
        contact,
        stats,
        samples,
        final_state: {
            let mut state = [0.0; MAX_STATE];
            state[..S].copy_from_slice(y.as_slice());
            state
        },
    })
}

/// The outputs searched for their continuous-time maxima: |torque1|, |torque2|, sigma_1,
/// sigma_2 and the contact force.
const PEAKED: usize = 5;
/// The contact force's place among them.
const CONTACT_FORCE: usize = 4;

#[inline]
fn peaked(o: &Observation) -> [f64; PEAKED] {
    [
        o.torque[0].abs(),
        o.torque[1].abs(),
        o.root_stress[0],
        o.root_stress[1],
        o.contact_force.max(0.0),
    ]
}

/// What a run records of the wall ([`super::contact`]; zeros without one).
#[derive(Clone, Copy, Debug, Default)]
struct ContactRecord {
    /// Largest normal force, N.
    peak_force: f64,
    /// Time in contact, s.
    time: f64,
    /// Onsets (the start counts as one when the run starts in contact).
    impacts: usize,
    /// The spring energy the releases left in the wall less what onsets inside it gave back, J
    /// ([`super::contact::Wall::spring_energy`]).
    released: f64,
}

/// Whether a step whose end values are `a` and `b` can raise the running `peak` of |value|, so
/// that its midpoint's dynamics (torques and root stresses: a mass matrix and a solve) are
/// needed. The search's own premise (`outputs::REFINE_THRESHOLD`: the error control keeps
/// w h below 1 for the oscillations that carry an output) bounds an interior maximum by
/// 1 / cos(1/2) = 1.14 times the larger end value, so a step whose ends are both below 0.83 of
/// the running peak cannot reach the 0.9 of it (squared) at which `step_maximum` refines.
/// Measured: on every design of korayem2013 every output is the same to the last bit as with
/// the midpoint evaluated on every step, and the study's instructions fall by 18 %
/// (docs/performance.md).
#[inline]
fn could_hold_peak(a: f64, b: f64, peak: f64) -> bool {
    a.abs().max(b.abs()) >= 0.83 * peak
}

fn sample_at<const S: usize, A: ArmSystem<S>>(
    system: &A,
    t: f64,
    y: &SVector<f64, S>,
) -> TrajectorySample {
    let observation = system.observe(t, y);
    TrajectorySample {
        t,
        coordinates: system.coordinates(t, y),
        deflection: system.deflection(t, y),
        torque: observation.torque,
        root_stress: observation.root_stress,
        motor_angle: system.motor_angles(t, y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failure's message carries the time, the kind and the design's values.
    #[test]
    fn failure_messages_include_the_design() {
        let p = ArmParams::default();
        let e = SimError::from_failure(IntegrationFailure::StepLimit { t: 1.25, steps: 7 }, &p);
        let text = e.to_string();
        assert!(
            text.contains("t = 1.25 s") && text.contains("step limit of 7 steps"),
            "{text}"
        );
        assert!(
            text.contains("L1=0.8") && text.contains("youngs_modulus=70000000000"),
            "{text}"
        );
        let e = SimError::from_failure(IntegrationFailure::NonFinite { t: 0.5 }, &p);
        assert!(e.to_string().contains("non-finite") && e.to_string().contains("T2=0.0025"));
        let e = SimError::from_failure(
            IntegrationFailure::StepSizeUnderflow { t: 0.5, h: 1e-17 },
            &p,
        );
        assert!(e.to_string().contains("underflow") && e.to_string().contains("drive=prescribed"));
    }
}
