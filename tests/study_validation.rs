//! Study validation: every invalid study is rejected before anything runs, with a message that
//! names the field, the value and what is allowed (issue 4, "Validation before any simulation").

mod common;

use flexsa::study::{ModelSpec, Study};

fn arm_study(factors: &str, extra: &str) -> String {
    format!(
        r#"{{ "name": "t", "model": {{ "type": "flexible_arm" }}, "factors": [{factors}],
             "outputs": ["ve"], "sampling": {{ "base_samples": 8, "seed": 1 }} {extra} }}"#
    )
}

const L1: &str = r#"{ "name": "L1", "min": 20, "max": 140, "unit": "cm" }"#;

fn err(text: &str) -> String {
    Study::parse(text)
        .expect_err("the study must be rejected")
        .to_string()
}

/// Every study file shipped in studies/ loads, under its own file name (the list is the
/// directory, so a study added later is checked too).
#[test]
fn shipped_studies_are_valid() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let name = path.file_stem().unwrap().to_str().unwrap().to_string();
            let study = Study::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(study.name, name);
            names.push(name);
        }
    }
    names.sort();
    assert_eq!(
        names,
        [
            "elastic-joints",
            "fixed-reach",
            "harmonic-drive",
            "ishigami",
            "korayem2013",
            "korayem2013-pce",
            "korayem2013-pd",
            "korayem2013-torque",
            "korayem2013-vertical",
            "quick",
            "vertical-contact"
        ]
    );
}

#[test]
fn korayem2013_is_the_papers_study() {
    let path = format!("{}/studies/korayem2013.json", env!("CARGO_MANIFEST_DIR"));
    let study = Study::load(std::path::Path::new(&path)).unwrap();
    // Table 1 of the paper: lengths 20-140 cm, thicknesses 0.1-0.4 cm, widths 4-7 cm, in SI here.
    assert_eq!(study.factor_names(), ["L1", "T1", "W1", "L2", "T2", "W2"]);
    let ranges: Vec<(f64, f64)> = study
        .factors
        .iter()
        .map(|f| match f.distribution {
            flexsa::sampling::Distribution::Uniform { min, max } => (min, max),
            ref d => panic!("{}: expected uniform, got {d:?}", f.name),
        })
        .collect();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    for (i, (lo, hi)) in ranges.iter().enumerate() {
        let (elo, ehi) = [(0.2, 1.4), (0.001, 0.004), (0.04, 0.07)][i % 3];
        assert!(close(*lo, elo) && close(*hi, ehi), "factor {i}: {lo}..{hi}");
    }
    assert_eq!(study.sampling.base_samples, 1024);
    assert!(study.sampling.second_order);
    assert_eq!(study.evaluations(), 14_336);
    let ModelSpec::FlexibleArm { fixed } = &study.model else {
        panic!("flexible arm expected")
    };
    assert_eq!(fixed.get_value("density"), Some(2700.0));
    assert_eq!(fixed.get_value("youngs_modulus"), Some(70e9));
}

#[test]
fn unknown_keys_list_the_allowed_ones() {
    let e = err(&arm_study(L1, r#", "sampler": "sobol""#));
    assert!(e.contains("unknown key \"sampler\""), "{e}");
    assert!(e.contains("allowed keys: name, description, model"), "{e}");
    let e = err(&arm_study(
        r#"{ "name": "L1", "min": 20, "max": 140, "units": "cm" }"#,
        "",
    ));
    assert!(
        e.contains("factors[0]") && e.contains("\"units\"") && e.contains("unit"),
        "{e}"
    );
}

#[test]
fn bad_ranges_name_the_factor() {
    let e = err(&arm_study(
        r#"{ "name": "L1", "min": 140, "max": 20, "unit": "cm" }"#,
        "",
    ));
    assert!(e.contains("L1"), "{e}");
    // A zero thickness is outside what the model accepts: caught before any simulation.
    let e = err(&arm_study(
        r#"{ "name": "T1", "min": 0, "max": 0.4, "unit": "cm" }"#,
        "",
    ));
    assert!(e.contains("T1") && e.contains("rejects"), "{e}");
}

#[test]
fn bad_units_say_which_are_allowed() {
    let e = err(&arm_study(
        r#"{ "name": "L1", "min": 20, "max": 140, "unit": "inch" }"#,
        "",
    ));
    assert!(
        e.contains("factors[0] (L1).unit") && e.contains("m, cm, mm"),
        "{e}"
    );
    let e = err(&arm_study(
        r#"{ "name": "theta", "field": "theta_end1", "min": 10, "max": 90, "unit": "cm" }"#,
        "",
    ));
    assert!(e.contains("rad, deg"), "{e}");
}

/// A distribution whose support leaves its field's range is refused before any run (issue
/// 32), naming the factor, the distribution and what the field allows; one whose support the
/// field takes (a log-normal joint stiffness, any positive value) is accepted.
#[test]
fn distributions_reaching_outside_their_field_are_refused() {
    let e = err(&arm_study(
        r#"{ "name": "T2", "distribution": "normal", "mean": 0.2, "sd": 0.01, "unit": "cm" }"#,
        "",
    ));
    assert!(
        e.contains("factors[0] (T2)")
            && e.contains("normal distribution reaches every value")
            && e.contains("thickness from 1e-12 m to 1 m")
            && e.contains("truncated_normal"),
        "{e}"
    );
    let e = err(&arm_study(
        r#"{ "name": "E", "field": "youngs_modulus", "distribution": "lognormal", "mu": 24.97, "sigma": 0.1 }"#,
        "",
    ));
    assert!(
        e.contains("lognormal distribution reaches every positive value") && e.contains("1e18 Pa"),
        "{e}"
    );
    let jointed = arm_study(
        r#"{ "name": "k1", "field": "joint1_stiffness", "distribution": "lognormal", "mu": 5, "sigma": 0.5 }"#,
        "",
    )
    .replace(
        r#""type": "flexible_arm""#,
        r#""type": "flexible_arm", "fixed": { "joint1_stiffness": 100, "motor1_inertia": 0.01 }"#,
    );
    Study::parse(&jointed).expect("a log-normal stiffness stays in its range");
    let truncated = arm_study(
        r#"{ "name": "T2", "distribution": "truncated_normal", "mean": 0.2, "sd": 0.05, "min": 0.1, "max": 0.4, "unit": "cm" }"#,
        "",
    );
    Study::parse(&truncated).expect("a truncated normal inside the range");
}

#[test]
fn bad_distributions_are_named() {
    let e = err(&arm_study(
        r#"{ "name": "L1", "distribution": "weibull", "min": 0.2, "max": 1 }"#,
        "",
    ));
    assert!(
        e.contains("weibull") && e.contains("truncated_normal"),
        "{e}"
    );
    let e = err(&arm_study(
        r#"{ "name": "L1", "distribution": "normal", "mean": 0.8 }"#,
        "",
    ));
    assert!(e.contains("factors[0] (L1).sd: missing"), "{e}");
    let e = err(&arm_study(
        r#"{ "name": "L1", "distribution": "uniform", "min": 0.2, "max": 1, "sd": 3 }"#,
        "",
    ));
    assert!(
        e.contains("sd") && e.contains("not a parameter of a uniform"),
        "{e}"
    );
}

#[test]
fn bad_output_and_field_names_list_the_allowed_ones() {
    let text = arm_study(L1, "").replace(r#"["ve"]"#, r#"["vibration"]"#);
    let e = err(&text);
    assert!(
        e.contains("\"vibration\"") && e.contains("ve, md, residual"),
        "{e}"
    );
    let text = arm_study(L1, "").replace(r#"["ve"]"#, r#"[{"name": "ve", "scale": "ln"}]"#);
    assert!(err(&text).contains("linear, log10"));
    let e = err(&arm_study(
        r#"{ "name": "X", "field": "length", "min": 1, "max": 2 }"#,
        "",
    ));
    assert!(e.contains("\"length\"") && e.contains("L1"), "{e}");
}

#[test]
fn bad_sampling_and_model_settings_are_rejected() {
    let text = arm_study(L1, "").replace(r#""base_samples": 8"#, r#""base_samples": 1"#);
    assert!(err(&text).contains("sampling.base_samples"));
    let text = arm_study(L1, "").replace(r#""type": "flexible_arm""#, r#""type": "scara""#);
    assert!(err(&text).contains("flexible_arm, ishigami, g_function, linear"));
    let text = arm_study(L1, "").replace(
        r#""type": "flexible_arm""#,
        r#""type": "flexible_arm", "fixed": { "modes": 9 }"#,
    );
    assert!(err(&text).contains("modes"));
    let text = arm_study(L1, r#", "analysis": { "confidence": 1.5 }"#);
    assert!(err(&text).contains("analysis.confidence"));
}

#[test]
fn units_are_converted_to_si() {
    let text = arm_study(L1, "").replace(
        r#""type": "flexible_arm""#,
        r#""type": "flexible_arm", "fixed": { "T2": "2.5 mm", "youngs_modulus": "69 GPa", "theta_end1": "45 deg" }"#,
    );
    let study = Study::parse(&text).unwrap();
    let ModelSpec::FlexibleArm { fixed } = &study.model else {
        panic!()
    };
    assert_eq!(fixed.get_value("T2"), Some(0.0025));
    assert_eq!(fixed.get_value("youngs_modulus"), Some(69e9));
    assert!((fixed.get_value("theta_end1").unwrap() - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
}

/// `report.model_check` (issue 25): a subsample larger than the design, a threshold outside
/// (0, 1), a refined setting that is not finer than the study's, unknown keys, and the check on a
/// model other than the arm are refused, naming the field and what is allowed.
#[test]
fn model_check_settings_are_validated() {
    let check = |body: &str| arm_study(L1, &format!(r#", "report": {{ "model_check": {body} }}"#));
    // The design has 8 x (2 x 1 + 2) = 32 evaluations (second order by default).
    let e = err(&check(r#"{ "designs": 33 }"#));
    assert!(
        e.contains("report.model_check.designs") && e.contains("33"),
        "{e}"
    );
    for threshold in ["0", "1", "-0.1", "1.5"] {
        let e = err(&check(&format!(r#"{{ "threshold": {threshold} }}"#)));
        assert!(
            e.contains("report.model_check.threshold") && e.contains("(0, 1)"),
            "{threshold}: {e}"
        );
    }
    // The default study: 2 functions per link, rtol 1e-6.
    for body in [
        r#"{ "modes": 2, "rtol": 1e-6 }"#,
        r#"{ "modes": 4, "rtol": 1e-5 }"#,
        r#"{ "modes": 1, "rtol": 1e-8 }"#,
    ] {
        let e = err(&check(body));
        assert!(
            e.contains("report.model_check") && e.contains("not finer"),
            "{body}: {e}"
        );
    }
    let e = err(&check(r#"{ "modes": 7 }"#));
    assert!(e.contains("report.model_check.modes"), "{e}");
    let e = err(&check(r#"{ "rtol": 0 }"#));
    assert!(e.contains("report.model_check.rtol"), "{e}");
    let e = err(&check(r#"{ "design": 4 }"#));
    assert!(e.contains("design"), "{e}");
    let not_an_arm = common::studies::with(
        common::studies::ishigami(8),
        &[(
            "/report",
            Some(serde_json::json!({ "model_check": { "designs": 4 } })),
        )],
    );
    let e = err(&not_an_arm.to_string());
    assert!(
        e.contains("report.model_check") && e.contains("flexible_arm"),
        "{e}"
    );
    // Valid: the defaults, a finer rtol alone, more modes alone, 0 designs (off).
    for body in [
        "{}",
        r#"{ "rtol": 1e-7 }"#,
        r#"{ "modes": 3, "rtol": 1e-6 }"#,
        r#"{ "designs": 0 }"#,
    ] {
        Study::parse(&check(body)).unwrap_or_else(|e| panic!("{body}: {e}"));
    }
}

/// Truth: the study file as written. A factor on a field that the file's model.fixed also
/// sets (directly, or as one angle of the theta_end pair) is refused naming the factor, the
/// field and the fixed key; the same factor without the fixed setting is valid, and a report's
/// resolved definition (every field listed, factors included) still parses.
#[test]
fn a_factor_that_model_fixed_also_sets_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let load = |text: String| {
        let path = dir.path().join("s.json");
        std::fs::write(&path, text).unwrap();
        Study::load(&path)
    };
    let l1 = r#"{ "name": "L1", "min": 20, "max": 140, "unit": "cm" }"#;
    let with = |fixed: &str, factor: &str| {
        format!(
            r#"{{ "name": "c", "model": {{ "type": "flexible_arm", "fixed": {{ {fixed} }} }},
                "factors": [{factor}], "outputs": ["ve"], "sampling": {{ "base_samples": 8 }} }}"#
        )
    };
    let e = load(with(r#""L1": "50 cm""#, l1))
        .expect_err("a collision")
        .to_string();
    assert!(
        e.contains("factors[0] (\"L1\") varies `L1`") && e.contains("model.fixed.L1"),
        "{e}"
    );
    let angle = r#"{ "name": "a", "field": "theta_end2", "min": 0, "max": 1 }"#;
    let e = load(with(r#""theta_end": "90,90""#, angle))
        .expect_err("a collision")
        .to_string();
    assert!(
        e.contains("`theta_end2`") && e.contains("model.fixed.theta_end"),
        "{e}"
    );
    let study = load(with(r#""density": "2700 kg/m^3""#, l1)).expect("no collision");
    Study::parse(&study.definition().to_string()).expect("the resolved definition parses");
}

/// Truth: the study as written. A factor on a joint's stiffness makes that joint elastic
/// without a fixed stiffness (the fixed set may then give its damping), and the study's fixed
/// set holds the factor's median, the value the resolved definition lists: 26.5 N m/rad for
/// elastic-joints' uniform 3-50 N m/rad on joint 1, 3.4 for 0.4-6.4 on joint 2.
#[test]
fn a_factor_on_a_stiffness_makes_the_joint_elastic() {
    let path = format!("{}/studies/elastic-joints.json", env!("CARGO_MANIFEST_DIR"));
    let study = Study::load(std::path::Path::new(&path)).unwrap();
    let ModelSpec::FlexibleArm { fixed } = &study.model else {
        panic!("flexible arm expected")
    };
    let stiffness = fixed.joints.stiffness.map(Option::unwrap);
    assert!((stiffness[0] - 26.5).abs() < 1e-12, "{stiffness:?}");
    assert!((stiffness[1] - 3.4).abs() < 1e-12, "{stiffness:?}");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        !text.contains("\"joint1_stiffness\": "),
        "the study fixes no stiffness"
    );
}

/// Truth: the study as written. `gravity` fixed puts the arm in a vertical plane and adds the
/// gravity outputs after the rigid-joint ones; a factor on it does the same with the fixed set at
/// its median (5.0 m/s^2 for uniform 0.2-9.8); a factor centred on 0 is refused naming the
/// field, and a gravity that is not a number, or outside -1000..1000 m/s^2, is refused before
/// anything runs. A horizontal study's definition does not list `gravity` (its fingerprint and
/// report are what they were).
#[test]
fn gravity_puts_the_arm_in_a_vertical_plane() {
    let outputs = |study: &Study| study.model.output_names().to_vec();
    let horizontal = Study::parse(&arm_study(L1, "")).unwrap();
    assert!(!outputs(&horizontal).contains(&"static_sag"));
    assert!(!horizontal.definition().to_string().contains("gravity"));
    let fixed = Study::parse(&arm_study(L1, "").replace(
        r#""type": "flexible_arm""#,
        r#""type": "flexible_arm", "fixed": { "gravity": "9.81 m/s^2" }"#,
    ))
    .unwrap();
    let names = outputs(&fixed);
    assert_eq!(&names[names.len() - 2..], ["static_sag", "ve_dynamic"]);
    assert!(fixed.definition().to_string().contains(r#""gravity":9.81"#));
    let g = r#"{ "name": "gravity", "min": 0.2, "max": 9.8 }"#;
    let varied = Study::parse(&arm_study(&format!("{L1}, {g}"), "")).unwrap();
    let ModelSpec::FlexibleArm { fixed: params } = &varied.model else {
        panic!("flexible arm expected")
    };
    assert!((params.gravity - 5.0).abs() < 1e-12, "{}", params.gravity);
    assert!(outputs(&varied).contains(&"ve_dynamic"));
    let centred = r#"{ "name": "gravity", "min": -1, "max": 1 }"#;
    let e = err(&arm_study(&format!("{L1}, {centred}"), ""));
    assert!(e.contains("`gravity`") && e.contains("median"), "{e}");
    for bad in [r#""inf""#, r#""2000 m/s^2""#, r#""heavy""#] {
        let e = err(&arm_study(L1, "").replace(
            r#""type": "flexible_arm""#,
            &format!(r#""type": "flexible_arm", "fixed": {{ "gravity": {bad} }}"#),
        ));
        assert!(e.contains("gravity"), "{bad}: {e}");
    }
}
