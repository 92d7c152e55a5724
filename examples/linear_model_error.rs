//! How wrong is the linear (assumed-modes) kinematics, design by design? Samples designs
//! uniformly from the korayem2013 factor ranges (seeded), simulates each with both formulations
//! at the study's manoeuvre, and tabulates the relative error of the assumed-modes ve and md
//! against the geometrically exact ones, binned by the exact md / (L1 + L2).
//!
//! Run: `cargo run --release --example linear_model_error [designs] [seed]` (default 600, 2013).
//! The README's and the model docs' statements about the small-deflection flag come from it.

use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use flexsa::model::{simulate, ArmParams};

const EDGES: [f64; 9] = [0.0, 0.01, 0.03, 0.05, 0.1, 0.2, 0.5, 1.0, f64::INFINITY];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let designs: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(600);
    let seed: u64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(2013);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let points: Vec<[f64; 6]> = (0..designs)
        .map(|_| {
            [
                rng.random_range(0.2..1.4),
                rng.random_range(0.001..0.004),
                rng.random_range(0.04..0.07),
                rng.random_range(0.2..1.4),
                rng.random_range(0.001..0.004),
                rng.random_range(0.04..0.07),
            ]
        })
        .collect();
    let results: Vec<Option<(f64, f64, f64)>> = points
        .par_iter()
        .map(|x| {
            let mut p = ArmParams::default();
            for (name, v) in ["L1", "T1", "W1", "L2", "T2", "W2"].iter().zip(x) {
                p.set_value(name, *v).unwrap();
            }
            let linear = simulate(&p).ok()?;
            p.set("formulation", "geometrically_exact").unwrap();
            let exact = simulate(&p).ok()?;
            Some((
                exact.md / (x[0] + x[3]),
                linear.ve / exact.ve - 1.0,
                linear.md / exact.md - 1.0,
            ))
        })
        .collect();
    let failed = results.iter().filter(|r| r.is_none()).count();
    println!(
        "{designs} designs (seed {seed}), {failed} failed; error = assumed_modes / geometrically_exact - 1"
    );
    println!("| exact md/(L1+L2) | designs | ve error median [10 %, 90 %] | md error median [10 %, 90 %] |");
    println!("|---|---|---|---|");
    for w in EDGES.windows(2) {
        let bin: Vec<&(f64, f64, f64)> = results
            .iter()
            .flatten()
            .filter(|r| r.0 >= w[0] && r.0 < w[1])
            .collect();
        if bin.is_empty() {
            continue;
        }
        let quantiles = |pick: fn(&(f64, f64, f64)) -> f64| {
            let mut v: Vec<f64> = bin.iter().map(|r| pick(r)).collect();
            v.sort_by(f64::total_cmp);
            let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
            format!(
                "{:+.1} % [{:+.1}, {:+.1}]",
                100.0 * q(0.5),
                100.0 * q(0.1),
                100.0 * q(0.9)
            )
        };
        println!(
            "| {} to {} | {} | {} | {} |",
            w[0],
            w[1],
            bin.len(),
            quantiles(|r| r.1),
            quantiles(|r| r.2)
        );
    }
}
