//! Time histories of one simulation as CSV: what users plot and what a reviewer compares with
//! another code. The samples come from the integrator's dense output on a uniform grid (the same
//! run as `simulate`, not a re-run per time and not only the step ends).

use std::io::{self, Write};

use crate::model::{simulate_trajectory, ArmParams, SimError, TrajectorySample};

/// Finest sampling interval accepted, s (a 3 s run at 1 us is 3e6 rows, about 0.5 GB of text).
pub const MIN_INTERVAL: f64 = 1e-6;

/// The sampled history of one design.
pub struct History {
    /// Shape functions per link of the run sampled.
    pub modes: usize,
    pub samples: Vec<TrajectorySample>,
}

impl History {
    /// Simulates `params` and samples the state every `interval` s over [0, T + Ts] (the end
    /// time included). `interval` must be finite and at least [`MIN_INTERVAL`].
    pub fn sample(params: &ArmParams, interval: f64) -> Result<History, SimError> {
        let end = params.duration + params.settle;
        // k * interval can overshoot the end by rounding (1.5 + 0.8 s at 1 ms: sample 2300 is
        // 2.3000000000000003 s): a sample within 1e-9 of the end is the end.
        let count = (end / interval + 1e-9).floor() as usize;
        let mut times: Vec<f64> = (0..=count).map(|k| k as f64 * interval).collect();
        if end - times[count] > 1e-9 * end {
            times.push(end);
        } else {
            times[count] = end;
        }
        let samples = simulate_trajectory(params, &times)?;
        // The functions per link of the run sampled, which can exceed `modes` on curled links
        // (`ArmParams::curl_refinement`).
        let modes = (samples[0].coordinates.len() - 2) / 2;
        Ok(History { modes, samples })
    }

    fn has_motors(&self) -> bool {
        self.samples
            .first()
            .is_some_and(|s| s.motor_angle.is_some())
    }

    /// Column names with their units.
    pub fn header(&self) -> Vec<String> {
        let mut names: Vec<String> = ["t_s", "theta1_rad", "theta2_rad", "dx_m", "dy_m", "d_m"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for link in 1..=2 {
            for j in 1..=self.modes {
                names.push(format!("q{link}_{j}_m"));
            }
        }
        names.extend(
            ["tau1_Nm", "tau2_Nm", "stress1_Pa", "stress2_Pa"]
                .iter()
                .map(|s| s.to_string()),
        );
        // Elastic joints: the motor angles (a rigid joint's equals its link angle).
        if self.has_motors() {
            names.extend(["motor1_rad".to_string(), "motor2_rad".to_string()]);
        }
        names
    }

    /// Writes the header and one row per sample (full precision, shortest round-trip form).
    pub fn write_csv(&self, out: &mut dyn Write) -> io::Result<()> {
        writeln!(out, "{}", self.header().join(","))?;
        for s in &self.samples {
            let d = s.deflection;
            let mut row: Vec<f64> = vec![s.t, s.coordinates[0], s.coordinates[1], d[0], d[1]];
            row.push(d[0].hypot(d[1]));
            row.extend_from_slice(&s.coordinates[2..]);
            row.extend_from_slice(&s.torque);
            row.extend_from_slice(&s.root_stress);
            if let Some(motor) = s.motor_angle {
                row.extend_from_slice(&motor);
            }
            let text: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            writeln!(out, "{}", text.join(","))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sample times for end times that are not multiples of the interval (truth: the grid
    /// k * interval, then the end itself): the simulation accepts every time, the last sample is
    /// the end exactly, and no sample leaves [0, end]. 1.5 + 0.8 s at 1 ms once overshot the end
    /// by rounding (2.3000000000000003 s, refused as out of range).
    #[test]
    fn sample_times_end_at_the_end_for_any_interval() {
        for (duration, settle, interval, expected_rows) in [
            (1.5, 0.8, 1e-3, 2301),
            (1.0, 0.35, 0.1, 15),
            (0.7, 0.0, 0.3, 4),
            (2.0, 1.0, 0.001, 3001),
        ] {
            let mut params = ArmParams::default();
            params.duration = duration;
            params.settle = settle;
            let history = History::sample(&params, interval).unwrap();
            let end = duration + settle;
            let times: Vec<f64> = history.samples.iter().map(|s| s.t).collect();
            assert_eq!(
                times.len(),
                expected_rows,
                "{duration} + {settle} at {interval}"
            );
            assert_eq!(*times.last().unwrap(), end);
            assert!(times.windows(2).all(|w| w[1] > w[0] && w[1] <= end));
            for (k, t) in times[..times.len() - 1].iter().enumerate() {
                assert!(
                    (t - k as f64 * interval).abs() <= 1e-9 * end,
                    "sample {k}: {t}"
                );
            }
        }
    }
}
