//! Factor validation and the inverse-CDF map from the unit interval.

use flexsa::sampling::{Distribution, Factor, FactorSpace, SamplingError};
use statrs::distribution::{ContinuousCDF, Normal};

fn one(distribution: Distribution) -> Result<FactorSpace, SamplingError> {
    FactorSpace::new(vec![Factor {
        name: "stiffness".into(),
        distribution,
    }])
}

fn message(distribution: Distribution) -> String {
    one(distribution).expect_err("must be rejected").to_string()
}

#[test]
fn bad_parameters_are_rejected_naming_factor_and_field() {
    use Distribution::*;
    let cases = [
        (
            Uniform { min: 2.0, max: 2.0 },
            "min = 2 must be less than max = 2",
        ),
        (
            Uniform {
                min: f64::NAN,
                max: 1.0,
            },
            "min = NaN",
        ),
        (
            Normal { mean: 0.0, sd: 0.0 },
            "sd = 0 must be greater than 0",
        ),
        (
            Normal {
                mean: f64::INFINITY,
                sd: 1.0,
            },
            "mean = inf",
        ),
        (
            LogNormal {
                mu: 0.0,
                sigma: -1.0,
            },
            "sigma = -1",
        ),
        (
            Triangular {
                min: 0.0,
                mode: 2.0,
                max: 1.0,
            },
            "mode = 2 must lie in [min, max]",
        ),
        (
            Triangular {
                min: 1.0,
                mode: 1.0,
                max: 0.0,
            },
            "min = 1 must be less than max = 0",
        ),
        (
            TruncatedNormal {
                mean: 0.0,
                sd: -2.0,
                min: 0.0,
                max: 1.0,
            },
            "sd = -2",
        ),
        (
            TruncatedNormal {
                mean: 0.0,
                sd: 1.0,
                min: 1.0,
                max: 0.5,
            },
            "min = 1 must be less than max = 0.5",
        ),
        (
            TruncatedNormal {
                mean: 0.0,
                sd: 1.0,
                min: 50.0,
                max: 60.0,
            },
            "too far in the tail",
        ),
    ];
    for (d, want) in cases {
        let m = message(d.clone());
        assert!(m.contains("`stiffness`") && m.contains(want), "{d:?}: {m}");
    }
    let dup = FactorSpace::new(vec![
        Factor::uniform("x", 0.0, 1.0),
        Factor::uniform("x", 0.0, 2.0),
    ])
    .err()
    .unwrap();
    assert!(
        dup.to_string().contains("`x` is used more than once"),
        "{dup}"
    );
    assert!(matches!(
        FactorSpace::new(vec![]),
        Err(SamplingError::NoFactors)
    ));
    assert!(FactorSpace::new(vec![Factor::uniform(" ", 0.0, 1.0)])
        .err()
        .unwrap()
        .to_string()
        .contains("empty"));
}

#[test]
fn space_reports_names_and_dimension() {
    let s = FactorSpace::new(vec![
        Factor::uniform("length", 0.5, 1.0),
        Factor::uniform("mass", 1.0, 2.0),
    ])
    .unwrap();
    assert_eq!(s.dim(), 2);
    assert_eq!(s.names(), ["length", "mass"]);
    assert_eq!(
        s.factors()[1].distribution,
        Distribution::Uniform { min: 1.0, max: 2.0 }
    );
}

/// Truths: published quantiles and closed-form inverse CDFs.
#[test]
fn quantiles_match_closed_forms() {
    let q = |d: Distribution, u: f64| one(d).unwrap().value(0, u);
    // Uniform: u (max - min) + min, the same arithmetic as SALib.
    assert_eq!(
        q(
            Distribution::Uniform {
                min: -1.0,
                max: 3.0
            },
            0.25
        ),
        0.0
    );
    // Normal: z_0.975 = 1.959963984540054 (Abramowitz & Stegun table 26.5, 16 digits).
    let x = q(
        Distribution::Normal {
            mean: 10.0,
            sd: 2.0,
        },
        0.975,
    );
    assert!((x - (10.0 + 2.0 * 1.959963984540054)).abs() < 1e-12, "{x}");
    // Log-normal: median exp(mu); 97.5% quantile exp(mu + 1.959963984540054 sigma).
    assert!(
        (q(
            Distribution::LogNormal {
                mu: 1.0,
                sigma: 0.5
            },
            0.5
        ) - 1f64.exp())
        .abs()
            < 1e-12
    );
    let x = q(
        Distribution::LogNormal {
            mu: 1.0,
            sigma: 0.5,
        },
        0.975,
    );
    assert!(
        (x - (1.0 + 0.5 * 1.959963984540054f64).exp()).abs() < 1e-11,
        "{x}"
    );
    // Log-uniform on [1e3, 1e5): ln X uniform, so the median is the geometric mean 1e4 and the
    // quarter point 1e3 * 100^0.25 = 10^3.5.
    let lu = Distribution::LogUniform { min: 1e3, max: 1e5 };
    assert!((q(lu.clone(), 0.0) - 1e3).abs() < 1e-9);
    assert!((q(lu.clone(), 0.5) - 1e4).abs() < 1e-8);
    assert!((q(lu, 0.25) - 10f64.powf(3.5)).abs() < 1e-8);
    // Triangular: F(mode) = (mode - min) / (max - min); F(x) = (x - min)^2 / ((max - min)(mode - min)).
    let tri = Distribution::Triangular {
        min: 0.0,
        mode: 1.0,
        max: 4.0,
    };
    assert!((q(tri.clone(), 0.25) - 1.0).abs() < 1e-12);
    assert!((q(tri, 0.01) - (0.01f64 * 4.0).sqrt()).abs() < 1e-12);
}

/// Truth: the truncated normal CDF, (Phi(z) - Phi(alpha)) / (Phi(beta) - Phi(alpha)), inverts the
/// map, including a truncation far in the upper tail where a naive Phi(alpha) ~ 1 loses digits.
#[test]
fn truncated_normal_inverts_its_cdf() {
    let phi = Normal::new(0.0, 1.0).unwrap();
    for (mean, sd, min, max) in [
        (0.0, 1.0, -1.0, 2.0),
        (5.0, 2.0, 11.0, 15.0),
        (0.0, 1.0, -9.0, -7.0),
    ] {
        let s = one(Distribution::TruncatedNormal { mean, sd, min, max }).unwrap();
        let (al, be) = ((min - mean) / sd, (max - mean) / sd);
        for u in [0.0, 0.01, 0.3, 0.5, 0.9, 0.999] {
            let x = s.value(0, u);
            assert!((min..=max).contains(&x), "{x} outside [{min}, {max}]");
            let z = (x - mean) / sd;
            // Upper-tail cases compared through the survival function, where the digits are.
            let back = if al > 0.0 {
                1.0 - (phi.sf(z) - phi.sf(be)) / (phi.sf(al) - phi.sf(be))
            } else {
                (phi.cdf(z) - phi.cdf(al)) / (phi.cdf(be) - phi.cdf(al))
            };
            assert!(
                (back - u).abs() < 1e-9,
                "TN({mean}, {sd}, [{min}, {max}]) at u = {u}: F(x) = {back}"
            );
        }
    }
    // Symmetric truncation: the median is the mean.
    let s = one(Distribution::TruncatedNormal {
        mean: 3.0,
        sd: 1.0,
        min: 1.0,
        max: 5.0,
    })
    .unwrap();
    assert!((s.value(0, 0.5) - 3.0).abs() < 1e-12);
}
