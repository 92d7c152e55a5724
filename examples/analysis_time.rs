//! Times the analysis alone (the `analysis` bench's workload, issue 14) once per size, and
//! prints a hash of the report's analyses so that two builds can be checked bit for bit:
//! `cargo run --release --example analysis_time -- 8192 65536`.
//! The report's `run` and `provenance` blocks (timings, revision, command line) and timestamps
//! are left out of the hash.

use std::hash::{Hash, Hasher};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use flexsa::pipeline;

#[path = "../benches/common/stand_in.rs"]
mod stand_in;
use stand_in::{stand_in, study};

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("base sample sizes"))
        .collect();
    for n in sizes {
        let study = study(n);
        let columns = stand_in(&study);
        let names = vec!["ve".to_string(), "md".to_string()];
        let stop = AtomicBool::new(false);
        let start = Instant::now();
        let report = pipeline::analyze_external(&study, &names, columns, Some(2), &stop, vec![])
            .expect("analyses");
        let wall = start.elapsed().as_secs_f64();
        let mut json = serde_json::to_value(&report).expect("report as JSON");
        strip(&mut json);
        let mut h = std::collections::hash_map::DefaultHasher::new();
        json.to_string().hash(&mut h);
        println!("N = {n}: {wall:.3} s, analyses hash {:016x}", h.finish());
        if let Ok(dir) = std::env::var("ANALYSIS_DUMP") {
            std::fs::write(
                format!("{dir}/n{n}.json"),
                serde_json::to_string_pretty(&json).expect("JSON"),
            )
            .expect("dump");
        }
    }
}

/// Removes what differs from run to run and build to build: the `run` and `provenance` blocks
/// and every timestamp.
fn strip(value: &mut serde_json::Value) {
    match value {
        serde_json::Value::Object(map) => {
            map.remove("run");
            map.remove("provenance");
            map.remove("timestamp");
            map.values_mut().for_each(strip);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
        _ => {}
    }
}
