//! The Sobol sequence, its scrambling, and the Saltelli design built from it.

use flexsa::sampling::{
    saltelli, Block, Distribution, Factor, FactorSpace, SaltelliOptions, SamplerKind, SobolPoints,
};

fn points(dims: usize, n: usize, seed: Option<u64>) -> Vec<Vec<u32>> {
    let mut s = SobolPoints::new(dims, seed).unwrap();
    (0..n).map(|_| s.next_point().unwrap()).collect()
}

/// Every elementary box 2^-a x 2^-(m-a) of the unit square holds exactly one of `pts` (2^m points
/// of the coordinates `i`, `j`): the (0, m, 2)-net property.
fn is_net(pts: &[Vec<u32>], m: u32, i: usize, j: usize) -> bool {
    (0..=m).all(|a| {
        let mut seen = vec![false; 1 << m];
        pts.iter().all(|p| {
            // First a digits of coordinate i, then first m - a digits of coordinate j.
            let cell = (((p[i] as u64) >> (32 - a)) << (m - a)) | ((p[j] as u64) >> (32 - (m - a)));
            !std::mem::replace(&mut seen[cell as usize], true)
        })
    })
}

/// Truth (Sobol' 1967; Joe & Kuo 2008): the first 2^m points of a Sobol sequence stratify each
/// coordinate perfectly, and the first two coordinates form a (0, m, 2)-net. A linear matrix
/// scramble with a nonsingular lower-triangular matrix plus a digital shift preserves both
/// (Matousek 1998; Owen 2003), so a wrong scramble (e.g. acting on finer digits first) fails here.
#[test]
fn scrambling_preserves_net_structure() {
    let m = 10;
    let n = 1usize << m;
    for seed in [None, Some(1), Some(2), Some(12345)] {
        let pts = points(6, n, seed);
        for d in 0..6 {
            let mut seen = vec![false; n];
            for p in &pts {
                let cell = (p[d] >> (32 - m)) as usize;
                assert!(
                    !std::mem::replace(&mut seen[cell], true),
                    "seed {seed:?} coordinate {d}: two points in one cell"
                );
            }
        }
        assert!(
            is_net(&pts, m, 0, 1),
            "seed {seed:?}: coordinates 1 and 2 are not a (0, m, 2)-net"
        );
    }
}

#[test]
fn scrambling_is_seeded_and_random() {
    let plain = points(4, 64, None);
    let a = points(4, 64, Some(7));
    assert_eq!(a, points(4, 64, Some(7)));
    assert_ne!(a, points(4, 64, Some(8)));
    assert_ne!(a, plain);
    // The unscrambled sequence starts at the origin, then (1/2, ..., 1/2).
    assert!(plain[0].iter().all(|&x| x == 0) && plain[1].iter().all(|&x| x == 1 << 31));
    // Shifted: the scrambled first point is not the origin.
    assert!(a[0].iter().any(|&x| x != 0));
}

fn space(d: usize) -> FactorSpace {
    FactorSpace::new(
        (0..d)
            .map(|i| Factor::uniform(&format!("x{i}"), i as f64, i as f64 + 1.0))
            .collect(),
    )
    .unwrap()
}

/// Truth: the definition of Saltelli's design. AB_i is A with column i from B, BA_i is B with
/// column i from A, rows of one base sample are contiguous in SALib's order.
#[test]
fn design_has_saltelli_structure() {
    let d = 3;
    for (sampler, scramble, second_order) in [
        (SamplerKind::Sobol, false, true),
        (SamplerKind::Sobol, true, false),
        (SamplerKind::MonteCarlo, false, true),
    ] {
        let opts = SaltelliOptions {
            base_samples: 32,
            second_order,
            sampler,
            scramble,
            skip_first: !scramble,
            seed: 3,
        };
        let design = saltelli(&space(d), &opts).unwrap();
        let l = design.layout();
        assert_eq!(
            l.evaluations(),
            32 * if second_order { 2 * d + 2 } else { d + 2 }
        );
        assert_eq!(design.points().len(), l.evaluations() * d);
        for n in 0..32 {
            let row = |b: Block| design.point(n * l.rows_per_base() + l.offset(b));
            let (a, b) = (row(Block::A), row(Block::B));
            for i in 0..d {
                for j in 0..d {
                    assert_eq!(row(Block::AB(i))[j], if i == j { b[j] } else { a[j] });
                    if second_order {
                        assert_eq!(row(Block::BA(i))[j], if i == j { a[j] } else { b[j] });
                    }
                }
                // Values lie in the factor's range.
                assert!((i as f64..i as f64 + 1.0).contains(&a[i]));
            }
            // Only the unscrambled second point, (1/2, ..., 1/2), has A = B.
            if n > 0 || scramble || sampler == SamplerKind::MonteCarlo {
                assert_ne!(a, b);
            }
        }
        assert!(design.warnings().is_empty(), "{:?}", design.warnings());
    }
}

#[test]
fn design_options_are_checked_and_warned() {
    let base = SaltelliOptions {
        base_samples: 64,
        second_order: false,
        ..Default::default()
    };
    // skip_first: the unscrambled sequence's first point maps to the lower bounds, the second to the middle.
    let kept = saltelli(
        &space(2),
        &SaltelliOptions {
            skip_first: false,
            ..base.clone()
        },
    )
    .unwrap();
    assert_eq!(kept.point(0), [0.0, 1.0]);
    let skipped = saltelli(&space(2), &base).unwrap();
    assert_eq!(skipped.point(0), [0.5, 1.5]);

    let w = saltelli(
        &space(2),
        &SaltelliOptions {
            base_samples: 1000,
            ..base.clone()
        },
    )
    .unwrap();
    assert!(
        w.warnings()
            .iter()
            .any(|w| w.contains("not a power of two") && w.contains("1024")),
        "{:?}",
        w.warnings()
    );

    let e = saltelli(
        &space(2),
        &SaltelliOptions {
            base_samples: 1,
            ..base.clone()
        },
    )
    .err()
    .unwrap();
    assert!(
        e.to_string().contains("base_samples") && e.to_string().contains("at least 2"),
        "{e}"
    );

    let w = saltelli(
        &space(2),
        &SaltelliOptions {
            scramble: true,
            ..base.clone()
        },
    )
    .unwrap();
    assert!(
        w.warnings()
            .iter()
            .any(|w| w.contains("set skip_first = false")),
        "{:?}",
        w.warnings()
    );

    let mc = SaltelliOptions {
        sampler: SamplerKind::MonteCarlo,
        scramble: true,
        ..base.clone()
    };
    let w = saltelli(&space(2), &mc).unwrap();
    assert!(
        w.warnings()
            .iter()
            .any(|w| w.contains("Sobol sampler only")),
        "{:?}",
        w.warnings()
    );
    assert_eq!(
        w.points(),
        saltelli(&space(2), &mc).unwrap().points(),
        "Monte Carlo is seeded"
    );

    // An unbounded factor at the all-zero point: a finite value and a warning saying what to do.
    let normal = FactorSpace::new(vec![Factor {
        name: "load".into(),
        distribution: Distribution::Normal { mean: 0.0, sd: 1.0 },
    }])
    .unwrap();
    let d = saltelli(
        &normal,
        &SaltelliOptions {
            skip_first: false,
            ..base
        },
    )
    .unwrap();
    assert!(d.points().iter().all(|v| v.is_finite()));
    assert!(d.point(0)[0] < -6.0);
    assert!(
        d.warnings()
            .iter()
            .any(|w| w.contains("`load`") && w.contains("skip_first = true")),
        "{:?}",
        d.warnings()
    );
}
