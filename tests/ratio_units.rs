//! Units of the design ratio, the source paper's reachable range, and input errors.

use flexsa::analysis::ratio::{
    design_ratio, design_ratio_range, ratio_analysis, RatioError, RatioOptions, MIN_BOOTSTRAP,
    PER_M2_TO_PER_CM2,
};

/// Hand value: L = 20 cm, T = 0.4 cm, W = 7 cm on both links gives
/// R = 20·20 / (0.4·0.4·7·7) = 400 / 7.84 = 51.0204 1/cm², i.e. 5.10204e5 1/m².
#[test]
fn design_ratio_hand_value() {
    let r_m2 = design_ratio(0.20, 0.004, 0.07, 0.20, 0.004, 0.07);
    assert!((r_m2 - 400.0 / 7.84 * 1e4).abs() / r_m2 < 1e-12);
    assert!((r_m2 * PER_M2_TO_PER_CM2 - 51.0204).abs() < 1e-4);
    // Asymmetric links: L1 = 1 m, L2 = 0.5 m, T1 = 2 mm, T2 = 1 mm, W1 = 5 cm, W2 = 4 cm:
    // 0.5 / (0.002·0.001·0.05·0.04) = 0.5 / 4e-9 = 1.25e8 1/m² = 1.25e4 1/cm².
    let r = design_ratio(1.0, 0.002, 0.05, 0.5, 0.001, 0.04);
    assert!((r - 1.25e8).abs() / 1.25e8 < 1e-12);
}

/// The paper's ranges (L 20-140 cm, T 0.1-0.4 cm, W 4-7 cm) bound R to
/// 20² / (0.4² · 7²) = 51.02 and 140² / (0.1² · 4²) = 122 500 1/cm² (hand values), so the paper's
/// reported optima, 1.54e6 1/cm² for vibration energy and 1.1e7 1/cm² for maximum deflection
/// (Korayem et al.), lie outside every design it sampled.
#[test]
fn paper_optima_are_outside_its_own_range() {
    let l = (0.20, 1.40);
    let t = (0.001, 0.004);
    let w = (0.04, 0.07);
    let (lo, hi) = design_ratio_range(l, t, w, l, t, w);
    let (lo_cm2, hi_cm2) = (lo * PER_M2_TO_PER_CM2, hi * PER_M2_TO_PER_CM2);
    assert!((lo_cm2 - 51.0204).abs() < 1e-4, "{lo_cm2}");
    assert!((hi_cm2 - 122_500.0).abs() < 1e-6, "{hi_cm2}");
    for paper_optimum in [1.54e6, 1.1e7] {
        assert!(paper_optimum > hi_cm2);
    }
    // The extremes are the corners: no random design inside the box leaves [lo, hi].
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut u = |(a, b): (f64, f64)| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        a + (b - a) * (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..10_000 {
        let r = design_ratio(u(l), u(t), u(w), u(l), u(t), u(w));
        assert!(lo <= r && r <= hi);
    }
}

fn designs(n: usize) -> (Vec<f64>, Vec<f64>) {
    let r: Vec<f64> = (0..n).map(|i| 1e6 * (1.0 + i as f64)).collect();
    let y: Vec<f64> = (0..n).map(|i| ((i * 7919) % 101) as f64).collect();
    (r, y)
}

/// Each bad input gets its own error naming the field and value, never a panic.
#[test]
fn bad_input_is_a_clear_error() {
    let opts = RatioOptions::default();
    let (r, y) = designs(200);

    let e = ratio_analysis("ve", &r, &y[..199], &opts).unwrap_err();
    assert!(matches!(
        e,
        RatioError::LengthMismatch {
            r_len: 200,
            y_len: 199,
            ..
        }
    ));
    assert!(e
        .to_string()
        .contains("r_per_m2 has 200 values but y has 199"));

    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut rb = r.clone();
        rb[17] = bad;
        let e = ratio_analysis("ve", &rb, &y, &opts).unwrap_err();
        assert!(
            matches!(e, RatioError::InvalidRatio { index: 17, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("r_per_m2[17]"));
    }

    let e = ratio_analysis(
        "ve",
        &r,
        &y,
        &RatioOptions {
            bins: 1,
            ..opts.clone()
        },
    )
    .unwrap_err();
    assert_eq!(e, RatioError::TooFewBins { bins: 1 });

    // 20 bins need 100 designs with a finite output; 99 finite (+ 101 NaN) are too few.
    let mut yn = y.clone();
    for v in yn.iter_mut().skip(99) {
        *v = f64::NAN;
    }
    let e = ratio_analysis("md", &r, &yn, &opts).unwrap_err();
    assert!(matches!(
        e,
        RatioError::TooFewPoints {
            used: 99,
            skipped: 101,
            bins: 20,
            needed: 100,
            ..
        }
    ));
    assert!(e.to_string().contains("'md'"));

    let e = ratio_analysis(
        "ve",
        &r,
        &y,
        &RatioOptions {
            bootstrap: MIN_BOOTSTRAP - 1,
            ..opts.clone()
        },
    )
    .unwrap_err();
    assert!(matches!(e, RatioError::TooFewResamples { .. }));

    for confidence in [0.0, 1.0, 1.5, f64::NAN] {
        let e = ratio_analysis(
            "ve",
            &r,
            &y,
            &RatioOptions {
                confidence,
                ..opts.clone()
            },
        )
        .unwrap_err();
        assert!(matches!(e, RatioError::InvalidConfidence { .. }));
    }

    let e = ratio_analysis("ve", &r, &vec![3.0; 200], &opts).unwrap_err();
    assert!(matches!(e, RatioError::ConstantOutput { .. }));

    let e = ratio_analysis("ve", &vec![2e6; 200], &y, &opts).unwrap_err();
    assert!(matches!(e, RatioError::ConstantRatio { .. }));
}

/// Non-finite outputs are skipped and counted; the rest are all used.
#[test]
fn nonfinite_outputs_are_skipped_and_counted() {
    let (r, mut y) = designs(230);
    y[3] = f64::NAN;
    y[50] = f64::INFINITY;
    y[51] = f64::NEG_INFINITY;
    let a = ratio_analysis("ve", &r, &y, &RatioOptions::default()).unwrap();
    assert_eq!(a.used, 227);
    assert_eq!(a.skipped_nonfinite, 3);
    assert_eq!(a.bins.iter().map(|b| b.count).sum::<usize>(), 227);
    // R of the used designs: 1e6·(1..=230) 1/m², i.e. 100 to 23 000 1/cm² (design 3 is R = 4e6
    // 1/m², not an extreme, so the range is unchanged).
    assert!((a.sampled_r_cm2[0] - 100.0).abs() < 1e-9);
    assert!((a.sampled_r_cm2[1] - 23_000.0).abs() < 1e-7);
}

/// The report documents these keys; renaming one breaks readers of the JSON.
#[test]
fn report_keys_are_stable() {
    let (r, y) = designs(230);
    let a = ratio_analysis("ve", &r, &y, &RatioOptions::default()).unwrap();
    let v = serde_json::to_value(&a).unwrap();
    for key in [
        "output",
        "used",
        "skipped_nonfinite",
        "sampled_r_cm2",
        "bins",
        "optimum_median",
        "optimum_mean",
        "spearman",
        "explained_share",
        "explained_share_adjusted",
        "bootstrap",
        "confidence",
        "summary",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in ["value", "ci_low", "ci_high"] {
        assert!(v["spearman"][key].is_number(), "spearman.{key}");
    }
    for key in [
        "r_min_cm2",
        "r_max_cm2",
        "r_min_m2",
        "r_max_m2",
        "log10_r_cm2",
        "count",
        "mean",
        "median",
        "p10",
        "p90",
    ] {
        assert!(v["bins"][0][key].is_number(), "bins[0].{key}");
    }
    for key in [
        "statistic",
        "bin",
        "output_value",
        "log10_r_cm2",
        "r_cm2",
        "r_m2",
        "at_edge",
        "interval_reaches_edge",
        "interior",
        "spearman_below",
        "spearman_above",
        "ci_bins",
        "bootstrap_share",
    ] {
        assert!(
            v["optimum_median"].get(key).is_some(),
            "optimum_median.{key}"
        );
    }
    assert_eq!(v["bins"].as_array().unwrap().len(), 20);
}
