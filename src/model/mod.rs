//! The planar two-link arm with flexible links: physics core. Two formulations (`formulation=`):
//! the assumed-modes derivation below (the default) and [`geometrically_exact`] (exact kinematics).
//!
//! # Formulations
//! One arm description ([`params`]), two kinematic formulations behind one interface
//! ([`formulation::ArmFormulation`]: mass matrix, velocity forces, link forces, deflection), the
//! drives written once over it ([`drive`], [`joint`]) and run by one segment loop
//! ([`simulation`]), chosen by `formulation`:
//! `assumed_modes` (default for `flexsa simulate`; linear kinematics, derived below) and
//! `geometrically_exact` ([`geometrically_exact`]; exact planar kinematics of inextensible
//! links, the cross-section angle psi_i(s) = theta + sum_j phi_ij'(s) q_ij as the field, positions
//! integrals of (cos psi, sin psi)), the shipped studies' choice. Both use the same basis, the
//! same stiffness and damping, and agree in the small-amplitude limit (tests/model_geometrically_exact.rs).
//!
//! # Model
//! Each link i = 1, 2 is an aluminium Euler-Bernoulli beam of length L_i, thickness T_i (the
//! bending direction) and width W_i: A = W T, I = W T^3/12, mass per length m = rho A (kg/m),
//! flexural rigidity EI (N m^2). Lumped: hub-1 inertia J_h1, motor-2 mass m_h2 and inertia J_h2 at
//! joint 2, payload m_p and J_p at the tip. Motion in a horizontal plane: no gravity.
//!
//! Deflection v_i(x, t) = sum_j phi_ij(x) q_ij(t), n = `modes` shape functions per link, all
//! clamped at the link's root ([`basis`]):
//! - `basis=joint_loads` (default, n = 2..=6): clamped-mass modes, the exact modes of the link
//!   clamped at its root and carrying at its tip the rigid body of everything outboard (link 1:
//!   link 2 as a straight rigid rod with motor 2 and the payload; link 2: the payload). They carry
//!   the force and moment at joint 2 that clamped-free shapes cannot: with 2 per link the
//!   joint-locked arm's first two frequencies are within 0.34 % of the exact stepped beam and its
//!   quasi-static tip deflection within 0.05 % (clamped-free: 3 % and 12 % off, 6.9 % low on the
//!   mid design); measured figures in [`basis`].
//! - `basis=clamped_free` (n = 1..=6): the cantilever modes phi_j(x) = cosh(b_j x/L) - cos(b_j
//!   x/L) - s_j (sinh(b_j x/L) - sin(b_j x/L)), s_j = (cosh b_j + cos b_j)/(sinh b_j + sin b_j),
//!   b_j the roots of 1 + cos b cosh b = 0 ([`modes`]), phi_j(L) = 2 (-1)^(j+1): the earlier
//!   model, reproduced bit for bit.
//!
//! Why not the source paper's simply supported shapes sin(j pi x/L): they vanish at x = L, so each
//! link's tip stays on its chord and, with link 2's base frame turning with link 1's chord, the
//! end effector stays exactly at its rigid position: its deflection is identically zero.
//!
//! # Coordinates and kinematics
//! Q = [theta1, theta2, q_11..q_1n, q_21..q_2n] (rad, rad, m...). De Luca-Siciliano planar model
//! without foreshortening (the weight's potential keeps its second-order term,
//! [`assumed_modes::gravity`]): p1(x) = R(theta1) [x, v1(x)]; joint 2 at p1(L1); link 2's base
//! frame is turned by a2 = theta1 + v1'(L1) + theta2; p2(x) = p1(L1) + R(a2) [x, v2(x)]; the end
//! effector is p2(L2). The deviation from the rigid arm is d = p2(L2) - p_rigid(theta) with
//! p_rigid = [L1 cos th1 + L2 cos(th1 + th2), L1 sin th1 + L2 sin(th1 + th2)].
//!
//! # Energies and equations of motion
//! ```text
//! T = 1/2 sum_i int m_i |p_i'|^2 dx + 1/2 J_h1 th1'^2 + 1/2 m_h2 |p1(L1)'|^2
//!     + 1/2 J_h2 a2'^2 + 1/2 m_p |p2(L2)'|^2 + 1/2 J_p (a2' + v2'(L2)')^2 = 1/2 Q'^T M(Q) Q'
//! ```
//! Strain energy 1/2 sum_i int EI_i (v_i'')^2 dx = 1/2 Q^T K Q. Damping D, one block D_i per link
//! (`damping_model`, [`integrals`]): `modal` (default), every clamped mode of the bare link in its
//! basis (eigenproblem K_i, M_i = m_i int phi phi dx) gets the ratio zeta, D_i = M_i Phi
//! diag(2 zeta w_k) Phi^T M_i (clamped-free: diag(2 zeta w_ij m_i int phi_j^2) with w_ij =
//! (b_j/L_i)^2 sqrt(EI_i/m_i)); `stiffness_proportional`, D_i = (2 zeta / w_i1) K_i with w_i1 =
//! (1.8751040687119611/L_i)^2 sqrt(EI_i/m_i), the bare link's first cantilever frequency (Exudyn's
//! definition: mode j of the link gets zeta w_j/w_i1). Lagrange gives
//! M(Q) Q'' + h(Q, Q') + K Q + D Q' = [tau1, tau2, 0, ..., 0], h the full Coriolis and centrifugal
//! terms ([`assumed_modes::dynamics`]); the modal integrals are computed once per design ([`integrals`]).
//!
//! # Manoeuvre, drives and integration
//! Rest-to-rest from theta_start to theta_end over T (trapezoidal velocity with acceleration
//! fraction a, cycloidal or quintic), then a settle time Ts ([`profile`]). Drives ([`drive`]):
//! prescribed (ideal servo; only the elastic rows are integrated, torques from the joint rows),
//! pd (full dynamics, rigid inverse-dynamics feed-forward + PD), torque (open-loop bang-bang).
//! Integration (`integrator=`): Dormand-Prince 5(4) with dense output ([`integrators::dopri5`], the
//! default) or velocity Verlet with a local position-error estimate ([`integrators::verlet`]: one evaluation
//! per step and twice the stability interval per evaluation, second order), restarted at every
//! breakpoint where the acceleration may jump; which tolerance a study needs is the rule of
//! `study::tolerance`. Error control per component: elastic coordinates
//! atol (m) + rtol |q|, their rates atol w_ij (m/s, w_ij the link's clamped frequencies in its
//! basis), joint angles atol/(L1+L2) (rad), ve atol (L1+L2)(T+Ts). The stepper is explicit: on
//! stiff designs its step is bounded by stability at the highest frequency of the elastic system,
//! not by accuracy. Stiff corner (0.2 m, 4 mm, 7 cm): joint-locked highest frequency 6330 rad/s
//! with 2 joint-loads functions per link against 5400 rad/s with 2 clamped-free modes, and
//! 7440-7840 accepted steps for any rtol from 1e-3 to 1e-8 (clamped-free 6550-7110), about 1.3x
//! the stability minimum 3 s x w_max / 3.3 = 5750 (Dormand-Prince: h w_max <= 3.3). Velocity
//! Verlet ([`integrators::verlet`]) is stable to h w_max < 2 with one evaluation per step: 13,912 evaluations
//! on the stiff corner at rtol 1e-3 against Dormand-Prince's 52,232 (its floor 3 s x w_max / 2 =
//! 9,495). An integrator whose stability does not depend on w_max (implicit, Rosenbrock, or
//! exponential for the linear elastic part) would remove that cost; the stiffness ratio within a
//! link is only about 6 (its second to first frequency), so such a method would still have to
//! resolve the first mode's ringing at these tolerances.
//!
//! # Outputs (SI)
//! ve = int_0^(T+Ts) |d|^2 dt (m^2 s, an extra state); md = max |d| over [0, T+Ts] and residual =
//! max |d| over [T, T+Ts] (m), continuous-time maxima searched in each step's dense output;
//! peak_torque = [max |tau1|, max |tau2|] (N m), continuous-time maxima found the same way, with
//! both one-sided values at each breakpoint (each segment evaluates its own side);
//! peak_stress = [max sigma_1, max sigma_2] (Pa), sigma_i = E (T_i/2) |sum_j phi_ij''(0) q_ij| the
//! bending stress at link i's root (both formulations: psi_i'(0) is the same sum), continuous-time
//! maxima; mass (kg). A diverging run (non-finite state or output) is a `SimError`, never a number.
//!
//! Validity flags (information, not errors): `above_yield` when a peak root stress exceeds
//! `yield_strength` (default 270 MPa, 6061-T6); `small_deflection_exceeded` when md > 5 % of
//! L1 + L2. What that threshold means, measured against the geometrically exact formulation
//! (`cargo run --release --example linear_model_error 2000 7`: 2000 designs of the korayem2013
//! ranges at its manoeuvre; error of the assumed-modes ve and md, median [10 %, 90 %]):
//!
//! | exact md/(L1+L2) | designs | ve error | md error |
//! |---|---|---|---|
//! | < 0.01 | 73 | +0.1 % [-0.2, +0.6] | +0.0 % [+0.0, +0.1] |
//! | 0.01-0.05 | 199 | +0.2 % [-0.7, +1.1] | +0.1 % [-0.2, +0.2] |
//! | 0.05-0.1 | 158 | +0.2 % [-2.8, +2.1] | +0.2 % [-2.4, +1.1] |
//! | 0.1-0.2 | 289 | +1.3 % [-0.9, +7.8] | +1.0 % [-1.4, +3.7] |
//! | 0.2-0.5 | 761 | +1.4 % [-2.8, +19.1] | +4.3 % [-0.0, +11.2] |
//! | 0.5-1 | 403 | +8.8 % [-6.6, +56.1] | +8.9 % [-9.7, +38.6] |
//! | > 1 | 117 | +80.7 % [-3.8, +173.5] | +39.2 % [-6.4, +62.9] |
//!
//! So below the 5 % flag the linear kinematics is within about 1 % of the exact ones; up to 10 %
//! within 3 %; past 20 % of the reach its errors are tens of percent and it overestimates. The
//! geometrically exact formulation holds across the range (within 1 % of the Exudyn peer on ve
//! and md up to md/(L1+L2) = 1.3, tests/model_peer.rs), so with it the flag only says where the
//! linear model would have been wrong.
//!
//! Peak torques and acceleration jumps: at a jump of the prescribed acceleration the elastic
//! coordinates cannot respond instantly, so the joint torque jumps by the *effective* inertia
//! (M_rr - M_rf M_ff^-1 M_fr) times the jump, and the vibration this excites makes the torque
//! oscillate about the rigid value with an amplitude that does not shrink as E grows (only its
//! frequency rises). Peak torques of the trapezoidal profile therefore stay near twice the
//! rigid-arm peak for any stiffness (default design, joint 1: 3.25 N m at E x 1e4 and x 1e6
//! against a rigid peak of 1.63 N m); away from the jumps, once that vibration has decayed, the
//! torques tend to the rigid inverse dynamics (tests/model_simulation.rs).
//!
//! # Defaults chosen here (the issue is silent)
//! Geometry: the centre of the paper's ranges, L = 0.8 m, T = 2.5 mm, W = 5.5 cm for both links.
//! Basis: `joint_loads` with `modes` = 2, the fewest that meet issue 8's targets (0.5 %) on every
//! measured design; 3 per link costs 1.5x (mid) to 2.4x (stiff corner) the steps for changes of
//! ~0.1 % in ve and md. Damping: `modal`, zeta = 0.01.
//! rtol = 1e-6 (tightening it 100x moves ve and md by ~1e-9 on the default design), atol = 1e-12 m
//! on the elastic coordinates (the stiffest study design deflects ~1e-4 m, so rtol governs).
//! PD: kp = 100 N m/rad, kd = 10 N m s/rad on both joints (collocated PD plus feed-forward is
//! stable for any positive gains). Bang-bang: torque1 = 1.0 N m, torque2 = 0.3 N m,
//! torque_switch = 1 s (+ on [0, 1 s), - on [1 s, 2 s), zero after).

pub mod analytic;
pub mod assumed_modes;
pub mod basis;
pub mod contact;
pub mod drive;
pub mod formulation;
pub mod frequency;
pub mod geometrically_exact;
pub mod gravity;
pub mod integrals;
pub mod integrators;
pub mod joint;
pub mod modes;
pub mod outputs;
pub mod params;
pub mod profile;
pub mod quadrature;
pub mod simulation;

pub use assumed_modes::ArmDynamics;
pub use outputs::{
    output_unit, ArmOutputs, OutputField, OutputGroups, CONTACT_OUTPUTS, GRAVITY_OUTPUTS,
    JOINT_OUTPUTS, RIGID_OUTPUTS,
};
pub use params::JointParams;
pub use params::{
    default_modes, ArmParams, Basis, DampingModel, DriveKind, Formulation, Integrator, ParamError,
    ProfileKind, CURL_REFINEMENT_REACH, CURL_REFINEMENT_REACH_ELASTIC_JOINTS,
};
pub use simulation::{
    integrate_forced, integrate_forced_with_motors, simulate, simulate_trajectory,
    simulate_with_stats, ForcedMotion, SimError, SimStats, SimulationRecord, TrajectorySample,
};
