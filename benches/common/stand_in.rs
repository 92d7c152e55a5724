//! The analysis benchmark's stand-in for the arm (shared by `benches/analysis.rs` and
//! `examples/analysis_time.rs`): a cantilever's static tip deflection under its own weight
//! scales as L^4 / T^2 (uniform load rho·g·T·W over the flexural rigidity E·W·T³/12), so md is
//! the two links' sum of L^4/T^2 with a width term, and ve grows as md² times the links' mass per
//! length with an interaction; they are smooth, positive and skewed like the real outputs, and
//! the analysis' cost does not depend on their values.

use flexsa::study::Study;

/// The shipped korayem2013 study at `base_samples`.
pub fn study(base_samples: usize) -> Study {
    let path = format!("{}/studies/korayem2013.json", env!("CARGO_MANIFEST_DIR"));
    let mut study = Study::load(std::path::Path::new(&path)).expect("shipped study");
    study.sampling.base_samples = base_samples;
    study
}

/// ve and md of the stand-in for every design of the study, in canonical order.
pub fn stand_in(study: &Study) -> Vec<Vec<f64>> {
    let design = study.design().expect("design");
    let (mut ve, mut md) = (Vec::new(), Vec::new());
    for k in 0..design.layout().evaluations() {
        // L, T, W in cm as the study gives them.
        let [l1, t1, w1, l2, t2, w2] = <[f64; 6]>::try_from(design.point(k)).expect("D = 6");
        let deflection =
            1e-7 * (l1.powi(4) / (t1 * t1) + l2.powi(4) / (t2 * t2)) / (w1 * w2).sqrt();
        md.push(deflection);
        ve.push(deflection * deflection * (t1 * w1 + t2 * w2) * (1.0 + 0.3 * (l1 / l2).sin()));
    }
    vec![ve, md]
}
