//! `flexsa compare`'s verdicts on the source paper's claims, on hand-built reports whose answer
//! is known by construction.

use flexsa::report::compare::{
    claim_interior_optimum, claim_t2_most_influential, claim_ve_falls_with_l2, markdown, Labelled,
};
use serde_json::{json, Value};

fn est(value: f64, half: f64) -> Value {
    json!({ "value": value, "ci_low": value - half, "ci_high": value + half, "half_width": half })
}

fn report(t2: f64, l2: f64, rho_l2: f64, at_edge: bool, interior: bool) -> Value {
    let first = json!({ "L2": est(l2, 0.02), "T2": est(t2, 0.02), "L1": est(0.1, 0.02) });
    let output = json!({
        "scale": "log10", "first_order": first, "total_order": first,
        "rank_correlation": { "L2": rho_l2, "T2": 0.0 },
        "checks": { "sum_first_order": t2 + l2 + 0.1, "sum_second_order": 0.05 },
    });
    let optimum = json!({ "r_cm2": est(500.0, 100.0), "at_edge": at_edge, "interior": interior });
    json!({
        "study": { "name": "synthetic", "definition": { "model": { "type": "flexible_arm" } } },
        "factors": ["L1", "L2", "T2"],
        "sampling": { "base_samples": 1024, "evaluations": 8192, "failed": 0 },
        "flags": { "outside_small_deflection": 3 },
        "outputs": { "ve": output.clone(), "md": output },
        "ratio": { "outputs": {
            "ve": { "optimum_median": optimum.clone(), "spearman": est(0.5, 0.1), "explained_share": est(0.4, 0.1) },
            "md": { "optimum_median": optimum, "spearman": est(0.5, 0.1), "explained_share": est(0.4, 0.1) },
        } },
    })
}

#[test]
fn claims_that_hold_are_said_to_hold() {
    // T2 clearly on top, VE falling with L2 beyond 2/sqrt(2N) = 0.044, an interior optimum.
    let r = report(0.6, 0.2, -0.3, false, true);
    assert!(
        claim_t2_most_influential(&r).starts_with("holds"),
        "{}",
        claim_t2_most_influential(&r)
    );
    assert!(claim_t2_most_influential(&r).contains("clearly"));
    assert!(claim_ve_falls_with_l2(&r).starts_with("holds"));
    assert!(claim_interior_optimum(&r).contains("ve: yes"));
}

#[test]
fn claims_that_fail_are_said_to_fail() {
    let r = report(0.0, 0.5, 0.7, true, false);
    let c1 = claim_t2_most_influential(&r);
    assert!(
        c1.starts_with("does not hold") && c1.contains("top is L2"),
        "{c1}"
    );
    assert!(claim_ve_falls_with_l2(&r).starts_with("does not hold"));
    assert!(claim_interior_optimum(&r).contains("no: minimum at the edge"));
}

#[test]
fn unresolved_evidence_is_not_called_either_way() {
    // rho within the noise level; T2 on top but overlapping L2's interval; a non-edge minimum
    // without significant trends on both sides.
    let r = report(0.31, 0.30, 0.01, false, false);
    assert!(claim_ve_falls_with_l2(&r).starts_with("not resolved"));
    assert!(claim_t2_most_influential(&r).contains("within the intervals of others"));
    assert!(claim_interior_optimum(&r).contains("not resolved"));
}

#[test]
fn markdown_puts_reports_side_by_side() {
    let a = Labelled {
        label: "one".into(),
        report: report(0.6, 0.2, -0.3, false, true),
    };
    let b = Labelled {
        label: "two".into(),
        report: report(0.0, 0.5, 0.7, true, false),
    };
    let md = markdown(&[a, b]);
    assert!(md.starts_with("| | one | two |"), "{md}");
    assert!(
        md.contains("| ve S1 T2 | 0.600 [0.580, 0.620] | 0.000 [-0.020, 0.020] |"),
        "{md}"
    );
    assert!(md.contains("- one:") && md.contains("- two:"));
}
