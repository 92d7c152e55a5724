//! flexsa's polynomial chaos expansion against OpenTURNS 1.28 on the same data
//! (tests/fixtures/openturns_pce.json, made by tests/fixtures/make_openturns_pce_reference.py):
//! the orthonormal polynomials, the least-squares fit on a full basis, and the sparse fit by
//! LARS with the corrected leave-one-out error (entry order, error at every step, terms kept,
//! coefficients, Sobol indices).

use flexsa::analysis::pce::{
    fit_candidates, least_squares, standardize, Expansion, Germ, MultiIndex,
};
use flexsa::sampling::{Distribution, Factor, FactorSpace};
use serde_json::Value;

fn fixture() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/openturns_pce.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn multi(v: &Value) -> MultiIndex {
    v.as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_u64().unwrap() as u8)
        .collect()
}

struct Case {
    germs: Vec<Germ>,
    z: Vec<f64>,
    y: Vec<f64>,
    fits: Value,
    dim: usize,
}

fn case(name: &str) -> Case {
    let f = fixture();
    let c = &f["cases"][name];
    let factors: Vec<Factor> = c["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| Factor {
            name: f["name"].as_str().unwrap().into(),
            distribution: match f["distribution"].as_str().unwrap() {
                "uniform" => Distribution::Uniform {
                    min: f["lower"].as_f64().unwrap(),
                    max: f["upper"].as_f64().unwrap(),
                },
                "normal" => Distribution::Normal {
                    mean: f["mean"].as_f64().unwrap(),
                    sd: f["std"].as_f64().unwrap(),
                },
                other => panic!("{other}"),
            },
        })
        .collect();
    let space = FactorSpace::new(factors).unwrap();
    let dim = space.dim();
    let mut z = Vec::new();
    for row in c["X"].as_array().unwrap() {
        for (i, x) in floats(row).into_iter().enumerate() {
            z.push(standardize(&space, i, x));
        }
    }
    Case {
        germs: space
            .factors()
            .iter()
            .map(|f| Germ::of(&f.distribution))
            .collect(),
        z,
        y: floats(&c["Y"]),
        fits: c["fits"].clone(),
        dim,
    }
}

/// Coefficients per multi-index equal within `tol` times the largest; every term of each found
/// in the other (a term OpenTURNS kept at zero is absent).
fn assert_same_terms(what: &str, e: &Expansion, fit: &Value, tol: f64) {
    let theirs: Vec<(MultiIndex, f64)> = fit["terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (multi(&t["multi_index"]), t["coefficient"].as_f64().unwrap()))
        .collect();
    let scale = theirs.iter().map(|(_, c)| c.abs()).fold(0.0, f64::max);
    for (t, c) in &theirs {
        let ours = e
            .terms
            .iter()
            .position(|u| u == t)
            .map(|k| e.coefficients[k])
            .unwrap_or(0.0);
        assert!(
            (ours - c).abs() <= tol * scale,
            "{what} {t:?}: ours {ours}, OpenTURNS {c}"
        );
    }
    for (t, c) in e.terms.iter().zip(&e.coefficients) {
        if !theirs.iter().any(|(u, _)| u == t) {
            assert!(
                c.abs() <= tol * scale,
                "{what} {t:?}: ours {c}, absent in OpenTURNS"
            );
        }
    }
}

fn assert_same_indices(what: &str, e: &Expansion, fit: &Value, dim: usize, tol: f64) {
    for (i, (ours, theirs)) in e.first_order().iter().zip(floats(&fit["S1"])).enumerate() {
        assert!(
            (ours - theirs).abs() <= tol,
            "{what} S1[{i}]: {ours} vs {theirs}"
        );
    }
    for (i, (ours, theirs)) in e.total_order().iter().zip(floats(&fit["ST"])).enumerate() {
        assert!(
            (ours - theirs).abs() <= tol,
            "{what} ST[{i}]: {ours} vs {theirs}"
        );
    }
    for (i, j, ours) in e.second_order() {
        let theirs = fit["S2"][i][j].as_f64().unwrap();
        assert!(
            (ours - theirs).abs() <= tol,
            "{what} S2[{i},{j}]: {ours} vs {theirs}"
        );
    }
    assert!(
        (e.mean() - fit["mean"].as_f64().unwrap()).abs()
            <= tol * fit["mean"].as_f64().unwrap().abs().max(1.0)
    );
    let _ = dim;
}

/// Truth: OpenTURNS' `LegendreFactory` and `HermiteFactory` polynomials at the fixture's points.
#[test]
fn polynomials_equal_openturns() {
    let f = fixture();
    let mut values = vec![0.0; 11];
    for check in f["basis_check"].as_array().unwrap() {
        let germ = if check["kind"] == "legendre" {
            Germ::Legendre
        } else {
            Germ::Hermite
        };
        let (k, z, want) = (
            check["degree"].as_u64().unwrap() as usize,
            check["z"].as_f64().unwrap(),
            check["value"].as_f64().unwrap(),
        );
        germ.values(z, &mut values[..=k]);
        assert!(
            (values[k] - want).abs() <= 1e-12 * want.abs().max(1.0),
            "{germ:?} {k} at {z}: {} vs {want}",
            values[k]
        );
    }
}

/// Truth: OpenTURNS' plain least squares on every candidate (`LeastSquaresStrategy()`), the
/// fixture's "full" fit: coefficients to 1e-9 of the largest, indices to 1e-9.
#[test]
fn least_squares_equals_openturns() {
    for name in ["ishigami", "hermite_mix", "borehole_uniform"] {
        let c = case(name);
        let fit = &c.fits["full"];
        let terms: Vec<MultiIndex> = fit["candidates"]
            .as_array()
            .unwrap()
            .iter()
            .map(multi)
            .collect();
        let e = least_squares(&c.germs, &c.z, &c.y, &terms).unwrap();
        assert_same_terms(name, &e, fit, 1e-9);
        assert_same_indices(name, &e, fit, c.dim, 1e-9);
    }
}

/// Truth: OpenTURNS' `LARS` + `CorrectedLeaveOneOut`, the fixture's "lars" fits: the same
/// entry order, the same corrected error at every step (to 1e-9 relative), the same terms kept,
/// their coefficients and the indices to 1e-9. flexsa's path ends sooner (its patience stop,
/// `lars::PATIENCE`), so the steps it takes are compared, and they must reach past OpenTURNS'
/// choice. hermite_mix is exact at 9 terms (its error falls to 1e-30 there), so only those 9
/// steps are compared: what follows is rounding.
#[test]
fn lars_selection_equals_openturns() {
    for (name, fit_name) in [
        ("ishigami", "lars"),
        ("ishigami", "lars_ot_size"),
        ("hermite_mix", "lars"),
        ("borehole_uniform", "lars"),
    ] {
        let c = case(name);
        let fit = &c.fits[fit_name];
        let candidates: Vec<MultiIndex> = fit["candidates"]
            .as_array()
            .unwrap()
            .iter()
            .map(multi)
            .collect();
        let (e, path) = fit_candidates(&c.germs, &c.z, &c.y, &candidates).unwrap();
        let order: Vec<usize> = fit["entry_order"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let errors = floats(&fit["error_history"]);
        let compared = if name == "hermite_mix" {
            9
        } else {
            path.entered.len()
        };
        if name != "hermite_mix" {
            let chosen = fit["chosen_step"].as_u64().unwrap() as usize;
            assert!(
                chosen < path.entered.len() && path.entered.len() <= order.len(),
                "{name} {fit_name}: {} steps, OpenTURNS {} with its choice at step {chosen}",
                path.entered.len(),
                order.len()
            );
        }
        assert_eq!(
            &path.entered[..compared],
            &order[..compared],
            "{name} {fit_name}: entry order"
        );
        for (k, (ours, theirs)) in path.errors.iter().zip(&errors).take(compared).enumerate() {
            assert!(
                (ours - theirs).abs() <= 1e-9 * theirs.abs() + 1e-25,
                "{name} {fit_name} step {k}: error {ours} vs {theirs}"
            );
        }
        if name != "hermite_mix" {
            assert_eq!(
                e.terms.len(),
                fit["n_terms"].as_u64().unwrap() as usize,
                "{name} {fit_name}: terms kept"
            );
        }
        assert_same_terms(name, &e, fit, 1e-9);
        assert_same_indices(&format!("{name} {fit_name}"), &e, fit, c.dim, 1e-9);
        eprintln!(
            "{name} {fit_name}: {} steps (OpenTURNS {}), {} terms kept, loo {:.4e}",
            path.entered.len(),
            order.len(),
            e.terms.len(),
            e.loo_error
        );
    }
}
