//! The command line's own documentation and the `html` command's input checks (issue 11).

use std::process::Command;

use flexsa::model::ArmParams;

fn flexsa(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexsa"))
        .args(args)
        .output()
        .expect("flexsa runs")
}

/// Truth: the parameter table (`ArmParams::field_names`, `ArmParams::quantity`'s SI units and
/// `ArmParams::default`): `simulate --help` names every parameter with its unit and default.
#[test]
fn simulate_help_lists_every_parameter_with_unit_and_default() {
    let out = flexsa(&["simulate", "--help"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let defaults = ArmParams::default();
    for name in ArmParams::field_names() {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no line for {name} in:\n{text}"));
        if ArmParams::NUMERIC_FIELDS.contains(&name) {
            let unit = ArmParams::quantity(name).si_unit();
            let value = defaults.get_value(name).unwrap().to_string();
            assert!(line.contains(unit), "{line}: unit {unit}");
            assert!(
                line.contains(&format!("default {value}")),
                "{line}: default {value}"
            );
        } else if name.starts_with("joint") || name.starts_with("motor") {
            // Elastic-joint fields: SI unit, absent (rigid) by default.
            let unit = ArmParams::quantity(name).si_unit();
            assert!(line.contains(unit), "{line}: unit {unit}");
            let default = if name.ends_with("_stiffness") {
                "default none"
            } else {
                "default 0"
            };
            assert!(line.contains(default), "{line}: {default}");
        } else {
            assert!(line.contains("default "), "{line}");
        }
    }
    assert!(text.contains("default 90,90"), "theta_end in degrees");
}

/// Truth: clap's help layout, one argument per line as `  -x, --name <V>  description`: no
/// argument of any command is left without a description.
#[test]
fn every_help_argument_has_a_description() {
    for cmd in [
        "run", "html", "sample", "analyze", "validate", "simulate", "compare", "export",
    ] {
        let out = flexsa(&[cmd, "--help"]);
        assert!(out.status.success(), "{cmd}");
        let text = String::from_utf8(out.stdout).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let mut section = "";
        for (i, line) in lines.iter().enumerate() {
            if line.ends_with(':') && !line.starts_with(' ') {
                section = line;
                continue;
            }
            if !(section == "Arguments:" || section == "Options:") || !line.starts_with("  ") {
                continue;
            }
            let item = line.trim_start();
            // "-o, --output <OUTPUT>  Report path ..." or "<STUDY>  Study ...", or (clap's long
            // layout, used when a value has its own docs) the description on the next, deeper line.
            // Argument lines are indented 2 (or 6: a long option without a short one);
            // deeper lines are descriptions, possible values and defaults.
            if line.len() - item.len() > 6 {
                continue;
            }
            if (item.starts_with('-') && !item.starts_with("- "))
                || item.starts_with('<')
                || item.starts_with('[')
            {
                let indent = line.len() - item.len();
                let next_deeper = lines.get(i + 1).is_some_and(|n| {
                    let t = n.trim_start();
                    !t.is_empty() && n.len() - t.len() > indent
                });
                assert!(
                    item.contains("  ") || next_deeper,
                    "{cmd} --help: an argument without description: {line}"
                );
            }
        }
    }
}

/// Truth: the rule for bad input: exit 2 with a message naming the file, before any
/// work; nothing written.
#[test]
fn html_refuses_what_is_not_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("x.json");
    std::fs::write(&bad, "{\"not\": \"a report\"}").unwrap();
    let out = flexsa(&["html", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is not a flexsa report"), "{err}");
    assert!(!dir.path().join("x.html").exists());
    let missing = dir.path().join("missing.json");
    let out = flexsa(&["html", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read the report"));
}

/// The exit codes are one table (`flexsa::exit::TABLE`): `flexsa --help` prints it, and the
/// README's table says the same, row for row.
#[test]
fn the_exit_code_table_is_the_one_the_readme_shows() {
    let help = String::from_utf8(flexsa(&["--help"]).stdout).unwrap();
    let section = help
        .split("Exit codes:\n")
        .nth(1)
        .expect("--help lists the exit codes");
    let printed: Vec<(String, String)> = section
        .lines()
        .take_while(|l| l.starts_with("  "))
        .map(|l| {
            let (code, meaning) = l.trim().split_at(13.min(l.trim().len()));
            (code.trim().to_string(), meaning.trim().to_string())
        })
        .collect();
    let table: Vec<(String, String)> = flexsa::exit::TABLE
        .iter()
        .map(|(c, m)| (c.to_string(), m.to_string()))
        .collect();
    assert_eq!(printed, table);
    let readme =
        std::fs::read_to_string(format!("{}/README.md", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let rows: Vec<(String, String)> = readme
        .split("| exit code | meaning |\n|---|---|\n")
        .nth(1)
        .expect("README has the exit code table")
        .lines()
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").collect();
            (cells[0].trim().to_string(), cells[1].trim().to_string())
        })
        .collect();
    assert_eq!(rows, table);
}

/// Truth: the output table (`flexsa::model::RIGID_OUTPUTS`, `JOINT_OUTPUTS`, `GRAVITY_OUTPUTS`,
/// `CONTACT_OUTPUTS`): the README's
/// table of the arm's outputs is it, row by row (name, unit, meaning), so the user's
/// documentation cannot drift from what a study writes.
#[test]
fn the_readme_output_table_is_the_output_table() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let start = readme
        .find("| output | unit | meaning |")
        .expect("the README has an output table");
    let rows: Vec<String> = readme[start..]
        .lines()
        .skip(2)
        .map(str::trim)
        .take_while(|l| l.starts_with('|'))
        .map(str::to_string)
        .collect();
    let expected: Vec<String> = flexsa::model::RIGID_OUTPUTS
        .iter()
        .chain(&flexsa::model::JOINT_OUTPUTS)
        .chain(&flexsa::model::GRAVITY_OUTPUTS)
        .chain(&flexsa::model::CONTACT_OUTPUTS)
        .map(|o| {
            format!(
                "| `{}` | {} | {} |",
                o.name,
                o.unit,
                o.doc.replace('|', "\\|")
            )
        })
        .collect();
    assert_eq!(rows, expected);
}
