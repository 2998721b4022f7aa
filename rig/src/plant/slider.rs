//! One slider drive: a rate-limited profile generator followed by a first-order lag.
//!
//! The drive moves an internal reference towards the (interpolated, moving) setpoint within its
//! speed and acceleration limits: it feeds the setpoint's speed forward and closes the remaining
//! error as fast as it can while still able to brake onto it (time-optimal braking distance), and
//! the carriage follows the reference through a first-order lag of time constant τ
//! (ẋ = (r − x)/τ, integrated exactly over a sub-step). Positions are slider coordinates along the
//! rail [m], as `psr` uses them; the travel limits clamp the reference.

/// Rate limits of one slider drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimits {
    /// Lowest reachable position [m].
    pub min_m: f64,
    /// Highest reachable position [m].
    pub max_m: f64,
    /// Speed limit [m/s].
    pub max_speed_mps: f64,
    /// Acceleration limit [m/s²].
    pub max_accel_mps2: f64,
}

/// One slider drive's state.
#[derive(Debug, Clone)]
pub struct SliderDrive {
    limits: RateLimits,
    lag_time_constant_s: f64,
    reference_m: f64,
    reference_speed_mps: f64,
    position_m: f64,
    faulted: bool,
    /// The lag's blend factor 1 − exp(−h/τ) for the last sub-step h, as (h, factor): the
    /// plant's sub-step is constant, so the exponential is computed once.
    lag_blend: Option<(f64, f64)>,
}

impl SliderDrive {
    /// A drive at rest at `position_m`.
    pub fn new(limits: RateLimits, lag_time_constant_s: f64, position_m: f64) -> SliderDrive {
        SliderDrive {
            limits,
            lag_time_constant_s,
            reference_m: position_m,
            reference_speed_mps: 0.0,
            position_m,
            faulted: false,
            lag_blend: None,
        }
    }

    /// Carriage position [m].
    pub fn position_m(&self) -> f64 {
        self.position_m
    }

    /// Speed of the internal reference [m/s].
    pub fn reference_speed_mps(&self) -> f64 {
        self.reference_speed_mps
    }

    /// Whether the drive has faulted (it then brakes to a stop and ignores setpoints).
    pub fn faulted(&self) -> bool {
        self.faulted
    }

    /// Trips the drive: from now on it brakes at its acceleration limit and holds.
    pub fn trip(&mut self) {
        self.faulted = true;
    }

    /// 1 − exp(−h/τ), kept for the last `h_s`.
    fn lag_blend_for(&mut self, h_s: f64) -> f64 {
        match self.lag_blend {
            Some((h, blend)) if h == h_s => blend,
            _ => {
                let blend = 1.0 - (-h_s / self.lag_time_constant_s).exp();
                self.lag_blend = Some((h_s, blend));
                blend
            }
        }
    }

    /// Advances one sub-step of `h_s` towards `setpoint_m`, which moves at `setpoint_speed_mps`.
    pub fn step(&mut self, h_s: f64, setpoint_m: f64, setpoint_speed_mps: f64) {
        let l = self.limits;
        let v = self.reference_speed_mps;
        let desired = if self.faulted {
            0.0
        } else {
            let target = if setpoint_m.is_finite() {
                setpoint_m.clamp(l.min_m, l.max_m)
            } else {
                self.reference_m
            };
            let error = target - self.reference_m;
            // The setpoint's speed, plus the fastest closing speed from which the drive can still
            // brake onto the error, and no faster than it covers the error in one sub-step.
            let braking = (2.0 * l.max_accel_mps2 * error.abs()).sqrt();
            let feed_forward = if setpoint_speed_mps.is_finite() {
                setpoint_speed_mps
            } else {
                0.0
            };
            let closing = (error.abs() / h_s).min(braking).copysign(error);
            (feed_forward + closing).clamp(-l.max_speed_mps, l.max_speed_mps)
        };
        let dv = (desired - v).clamp(-l.max_accel_mps2 * h_s, l.max_accel_mps2 * h_s);
        let v_new = v + dv;
        self.reference_m = (self.reference_m + 0.5 * (v + v_new) * h_s).clamp(l.min_m, l.max_m);
        self.reference_speed_mps = v_new;
        let blend = self.lag_blend_for(h_s);
        self.position_m += blend * (self.reference_m - self.position_m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: RateLimits = RateLimits {
        min_m: 0.0,
        max_m: 2.0,
        max_speed_mps: 0.8,
        max_accel_mps2: 4.0,
    };
    const H: f64 = 1e-3;

    #[test]
    fn reaches_a_step_setpoint_within_limits() {
        let mut s = SliderDrive::new(LIMITS, 0.02, 0.5);
        let mut previous = s.position_m();
        let mut peak_speed: f64 = 0.0;
        for _ in 0..3000 {
            s.step(H, 1.5, 0.0);
            assert!(s.reference_speed_mps().abs() <= LIMITS.max_speed_mps + 1e-12);
            peak_speed = peak_speed.max((s.position_m() - previous).abs() / H);
            previous = s.position_m();
        }
        assert!((s.position_m() - 1.5).abs() < 1e-9, "{}", s.position_m());
        assert!(
            peak_speed <= LIMITS.max_speed_mps + 1e-9 && peak_speed > 0.7,
            "{peak_speed}"
        );
    }

    #[test]
    fn follows_a_slow_ramp_with_the_lag() {
        let mut s = SliderDrive::new(LIMITS, 0.02, 0.5);
        let speed = 0.2;
        for k in 0..2000 {
            s.step(H, 0.5 + speed * (k + 1) as f64 * H, speed);
        }
        let setpoint = 0.5 + speed * 2.0;
        // A first-order lag trails a ramp by speed·τ.
        assert!(
            (setpoint - s.position_m() - speed * 0.02).abs() < 2e-3,
            "{}",
            s.position_m()
        );
    }

    #[test]
    fn travel_limits_and_bad_setpoints() {
        let mut s = SliderDrive::new(LIMITS, 0.02, 1.9);
        for _ in 0..2000 {
            s.step(H, 5.0, 0.0);
        }
        assert!(s.position_m() <= LIMITS.max_m);
        for _ in 0..100 {
            s.step(H, f64::NAN, f64::NAN);
        }
        assert!(s.position_m().is_finite());
    }

    #[test]
    fn a_tripped_drive_brakes_and_holds() {
        let mut s = SliderDrive::new(LIMITS, 0.02, 0.2);
        for _ in 0..500 {
            s.step(H, 1.8, 0.0);
        }
        s.trip();
        for _ in 0..1000 {
            s.step(H, 0.0, 0.0);
        }
        let held = s.position_m();
        for _ in 0..1000 {
            s.step(H, 0.0, 0.0);
        }
        assert_eq!(s.reference_speed_mps(), 0.0);
        assert!((s.position_m() - held).abs() < 1e-9);
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn reference_respects_travel_speed_and_acceleration(
            setpoints in proptest::collection::vec((-1.0..3.0f64, -2.0..2.0f64), 1..30),
        ) {
            let l = RateLimits { min_m: 0.0, max_m: 2.0, max_speed_mps: 0.8, max_accel_mps2: 4.0 };
            let mut s = SliderDrive::new(l, 0.02, 1.0);
            let mut v = 0.0;
            for (p, speed) in setpoints {
                for _ in 0..100 {
                    s.step(1e-3, p, speed);
                    let v_new = s.reference_speed_mps();
                    prop_assert!(v_new.abs() <= l.max_speed_mps + 1e-12);
                    prop_assert!((v_new - v).abs() <= l.max_accel_mps2 * 1e-3 + 1e-12);
                    prop_assert!((l.min_m..=l.max_m).contains(&s.position_m()));
                    v = v_new;
                }
            }
        }
    }
}
