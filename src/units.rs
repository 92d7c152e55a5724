//! Units a user may write next to a number (in a study or after `--set`). Everything is
//! converted to SI before it reaches the sampler or the model; reports state SI.

/// The physical kind of a model field, which fixes the units it accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Length,
    Angle,
    Density,
    Pressure,
    Mass,
    Inertia,
    Time,
    Torque,
    /// Proportional gain, N m/rad.
    Stiffness,
    /// Derivative gain, N m s/rad.
    AngularDamping,
    /// Gravitational acceleration, m/s^2.
    Acceleration,
    /// A wall's stiffness, N/m.
    LinearStiffness,
    /// A wall's damping, N s/m.
    LinearDamping,
    Dimensionless,
}

impl Quantity {
    /// Every quantity, in declaration order.
    pub const ALL: [Quantity; 14] = [
        Quantity::Length,
        Quantity::Angle,
        Quantity::Density,
        Quantity::Pressure,
        Quantity::Mass,
        Quantity::Inertia,
        Quantity::Time,
        Quantity::Torque,
        Quantity::Stiffness,
        Quantity::AngularDamping,
        Quantity::Acceleration,
        Quantity::LinearStiffness,
        Quantity::LinearDamping,
        Quantity::Dimensionless,
    ];

    /// The SI unit, as written in reports.
    pub fn si_unit(self) -> &'static str {
        match self {
            Quantity::Length => "m",
            Quantity::Angle => "rad",
            Quantity::Density => "kg/m^3",
            Quantity::Pressure => "Pa",
            Quantity::Mass => "kg",
            Quantity::Inertia => "kg m^2",
            Quantity::Time => "s",
            Quantity::Torque => "N m",
            Quantity::Stiffness => "N m/rad",
            Quantity::AngularDamping => "N m s/rad",
            Quantity::Acceleration => "m/s^2",
            Quantity::LinearStiffness => "N/m",
            Quantity::LinearDamping => "N s/m",
            Quantity::Dimensionless => "1",
        }
    }

    /// Units accepted for this quantity with their factor to SI.
    pub fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Quantity::Length => &[("m", 1.0), ("cm", 0.01), ("mm", 0.001)],
            Quantity::Angle => &[("rad", 1.0), ("deg", std::f64::consts::PI / 180.0)],
            Quantity::Density => &[("kg/m^3", 1.0), ("g/cm^3", 1000.0)],
            Quantity::Pressure => &[("Pa", 1.0), ("MPa", 1e6), ("GPa", 1e9)],
            Quantity::Mass => &[("kg", 1.0), ("g", 0.001)],
            Quantity::Inertia => &[("kg m^2", 1.0)],
            Quantity::Time => &[("s", 1.0), ("ms", 0.001)],
            Quantity::Torque => &[("N m", 1.0)],
            Quantity::Stiffness => &[("N m/rad", 1.0)],
            Quantity::AngularDamping => &[("N m s/rad", 1.0)],
            Quantity::Acceleration => &[("m/s^2", 1.0)],
            Quantity::LinearStiffness => &[("N/m", 1.0), ("kN/m", 1e3), ("N/mm", 1e3)],
            Quantity::LinearDamping => &[("N s/m", 1.0)],
            Quantity::Dimensionless => &[("1", 1.0)],
        }
    }

    /// Factor to SI for `unit`, or a message listing what is allowed.
    pub fn factor(self, unit: &str) -> Result<f64, String> {
        self.units()
            .iter()
            .find(|(name, _)| *name == unit.trim())
            .map(|(_, f)| *f)
            .ok_or_else(|| {
                let names: Vec<&str> = self.units().iter().map(|(n, _)| *n).collect();
                format!(
                    "unit \"{unit}\" is not allowed; use one of: {}",
                    names.join(", ")
                )
            })
    }
}

/// Parses `"80 cm"`, `"80cm"` or `"80"` (SI) into an SI number.
pub fn parse_quantity(text: &str, quantity: Quantity) -> Result<f64, String> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let value: f64 = number.parse().map_err(|_| {
        format!("\"{text}\" is not a number with an optional unit (e.g. \"80 cm\")")
    })?;
    if !value.is_finite() {
        return Err(format!("\"{text}\" is not a finite number"));
    }
    let unit = unit.trim();
    let factor = if unit.is_empty() {
        1.0
    } else {
        quantity.factor(unit)?
    };
    Ok(value * factor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_lengths_and_angles_to_si() {
        assert_eq!(parse_quantity("80cm", Quantity::Length).unwrap(), 0.8);
        assert_eq!(parse_quantity("2.5 mm", Quantity::Length).unwrap(), 0.0025);
        assert_eq!(parse_quantity("0.3", Quantity::Length).unwrap(), 0.3);
        let rad = parse_quantity("90 deg", Quantity::Angle).unwrap();
        assert!((rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(parse_quantity("70 GPa", Quantity::Pressure).unwrap(), 70e9);
    }

    #[test]
    fn rejects_wrong_units_naming_the_allowed_ones() {
        let err = parse_quantity("80 inch", Quantity::Length).unwrap_err();
        assert!(err.contains("inch") && err.contains("m, cm, mm"), "{err}");
        assert!(parse_quantity("abc", Quantity::Length).is_err());
    }
}
