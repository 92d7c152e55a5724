//! The integration-tolerance rule (issue 14): a study's `rtol` and `integrator` are good enough
//! when they move no index, ratio or trade-off finding by more than 1 % of its interval's
//! half-width against the same study at Dormand-Prince rtol 1e-8.
//!
//! # The measurements behind it
//! Each shipped study's drive, each report compared with the same study at Dormand-Prince rtol
//! 1e-8 by `examples/report_shift.rs` (the largest |shift| / half-width over every interval
//! estimate of the outputs, ratio, trade-offs and convergence sections); geometrically exact
//! formulation, azzini, 1000 resamples. The full table is [`MEASURED`]; its sources, commands
//! and timings are in docs/model.md ("Integrators and the tolerance rule"). On the prescribed
//! drive with rigid joints (korayem2013, N = 1024):
//!
//! | integrator | rtol | largest shift / half-width |
//! |---|---|---|
//! | dopri5 | 1e-3 | 6.5e-6 |
//! | dopri5 | 1e-2 | 8.0e-5 |
//! | velocity_verlet | 1e-3 | 1.98e-3 |
//! | velocity_verlet | 1.5e-3 | 2.43e-3 |
//! | velocity_verlet | 2e-3 | 2.69e-3 |
//! | velocity_verlet | 3e-3 | 3.26e-3 |
//!
//! # The rule
//! The shift is a bias of each design's outputs, so it does not shrink with N while the
//! half-widths shrink as 1/sqrt(N): the predicted shift at N base samples is the measured one
//! times sqrt(N / N_measured). Between two measured tolerances it is interpolated in log-log; at
//! a tighter tolerance than the tightest measured, the tightest's (errors do not grow as the
//! tolerance tightens); a looser tolerance than the loosest measured, and a drive or integrator
//! never measured, are not covered. `flexsa validate` prints the prediction for the study's
//! largest N (`base_samples`, or `max_base_samples` when sampling sequentially) and the N up to
//! which it holds, and warns when the rule does not hold or does not cover the study.

use crate::model::{ArmParams, DriveKind, Integrator};

use super::{ModelSpec, Study};

/// The rule's bound: largest shift of any finding, as a fraction of its interval half-width.
pub const MAX_SHIFT: f64 = 1e-2;

/// The kinds of arm the measurements distinguish: the drive, whether joints are elastic, and
/// whether there is a wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArmKind {
    Prescribed,
    PrescribedElasticJoints,
    Pd,
    Torque,
    /// A full-dynamics drive with elastic joints: no shipped study, never measured.
    ForcedElasticJoints,
    /// The prescribed drive with rigid joints and a wall (studies/vertical-contact.json).
    PrescribedWall,
    /// A wall with another drive or elastic joints: no shipped study, never measured.
    OtherWall,
}

impl ArmKind {
    pub fn of(params: &ArmParams) -> ArmKind {
        let elastic = params.joints.is_elastic();
        if params.wall().is_some() {
            return match (params.drive, elastic) {
                (DriveKind::Prescribed, false) => ArmKind::PrescribedWall,
                _ => ArmKind::OtherWall,
            };
        }
        match (params.drive, elastic) {
            (DriveKind::Prescribed, false) => ArmKind::Prescribed,
            (DriveKind::Prescribed, true) => ArmKind::PrescribedElasticJoints,
            (DriveKind::Pd, false) => ArmKind::Pd,
            (DriveKind::Torque, false) => ArmKind::Torque,
            (_, true) => ArmKind::ForcedElasticJoints,
        }
    }

    fn describe(self) -> &'static str {
        match self {
            ArmKind::Prescribed => "the prescribed drive",
            ArmKind::PrescribedElasticJoints => "the prescribed drive with elastic joints",
            ArmKind::Pd => "the pd drive",
            ArmKind::Torque => "the torque drive",
            ArmKind::ForcedElasticJoints => "a full-dynamics drive with elastic joints",
            ArmKind::PrescribedWall => "the prescribed drive with a wall",
            ArmKind::OtherWall => "a wall with the pd or torque drive or elastic joints",
        }
    }
}

/// One measurement: on `kind` with `modes` functions per link at N = `base_samples`,
/// `integrator` at `rtol` moved the findings by at most `shift` of their half-widths against
/// Dormand-Prince at rtol 1e-8.
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    pub kind: ArmKind,
    pub modes: usize,
    pub integrator: Integrator,
    pub rtol: f64,
    pub base_samples: usize,
    pub shift: f64,
    /// Whether the findings measured include the outputs most sensitive to the tolerance
    /// ([`SENSITIVE_OUTPUTS`]). A measurement with them also covers a study without those
    /// outputs (they are the more sensitive); one without them covers only such studies.
    pub sensitive: bool,
}

/// The outputs more sensitive to the tolerance than ve and md, measured apart: the gears'
/// twist (a difference of two angles each held to rtol of itself, once the gears are stiff)
/// and the wall's contact time and impact count (where the tip grazes the wall, a bounce more
/// or less: at N = 128 they move the vertical-contact findings by 6e-2 of a half-width even
/// between Dormand-Prince at rtol 1e-7 and 1e-8).
pub const SENSITIVE_OUTPUTS: [&str; 5] = [
    "joint_deflection1",
    "joint_deflection2",
    "joint_residual",
    "contact_time",
    "impacts",
];

impl Measurement {
    /// The same measurement, of findings without the [`SENSITIVE_OUTPUTS`].
    const fn without_sensitive(self) -> Measurement {
        Measurement {
            sensitive: false,
            ..self
        }
    }
}

const fn m(
    (kind, modes): (ArmKind, usize),
    integrator: Integrator,
    rtol: f64,
    base_samples: usize,
    shift: f64,
) -> Measurement {
    Measurement {
        kind,
        modes,
        integrator,
        rtol,
        base_samples,
        shift,
        // Every elastic-joint and wall study measured has sensitive outputs among its own.
        sensitive: matches!(
            kind,
            ArmKind::PrescribedElasticJoints
                | ArmKind::ForcedElasticJoints
                | ArmKind::PrescribedWall
                | ArmKind::OtherWall
        ),
    }
}

/// Every measurement, ascending rtol per (kind, functions per link, integrator), with model
/// version 5 (the curl refinement) where the drive is prescribed. Sources:
/// docs/model.md ("Integrators and the tolerance rule"). Every drive at its default number of
/// functions (2; the torque drive also at 2, its default before it became 3). Velocity Verlet
/// (with its PI step-size controller, model version 3) fails the rule on the torque drive, whose
/// links whip (0.208 at N = 128, 2 functions); with elastic joints it holds only to N = 1889
/// (2.603e-3 at N = 128); on pd 19 of 128 base rows failed (step limit, measured with model
/// version 2's controller). With 2 functions the torque drive is sensitive to the tolerance even
/// with Dormand-Prince (2.9e-2 at rtol 1e-3, 8.2e-3 at 1e-6, 1.67e-3 at 1e-7); with its default
/// 3 far less (1.30e-3 at rtol 1e-5, 7.7e-4 at 1e-6, 1.50e-3 at 1e-7, all at N = 128: at that
/// level the shift does not fall with the tolerance), so its study ships rtol 1e-5, which holds
/// to N = 7585. The implicit generalized-alpha method on the harmonic-drive study (gears of 1e3 to
/// 1e5 N m/rad, N = 64): its numerical dissipation of the stiff designs' vibration makes it need
/// tight tolerances (ve and md: 8.2e-3 at rtol 1e-5, 1.8e-3 at 1e-6, 5.8e-4 at 1e-7), and
/// the gears' twist tighter still (6.9e-3 at 1e-7), so that study ships ve and md at rtol 1e-6.
/// With a wall (the vertical-contact study, N = 128): velocity Verlet at korayem2013's rtol 2e-3
/// moves ve and the residual by half a half-width (0.51) and the contact time and impacts by
/// 2.2; Dormand-Prince holds ve, the residual and the peak contact force at rtol 1e-6 (3.4e-4;
/// 2.3e-3 at 1e-5, holding only to N = 2503), so that study ships it; its contact time and
/// impacts stay above the rule at every rtol measured (0.15 at 1e-6, 6.2e-2 at 1e-7), so
/// `validate` warns of them.
/// On the pd drive (korayem2013-pd, N = 128) the same method moves the findings by 1.3e-3 at
/// rtol 1e-4, 4.9e-5 at 1e-5 and 1.1e-5 at 1e-6, where Dormand-Prince is held at its stability
/// bound at any rtol (the stiff corner: 1.24 million right-hand sides against 16,000), so that
/// study ships it at rtol 1e-5 (holding to any N it can reach).
pub const MEASURED: &[Measurement] = &[
    m(
        (ArmKind::Prescribed, 2),
        Integrator::Dopri5,
        1e-3,
        1024,
        6.525e-6,
    ),
    m(
        (ArmKind::Prescribed, 2),
        Integrator::Dopri5,
        1e-2,
        1024,
        8.047e-5,
    ),
    m(
        (ArmKind::Prescribed, 2),
        Integrator::VelocityVerlet,
        1e-3,
        1024,
        1.975e-3,
    ),
    m(
        (ArmKind::Prescribed, 2),
        Integrator::VelocityVerlet,
        1.5e-3,
        1024,
        2.430e-3,
    ),
    m(
        (ArmKind::Prescribed, 2),
        Integrator::VelocityVerlet,
        2e-3,
        1024,
        2.687e-3,
    ),
    m(
        (ArmKind::Prescribed, 2),
        Integrator::VelocityVerlet,
        3e-3,
        1024,
        3.262e-3,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::Dopri5,
        1e-3,
        128,
        1.809e-4,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::VelocityVerlet,
        1e-3,
        128,
        2.603e-3,
    ),
    // The harmonic-drive study (gears of 1e3 to 1e5 N m/rad) at N = 64: with the gears' twist,
    // then ve and md alone.
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-7,
        64,
        6.878e-3,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-6,
        64,
        3.069e-2,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-5,
        64,
        0.1141,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-4,
        64,
        0.5898,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-3,
        64,
        18.00,
    ),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-7,
        64,
        5.793e-4,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-6,
        64,
        1.773e-3,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-5,
        64,
        8.166e-3,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-4,
        64,
        0.1056,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedElasticJoints, 2),
        Integrator::GeneralizedAlpha,
        1e-3,
        64,
        0.7686,
    )
    .without_sensitive(),
    m((ArmKind::Pd, 2), Integrator::Dopri5, 1e-3, 128, 8.6e-8),
    // The implicit method on the pd drive, against Dormand-Prince at rtol 1e-8 of this build.
    m(
        (ArmKind::Pd, 2),
        Integrator::GeneralizedAlpha,
        1e-6,
        128,
        1.071e-5,
    ),
    m(
        (ArmKind::Pd, 2),
        Integrator::GeneralizedAlpha,
        1e-5,
        128,
        4.874e-5,
    ),
    m(
        (ArmKind::Pd, 2),
        Integrator::GeneralizedAlpha,
        1e-4,
        128,
        1.291e-3,
    ),
    m((ArmKind::Torque, 2), Integrator::Dopri5, 1e-7, 128, 1.67e-3),
    m((ArmKind::Torque, 2), Integrator::Dopri5, 1e-6, 128, 8.2e-3),
    m((ArmKind::Torque, 2), Integrator::Dopri5, 1e-3, 128, 2.9e-2),
    m(
        (ArmKind::Torque, 2),
        Integrator::VelocityVerlet,
        1e-3,
        128,
        0.208,
    ),
    m(
        (ArmKind::Torque, 3),
        Integrator::Dopri5,
        1e-7,
        128,
        1.498e-3,
    ),
    m((ArmKind::Torque, 3), Integrator::Dopri5, 1e-6, 128, 7.68e-4),
    m(
        (ArmKind::Torque, 3),
        Integrator::Dopri5,
        1e-5,
        128,
        1.299e-3,
    ),
    // The vertical-contact study at N = 128: with its contact time and impacts, then without.
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-7,
        128,
        6.189e-2,
    ),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-6,
        128,
        0.1490,
    ),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-5,
        128,
        0.3882,
    ),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-4,
        128,
        0.2711,
    ),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-7,
        128,
        1.753e-4,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-6,
        128,
        3.447e-4,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-5,
        128,
        2.261e-3,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::Dopri5,
        1e-4,
        128,
        2.689e-2,
    )
    .without_sensitive(),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::VelocityVerlet,
        2e-3,
        128,
        2.218,
    ),
    m(
        (ArmKind::PrescribedWall, 2),
        Integrator::VelocityVerlet,
        2e-3,
        128,
        0.5110,
    )
    .without_sensitive(),
];

/// What the rule says about one study.
#[derive(Clone, Debug, PartialEq)]
pub struct ToleranceCheck {
    pub kind: ArmKind,
    /// Functions per link (`modes`): the measurements are per number of functions.
    pub modes: usize,
    pub integrator: Integrator,
    pub rtol: f64,
    /// The study's largest N.
    pub base_samples: usize,
    /// Predicted largest shift / half-width at that N; None when no measurement covers the
    /// study's kind, integrator and tolerance.
    pub predicted_shift: Option<f64>,
    /// Largest N for which the prediction stays within [`MAX_SHIFT`].
    pub max_base_samples: Option<usize>,
    /// The study's [`SENSITIVE_OUTPUTS`], and (shift, largest N) predicted for its other
    /// findings without them, where measured.
    pub sensitive: Vec<String>,
    pub without_sensitive: Option<(f64, usize)>,
}

impl ToleranceCheck {
    pub fn holds(&self) -> bool {
        self.predicted_shift.is_some_and(|s| s <= MAX_SHIFT)
    }

    /// One line for `validate`.
    pub fn describe(&self) -> String {
        let name = crate::model::params::text_name(&self.integrator);
        match (self.predicted_shift, self.max_base_samples) {
            (Some(shift), Some(max_n)) => {
                let mut line = format!(
                    "integration tolerance: {name} at rtol {:e} moves the findings by an estimated {shift:.1e} of their half-widths at N = {} (rule: at most {MAX_SHIFT:e}; holds up to N = {max_n})",
                    self.rtol, self.base_samples
                );
                if let (false, Some((other, other_max_n))) = (self.holds(), self.without_sensitive) {
                    line.push_str(&format!(
                        "; the findings of {}, the outputs most sensitive to the tolerance, make that: without them {other:.1e} (holds up to N = {other_max_n})",
                        self.sensitive.join(", ")
                    ));
                }
                line
            }
            _ => format!(
                "integration tolerance: {name} at rtol {:e} on {} with {} functions per link is not covered by a measurement (src/study/tolerance.rs); compare a run with one at dopri5 rtol 1e-8 (examples/report_shift.rs)",
                self.rtol,
                self.kind.describe(),
                self.modes
            ),
        }
    }
}

/// The measurement-based prediction for `kind`, `integrator` and `rtol`, as (shift, N it was
/// measured at); None if not covered.
pub fn prediction(
    kind: ArmKind,
    modes: usize,
    integrator: Integrator,
    rtol: f64,
    sensitive: bool,
) -> Option<(f64, usize)> {
    let series = |with_sensitive: bool| -> Vec<&Measurement> {
        MEASURED
            .iter()
            .filter(|m| {
                m.kind == kind
                    && m.modes == modes
                    && m.integrator == integrator
                    && m.sensitive == with_sensitive
            })
            .collect()
    };
    // Findings without the sensitive outputs: their own series where measured, else the series
    // with them (the more sensitive findings bound them).
    let mut points = series(sensitive);
    if points.is_empty() && !sensitive {
        points = series(true);
    }
    let first = points.first()?;
    if rtol <= first.rtol {
        return Some((first.shift, first.base_samples));
    }
    for pair in points.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if rtol == b.rtol {
            return Some((b.shift, b.base_samples));
        }
        if rtol < b.rtol {
            // Log-log in rtol, each end scaled to the larger of the two measured N.
            let n = a.base_samples.max(b.base_samples);
            let at = |p: &Measurement| (p.shift * (n as f64 / p.base_samples as f64).sqrt()).ln();
            let x = (rtol.ln() - a.rtol.ln()) / (b.rtol.ln() - a.rtol.ln());
            return Some(((at(a) + x * (at(b) - at(a))).exp(), n));
        }
    }
    None
}

/// The rule applied to an arm study; None for the analytic models.
pub fn check(study: &Study) -> Option<ToleranceCheck> {
    let ModelSpec::FlexibleArm { fixed } = &study.model else {
        return None;
    };
    let params: &ArmParams = fixed;
    let kind = ArmKind::of(params);
    let base_samples = study
        .sequential
        .as_ref()
        .map_or(study.sampling.base_samples, |s| s.max_base_samples);
    let sensitive_outputs: Vec<String> = study
        .outputs
        .iter()
        .filter(|o| SENSITIVE_OUTPUTS.contains(&o.name.as_str()))
        .map(|o| o.name.clone())
        .collect();
    let sensitive = !sensitive_outputs.is_empty();
    let measured = prediction(
        kind,
        params.modes,
        params.integrator,
        params.rtol,
        sensitive,
    );
    // At the study's N, and the largest N within the rule.
    let at_study = |(s, n): (f64, usize)| {
        (
            s * (base_samples as f64 / n as f64).sqrt(),
            ((MAX_SHIFT / s).powi(2) * n as f64).floor() as usize,
        )
    };
    let predicted_shift = measured.map(|m| at_study(m).0);
    let max_base_samples = measured.map(|m| at_study(m).1);
    let without_sensitive = if sensitive {
        prediction(kind, params.modes, params.integrator, params.rtol, false)
            .filter(|&m| Some(m) != measured)
            .map(at_study)
    } else {
        None
    };
    Some(ToleranceCheck {
        kind,
        modes: params.modes,
        integrator: params.integrator,
        rtol: params.rtol,
        base_samples,
        predicted_shift,
        max_base_samples,
        sensitive: sensitive_outputs,
        without_sensitive,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sensitive outputs (the gears' twist, the wall's contact time and impacts): a study
    /// with them is predicted from the series measured with them, one without from its own
    /// series, or from the sensitive one's where it has none.
    #[test]
    fn findings_with_sensitive_outputs_use_their_own_measurements() {
        let ga = Integrator::GeneralizedAlpha;
        let kind = ArmKind::PrescribedElasticJoints;
        assert_eq!(prediction(kind, 2, ga, 1e-6, true), Some((3.069e-2, 64)));
        assert_eq!(prediction(kind, 2, ga, 1e-6, false), Some((1.773e-3, 64)));
        let dp = Integrator::Dopri5;
        assert_eq!(prediction(kind, 2, dp, 1e-3, false), Some((1.809e-4, 128)));
        assert_eq!(
            prediction(ArmKind::Prescribed, 2, dp, 1e-3, true),
            None,
            "a rigid-joint measurement has no twist"
        );
        let wall = ArmKind::PrescribedWall;
        assert_eq!(prediction(wall, 2, dp, 1e-5, true), Some((0.3882, 128)));
        assert_eq!(prediction(wall, 2, dp, 1e-5, false), Some((2.261e-3, 128)));
        assert_eq!(
            prediction(ArmKind::OtherWall, 2, dp, 1e-5, false),
            None,
            "never measured"
        );
    }

    /// Truth: the table itself at its points, and the log-log interpolation between them (the
    /// geometric mean at the geometric-mean tolerance).
    #[test]
    fn interpolation_passes_through_the_measurements() {
        for p in MEASURED {
            assert_eq!(
                prediction(p.kind, p.modes, p.integrator, p.rtol, p.sensitive),
                Some((p.shift, p.base_samples))
            );
        }
        let (vv, rtol) = (Integrator::VelocityVerlet, 2e-3f64.sqrt() * 3e-3f64.sqrt());
        let (mid, n) = prediction(ArmKind::Prescribed, 2, vv, rtol, false).unwrap();
        assert!((mid - (2.687e-3f64 * 3.262e-3).sqrt()).abs() < 1e-12 && n == 1024);
        assert_eq!(
            prediction(ArmKind::Prescribed, 2, Integrator::Dopri5, 1e-6, false),
            Some((6.525e-6, 1024)),
            "tighter than measured: the tightest measured"
        );
        assert_eq!(
            prediction(ArmKind::Prescribed, 2, Integrator::Dopri5, 0.05, false),
            None
        );
        assert_eq!(
            prediction(
                ArmKind::ForcedElasticJoints,
                2,
                Integrator::Dopri5,
                1e-6,
                true
            ),
            None
        );
    }
}
