//! The hot path does not touch the heap: a counting global allocator around full default
//! simulations (prescribed and bang-bang drives), a PD-driven design with lumped masses
//! (clamped-mass shapes on both links, roots found inside `simulate`), the geometrically exact
//! formulation with all three drives, the shipped integrator (velocity Verlet) on every drive,
//! elastic joints on both formulations and all three integrators, and right-hand-side evaluations
//! of both formulations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use flexsa::model::drive::PrescribedArm;
use flexsa::model::geometrically_exact::{nodes_per_link, ExactArm};
use flexsa::model::integrals::ModalArm;
use flexsa::model::integrators::OdeSystem;
use flexsa::model::profile::Profile;
use flexsa::model::{simulate, ArmParams};
use nalgebra::SVector;

struct Counting;

thread_local! {
    /// Allocations made by this thread: the test harness's own threads allocate at times of
    /// their choosing (output capture, timers), which must not count against the model.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Truth: this thread's allocation counter does not move while the model runs.
#[test]
fn simulation_and_rhs_do_not_allocate() {
    let params = ArmParams::default();
    let design = ModalArm::<2>::new(&params);
    let system: PrescribedArm<ModalArm<2>, 6, 4, 9> =
        PrescribedArm::new(&design, Profile::new(&params));
    let y = SVector::<f64, 9>::from_element(1e-3);
    let mut dy = SVector::<f64, 9>::zeros();
    let before = allocations();
    for i in 0..1000 {
        system.rhs(i as f64 * 1e-3, &y, &mut dy);
    }
    let outputs = simulate(&params).unwrap();
    let mut bang_bang = params.clone();
    bang_bang.set("drive", "torque").unwrap();
    let forced = simulate(&bang_bang).unwrap();
    let mut loaded = params.clone();
    loaded.set("drive", "pd").unwrap();
    loaded.set_value("payload_mass", 0.1).unwrap();
    loaded.set_value("joint2_mass", 0.2).unwrap();
    loaded.set_value("modes", 3.0).unwrap();
    let pd = simulate(&loaded).unwrap();
    // The geometrically exact formulation: its right-hand side, then every drive end to end
    // (the per-design tables are built inside `simulate`, on the stack as well).
    const K: usize = nodes_per_link(2);
    let arm = ExactArm::<2, 6, K>::new(&params);
    let exact: PrescribedArm<ExactArm<2, 6, K>, 6, 4, 9> =
        PrescribedArm::new(&arm, Profile::new(&params));
    for i in 0..1000 {
        exact.rhs(i as f64 * 1e-3, &y, &mut dy);
    }
    let mut exact_md = [0.0; 3];
    let mut exact_params = params.clone();
    exact_params
        .set("formulation", "geometrically_exact")
        .unwrap();
    for (md, drive) in exact_md.iter_mut().zip(["prescribed", "pd", "torque"]) {
        exact_params.set("drive", drive).unwrap();
        *md = simulate(&exact_params).unwrap().md;
    }
    // The shipped settings (velocity Verlet at rtol 2e-3, as korayem2013 runs) on every drive,
    // and elastic joints on both formulations and all three integrators.
    // (A fixed array: a Vec's own growth would be counted.)
    let mut shipped_md = [0.0; 9];
    let mut slots = shipped_md.iter_mut();
    let mut shipped = exact_params.clone();
    shipped.set("integrator", "velocity_verlet").unwrap();
    shipped.set_value("rtol", 2e-3).unwrap();
    for drive in ["prescribed", "pd", "torque"] {
        shipped.set("drive", drive).unwrap();
        *slots.next().unwrap() = simulate(&shipped).unwrap().md;
    }
    for formulation in ["assumed_modes", "geometrically_exact"] {
        for integrator in ["dopri5", "velocity_verlet", "generalized_alpha"] {
            let mut jointed = params.clone();
            jointed.set("formulation", formulation).unwrap();
            jointed.set("integrator", integrator).unwrap();
            for (field, value) in [
                ("joint1_stiffness", 300.0),
                ("joint2_stiffness", 100.0),
                ("motor1_inertia", 0.01),
                ("motor2_inertia", 0.005),
            ] {
                jointed.set_value(field, value).unwrap();
            }
            *slots.next().unwrap() = simulate(&jointed).unwrap().md;
        }
    }
    // In a vertical plane (the rests at the start and end poses, the weight, `ve_dynamic`):
    // both formulations, every drive, and elastic joints.
    let mut vertical_md = [0.0; 8];
    let mut vertical_slots = vertical_md.iter_mut();
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let mut vertical = params.clone();
        vertical.set("formulation", formulation).unwrap();
        vertical.set_value("gravity", 9.81).unwrap();
        vertical.set_value("youngs_modulus", 70e10).unwrap();
        for drive in ["prescribed", "pd", "torque"] {
            vertical.set("drive", drive).unwrap();
            *vertical_slots.next().unwrap() = simulate(&vertical).unwrap().md;
        }
        vertical.set("drive", "prescribed").unwrap();
        vertical.set_value("joint1_stiffness", 300.0).unwrap();
        vertical.set_value("joint2_stiffness", 100.0).unwrap();
        *vertical_slots.next().unwrap() = simulate(&vertical).unwrap().md;
    }
    // Against a wall (the located switches, the contact force and its peak search): both
    // formulations under the prescribed and pd drives, the tip swinging into a wall at x = -5 cm.
    let mut contact_impacts = [0usize; 4];
    let mut contact_slots = contact_impacts.iter_mut();
    for formulation in ["assumed_modes", "geometrically_exact"] {
        let mut walled = params.clone();
        walled.set("formulation", formulation).unwrap();
        for (field, value) in [
            ("theta_end1", std::f64::consts::FRAC_PI_2),
            ("theta_end2", 0.0),
            ("contact_stiffness", 1e4),
            ("contact_damping", 20.0),
            ("contact_friction", 0.3),
            ("wall_x", -0.05),
        ] {
            walled.set_value(field, value).unwrap();
        }
        for drive in ["prescribed", "pd"] {
            walled.set("drive", drive).unwrap();
            *contact_slots.next().unwrap() = simulate(&walled).unwrap().impacts.unwrap();
        }
    }
    let after = allocations();
    assert!(
        contact_impacts.iter().all(|n| *n > 0),
        "{contact_impacts:?}"
    );
    assert!(vertical_md.iter().all(|md| *md > 0.0), "{vertical_md:?}");
    assert!(shipped_md.iter().all(|md| *md > 0.0), "{shipped_md:?}");
    assert!(exact_md.iter().all(|md| *md > 0.0));
    assert!(forced.md > 0.0 && pd.md > 0.0);
    assert!(outputs.md > 0.0 && dy.iter().all(|v| v.is_finite()));
    assert_eq!(after - before, 0, "heap allocations on the hot path");
}
