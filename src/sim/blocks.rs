//! The control blocks the reference models share, as pure functions of their state and
//! input: first-order lags (with the `T = 0` algebraic bypass of the WECC specifications),
//! anti-windup integrators (a state that stops at its bounds, PSS/E "non-windup" style), the
//! circular current clamp (magnitude limited, angle kept), a rotation into a controller's
//! own frame, and the phase-locked loop used as an observer. No block holds state of its own;
//! the models keep their states in the simulator's vector.

use crate::dq::{rot, Dq};

/// Rate of a first-order lag `y' = (u − y)/T` (1/s·unit); 0 when `T = 0` (bypassed).
pub fn lag_rate(y: f64, u: f64, t_s: f64) -> f64 {
    if t_s > 0.0 {
        (u - y) / t_s
    } else {
        0.0
    }
}

/// Output of a first-order lag: its state, or the input itself when `T = 0`.
pub fn lag_out(y: f64, u: f64, t_s: f64) -> f64 {
    if t_s > 0.0 {
        y
    } else {
        u
    }
}

/// Rate of a non-windup integrator at `x` with bounds `[lo, hi]`: zero while the state
/// sits at a bound and the rate pushes it further out.
pub fn bounded_rate(x: f64, rate: f64, lo: f64, hi: f64) -> f64 {
    if (x >= hi && rate > 0.0) || (x <= lo && rate < 0.0) {
        0.0
    } else {
        rate
    }
}

/// The circular clamp of the specifications: `i` scaled to magnitude `i_max` when larger,
/// its angle kept. Returns the current and whether it was limited.
pub fn clamp_magnitude(i: Dq, i_max_pu: f64) -> (Dq, bool) {
    let m = i.norm();
    if m > i_max_pu && m > 0.0 {
        (i * (i_max_pu / m), true)
    } else {
        (i, false)
    }
}

/// `j·v` (a phasor turned by +90°).
pub fn j(v: Dq) -> Dq {
    Dq::new(-v.y, v.x)
}

/// Coordinates of plant-frame vector `v` in a frame at angle `delta_rad` (`v·e^{−jδ}`).
pub fn to_frame(v: Dq, delta_rad: f64) -> Dq {
    rot(delta_rad) * v
}

/// Plant-frame vector of frame-`delta_rad` coordinates `v` (`v·e^{+jδ}`).
pub fn from_frame(v: Dq, delta_rad: f64) -> Dq {
    rot(-delta_rad) * v
}

/// A PI phase-locked loop on the terminal voltage, used only as an observer (REGFM_B1
/// sec. 2.1 of the reference note): `vq = |v| sin(θ − δ_PLL)`, `x' = ki vq`,
/// `Δω = clamp(kp vq + x, ±Δω_max)`, `δ' = ω0 Δω`; both integrators frozen while
/// `|v| < v_freeze`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pll {
    /// Proportional gain (pu/pu).
    pub kp: f64,
    /// Integral gain (pu/pu/s).
    pub ki: f64,
    /// Frequency-deviation limit (pu).
    pub dw_max_pu: f64,
    /// Voltage below which the PLL freezes (pu).
    pub v_freeze_pu: f64,
}

/// The PLL's rates and output at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PllRates {
    /// `x'` (pu/s).
    pub dx: f64,
    /// `δ'` (rad/s).
    pub ddelta: f64,
    /// Frequency deviation Δω_PLL (pu).
    pub dw_pu: f64,
}

impl Pll {
    /// Rates at integrator state `x`, angle `delta_rad`, terminal voltage `v`, frame speed ω0.
    pub fn rates(&self, x: f64, delta_rad: f64, v: Dq, omega0_rad_s: f64) -> PllRates {
        if v.norm() < self.v_freeze_pu {
            return PllRates {
                dx: 0.0,
                ddelta: 0.0,
                dw_pu: 0.0,
            };
        }
        let vq = to_frame(v, delta_rad).y;
        let dw = (self.kp * vq + x).clamp(-self.dw_max_pu, self.dw_max_pu);
        PllRates {
            dx: self.ki * vq,
            ddelta: omega0_rad_s * dw,
            dw_pu: dw,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_bypass_and_rate() {
        // y' = (u − y)/T: u = 1, y = 0.25, T = 0.5 → 1.5/s.
        assert_eq!(lag_rate(0.25, 1.0, 0.5), 1.5);
        assert_eq!(lag_rate(0.25, 1.0, 0.0), 0.0);
        assert_eq!(lag_out(0.25, 1.0, 0.0), 1.0);
        assert_eq!(lag_out(0.25, 1.0, 0.01), 0.25);
    }

    #[test]
    fn integrator_stops_only_outwards() {
        assert_eq!(bounded_rate(1.0, 2.0, 0.0, 1.0), 0.0);
        assert_eq!(bounded_rate(1.0, -2.0, 0.0, 1.0), -2.0);
        assert_eq!(bounded_rate(0.0, -2.0, 0.0, 1.0), 0.0);
        assert_eq!(bounded_rate(0.5, 2.0, 0.0, 1.0), 2.0);
    }

    #[test]
    fn clamp_keeps_the_angle() {
        // 3 + 4j (|i| = 5) clamped to 2 → 1.2 + 1.6j.
        let (i, lim) = clamp_magnitude(Dq::new(3.0, 4.0), 2.0);
        assert!(lim && (i - Dq::new(1.2, 1.6)).norm() < 1e-15);
        let (i, lim) = clamp_magnitude(Dq::new(0.3, 0.4), 2.0);
        assert!(!lim && i == Dq::new(0.3, 0.4));
    }

    #[test]
    fn frames_round_trip_and_turn_the_right_way() {
        // 1∠30° seen from a frame at 30° is 1∠0.
        let a = 30f64.to_radians();
        let v = Dq::new(a.cos(), a.sin());
        assert!((to_frame(v, a) - Dq::new(1.0, 0.0)).norm() < 1e-15);
        assert!((from_frame(to_frame(v, 0.7), 0.7) - v).norm() < 1e-15);
        assert_eq!(j(Dq::new(1.0, 2.0)), Dq::new(-2.0, 1.0));
    }

    #[test]
    fn pll_rates_by_hand() {
        // v = 1∠10°, δ = 0: vq = sin 10° = 0.173648; Δω = 0.265·vq + 0.01 = 0.056017 pu;
        // δ' = 377·Δω; x' = 2.65·vq.
        let p = Pll {
            kp: 0.265,
            ki: 2.65,
            dw_max_pu: 0.2,
            v_freeze_pu: 0.05,
        };
        let a = 10f64.to_radians();
        let r = p.rates(0.01, 0.0, Dq::new(a.cos(), a.sin()), 377.0);
        let vq = a.sin();
        assert!((r.dw_pu - (0.265 * vq + 0.01)).abs() < 1e-15);
        assert!((r.ddelta - 377.0 * r.dw_pu).abs() < 1e-12);
        assert!((r.dx - 2.65 * vq).abs() < 1e-15);
        // Clamped at ±0.2 pu, frozen below 0.05 pu.
        assert_eq!(p.rates(1.0, 0.0, Dq::new(0.0, 1.0), 377.0).dw_pu, 0.2);
        assert_eq!(p.rates(0.0, 0.0, Dq::new(0.0, 0.01), 377.0).ddelta, 0.0);
    }
}
