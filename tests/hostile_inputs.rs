//! Malformed and hostile input, as a tester would try it (issues 9 and 32): every case is a
//! study file, a CSV or a command line that must be refused before any work, with the exit
//! code (2 for input, 1 for a run-time condition such as a lock) and a message that names the
//! field or option, within a time limit and without touching a file.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::cli::bin;
use common::studies::{arm, ishigami, n, s, u, with};
use serde_json::{json, Value};

fn scratch(name: &str) -> common::Scratch {
    common::scratch("hostile", name)
}

/// One malformed input: what to write, what to run, the exit code and a needle of the message.
struct Case {
    label: String,
    /// Files to create in the case's directory: (name, contents).
    files: Vec<(&'static str, String)>,
    args: Vec<String>,
    code: i32,
    needle: String,
}

fn study_case(label: &str, study: Value, code: i32, needle: &str) -> Case {
    Case {
        label: label.to_string(),
        files: vec![("s.json", study.to_string())],
        args: vec!["validate".into(), "s.json".into()],
        code,
        needle: needle.to_string(),
    }
}

fn text_case(label: &str, text: &str, needle: &str) -> Case {
    Case {
        label: label.to_string(),
        files: vec![("s.json", text.to_string())],
        args: vec!["validate".into(), "s.json".into()],
        code: 2,
        needle: needle.to_string(),
    }
}

fn cli_case(label: &str, args: &[&str], code: i32, needle: &str) -> Case {
    Case {
        label: label.to_string(),
        files: vec![
            ("s.json", ishigami(8).to_string()),
            ("arm.json", arm(4).to_string()),
        ],
        args: args.iter().map(|s| s.to_string()).collect(),
        code,
        needle: needle.to_string(),
    }
}

fn csv_case(label: &str, csv: &str, needle: &str) -> Case {
    Case {
        label: label.to_string(),
        files: vec![
            ("s.json", ishigami(4).to_string()),
            ("y.csv", csv.to_string()),
        ],
        args: ["analyze", "s.json", "--outputs", "y.csv", "-o", "r.json"]
            .map(String::from)
            .to_vec(),
        code: 2,
        needle: needle.to_string(),
    }
}

fn cases() -> Vec<Case> {
    let i = || ishigami(8);
    let a = || arm(4);
    let y_rows = |k: usize| format!("y\n{}", "1.0\n".repeat(k));
    vec![
        // --- the study file: syntax and top level
        text_case("not JSON", "{ this is not json", "not valid JSON"),
        text_case("a JSON array", "[1, 2, 3]", "expected a JSON object"),
        text_case("empty file", "", "not valid JSON"),
        study_case(
            "unknown top-level key",
            with(i(), &[("/nmae", s("x"))]),
            2,
            "unknown key \"nmae\"",
        ),
        study_case("no name", with(i(), &[("/name", None)]), 2, "name: missing"),
        study_case(
            "empty name",
            with(i(), &[("/name", s("  "))]),
            2,
            "name: must not be empty",
        ),
        study_case(
            "name not a string",
            with(i(), &[("/name", n(5.0))]),
            2,
            "name",
        ),
        // --- model
        study_case(
            "no model",
            with(i(), &[("/model", None)]),
            2,
            "model: missing",
        ),
        study_case(
            "unknown model type",
            with(i(), &[("/model/type", s("banana"))]),
            2,
            "model.type",
        ),
        study_case(
            "model without type",
            with(i(), &[("/model/type", None)]),
            2,
            "model.type",
        ),
        study_case(
            "unknown model key",
            with(i(), &[("/model/colour", s("red"))]),
            2,
            "unknown key \"colour\"",
        ),
        study_case(
            "ishigami a not a number",
            with(i(), &[("/model/fixed/a", s("seven"))]),
            2,
            "model.fixed.a",
        ),
        study_case(
            "g_function without a",
            with(i(), &[("/model", Some(json!({"type": "g_function"})))]),
            2,
            "model.fixed.a",
        ),
        study_case(
            "g_function negative a",
            with(
                i(),
                &[(
                    "/model",
                    Some(json!({"type": "g_function", "fixed": {"a": [-1, 0, 0]}})),
                )],
            ),
            2,
            "model.fixed.a[0]",
        ),
        study_case(
            "linear empty coefficients",
            with(
                i(),
                &[(
                    "/model",
                    Some(json!({"type": "linear", "fixed": {"coefficients": []}})),
                )],
            ),
            2,
            "coefficients",
        ),
        study_case(
            "arm unknown fixed field",
            with(a(), &[("/model/fixed/colour", s("blue"))]),
            2,
            "colour",
        ),
        study_case(
            "arm negative modulus",
            with(a(), &[("/model/fixed/youngs_modulus", s("-70 GPa"))]),
            2,
            "youngs_modulus",
        ),
        study_case(
            "arm unknown unit",
            with(a(), &[("/model/fixed/youngs_modulus", s("70 furlongs"))]),
            2,
            "youngs_modulus",
        ),
        study_case(
            "arm too many modes",
            with(a(), &[("/model/fixed/modes", n(9.0))]),
            2,
            "modes",
        ),
        study_case(
            "arm tolerance the integrator cannot meet",
            with(
                a(),
                &[
                    ("/model/fixed/integrator", s("generalized_alpha")),
                    ("/model/fixed/rtol", n(1e-12)),
                ],
            ),
            2,
            "rtol",
        ),
        study_case(
            "model check finer than the integrator meets",
            with(
                a(),
                &[
                    ("/model/fixed/integrator", s("velocity_verlet")),
                    ("/model/fixed/rtol", n(1e-6)),
                    ("/report/model_check", Some(json!({"rtol": 1e-11}))),
                ],
            ),
            2,
            "report.model_check.rtol",
        ),
        study_case(
            "arm one end angle",
            with(a(), &[("/model/fixed/theta_end", s("90"))]),
            2,
            "theta_end",
        ),
        study_case(
            "arm unknown profile",
            with(a(), &[("/model/fixed/profile", s("square"))]),
            2,
            "profile",
        ),
        study_case(
            "arm unknown drive",
            with(a(), &[("/model/fixed/drive", s("magic"))]),
            2,
            "drive",
        ),
        study_case(
            "arm unknown formulation",
            with(a(), &[("/model/fixed/formulation", s("lumped"))]),
            2,
            "formulation",
        ),
        study_case(
            "arm fixed value a boolean",
            with(a(), &[("/model/fixed/zeta", Some(json!(true)))]),
            2,
            "model.fixed.zeta",
        ),
        // --- factors
        study_case(
            "no factors",
            with(i(), &[("/factors", None)]),
            2,
            "factors: missing",
        ),
        study_case(
            "empty factors",
            with(i(), &[("/factors", Some(json!([])))]),
            2,
            "factors: at least one",
        ),
        study_case(
            "factors not a list",
            with(i(), &[("/factors", s("x1"))]),
            2,
            "factors",
        ),
        study_case(
            "factor without name",
            with(i(), &[("/factors/0/name", None)]),
            2,
            "factors[0].name",
        ),
        study_case(
            "factor on an unknown field",
            with(a(), &[("/factors/0/name", s("L9"))]),
            2,
            "L9",
        ),
        study_case(
            "two factors on one field",
            with(a(), &[("/factors/1/field", s("L1"))]),
            2,
            "already varied",
        ),
        study_case(
            "unknown distribution",
            with(i(), &[("/factors/0/distribution", s("cauchy"))]),
            2,
            "factors[0] (x1).distribution",
        ),
        study_case(
            "uniform without max",
            with(i(), &[("/factors/0/max", None)]),
            2,
            "factors[0] (x1).max",
        ),
        study_case(
            "uniform with sd",
            with(i(), &[("/factors/0/sd", n(1.0))]),
            2,
            "factors[0] (x1).sd",
        ),
        study_case(
            "min above max",
            with(i(), &[("/factors/0/min", n(4.0))]),
            2,
            "x1",
        ),
        study_case(
            "min not a number",
            with(i(), &[("/factors/0/min", s("abc"))]),
            2,
            "factors[0].min",
        ),
        study_case(
            "normal with negative sd",
            with(
                i(),
                &[(
                    "/factors/0",
                    Some(json!({"name": "x1", "distribution": "normal", "mean": 0, "sd": -1})),
                )],
            ),
            2,
            "sd",
        ),
        study_case(
            "lognormal sigma 0",
            with(
                i(),
                &[(
                    "/factors/0",
                    Some(json!({"name": "x1", "distribution": "lognormal", "mu": 0, "sigma": 0})),
                )],
            ),
            2,
            "sigma",
        ),
        study_case(
            "log_uniform min 0",
            with(
                i(),
                &[(
                    "/factors/0",
                    Some(json!({"name": "x1", "distribution": "log_uniform", "min": 0, "max": 1})),
                )],
            ),
            2,
            "min = 0 must be greater than 0",
        ),
        study_case(
            "triangular mode outside",
            with(
                i(),
                &[(
                    "/factors/0",
                    Some(
                        json!({"name": "x1", "distribution": "triangular", "min": 0, "mode": 5, "max": 1}),
                    ),
                )],
            ),
            2,
            "mode",
        ),
        study_case(
            "truncated normal in the far tail",
            with(
                i(),
                &[(
                    "/factors/0",
                    Some(
                        json!({"name": "x1", "distribution": "truncated_normal", "mean": 0, "sd": 1, "min": 100, "max": 101}),
                    ),
                )],
            ),
            2,
            "x1",
        ),
        study_case(
            "a length in kg",
            with(a(), &[("/factors/0/unit", s("kg"))]),
            2,
            "factors[0] (L1).unit",
        ),
        study_case(
            "zero thickness in range",
            with(a(), &[("/factors/1/min", n(0.0))]),
            2,
            "T1",
        ),
        study_case(
            "ishigami with two factors",
            with(i(), &[("/factors/2", None)]),
            2,
            "exactly one factor",
        ),
        // --- outputs
        study_case(
            "no outputs",
            with(i(), &[("/outputs", None)]),
            2,
            "outputs: missing",
        ),
        study_case(
            "empty outputs",
            with(i(), &[("/outputs", Some(json!([])))]),
            2,
            "outputs: at least one",
        ),
        study_case(
            "unknown output",
            with(a(), &[("/outputs/1", s("vee"))]),
            2,
            "outputs[1]",
        ),
        study_case(
            "output twice",
            with(a(), &[("/outputs/1", s("ve"))]),
            2,
            "listed twice",
        ),
        study_case(
            "unknown scale",
            with(a(), &[("/outputs/0/scale", s("ln"))]),
            2,
            "outputs[0].scale",
        ),
        // --- sampling
        study_case(
            "no sampling",
            with(i(), &[("/sampling", None)]),
            2,
            "sampling: missing",
        ),
        study_case(
            "base_samples 1",
            with(i(), &[("/sampling/base_samples", n(1.0))]),
            2,
            "sampling.base_samples",
        ),
        study_case(
            "base_samples 2^25",
            with(i(), &[("/sampling/base_samples", Some(json!(1u64 << 25)))]),
            2,
            "sampling.base_samples",
        ),
        study_case(
            "base_samples negative",
            with(i(), &[("/sampling/base_samples", n(-5.0))]),
            2,
            "sampling.base_samples",
        ),
        study_case(
            "base_samples fractional",
            with(i(), &[("/sampling/base_samples", n(2.5))]),
            2,
            "sampling.base_samples",
        ),
        study_case(
            "unknown sampler",
            with(i(), &[("/sampling/sampler", s("latin"))]),
            2,
            "sampling.sampler",
        ),
        study_case(
            "scrambled Monte Carlo",
            with(
                i(),
                &[
                    ("/sampling/sampler", s("monte_carlo")),
                    ("/sampling/scramble", Some(json!(true))),
                ],
            ),
            2,
            "sampling.scramble",
        ),
        study_case(
            "negative seed",
            with(i(), &[("/sampling/seed", n(-1.0))]),
            2,
            "sampling.seed",
        ),
        study_case(
            "second_order as text",
            with(i(), &[("/sampling/second_order", s("yes"))]),
            2,
            "sampling.second_order",
        ),
        // --- sequential sampling and estimators (issue 12)
        study_case(
            "target half-width 0",
            with(
                i(),
                &[
                    ("/sampling/target_half_width", n(0.0)),
                    ("/sampling/max_base_samples", u(1024)),
                ],
            ),
            2,
            "sampling.target_half_width: 0 is not allowed: use a half-width in (0, 0.5]",
        ),
        study_case(
            "target half-width 0.6",
            with(
                i(),
                &[
                    ("/sampling/target_half_width", n(0.6)),
                    ("/sampling/max_base_samples", u(1024)),
                ],
            ),
            2,
            "sampling.target_half_width: 0.6 is not allowed",
        ),
        study_case(
            "target half-width without a cap",
            with(i(), &[("/sampling/target_half_width", n(0.02))]),
            2,
            "sampling.max_base_samples: missing",
        ),
        study_case(
            "cap below base_samples",
            with(
                i(),
                &[
                    ("/sampling/target_half_width", n(0.02)),
                    ("/sampling/max_base_samples", u(4)),
                ],
            ),
            2,
            "sampling.max_base_samples: 4 is not allowed: N doubles from base_samples = 8, so use base_samples times a power of two",
        ),
        study_case(
            "cap not reached by doubling",
            with(
                i(),
                &[
                    ("/sampling/target_half_width", n(0.02)),
                    ("/sampling/max_base_samples", u(24)),
                ],
            ),
            2,
            "sampling.max_base_samples: 24 is not allowed",
        ),
        study_case(
            "largest round beyond memory",
            with(
                a(),
                &[
                    ("/sampling/target_half_width", n(0.02)),
                    ("/sampling/max_base_samples", Some(json!(1u64 << 24))),
                ],
            ),
            2,
            "sampling.max_base_samples = 16777216: the run needs about",
        ),
        study_case(
            "cap without a target",
            with(i(), &[("/sampling/max_base_samples", u(1024))]),
            2,
            "sampling.max_base_samples: only used with sampling.target_half_width",
        ),
        study_case(
            "wall budget 0",
            with(
                i(),
                &[
                    ("/sampling/target_half_width", n(0.02)),
                    ("/sampling/max_base_samples", u(1024)),
                    ("/sampling/max_wall_s", n(0.0)),
                ],
            ),
            2,
            "sampling.max_wall_s",
        ),
        study_case(
            "unknown estimator",
            with(i(), &[("/analysis/estimator", s("owen"))]),
            2,
            "analysis.estimator: \"owen\" is not an estimator; allowed: salib, jansen, azzini",
        ),
        study_case(
            "whole-design estimator on a first-order design",
            with(
                i(),
                &[
                    ("/analysis/estimator", s("azzini")),
                    ("/sampling/second_order", Some(json!(false))),
                ],
            ),
            2,
            "analysis.estimator: \"azzini\" needs the BA_i rows",
        ),
        study_case(
            "dummy not a boolean",
            with(i(), &[("/analysis/dummy", s("yes"))]),
            2,
            "analysis.dummy",
        ),
        // --- analysis and report
        study_case(
            "confidence 1.5",
            with(i(), &[("/analysis/confidence", n(1.5))]),
            2,
            "analysis.confidence",
        ),
        study_case(
            "bootstrap 5",
            with(i(), &[("/analysis/bootstrap", n(5.0))]),
            2,
            "analysis.bootstrap",
        ),
        study_case(
            "unknown analysis key",
            with(i(), &[("/analysis/estimators", s("jansen"))]),
            2,
            "unknown key \"estimators\"",
        ),
        study_case(
            "unknown analysis method",
            with(i(), &[("/analysis/method", s("jansen"))]),
            2,
            "analysis.method: \"jansen\" is not a method; allowed: saltelli, pce",
        ),
        study_case(
            "ratio on an analytic model",
            with(i(), &[("/report", Some(json!({"ratio": true})))]),
            2,
            "report.ratio",
        ),
        study_case(
            "trade-offs on an analytic model",
            with(i(), &[("/report", Some(json!({"tradeoffs": true})))]),
            2,
            "report.tradeoffs",
        ),
        study_case(
            "ratio_bins 1",
            with(a(), &[("/report/ratio_bins", n(1.0))]),
            2,
            "report.ratio_bins",
        ),
        // --- settings that used to fail only after the whole batch
        study_case(
            "ratio_bins 1000 at N = 64",
            with(arm(64), &[("/report/ratio_bins", u(1000))]),
            2,
            "report.ratio_bins = 1000",
        ),
        study_case(
            "base_samples 2 on the arm",
            with(
                a(),
                &[
                    ("/sampling/base_samples", u(2)),
                    ("/report/ratio_bins", u(10)),
                ],
            ),
            2,
            "report.ratio_bins = 10",
        ),
        study_case(
            "bootstrap 50 with the ratio analysis",
            with(a(), &[("/analysis/bootstrap", u(50))]),
            2,
            "analysis.bootstrap = 50",
        ),
        study_case(
            "N = 2^24 does not fit in memory",
            with(a(), &[("/sampling/base_samples", Some(json!(1u64 << 24)))]),
            2,
            "sampling.base_samples = 16777216: the run needs about",
        ),
        // --- command lines
        cli_case(
            "missing study file",
            &["validate", "nothere.json"],
            2,
            "cannot read study file",
        ),
        cli_case(
            "study is a directory",
            &["validate", "."],
            2,
            "cannot read study file",
        ),
        cli_case(
            "threads 0",
            &["run", "s.json", "--threads", "0"],
            2,
            "--threads 0",
        ),
        cli_case(
            "threads 10000",
            &["run", "s.json", "--threads", "10000"],
            2,
            "--threads 10000: use 1 to",
        ),
        cli_case(
            "threads 10000 in validate",
            &["validate", "s.json", "--threads", "10000"],
            2,
            "--threads 10000",
        ),
        cli_case(
            "threads not a number",
            &["run", "s.json", "--threads", "many"],
            2,
            "--threads",
        ),
        cli_case(
            "report in a missing directory",
            &["run", "s.json", "-o", "/nonexistent_dir/r.json"],
            2,
            "-o /nonexistent_dir/r.json: the directory /nonexistent_dir does not exist",
        ),
        cli_case(
            "report is a directory",
            &["run", "s.json", "-o", "."],
            2,
            "-o .: is a directory",
        ),
        cli_case(
            "report where no file can be made",
            &["run", "s.json", "-o", "/proc/r.json"],
            2,
            "cannot create a file in /proc",
        ),
        cli_case(
            "validate checks the report path",
            &["validate", "s.json", "-o", "/nonexistent_dir/r.json"],
            2,
            "/nonexistent_dir does not exist",
        ),
        cli_case(
            "store in a missing directory",
            &["run", "s.json", "--store", "/nonexistent_dir/s.sqlite"],
            2,
            "--store /nonexistent_dir/s.sqlite",
        ),
        cli_case(
            "store is a study file",
            &["run", "s.json", "--store", "arm.json"],
            2,
            "arm.json is not a flexsa store",
        ),
        cli_case(
            "store equals report",
            &["run", "s.json", "--store", "r.json", "-o", "r.json"],
            2,
            "must be different files",
        ),
        cli_case(
            "store and no-store",
            &["run", "s.json", "--store", "x.sqlite", "--no-store"],
            2,
            "--no-store",
        ),
        cli_case(
            "fresh and no-store",
            &["run", "s.json", "--fresh", "--no-store"],
            2,
            "--no-store",
        ),
        cli_case("unknown subcommand", &["frobnicate"], 2, "frobnicate"),
        cli_case("unknown flag", &["run", "s.json", "--turbo"], 2, "--turbo"),
        cli_case(
            "simulate unknown field",
            &["simulate", "--set", "L9=1"],
            2,
            "L9",
        ),
        cli_case(
            "simulate negative thickness",
            &["simulate", "--set", "T1=-2mm"],
            2,
            "T1",
        ),
        cli_case(
            "simulate without value",
            &["simulate", "--set", "L1"],
            2,
            "NAME=VALUE",
        ),
        cli_case(
            "simulate seven modes",
            &["simulate", "--set", "modes=7"],
            2,
            "modes",
        ),
        cli_case(
            "simulate tolerance the integrator cannot meet",
            &[
                "simulate",
                "--set",
                "integrator=velocity_verlet",
                "--set",
                "rtol=1e-11",
            ],
            2,
            "at least 1e-10 with integrator=velocity_verlet",
        ),
        cli_case(
            "simulate bad unit",
            &["simulate", "--set", "W2=wide"],
            2,
            "W2",
        ),
        cli_case(
            "a diverging design is a failure, not a panic",
            &["simulate", "--set", "theta_end=720,720", "--set", "duration=0.01"],
            1,
            "cannot resolve the links' shape",
        ),
        cli_case("compare nothing", &["compare"], 2, "REPORTS"),
        cli_case(
            "compare a missing file",
            &["compare", "none.json"],
            2,
            "cannot read none.json",
        ),
        cli_case(
            "compare a study file",
            &["compare", "s.json"],
            2,
            "s.json is not a flexsa report",
        ),
        cli_case(
            "export a missing store",
            &["export", "none.sqlite"],
            2,
            "no store at none.sqlite",
        ),
        cli_case(
            "export a study file",
            &["export", "s.json"],
            2,
            "s.json is not a flexsa store",
        ),
        cli_case(
            "sample to a missing directory",
            &["sample", "s.json", "-o", "/nonexistent_dir/d.csv"],
            2,
            "-o /nonexistent_dir/d.csv",
        ),
        cli_case(
            "analyze to a missing directory",
            &[
                "analyze",
                "s.json",
                "--outputs",
                "s.json",
                "-o",
                "/nonexistent_dir/r.json",
            ],
            2,
            "/nonexistent_dir does not exist",
        ),
        cli_case(
            "analyze a missing outputs file",
            &["analyze", "s.json", "--outputs", "none.csv", "-o", "r.json"],
            2,
            "--outputs none.csv",
        ),
        // --- outputs CSVs for analyze (ishigami, N = 4: 32 rows)
        csv_case("empty CSV", "", "the file is empty"),
        csv_case(
            "too few rows",
            &y_rows(3),
            "3 data rows, but the design has 32",
        ),
        csv_case("too many rows", &y_rows(40), "more data rows than the 32"),
        csv_case(
            "a word among numbers",
            &format!("y\nabc\n{}", "1\n".repeat(31)),
            "column `y`",
        ),
        csv_case(
            "no column for the output",
            &format!("z\n{}", "1\n".repeat(32)),
            "no column \"y\"",
        ),
        csv_case(
            "empty header field",
            &format!("y,\n{}", "1,2\n".repeat(32)),
            "header field 2 is empty",
        ),
        csv_case(
            "a row with extra fields",
            &format!("y\n1,2\n{}", "1\n".repeat(31)),
            "2 fields, but the header names 1",
        ),
        Case {
            label: "negative values of a log10 output".into(),
            files: vec![
                (
                    "s.json",
                    with(i(), &[("/outputs/0", Some(json!({"name": "y", "scale": "log10"}))), ("/sampling/base_samples", u(4))]).to_string(),
                ),
                ("y.csv", format!("y\n-1\n-2\n{}", "1.0\n".repeat(30))),
            ],
            args: ["analyze", "s.json", "--outputs", "y.csv", "-o", "r.json"]
                .map(String::from)
                .to_vec(),
            code: 2,
            needle: "2 of its evaluations are zero or negative (the first: design 0, -1)".into(),
        },
    ]
}

/// Out-of-range, non-numeric and textual values for every numeric field of the arm, generated
/// from the fields' own ranges ([`ArmParams::range`]): through `simulate --set` and through a
/// study's `model.fixed` (`validate`). Each is refused with exit 2 naming the field.
fn field_cases() -> Vec<Case> {
    use flexsa::model::ArmParams;
    let mut cases = Vec::new();
    for field in ArmParams::field_names() {
        let Some((lo, hi)) = ArmParams::range(field) else {
            continue;
        };
        let named = format!("`{field}`");
        let mut values = vec![("not a number".to_string(), "nan".to_string())];
        if lo.is_finite() {
            values.push((
                "below its range".into(),
                format!("{:e}", lo - lo.abs().max(1.0)),
            ));
        }
        if hi.is_finite() {
            values.push((
                "above its range".into(),
                format!("{:e}", hi + hi.abs().max(1.0)),
            ));
        }
        values.push(("a word".into(), "many".into()));
        for (what, value) in &values {
            cases.push(cli_case(
                &format!("simulate --set {field} {what}"),
                &["simulate", "--set", &format!("{field}={value}")],
                2,
                &named,
            ));
        }
        let mut study = arm(4);
        study["model"]["fixed"][field] = json!(values.last().unwrap().1);
        cases.push(study_case(
            &format!("model.fixed.{field} a word"),
            study,
            2,
            field,
        ));
    }
    cases
}

/// Longest a refused input may take, s: every check is made before any work starts.
const CASE_TIME_LIMIT_S: u64 = 20;

/// Runs flexsa in `dir` with `TMPDIR` at `tmp`, killed after [`CASE_TIME_LIMIT_S`]: the exit
/// code (`None` when it had to be killed) and stderr.
fn run_limited(dir: &Path, tmp: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(bin())
        .args(args)
        .current_dir(dir)
        .env("TMPDIR", tmp)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = std::io::Read::read_to_string(&mut pipe, &mut text);
        text
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(CASE_TIME_LIMIT_S);
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    (code, reader.join().unwrap())
}

/// Every file under `dir` with its contents, sorted by path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir() {
                stack.push(path.clone());
                out.push((path, Vec::new()));
            } else {
                let bytes = std::fs::read(&path).unwrap_or_default();
                out.push((path, bytes));
            }
        }
    }
    out.sort();
    out
}

/// Issue 32's table: at least 200 malformed or hostile inputs across every command. Each
/// exits with its code, names its field or file, never panics, finishes within
/// [`CASE_TIME_LIMIT_S`], and changes nothing: its directory holds exactly the files it held
/// before (no report, store, lock or temporary file), and nothing appears beside it or in its
/// temporary directory.
#[test]
fn malformed_input_is_refused_with_its_exit_code_and_the_field_named() {
    let mut cases = cases();
    cases.extend(field_cases());
    assert!(cases.len() >= 200, "{} cases", cases.len());
    let root = scratch("cases");
    let mut failures = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let dir = root.join(format!("{k:03}"));
        let tmp = root.join(format!("{k:03}-tmp"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::create_dir_all(&tmp).unwrap();
        for (name, text) in &case.files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        let before = snapshot(&dir);
        let args: Vec<&str> = case.args.iter().map(String::as_str).collect();
        let (code, err) = run_limited(&dir, &tmp, &args);
        let changed: Vec<String> = {
            let after = snapshot(&dir);
            after
                .iter()
                .filter(|f| !before.contains(f))
                .chain(before.iter().filter(|f| !after.contains(f)))
                .map(|(p, _)| p.display().to_string())
                .collect()
        };
        let left_in_tmp = std::fs::read_dir(&tmp).unwrap().count();
        if code != Some(case.code)
            || !err.contains(case.needle.as_str())
            || err.contains("panicked")
            || !changed.is_empty()
            || left_in_tmp > 0
        {
            failures.push(format!(
                "{} ({:?}): exit {code:?} (None: killed after {CASE_TIME_LIMIT_S} s), files changed {changed:?}, {left_in_tmp} left in TMPDIR, stderr: {err}",
                case.label,
                case.args,
            ));
        }
    }
    let expected: Vec<String> = (0..cases.len())
        .flat_map(|k| [format!("{k:03}"), format!("{k:03}-tmp")])
        .collect();
    let mut beside: Vec<String> = std::fs::read_dir(&*root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !expected.contains(n))
        .collect();
    beside.sort();
    assert!(beside.is_empty(), "created beside the cases: {beside:?}");
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
