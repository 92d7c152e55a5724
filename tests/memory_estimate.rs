//! The memory estimate that `validate` prints and `run` / `analyze` check before any work
//! (`pipeline::memory_estimate`) against the truth: the heap the analysis really takes, counted
//! by this test binary's global allocator (every byte allocated less every byte freed, its
//! peak), on the shipped korayem2013 study's shape with stand-in outputs (the analysis' memory
//! does not depend on the outputs' values), on 1, 2 and 4 threads.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use flexsa::pipeline;

#[path = "../benches/common/stand_in.rs"]
mod stand_in;

struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(bytes: usize) {
    let live = LIVE.fetch_add(bytes, Ordering::SeqCst) + bytes;
    PEAK.fetch_max(live, Ordering::SeqCst);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                grew(new_size - layout.size());
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::SeqCst);
            }
        }
        p
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// The heap an analysis of `study` takes on `threads` threads, from before its outputs exist
/// (they are part of what a run holds) to the analysis' end: bytes at the peak.
fn measured_analysis_peak(study: &flexsa::study::Study, threads: usize) -> usize {
    let names = vec!["ve".to_string(), "md".to_string()];
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let columns = stand_in::stand_in(study);
    let stop = AtomicBool::new(false);
    pipeline::analyze_external(study, &names, columns, Some(threads), &stop, vec![])
        .expect("analyses");
    PEAK.load(Ordering::SeqCst) - before
}

/// The korayem2013 study at `base_samples` with a manoeuvre of 20 ms (so that its 14 N
/// simulations take seconds; a run's memory does not depend on how long each simulation is).
fn short_study(base_samples: usize) -> flexsa::study::Study {
    let path = format!("{}/studies/korayem2013.json", env!("CARGO_MANIFEST_DIR"));
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("shipped study")).expect("JSON");
    json["sampling"]["base_samples"] = base_samples.into();
    json["model"]["fixed"]["duration"] = "0.02 s".into();
    json["model"]["fixed"]["settle"] = "0.01 s".into();
    flexsa::study::Study::parse(&json.to_string()).expect("a valid study")
}

/// The heap of a whole run (`flexsa run --no-store`: sampling, the batch, the analysis).
fn measured_run_peak(study: &flexsa::study::Study, threads: usize) -> usize {
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let stop = AtomicBool::new(false);
    pipeline::run(study, Some(threads), &flexsa::batch::Silent, &stop).expect("a run");
    PEAK.load(Ordering::SeqCst) - before
}

/// How far above the measured peak the estimate may be: the workers' buffers are counted for
/// every worker and each output's analysis at its largest, all at once (the most there can be;
/// when each worker makes its buffers and which parts of the outputs' analyses overlap depends
/// on scheduling), and the batch's structures a run holds are counted in an analysis too.
const SLACK: f64 = 1.5;

fn check(what: &str, peak: usize, estimate: f64) {
    let peak = peak as f64;
    println!(
        "{what}: peak {:.1} MB, estimate {:.1} MB ({:.2}x)",
        peak / 1e6,
        estimate / 1e6,
        estimate / peak
    );
    assert!(
        estimate >= peak,
        "{what}: the estimate {estimate:.3e} B is below the measured peak {peak:.3e} B"
    );
    assert!(
        estimate <= SLACK * peak,
        "{what}: the estimate {estimate:.3e} B is more than {SLACK}x the measured peak {peak:.3e} B"
    );
}

// One test, so that no other test's allocations are counted.
#[test]
fn the_memory_estimate_covers_the_heap_of_an_analysis_and_a_run_on_any_thread_count() {
    for base_samples in [4096, 16384] {
        let study = stand_in::study(base_samples);
        for threads in [1, 2, 4] {
            check(
                &format!("analysis, N = {base_samples}, {threads} threads"),
                measured_analysis_peak(&study, threads),
                pipeline::memory_estimate(&study, Some(threads)).bytes,
            );
        }
    }
    let study = short_study(1024);
    for threads in [1, 4] {
        check(
            &format!("run, N = 1024, {threads} threads"),
            measured_run_peak(&study, threads),
            pipeline::memory_estimate(&study, Some(threads)).bytes,
        );
    }
    // A study beyond the memory given is refused with the largest N whose estimate fits.
    let study = stand_in::study(16384);
    let just_short = pipeline::memory_estimate(&study, Some(2)).bytes - 1.0;
    let refused = pipeline::preflight(&study, Some(2), &[], Some(just_short), true)
        .expect_err("the estimate exceeds the memory given");
    let message = refused.to_string();
    assert!(
        message.contains("sampling.base_samples = 16384")
            && message.contains("use base_samples = 8192 or less")
            && message.contains("or fewer --threads"),
        "{message}"
    );
    assert!(pipeline::preflight(&study, Some(2), &[], Some(just_short + 1.0), true).is_ok());
    // A shard only evaluates: the analysis' memory is not asked of it.
    assert!(pipeline::preflight(&study, Some(2), &[], Some(just_short), false).is_ok());
    let evaluation_only = pipeline::memory_estimate(&study, None).bytes;
    assert!(pipeline::preflight(&study, Some(2), &[], Some(evaluation_only - 1.0), false).is_err());
}
