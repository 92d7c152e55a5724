//! Speed of the model: one right-hand side, full simulations (both formulations), and the
//! hand-written Dopri5 against ode_solvers 0.6's Dopri5 on the same problem.
//!
//! Run: cargo bench --bench model (side by side: `-- rhs_`, `-- simulate/`; the shipped
//! korayem2013 fidelity: `-- shipped`; each drive at its study's settings, default functions
//! per link against 2: `-- drives/`; stiff gears under the implicit integrator: `-- stiff_gears/`)

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use flexsa::model::drive::{ForcedArm, PrescribedArm, TorqueLaw};
use flexsa::model::geometrically_exact::{nodes_per_link, ExactArm};
use flexsa::model::integrals::ModalArm;
use flexsa::model::integrators::dopri5::integrate;
use flexsa::model::integrators::{OdeSystem, Tolerances};
use flexsa::model::profile::Profile;
use flexsa::model::{simulate, simulate_with_stats, ArmParams, Basis};
use nalgebra::SVector;

fn design(length: f64, thickness: f64, width: f64, rtol: f64) -> ArmParams {
    let mut p = ArmParams::default();
    for link in ["1", "2"] {
        p.set_value(&format!("L{link}"), length).unwrap();
        p.set_value(&format!("T{link}"), thickness).unwrap();
        p.set_value(&format!("W{link}"), width).unwrap();
    }
    p.set_value("rtol", rtol).unwrap();
    p
}

fn mid(rtol: f64) -> ArmParams {
    design(0.8, 0.0025, 0.055, rtol)
}

fn stiff(rtol: f64) -> ArmParams {
    design(0.2, 0.004, 0.07, rtol)
}

/// The floppiest corner of the study (md 1.26 (L1 + L2) in the geometrically exact model).
fn floppy(rtol: f64) -> ArmParams {
    design(1.4, 0.001, 0.04, rtol)
}

fn exact(mut p: ArmParams) -> ArmParams {
    p.set("formulation", "geometrically_exact").unwrap();
    p
}

/// korayem2013's integrator on the geometrically exact formulation.
fn shipped(p: ArmParams) -> ArmParams {
    let mut p = exact(p);
    p.set("integrator", "velocity_verlet").unwrap();
    p
}

type Mid = PrescribedArm<'static, ModalArm<2>, 6, 4, 9>;

/// One right-hand side of each formulation (2 functions per link, 8 nodes per link in the
/// geometrically exact one) on the mid design and the stiff corner, prescribed drive (what the
/// studies integrate) and pd drive (full forward dynamics), at a deflected state: elastic
/// coordinates of 2.5% of the link length, rates as in a manoeuvre.
/// `cargo bench --bench model -- rhs_`
fn rhs(c: &mut Criterion) {
    const K: usize = nodes_per_link(2);
    let mut prescribed = c.benchmark_group("rhs_prescribed_2modes");
    for (name, p) in [("mid", mid(1e-6)), ("stiff", stiff(1e-6))] {
        let scale = p.length1 / 0.8;
        let y = SVector::<f64, 9>::from_column_slice(&[
            0.02 * scale,
            -0.001 * scale,
            0.01 * scale,
            0.0002 * scale,
            0.1 * scale,
            0.01 * scale,
            -0.05 * scale,
            0.001 * scale,
            0.0,
        ]);
        let mut dy = SVector::<f64, 9>::zeros();
        let design: &'static ModalArm<2> = Box::leak(Box::new(ModalArm::<2>::new(&p)));
        let profile = Profile::new(&p);
        let (segments, _) = profile.segments();
        let mut modal: Mid = PrescribedArm::new(design, profile);
        flexsa::model::drive::ArmSystem::set_segment(&mut modal, &segments[0]);
        prescribed.bench_function(format!("{name}_assumed_modes"), |b| {
            b.iter(|| {
                modal.rhs(black_box(0.3), black_box(&y), &mut dy);
                black_box(&dy);
            })
        });
        let arm: &'static ExactArm<2, 6, K> = Box::leak(Box::new(ExactArm::new(&p)));
        let mut exact: PrescribedArm<'static, ExactArm<2, 6, K>, 6, 4, 9> =
            PrescribedArm::new(arm, profile);
        flexsa::model::drive::ArmSystem::set_segment(&mut exact, &segments[0]);
        prescribed.bench_function(format!("{name}_geometrically_exact"), |b| {
            b.iter(|| {
                exact.rhs(black_box(0.3), black_box(&y), &mut dy);
                black_box(&dy);
            })
        });
    }
    prescribed.finish();
    let mut forced = c.benchmark_group("rhs_pd_2modes");
    for (name, p) in [("mid", mid(1e-6)), ("stiff", stiff(1e-6))] {
        let scale = p.length1 / 0.8;
        // Q = [theta1, theta2, q_f], Q' likewise, ve, dissipated energy.
        let y = SVector::<f64, 14>::from_column_slice(&[
            0.3,
            0.9,
            0.02 * scale,
            -0.001 * scale,
            0.01 * scale,
            0.0002 * scale,
            1.2,
            -0.8,
            0.1 * scale,
            0.01 * scale,
            -0.05 * scale,
            0.001 * scale,
            0.0,
            0.0,
        ]);
        let mut dy = SVector::<f64, 14>::zeros();
        let design: &'static ModalArm<2> = Box::leak(Box::new(ModalArm::<2>::new(&p)));
        let profile = Profile::new(&p);
        let (segments, _) = profile.segments();
        let law = TorqueLaw::new(&p);
        let mut modal: ForcedArm<'static, ModalArm<2>, 6, 14> =
            ForcedArm::new(design, profile, law);
        flexsa::model::drive::ArmSystem::set_segment(&mut modal, &segments[0]);
        forced.bench_function(format!("{name}_assumed_modes"), |b| {
            b.iter(|| {
                modal.rhs(black_box(0.3), black_box(&y), &mut dy);
                black_box(&dy);
            })
        });
        let arm: &'static ExactArm<2, 6, K> = Box::leak(Box::new(ExactArm::new(&p)));
        let mut exact: ForcedArm<'static, ExactArm<2, 6, K>, 6, 14> =
            ForcedArm::new(arm, profile, law);
        flexsa::model::drive::ArmSystem::set_segment(&mut exact, &segments[0]);
        forced.bench_function(format!("{name}_geometrically_exact"), |b| {
            b.iter(|| {
                exact.rhs(black_box(0.3), black_box(&y), &mut dy);
                black_box(&dy);
            })
        });
    }
    forced.finish();
}

/// The 4x4 SPD solve of the elastic rows (2 modes): the hand-written LDL^T vs nalgebra's
/// Cholesky.
fn cholesky(c: &mut Criterion) {
    let p = mid(1e-6);
    let design = ModalArm::<2>::new(&p);
    let q = SVector::<f64, 6>::from_column_slice(&[0.3, 0.9, 0.02, -0.001, 0.01, 0.0002]);
    let m = design.mass_matrix(&q);
    let m_ff: nalgebra::SMatrix<f64, 4, 4> = m.fixed_view::<4, 4>(2, 2).into_owned();
    let b = SVector::<f64, 4>::new(0.1, -0.2, 0.3, 0.05);
    let hand = flexsa::model::drive::solve_spd(&m_ff, &b);
    let crate_solution = flexsa::model::drive::solve_spd_nalgebra(&m_ff, &b);
    assert!((hand - crate_solution).amax() < 1e-12 * crate_solution.amax());
    let mut group = c.benchmark_group("cholesky_solve_4x4");
    group.bench_function("hand_written", |bench| {
        bench.iter(|| flexsa::model::drive::solve_spd(black_box(&m_ff), black_box(&b)))
    });
    group.bench_function("nalgebra", |bench| {
        bench.iter(|| flexsa::model::drive::solve_spd_nalgebra(black_box(&m_ff), black_box(&b)))
    });
    group.finish();
}

fn with_basis(mut p: ArmParams, basis: Basis) -> ArmParams {
    p.basis = basis;
    p
}

/// Default simulations (rtol 1e-6, 2 functions per link) of the mid design and the stiff
/// corner, in the default joint-loads basis and in the earlier clamped-free one.
fn simulations(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate");
    group.sample_size(30);
    // The default rtol is 1e-6, so these are also the default simulations: the earlier
    // clamped-free basis, the joint-loads basis (default) and the geometrically exact
    // formulation side by side (steps and right-hand sides printed).
    for (name, p) in [
        (
            "mid_clamped_free",
            with_basis(mid(1e-6), Basis::ClampedFree),
        ),
        ("mid_joint_loads", mid(1e-6)),
        ("mid_geometrically_exact", exact(mid(1e-6))),
        (
            "stiff_clamped_free",
            with_basis(stiff(1e-6), Basis::ClampedFree),
        ),
        ("stiff_joint_loads", stiff(1e-6)),
        ("stiff_geometrically_exact", exact(stiff(1e-6))),
        ("floppy_joint_loads", floppy(1e-6)),
        ("floppy_geometrically_exact", exact(floppy(1e-6))),
        // The shipped korayem2013 fidelity: velocity Verlet at rtol 2e-3.
        ("mid_geometrically_exact_shipped", shipped(mid(2e-3))),
        ("stiff_geometrically_exact_shipped", shipped(stiff(2e-3))),
        ("floppy_geometrically_exact_shipped", shipped(floppy(2e-3))),
    ] {
        let (outputs, stats) = simulate_with_stats(&p).unwrap();
        eprintln!(
            "{name}: md {:.4e} m, {} accepted + {} rejected steps, {} right-hand sides{}",
            outputs.md,
            stats.accepted_steps,
            stats.rejected_steps,
            stats.rhs_evaluations,
            stats
                .nodes_per_link
                .map_or(String::new(), |k| format!(", {k} nodes per link"))
        );
        group.bench_function(name, |b| b.iter(|| simulate(black_box(&p)).unwrap()));
    }
    group.finish();
}

/// Per-design setup (shape functions, integrals, damping): clamped-free modes against the
/// joint-loads basis (clamped-mass roots by scan and bisection, the links' eigenproblems).
fn design_setup(c: &mut Criterion) {
    let mut group = c.benchmark_group("design_new_2");
    for (name, p) in [
        ("clamped_free", with_basis(mid(1e-6), Basis::ClampedFree)),
        ("joint_loads", with_basis(mid(1e-6), Basis::JointLoads)),
    ] {
        group.bench_function(name, |b| b.iter(|| ModalArm::<2>::new(black_box(&p))));
    }
    group.finish();
}

/// ode_solvers' System over the same prescribed-drive right-hand side.
struct Wrapped<'a>(&'a Mid);

impl ode_solvers::System<f64, SVector<f64, 9>> for Wrapped<'_> {
    fn system(&self, t: f64, y: &SVector<f64, 9>, dy: &mut SVector<f64, 9>) {
        self.0.rhs(t, y, dy);
    }
}

/// The same problem for both: the default manoeuvre of the mid design, segment by segment,
/// rtol 1e-6 and a uniform atol 1e-12 (ode_solvers takes one scalar atol), no output search.
fn steppers(c: &mut Criterion) {
    let p = mid(1e-6);
    let design: &'static ModalArm<2> = Box::leak(Box::new(ModalArm::<2>::new(&p)));
    let profile = Profile::new(&p);
    let (segments, count) = profile.segments();
    let segments = segments[..count].to_vec();
    let run_mine = || {
        let mut system: Mid = PrescribedArm::new(design, profile);
        let tol = Tolerances {
            rtol: 1e-6,
            atol: SVector::from_element(1e-12),
            max_steps: 1_000_000,
        };
        let mut y = SVector::<f64, 9>::zeros();
        let mut steps = 0;
        for s in &segments {
            flexsa::model::drive::ArmSystem::set_segment(&mut system, s);
            let (y_end, stats) = integrate(&system, s.start, s.end, y, &tol, |_| ()).unwrap();
            y = y_end;
            steps += stats.accepted;
        }
        (y, steps)
    };
    let run_crate = || {
        let mut system: Mid = PrescribedArm::new(design, profile);
        let mut y = SVector::<f64, 9>::zeros();
        let mut steps = 0;
        for s in &segments {
            flexsa::model::drive::ArmSystem::set_segment(&mut system, s);
            let mut stepper = ode_solvers::Dopri5::from_param(
                Wrapped(&system),
                s.start,
                s.end,
                s.end - s.start,
                y,
                1e-6,
                1e-12,
                0.9,
                0.04,
                0.2,
                10.0,
                s.end - s.start,
                0.0,
                1_000_000,
                u32::MAX,
                ode_solvers::OutputType::Sparse,
            );
            let stats = stepper.integrate().unwrap();
            y = *stepper.y_out().last().unwrap();
            steps += stats.accepted_steps as usize;
        }
        (y, steps)
    };
    let (a, b) = (run_mine(), run_crate());
    eprintln!(
        "same problem: hand-written {} steps, ve {:.9e}; ode_solvers {} steps, ve {:.9e}",
        a.1, a.0[8], b.1, b.0[8]
    );
    let mut group = c.benchmark_group("stepper_mid_rtol1e-6");
    group.sample_size(30);
    group.bench_function("hand_written_dopri5", |bench| {
        bench.iter(|| black_box(run_mine()))
    });
    group.bench_function("ode_solvers_dopri5", |bench| {
        bench.iter(|| black_box(run_crate()))
    });
    group.finish();
}

/// The mid design with elastic joints (the elastic-joints study's centre: k1 = 13, k2 = 1.6
/// N m/rad, gear damping 0.05 and 0.006 N m s/rad, prescribed motors) against rigid joints, both
/// formulations: `cargo bench --bench model -- joints`.
fn elastic_joints(c: &mut Criterion) {
    let elastic = |mut p: ArmParams| {
        for (name, value) in [
            ("joint1_stiffness", 13.0),
            ("joint2_stiffness", 1.6),
            ("joint1_damping", 0.05),
            ("joint2_damping", 0.006),
        ] {
            p.set_value(name, value).unwrap();
        }
        p
    };
    let mut group = c.benchmark_group("joints");
    for (name, p) in [
        ("mid_assumed_modes_rigid", mid(1e-6)),
        ("mid_assumed_modes_elastic", elastic(mid(1e-6))),
        ("mid_geometrically_exact_rigid", exact(mid(1e-6))),
        ("mid_geometrically_exact_elastic", elastic(exact(mid(1e-6)))),
    ] {
        let (_, stats) = simulate_with_stats(&p).unwrap();
        println!(
            "{name}: {} accepted, {} rejected steps",
            stats.accepted_steps, stats.rejected_steps
        );
        group.bench_function(name, |b| b.iter(|| simulate(black_box(&p)).unwrap()));
    }
    group.finish();
}

/// Each drive at the fixed settings of its shipped study (korayem2013, -torque, -pd), on the mid
/// design and the stiff corner, with the drive's default number of functions per link
/// (`params::default_modes`) against 2 (the default of every drive before the torque drive got
/// 3): the cost of the defaults that the drives peer asked for. `cargo bench --bench model --
/// drives/`
fn drives(c: &mut Criterion) {
    let mut group = c.benchmark_group("drives");
    for study in ["korayem2013", "korayem2013-torque", "korayem2013-pd"] {
        let path = format!("{}/studies/{study}.json", env!("CARGO_MANIFEST_DIR"));
        let loaded =
            flexsa::study::Study::load(std::path::Path::new(&path)).expect("shipped study");
        let flexsa::study::ModelSpec::FlexibleArm { fixed } = &loaded.model else {
            unreachable!("the korayem2013 studies are arm studies")
        };
        for (name, length, thickness, width) in
            [("mid", 0.8, 0.0025, 0.055), ("stiff", 0.2, 0.004, 0.07)]
        {
            let mut p = (**fixed).clone();
            for link in ["1", "2"] {
                p.set_value(&format!("L{link}"), length).unwrap();
                p.set_value(&format!("T{link}"), thickness).unwrap();
                p.set_value(&format!("W{link}"), width).unwrap();
            }
            let default = p.modes;
            let mut two = p.clone();
            two.set_value("modes", 2.0).unwrap();
            let runs = if default == 2 {
                vec![(default, p)]
            } else {
                vec![(default, p), (2, two)]
            };
            for (modes, p) in runs {
                group.bench_function(format!("{study}/{name}_{modes}_functions"), |b| {
                    b.iter(|| simulate(black_box(&p)).unwrap())
                });
            }
        }
    }
    group.finish();
}

/// Stiff gears (issue 30): the mid design, geometrically exact, prescribed drive, rtol 1e-6,
/// undamped gears of k = 1e3 to 1e9 N m/rad under `integrator=generalized_alpha`, against the
/// rigid-joint arm under Dormand-Prince (the default) and under generalized_alpha. `cargo bench
/// --bench model -- stiff_gears/`
fn stiff_gears(c: &mut Criterion) {
    let mut group = c.benchmark_group("stiff_gears");
    group.sample_size(20);
    let implicit = |mut p: ArmParams| {
        p.set("integrator", "generalized_alpha").unwrap();
        p
    };
    let mut runs = vec![
        ("rigid_dopri5".to_string(), exact(mid(1e-6))),
        (
            "rigid_generalized_alpha".to_string(),
            implicit(exact(mid(1e-6))),
        ),
    ];
    for k in [1e3, 1e5, 1e7, 1e9] {
        let mut p = implicit(exact(mid(1e-6)));
        p.set_value("joint1_stiffness", k).unwrap();
        p.set_value("joint2_stiffness", k).unwrap();
        runs.push((format!("k{k:e}_generalized_alpha"), p));
    }
    for (name, p) in runs {
        let (_, stats) = simulate_with_stats(&p).unwrap();
        println!("{name}: {} right-hand sides", stats.rhs_evaluations);
        group.bench_function(name, |b| b.iter(|| simulate(black_box(&p)).unwrap()));
    }
    group.finish();
}

/// Gravity's cost (issue 29's target: at most 1.1x a horizontal run): the korayem2013 settings
/// (geometrically exact, velocity Verlet at rtol 2e-3, 0 -> 90 deg on both joints) on the mid
/// design and the stiff corner, horizontal against a vertical plane (gravity 9.81 m/s^2: the rest
/// at the start and end poses, the weight in every right-hand side, `ve_dynamic` on every step).
/// `cargo bench --bench model -- gravity/`
fn gravity(c: &mut Criterion) {
    let path = format!("{}/studies/korayem2013.json", env!("CARGO_MANIFEST_DIR"));
    let loaded = flexsa::study::Study::load(std::path::Path::new(&path)).expect("shipped study");
    let flexsa::study::ModelSpec::FlexibleArm { fixed } = &loaded.model else {
        unreachable!("korayem2013 is an arm study")
    };
    let mut group = c.benchmark_group("gravity");
    group.sample_size(30);
    for (name, length, thickness, width) in
        [("mid", 0.8, 0.0025, 0.055), ("stiff", 0.2, 0.004, 0.07)]
    {
        let mut horizontal = (**fixed).clone();
        for link in ["1", "2"] {
            horizontal.set_value(&format!("L{link}"), length).unwrap();
            horizontal
                .set_value(&format!("T{link}"), thickness)
                .unwrap();
            horizontal.set_value(&format!("W{link}"), width).unwrap();
        }
        let mut vertical = horizontal.clone();
        vertical.set_value("gravity", 9.81).unwrap();
        for (plane, p) in [("horizontal", horizontal), ("vertical", vertical)] {
            let (_, stats) = simulate_with_stats(&p).unwrap();
            println!(
                "{name}_{plane}: {} right-hand sides, {} functions per link",
                stats.rhs_evaluations, stats.functions_per_link
            );
            group.bench_function(format!("{name}_{plane}"), |b| {
                b.iter(|| simulate(black_box(&p)).unwrap())
            });
        }
    }
    group.finish();
}

/// Issue 29's contact cost target (at most 2x a run without): the vertical-contact study's
/// settings (korayem2013's in a vertical plane, the wall 5 mm inside the rigid end pose, 1e4
/// N/m) on the mid design and the stiff corner, with the wall against the same run without it,
/// and a wall never reached (the switches' sampling alone).
/// `cargo bench --bench model -- contact/`
fn contact(c: &mut Criterion) {
    let path = format!(
        "{}/studies/vertical-contact.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let loaded = flexsa::study::Study::load(std::path::Path::new(&path)).expect("shipped study");
    let flexsa::study::ModelSpec::FlexibleArm { fixed } = &loaded.model else {
        unreachable!("vertical-contact is an arm study")
    };
    let mut group = c.benchmark_group("contact");
    group.sample_size(30);
    for (name, length, thickness, width) in
        [("mid", 0.8, 0.0025, 0.055), ("stiff", 0.2, 0.004, 0.07)]
    {
        let mut walled = (**fixed).clone();
        for link in ["1", "2"] {
            walled.set_value(&format!("L{link}"), length).unwrap();
            walled.set_value(&format!("T{link}"), thickness).unwrap();
            walled.set_value(&format!("W{link}"), width).unwrap();
        }
        walled.set_value("contact_stiffness", 1e4).unwrap();
        walled.set_value("wall_x", 0.005 - length).unwrap();
        let mut unreached = walled.clone();
        unreached.set_value("wall_x", -10.0).unwrap();
        let mut without = walled.clone();
        for field in [
            "contact_stiffness",
            "contact_damping",
            "contact_friction",
            "wall_x",
        ] {
            without.set_value(field, 0.0).unwrap();
        }
        for (case, p) in [
            ("without", without),
            ("unreached", unreached),
            ("wall", walled),
        ] {
            let (outputs, stats) = simulate_with_stats(&p).unwrap();
            println!(
                "{name}_{case}: {} right-hand sides, {:?} impacts",
                stats.rhs_evaluations, outputs.impacts
            );
            group.bench_function(format!("{name}_{case}"), |b| {
                b.iter(|| simulate(black_box(&p)).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    contact,
    gravity,
    stiff_gears,
    drives,
    rhs,
    cholesky,
    simulations,
    design_setup,
    steppers,
    elastic_joints
);
criterion_main!(benches);
