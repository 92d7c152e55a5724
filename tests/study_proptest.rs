//! Property tests of the parser and the validation (issue 32): arbitrary study JSON, valid
//! studies with one value replaced by an arbitrary one, and arbitrary `--set NAME=VALUE` pairs
//! never panic; every refusal is a message naming where it is; an accepted `--set` value is
//! one the field's own range allows. 12,000 cases in all (4,000 per property), in CI.

use flexsa::model::ArmParams;
use flexsa::study::Study;
use proptest::prelude::*;
use serde_json::{Map, Value};

/// Keys a study file uses, so that arbitrary objects reach deep into the parser.
const STUDY_KEYS: &[&str] = &[
    "name",
    "model",
    "type",
    "fixed",
    "factors",
    "field",
    "distribution",
    "min",
    "max",
    "mean",
    "sd",
    "mu",
    "sigma",
    "mode",
    "unit",
    "outputs",
    "scale",
    "sampling",
    "base_samples",
    "second_order",
    "sampler",
    "scramble",
    "skip_first",
    "seed",
    "target_half_width",
    "max_base_samples",
    "max_wall_s",
    "analysis",
    "bootstrap",
    "confidence",
    "report",
    "ratio",
    "ratio_bins",
    "tradeoffs",
    "model_check",
    "designs",
    "threshold",
    "modes",
    "rtol",
];

/// The study keys and every field of the arm (from its own list), as object keys.
fn keys() -> Vec<&'static str> {
    STUDY_KEYS
        .iter()
        .copied()
        .chain(ArmParams::field_names())
        .collect()
}

/// Words a study file uses as values.
const WORDS: &[&str] = &[
    "flexible_arm",
    "ishigami",
    "g_function",
    "linear",
    "uniform",
    "normal",
    "lognormal",
    "triangular",
    "truncated_normal",
    "log_uniform",
    "cm",
    "mm",
    "m",
    "deg",
    "rad",
    "GPa",
    "kg",
    "ms",
    "s",
    "log10",
    "linear",
    "ve",
    "md",
    "y",
    "sobol",
    "monte_carlo",
    "prescribed",
    "torque",
    "pd",
    "geometrically_exact",
    "assumed_modes",
    "velocity_verlet",
    "dopri5",
    "90,90",
    "80 cm",
    "2.5 mm",
    "",
    "-1",
    "1e400",
    "NaN",
    "inf",
    "0x10",
    "é",
    "\u{0}",
];

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        any::<f64>()
            .prop_filter("JSON numbers are finite", |v| v.is_finite())
            .prop_map(Value::from),
        (-1e3..1e3f64).prop_map(Value::from),
        prop::sample::select(vec![0.0, -0.0, 1e-300, 1e300, 0.5, 1.0, 2.0, 1024.0, 1e9])
            .prop_map(Value::from),
    ]
}

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        number(),
        prop::sample::select(WORDS).prop_map(Value::from),
        ".{0,12}".prop_map(Value::from),
    ]
}

fn value() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((prop::sample::select(keys()), inner), 0..6).prop_map(|kv| {
                Value::Object(kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
            }),
        ]
    })
}

/// A study object: the top-level keys a study has, each with an arbitrary value.
fn study_like() -> impl Strategy<Value = Value> {
    prop::collection::vec(
        (
            prop::sample::select(
                &[
                    "name",
                    "model",
                    "factors",
                    "outputs",
                    "sampling",
                    "analysis",
                    "report",
                    "description",
                ][..],
            ),
            value(),
        ),
        0..8,
    )
    .prop_map(|kv| {
        let mut m = Map::new();
        for (k, v) in kv {
            m.insert(k.to_string(), v);
        }
        Value::Object(m)
    })
}

/// The shipped studies, the bases of the mutations.
fn shipped() -> Vec<Value> {
    [
        "korayem2013",
        "quick",
        "ishigami",
        "korayem2013-torque",
        "korayem2013-pd",
        "elastic-joints",
    ]
    .iter()
    .map(|name| {
        let path = format!("{}/studies/{name}.json", env!("CARGO_MANIFEST_DIR"));
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    })
    .collect()
}

/// Every JSON pointer of `v` (objects' keys and arrays' indices), `""` for the whole.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                pointers(x, format!("{at}/{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                pointers(x, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

/// A refusal is a message, not an empty string.
fn check(text: &str) -> Result<(), TestCaseError> {
    if let Err(e) = Study::parse(text) {
        prop_assert!(
            !e.to_string().trim().is_empty(),
            "an empty message for {text}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Arbitrary JSON shaped like a study: parsed or refused, never a panic.
    #[test]
    fn arbitrary_study_json_never_panics(study in study_like()) {
        check(&study.to_string())?;
    }

    /// A shipped study with one value (anywhere in it) replaced by an arbitrary one, or one
    /// key added to an object: parsed or refused with a message, never a panic.
    #[test]
    fn a_shipped_study_with_one_value_replaced_never_panics(
        base in 0..6usize,
        pick in any::<prop::sample::Index>(),
        key in prop::sample::select(keys()),
        replacement in value(),
        add in any::<bool>(),
    ) {
        let mut study = shipped().swap_remove(base);
        let mut all = Vec::new();
        pointers(&study, String::new(), &mut all);
        let at = pick.get(&all).clone();
        let target = study.pointer_mut(&at).unwrap();
        match target {
            Value::Object(m) if add => {
                m.insert(key.to_string(), replacement);
            }
            _ => *target = replacement,
        }
        check(&study.to_string())?;
    }

    /// `--set NAME=VALUE` with any name and value: set and validated, or refused naming the
    /// field; a numeric value accepted for a field with a range lies in that range.
    #[test]
    fn arbitrary_set_values_never_panic(
        name in prop_oneof![
            prop::sample::select(ArmParams::field_names()).prop_map(String::from),
            "[a-z_0-9]{0,12}",
        ],
        value in prop_oneof![
            any::<f64>().prop_map(|v| v.to_string()),
            (-1e4..1e4f64, prop::sample::select(&["", "cm", "mm", "m", "deg", "GPa", "kg", "ms", " s", "N m/rad", "furlong"][..]))
                .prop_map(|(v, u)| format!("{v}{u}")),
            prop::sample::select(WORDS).prop_map(String::from),
            ".{0,16}",
        ],
    ) {
        let mut params = ArmParams::default();
        match params.set(&name, &value).and_then(|_| params.validate()) {
            // The message names the parameter it refuses (the one set, or the one a relation
            // between fields puts the limit on).
            Err(e) => prop_assert!(e.to_string().contains("parameter `"), "{name}={value}: {e}"),
            Ok(()) => {
                if let (Some((lo, hi)), Ok(v)) = (ArmParams::range(&name), value.trim().parse::<f64>()) {
                    prop_assert!(v >= lo && v <= hi, "{name}={value} accepted outside [{lo}, {hi}]");
                }
            }
        }
    }
}

/// The generators reach the parser's valid side too (not only refusals): the shipped studies
/// themselves parse, so a mutation that changes nothing meaningful is accepted.
#[test]
fn the_bases_of_the_mutations_are_valid() {
    for study in shipped() {
        Study::parse(&study.to_string()).unwrap();
    }
}
