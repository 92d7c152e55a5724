//! The hot path does not touch the heap: a counting global allocator around full default
//! simulations (prescribed and bang-bang drives; the geometrically exact formulation with all
//! three drives) and right-hand-side evaluations of both formulations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use flexsa::model::drive::PrescribedArm;
use flexsa::model::geometrically_exact::{nodes_per_link, ExactArm, ExactPrescribed};
use flexsa::model::integrals::Design;
use flexsa::model::integrate::OdeSystem;
use flexsa::model::profile::Profile;
use flexsa::model::{simulate, ArmParams};
use nalgebra::SVector;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Truth: the allocation counter does not move while the model runs (the only test in this
/// binary, so no other thread allocates meanwhile).
#[test]
fn simulation_and_rhs_do_not_allocate() {
    let params = ArmParams::default();
    let design = Design::<2>::new(&params);
    let system: PrescribedArm<2, 6, 4, 9> = PrescribedArm::new(&design, Profile::new(&params));
    let y = SVector::<f64, 9>::from_element(1e-3);
    let mut dy = SVector::<f64, 9>::zeros();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for i in 0..1000 {
        system.rhs(i as f64 * 1e-3, &y, &mut dy);
    }
    let outputs = simulate(&params).unwrap();
    let mut bang_bang = params.clone();
    bang_bang.set("drive", "torque").unwrap();
    let forced = simulate(&bang_bang).unwrap();
    // The geometrically exact formulation: its right-hand side, then every drive end to end
    // (the per-design tables are built inside `simulate`, on the stack as well).
    const K: usize = nodes_per_link(2);
    let arm = ExactArm::<2, 6, K>::new(&params);
    let exact: ExactPrescribed<2, 6, 4, K, 9> = ExactPrescribed::new(&arm, Profile::new(&params));
    for i in 0..1000 {
        exact.rhs(i as f64 * 1e-3, &y, &mut dy);
    }
    let mut exact_md = [0.0; 3];
    let mut exact_params = params.clone();
    exact_params
        .set("formulation", "geometrically_exact")
        .unwrap();
    let allocations_before_exact = ALLOCATIONS.load(Ordering::SeqCst);
    for (md, drive) in exact_md.iter_mut().zip(["prescribed", "pd", "torque"]) {
        exact_params.set("drive", drive).unwrap();
        *md = simulate(&exact_params).unwrap().md;
    }
    // `set` builds no strings on success, so nothing but the simulations ran meanwhile.
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst) - allocations_before_exact,
        0,
        "heap allocations in the geometrically exact simulations"
    );
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(exact_md.iter().all(|md| *md > 0.0));
    assert!(forced.md > 0.0);
    assert!(outputs.md > 0.0 && dy.iter().all(|v| v.is_finite()));
    assert_eq!(after - before, 0, "heap allocations on the hot path");
}
