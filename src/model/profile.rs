//! Rest-to-rest joint profiles theta(t) = theta_start + (theta_end - theta_start) s(t/T), held at
//! theta_end after T. Split into pieces at the breakpoints where the acceleration may jump; each
//! piece is evaluated by its own formula, so at a breakpoint both one-sided values are available.

use super::params::{ArmParams, ProfileKind};

/// Joint angles, rates and accelerations (rad, rad/s, rad/s^2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointMotion {
    pub angle: [f64; 2],
    pub rate: [f64; 2],
    pub accel: [f64; 2],
}

/// Which formula applies on a piece.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Piece {
    Accelerate,
    Cruise,
    Decelerate,
    /// Cycloidal or quintic motion phase (acceleration continuous inside it).
    Smooth,
    Hold,
}

/// One integration segment [start, end] with its formula.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub start: f64,
    pub end: f64,
    pub piece: Piece,
}

#[derive(Clone, Copy, Debug)]
pub struct Profile {
    kind: ProfileKind,
    start: [f64; 2],
    delta: [f64; 2],
    duration: f64,
    accel_fraction: f64,
    settle: f64,
}

impl Profile {
    pub fn new(params: &ArmParams) -> Profile {
        Profile {
            kind: params.profile,
            start: params.theta_start,
            delta: [
                params.theta_end[0] - params.theta_start[0],
                params.theta_end[1] - params.theta_start[1],
            ],
            duration: params.duration,
            accel_fraction: params.accel_fraction,
            settle: params.settle,
        }
    }

    /// The integration segments over [0, T + Ts], split where the acceleration may jump (and at T).
    /// Zero-length pieces are dropped. Returns the array and how many entries are used.
    pub fn segments(&self) -> ([Segment; 4], usize) {
        let t = self.duration;
        let mut pieces = [Segment {
            start: 0.0,
            end: 0.0,
            piece: Piece::Hold,
        }; 4];
        let mut count = 0;
        let mut push = |start: f64, end: f64, piece: Piece| {
            if end > start {
                pieces[count] = Segment { start, end, piece };
                count += 1;
            }
        };
        match self.kind {
            ProfileKind::Trapezoidal => {
                let a = self.accel_fraction;
                push(0.0, a * t, Piece::Accelerate);
                push(a * t, (1.0 - a) * t, Piece::Cruise);
                push((1.0 - a) * t, t, Piece::Decelerate);
            }
            ProfileKind::Cycloidal | ProfileKind::Quintic => push(0.0, t, Piece::Smooth),
        }
        push(t, t + self.settle, Piece::Hold);
        (pieces, count)
    }

    /// Normalised s, ds/dtau, d2s/dtau2 of a piece at tau = t/T.
    fn normalised(&self, tau: f64, piece: Piece) -> [f64; 3] {
        use std::f64::consts::PI;
        let a = self.accel_fraction;
        let peak_rate = 1.0 / (1.0 - a);
        let accel = peak_rate / a;
        match piece {
            Piece::Accelerate => [0.5 * accel * tau * tau, accel * tau, accel],
            Piece::Cruise => [0.5 * peak_rate * a + peak_rate * (tau - a), peak_rate, 0.0],
            Piece::Decelerate => {
                let r = 1.0 - tau;
                [1.0 - 0.5 * accel * r * r, accel * r, -accel]
            }
            Piece::Smooth => match self.kind {
                ProfileKind::Cycloidal => {
                    let w = 2.0 * PI * tau;
                    [
                        tau - w.sin() / (2.0 * PI),
                        1.0 - w.cos(),
                        2.0 * PI * w.sin(),
                    ]
                }
                _ => {
                    let t2 = tau * tau;
                    [
                        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
                        30.0 * t2 * (1.0 - 2.0 * tau + t2),
                        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
                    ]
                }
            },
            Piece::Hold => [1.0, 0.0, 0.0],
        }
    }

    /// Joint motion at time t (s) by the formula of `piece`.
    pub fn eval(&self, t: f64, piece: Piece) -> JointMotion {
        let [s, ds, dds] = self.normalised(t / self.duration, piece);
        let mut motion = JointMotion::default();
        for i in 0..2 {
            motion.angle[i] = self.start[i] + self.delta[i] * s;
            motion.rate[i] = self.delta[i] * ds / self.duration;
            motion.accel[i] = self.delta[i] * dds / (self.duration * self.duration);
        }
        motion
    }
}
