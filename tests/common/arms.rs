//! Arm designs several physics test files share.

use flexsa::model::ArmParams;

/// Unequal links with every lumped mass and rotor, so that each term of M and h is exercised:
/// link 1 0.7 m x 3 mm x 5 cm, link 2 0.5 m x 2 mm x 6 cm, hub-1 inertia 2e-3 kg m^2, motor 2
/// 0.2 kg and 3e-4 kg m^2, payload 0.1 kg and 5e-5 kg m^2; `modes` functions per link, the
/// other fields at their defaults.
pub fn loaded_arm(modes: usize) -> ArmParams {
    let mut p = ArmParams::default();
    for (name, value) in [
        ("modes", modes as f64),
        ("L1", 0.7),
        ("T1", 0.003),
        ("W1", 0.05),
        ("L2", 0.5),
        ("T2", 0.002),
        ("W2", 0.06),
        ("hub1_inertia", 2e-3),
        ("joint2_mass", 0.2),
        ("joint2_inertia", 3e-4),
        ("payload_mass", 0.1),
        ("payload_inertia", 5e-5),
    ] {
        p.set_value(name, value).unwrap();
    }
    p
}
