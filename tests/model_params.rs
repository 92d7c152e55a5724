//! Parameter parsing and validation: every rejected case of the issue has its message checked
//! (the message must name the field, the value and what is allowed), at the library and the CLI.

use flexsa::model::{ArmParams, ParamError, ProfileKind};
use std::process::Command;

fn rejected(name: &str, value: &str) -> String {
    let mut p = ArmParams::default();
    let e = p.set(name, value).expect_err("must be rejected");
    e.to_string()
}

#[test]
fn unknown_name_is_rejected_with_the_allowed_names() {
    let msg = rejected("length", "0.5");
    assert!(
        msg.contains("`length`") && msg.contains("L1") && msg.contains("theta_end"),
        "{msg}"
    );
}

#[test]
fn non_positive_lengths_thicknesses_widths_are_rejected() {
    for name in ["L1", "T1", "W1", "L2", "T2", "W2"] {
        for value in ["0", "-0.2", "-3cm", "0mm"] {
            let msg = rejected(name, value);
            assert!(msg.contains(&format!("`{name}`")), "{msg}");
            assert!(msg.contains(value), "{msg}");
            let kind = match &name[..1] {
                "L" => "a length from",
                "T" => "a thickness from",
                _ => "a width from",
            };
            assert!(msg.contains(kind), "{msg}");
        }
    }
}

#[test]
fn modes_outside_one_to_six_are_rejected() {
    for value in ["0", "7", "2.5", "-1"] {
        let msg = rejected("modes", value);
        assert!(msg.contains("`modes`") && msg.contains("1 to 6"), "{msg}");
    }
    let mut p = ArmParams::default();
    p.set("modes", "6").unwrap();
    assert_eq!(p.modes, 6);
}

/// The joint-loads basis needs two shapes per link (a tip force and a tip moment); clamped-free
/// modes allow one. The cross-field check lives in `validate`, so it names `modes`, the value and
/// both ranges, whichever field was set last.
#[test]
fn joint_loads_basis_needs_two_functions_per_link() {
    let mut p = ArmParams::default();
    p.set("modes", "1").unwrap();
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.contains("`modes`")
            && msg.contains("value 1 ")
            && msg.contains("from 2 to 6 with basis=joint_loads")
            && msg.contains("1 to 6 with basis=clamped_free"),
        "{msg}"
    );
    p.set("basis", "clamped_free").unwrap();
    p.validate().unwrap();
    let msg = rejected("basis", "free_free");
    assert!(
        msg.contains("`basis`")
            && msg.contains("free_free")
            && msg.contains("joint_loads or clamped_free"),
        "{msg}"
    );
    let msg = rejected("damping_model", "rayleigh");
    assert!(
        msg.contains("`damping_model`") && msg.contains("modal or stiffness_proportional"),
        "{msg}"
    );
}

#[test]
fn non_numbers_are_rejected() {
    for (name, value) in [
        ("L1", "abc"),
        ("zeta", "0.0.1"),
        ("modes", "two"),
        ("rtol", "NaN"),
        ("L2", "5 inch"),
    ] {
        let msg = rejected(name, value);
        assert!(
            msg.contains(&format!("`{name}`")) && msg.contains("not a number"),
            "{msg}"
        );
    }
    let msg = rejected("theta_end", "90");
    assert!(
        msg.contains("`theta_end`") && msg.contains("degrees"),
        "{msg}"
    );
    let msg = rejected("profile", "sine");
    assert!(
        msg.contains("`profile`") && msg.contains("trapezoidal, cycloidal or quintic"),
        "{msg}"
    );
    let msg = rejected("drive", "servo");
    assert!(msg.contains("prescribed, pd or torque"), "{msg}");
    let msg = rejected("accel_fraction", "0.7");
    assert!(msg.contains("0 < a <= 0.5"), "{msg}");
}

#[test]
fn units_and_angles_are_parsed() {
    let mut p = ArmParams::default();
    p.set("L1", "80cm").unwrap();
    p.set("T1", "2.5mm").unwrap();
    p.set("W1", "0.055m").unwrap();
    p.set("theta_end", "90,45").unwrap();
    p.set("profile", "quintic").unwrap();
    assert!((p.length1 - 0.8).abs() < 1e-15 && (p.thickness1 - 0.0025).abs() < 1e-15);
    assert!((p.width1 - 0.055).abs() < 1e-15);
    assert!((p.theta_end[1] - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    assert_eq!(p.profile, ProfileKind::Quintic);
    for name in ArmParams::NUMERIC_FIELDS {
        let v = p.get_value(name).unwrap();
        p.set_value(name, v).unwrap();
    }
    p.validate().unwrap();
    // Mass: rho W T L per link plus lumped masses.
    p.set_value("payload_mass", 0.25).unwrap();
    let links = 2700.0 * (0.055 * 0.0025 * 0.8 * 2.0);
    assert!((p.arm_mass() - links - 0.25).abs() < 1e-12);
}

#[test]
fn validate_catches_fields_set_directly() {
    let p = ArmParams {
        thickness2: -1.0,
        ..ArmParams::default()
    };
    match p.validate() {
        Err(ParamError::OutOfRange { field, .. }) => assert_eq!(field, "T2"),
        other => panic!("expected OutOfRange, got {other:?}"),
    }
    let p = ArmParams {
        modes: 9,
        ..ArmParams::default()
    };
    assert!(p.validate().unwrap_err().to_string().contains("`modes`"));
}

/// The CLI: invalid input exits 2 with the message on stderr; a valid run prints one JSON object.
#[test]
fn cli_reports_bad_input_and_prints_json() {
    let exe = env!("CARGO_BIN_EXE_flexsa");
    for args in [
        vec!["simulate", "--set", "L1=-1"],
        vec!["simulate", "--set", "modes=7"],
        vec!["simulate", "--set", "modes=1"],
        vec!["simulate", "--set", "foo=1"],
        vec!["simulate", "--set", "T2=thin"],
    ] {
        let out = Command::new(exe).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        let field = args[2].split('=').next().unwrap();
        assert!(err.contains(&format!("`{field}`")), "{err}");
        assert!(out.stdout.is_empty());
    }
    let out = Command::new(exe)
        .args([
            "simulate",
            "--set",
            "L1=60cm",
            "--set",
            "theta_end=45,30",
            "--set",
            "rtol=1e-6",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["ve", "md", "residual", "mass"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}");
    }
    assert_eq!(v["peak_torque"].as_array().unwrap().len(), 2);
    assert!(v["small_deflection_exceeded"].is_boolean());
    assert_eq!(v["params"]["L1"].as_f64(), Some(0.6));
    assert_eq!(v["params"]["basis"].as_str(), Some("joint_loads"));
    let out = Command::new(exe)
        .args([
            "simulate",
            "--set",
            "basis=clamped_free",
            "--set",
            "modes=1",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Elastic joints (issue 13): negative stiffness or damping, a zero motor inertia with a finite
/// stiffness under the torque (or pd) drive, gear settings for a rigid joint and a joint the arm
/// does not have are refused with the field named, at the library and the CLI (exit 2).
#[test]
fn bad_joint_settings_are_rejected_naming_the_field() {
    for (name, value) in [
        ("joint1_stiffness", "-5"),
        ("joint2_stiffness", "0"),
        ("joint1_damping", "-0.1"),
        ("motor2_inertia", "-1"),
        ("joint3_stiffness", "10"),
        ("motor0_inertia", "1"),
    ] {
        let msg = rejected(name, value);
        assert!(msg.contains(&format!("`{name}`")), "{name}: {msg}");
    }
    assert!(rejected("joint3_stiffness", "10").contains("two joints"));
    let mut p = ArmParams::default();
    p.set("drive", "torque").unwrap();
    p.set("joint1_stiffness", "50").unwrap();
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.contains("`motor1_inertia`") && msg.contains("singular"),
        "{msg}"
    );
    p.set("motor1_inertia", "0.01").unwrap();
    p.validate().unwrap();
    let mut p = ArmParams::default();
    p.set("joint2_damping", "0.1").unwrap();
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.contains("`joint2_damping`") && msg.contains("joint2_stiffness"),
        "{msg}"
    );

    let exe = env!("CARGO_BIN_EXE_flexsa");
    for (args, field) in [
        (vec!["--set", "joint1_stiffness=-5"], "joint1_stiffness"),
        (
            vec!["--set", "joint1_stiffness=5", "--set", "joint1_damping=-1"],
            "joint1_damping",
        ),
        (
            vec![
                "--set",
                "drive=torque",
                "--set",
                "joint2_stiffness=5",
                "--set",
                "motor2_inertia=0",
            ],
            "motor2_inertia",
        ),
        (vec!["--set", "joint3_stiffness=5"], "joint3_stiffness"),
    ] {
        let out = Command::new(exe)
            .arg("simulate")
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("`{field}`")), "{args:?}: {err}");
        assert!(out.stdout.is_empty());
    }
    // A valid elastic-joint run prints the joint outputs and the gear settings.
    let out = Command::new(exe)
        .args([
            "simulate",
            "--set",
            "joint1_stiffness=20",
            "--set",
            "joint2_stiffness=4",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["joint_deflection1", "joint_deflection2", "joint_residual"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}");
    }
    assert_eq!(v["params"]["joint1_stiffness"].as_f64(), Some(20.0));
}

/// Truth: the stated physical ranges (`params::RANGES`, quoted in each message). A value just
/// past a bound is refused naming the field, the value and the range; the bound itself (where
/// it is allowed) is accepted. And a link too light for its tip body (more than
/// `params::MAX_TIP_RATIO` times its mass) is refused by the full check, naming its thickness,
/// where the joint-loads basis could not be built.
#[test]
fn every_field_is_held_to_its_physical_range() {
    use flexsa::model::ArmParams;
    for (name, inside, outside, words) in [
        ("L1", 1e-3, 100.5, "from 1 mm to 100 m"),
        ("T2", 1e-12, 0.9e-12, "from 1e-12 m to 1 m"),
        ("W1", 10.0, 10.5, "from 1e-12 m to 10 m"),
        ("density", 1e5, 0.5, "from 1 to 1e5 kg/m^3"),
        ("youngs_modulus", 1e18, 2e18, "from 1 kPa to 1e18 Pa"),
        ("duration", 1e4, 10001.0, "up to 10000 s"),
        ("settle", 0.0, 10001.0, "from 0 to 10000 s"),
        ("theta_end1", 12.5, 12.6, "from -720 to 720 deg"),
        ("theta_start2", -12.5, -12.6, "from -720 to 720 deg"),
        ("torque1", -1e6, 1.5e6, "from -1e6 to 1e6 N m"),
        ("payload_mass", 1e6, -1.0, "from 0 to 1e6 kg"),
        ("modes", 6.0, 2.5, "an integer from 1 to 6"),
    ] {
        let mut p = ArmParams::default();
        p.set_value(name, inside)
            .unwrap_or_else(|e| panic!("{name} = {inside}: {e}"));
        let e = p.set_value(name, outside).expect_err(name).to_string();
        assert!(
            e.contains(&format!("parameter `{name}`"))
                && e.contains(&outside.to_string())
                && e.contains(words),
            "{name}: {e}"
        );
    }
    let mut p = ArmParams::default();
    for (name, v) in [("T1", 1e-6), ("W1", 1e-6)] {
        p.set_value(name, v).unwrap();
    }
    let e = p
        .validate()
        .expect_err("a link of 1 um x 1 um under link 2")
        .to_string();
    assert!(
        e.contains("parameter `T1`") && e.contains("tip body is at most 1e8"),
        "{e}"
    );
}

/// The tolerance each integrator meets (`Integrator::lowest_rtol`, measured in its rustdoc):
/// accepted at its floor, refused just below it with a message naming the field, the
/// integrator and the floor; Dormand-Prince's floor is the field's own 1e-13.
#[test]
fn each_integrator_refuses_a_tolerance_it_cannot_meet() {
    for (integrator, floor) in [
        ("dopri5", 1e-13),
        ("velocity_verlet", 1e-10),
        ("generalized_alpha", 1e-10),
    ] {
        let mut p = ArmParams::default();
        p.set("integrator", integrator).unwrap();
        p.set_value("rtol", floor).unwrap();
        p.validate().unwrap();
        p.rtol = floor * 0.99;
        let message = p.validate().unwrap_err().to_string();
        assert!(message.contains("rtol"), "{message}");
        if integrator != "dopri5" {
            assert!(
                message.contains(&format!("at least 1e-10 with integrator={integrator}")),
                "{message}"
            );
        }
    }
}
