//! Spool dynamics: drum inertia, DC motor and drive, friction with stiction, the speed limit.
//!
//! State: spool angle θ [rad] and speed ω [rad/s], positive paying out; the paid-out (unstretched)
//! length is L = L0 + r·θ. The equation of motion, referred to the spool shaft, is
//!
//! J·ω̇ = τ_motor + r·T_bottom − τ_friction
//!
//! where the tether tension at the reel exit T_bottom pulls tether off the drum (pays out), and
//! τ_friction is Coulomb + viscous while sliding and holds the spool still (up to the breakaway
//! torque) while stuck (Karnopp's model: a spool whose speed would cross zero in a sub-step stops
//! exactly there and stays stuck until the applied torque exceeds the breakaway torque, so there is
//! no chatter around zero speed).
//!
//! The motor is a DC motor behind a gearbox of ratio N; referred to the spool, K = N·K_t is both the
//! torque constant [N·m/A] and the back-EMF constant [V·s/rad]; the winding inductance is neglected
//! (L/R ≈ 1 ms). Voltage mode: V = R·i + K·ω, τ = K·i. Torque mode (the drive's current loop):
//! i = τ/K. In both modes the drive limits |i| ≤ i_max and |R·i + K·ω| ≤ V_max, and it holds the
//! spool speed limit: when a sub-step would exceed it, the drive sets the current that lands exactly
//! on the limit (within its current limit). Integration: semi-implicit Euler at the sub-step.

use super::config::{MotorConfig, ReelConfig};

/// What the drive is asked to do (the plant's internal form of `SpoolCommand`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveDemand {
    /// Motor terminal voltage [V], positive pays out.
    Voltage(f64),
    /// Spool-shaft torque [N·m], positive pays out.
    Torque(f64),
}

/// The spool's state and parameters.
#[derive(Debug, Clone)]
pub struct Reel {
    reel: ReelConfig,
    motor: MotorConfig,
    initial_length_m: f64,
    /// Spool angle since start [rad].
    theta_rad: f64,
    /// Spool speed [rad/s].
    omega_rad_s: f64,
    last: DriveOutput,
}

/// What the motor did over the last sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveOutput {
    /// Motor current [A].
    pub current_a: f64,
    /// Torque on the spool shaft [N·m].
    pub torque_nm: f64,
    /// Terminal voltage [V].
    pub voltage_v: f64,
}

impl Reel {
    /// A spool at rest with `initial_length_m` paid out.
    pub fn new(reel: &ReelConfig, motor: &MotorConfig, initial_length_m: f64) -> Reel {
        Reel {
            reel: reel.clone(),
            motor: motor.clone(),
            initial_length_m,
            theta_rad: 0.0,
            omega_rad_s: 0.0,
            last: DriveOutput::default(),
        }
    }

    /// Paid-out unstretched length [m].
    pub fn length_m(&self) -> f64 {
        self.initial_length_m + self.reel.drum_radius_m * self.theta_rad
    }

    /// Spool angle [rad].
    pub fn angle_rad(&self) -> f64 {
        self.theta_rad
    }

    /// Spool speed [rad/s].
    pub fn speed_rad_s(&self) -> f64 {
        self.omega_rad_s
    }

    /// Tether speed at the drum surface [m/s], positive paying out.
    pub fn speed_mps(&self) -> f64 {
        self.reel.drum_radius_m * self.omega_rad_s
    }

    /// The motor's output over the last sub-step.
    pub fn drive_output(&self) -> DriveOutput {
        self.last
    }

    /// The speed limit [rad/s].
    pub fn max_speed_rad_s(&self) -> f64 {
        self.reel.max_speed_rpm * std::f64::consts::TAU / 60.0
    }

    fn k(&self) -> f64 {
        self.motor.spool_torque_constant_nm_per_a()
    }

    /// The current range the drive can deliver at speed ω: |i| ≤ i_max and |R·i + K·ω| ≤ V_max.
    fn current_range_a(&self, omega: f64) -> (f64, f64) {
        let (r, k, v_max, i_max) = (
            self.motor.resistance_ohm,
            self.k(),
            self.motor.max_voltage_v,
            self.motor.max_current_a,
        );
        let lo = ((-v_max - k * omega) / r).max(-i_max);
        let hi = ((v_max - k * omega) / r).min(i_max);
        if lo <= hi { (lo, hi) } else { (hi, hi) }
    }

    /// The current the drive delivers for the demand at the present speed.
    fn demanded_current_a(&self, demand: Option<DriveDemand>) -> f64 {
        let omega = self.omega_rad_s;
        let i = match demand {
            None => return 0.0,
            Some(DriveDemand::Voltage(v)) => {
                let v = v.clamp(-self.motor.max_voltage_v, self.motor.max_voltage_v);
                (v - self.k() * omega) / self.motor.resistance_ohm
            }
            Some(DriveDemand::Torque(t)) => t / self.k(),
        };
        let (lo, hi) = self.current_range_a(omega);
        i.clamp(lo, hi)
    }

    /// Advances one sub-step of `h_s` under `demand` (`None`: drive disabled, no torque) and the
    /// tether tension at the reel exit `tension_bottom_n` (≥ 0, pulling tether out).
    pub fn step(&mut self, h_s: f64, demand: Option<DriveDemand>, tension_bottom_n: f64) {
        let mut current = self.demanded_current_a(demand);
        let external = self.reel.drum_radius_m * tension_bottom_n;
        let mut omega_new = self.friction_step(h_s, self.k() * current + external);
        let limit = self.max_speed_rad_s();
        if demand.is_some() && omega_new.abs() > limit {
            // The drive holds the speed limit: the current that lands on ±limit, within its range.
            let target = limit.copysign(omega_new);
            let sliding = self.sliding_friction_nm(target);
            let needed = (self.reel.inertia_kg_m2 * (target - self.omega_rad_s) / h_s - external
                + sliding)
                / self.k();
            let (lo, hi) = self.current_range_a(self.omega_rad_s);
            current = needed.clamp(lo, hi);
            omega_new = self.friction_step(h_s, self.k() * current + external);
        }
        self.omega_rad_s = omega_new;
        self.theta_rad += h_s * omega_new;
        self.apply_end_stops();
        let k = self.k();
        self.last = DriveOutput {
            current_a: current,
            torque_nm: k * current,
            voltage_v: if demand.is_some() {
                self.motor.resistance_ohm * current + k * omega_new
            } else {
                0.0
            },
        };
    }

    /// Coulomb + viscous friction torque opposing motion at speed `omega` (≠ 0).
    fn sliding_friction_nm(&self, omega: f64) -> f64 {
        (self.reel.coulomb_friction_nm + self.reel.viscous_friction_nm_s_per_rad * omega.abs())
            .copysign(omega)
    }

    /// The speed after one sub-step under the applied (non-friction) torque, with stick/slip.
    fn friction_step(&self, h_s: f64, applied_nm: f64) -> f64 {
        let j = self.reel.inertia_kg_m2;
        let omega = self.omega_rad_s;
        if omega == 0.0 {
            if applied_nm.abs() <= self.reel.breakaway_friction_nm {
                return 0.0;
            }
            let net = applied_nm - self.reel.coulomb_friction_nm.copysign(applied_nm);
            return h_s * net / j;
        }
        // Viscous term implicit for unconditional stability.
        let b = self.reel.viscous_friction_nm_s_per_rad;
        let net = applied_nm - self.reel.coulomb_friction_nm.copysign(omega);
        let omega_new = (j * omega + h_s * net) / (j + h_s * b);
        if omega_new * omega < 0.0 {
            0.0
        } else {
            omega_new
        }
    }

    fn apply_end_stops(&mut self) {
        let r = self.reel.drum_radius_m;
        let length = self.length_m();
        let bound = length.clamp(0.0, self.reel.capacity_m);
        if bound != length {
            self.theta_rad = (bound - self.initial_length_m) / r;
            self.omega_rad_s = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-3;

    fn reel() -> Reel {
        Reel::new(&ReelConfig::default(), &MotorConfig::default(), 5.0)
    }

    fn run(reel: &mut Reel, seconds: f64, demand: Option<DriveDemand>, tension_n: f64) {
        for _ in 0..(seconds / H).round() as usize {
            reel.step(H, demand, tension_n);
        }
    }

    #[test]
    fn tension_below_breakaway_does_not_creep() {
        let mut r = reel();
        // 1.4 N at 0.1 m is 0.14 N·m < 0.15 N·m breakaway (but above the 0.10 N·m Coulomb level).
        run(&mut r, 10.0, Some(DriveDemand::Torque(0.0)), 1.4);
        assert_eq!(r.length_m(), 5.0);
        assert_eq!(r.speed_rad_s(), 0.0);
        // Drive disabled: the same.
        run(&mut r, 10.0, None, 1.4);
        assert_eq!(r.length_m(), 5.0);
    }

    #[test]
    fn tension_above_breakaway_pays_out() {
        let mut r = reel();
        run(&mut r, 1.0, None, 2.0);
        assert!(r.length_m() > 5.0 && r.speed_rad_s() > 0.0);
    }

    #[test]
    fn constant_voltage_reaches_v_over_k_within_friction() {
        let mut r = reel();
        let k = MotorConfig::default().spool_torque_constant_nm_per_a();
        let volts = 6.0; // 6 rad/s ideal, under the 10.47 rad/s limit
        run(&mut r, 3.0, Some(DriveDemand::Voltage(volts)), 0.0);
        let ideal = volts / k;
        // Steady state: K·(V − K·ω)/R = τ_c + b·ω  ⇒  ω = (K·V/R − τ_c)/(K²/R + b).
        let c = ReelConfig::default();
        let m = MotorConfig::default();
        let expected = (k * volts / m.resistance_ohm - c.coulomb_friction_nm)
            / (k * k / m.resistance_ohm + c.viscous_friction_nm_s_per_rad);
        assert!(
            (r.speed_rad_s() - expected).abs() < 1e-6,
            "{} vs {expected}",
            r.speed_rad_s()
        );
        assert!(r.speed_rad_s() < ideal && ideal - r.speed_rad_s() < 0.1);
        // Reeling in is symmetric.
        let mut r = reel();
        run(&mut r, 3.0, Some(DriveDemand::Voltage(-volts)), 0.0);
        assert!((r.speed_rad_s() + expected).abs() < 1e-6);
    }

    #[test]
    fn speed_limit_holds_in_both_modes_and_under_tension() {
        let limit = reel().max_speed_rad_s();
        for demand in [
            DriveDemand::Voltage(48.0),
            DriveDemand::Voltage(-48.0),
            DriveDemand::Torque(5.0),
        ] {
            let mut r = reel();
            let mut peak: f64 = 0.0;
            for _ in 0..3000 {
                r.step(H, Some(demand), 5.0);
                peak = peak.max(r.speed_rad_s().abs());
            }
            assert!(
                peak <= limit * (1.0 + 1e-12),
                "{demand:?}: {peak} > {limit}"
            );
            assert!(
                (r.speed_rad_s().abs() - limit).abs() < 1e-9,
                "{demand:?}: {}",
                r.speed_rad_s()
            );
        }
        // Tension alone (drive on, zero torque asked) is also held at the limit.
        let mut r = reel();
        run(&mut r, 3.0, Some(DriveDemand::Torque(0.0)), 40.0);
        assert!(r.speed_rad_s() <= limit * (1.0 + 1e-12));
    }

    #[test]
    fn torque_mode_equilibrium_balances_tension_and_friction() {
        // Reeling in against 20 N (2 N·m): a torque just inside the friction band stays put.
        let mut r = reel();
        let c = ReelConfig::default();
        run(
            &mut r,
            2.0,
            Some(DriveDemand::Torque(-2.0 + c.breakaway_friction_nm * 0.9)),
            20.0,
        );
        assert_eq!(r.speed_rad_s(), 0.0);
        assert!(
            (r.drive_output().torque_nm - (-2.0 + c.breakaway_friction_nm * 0.9)).abs() < 1e-12
        );
        run(
            &mut r,
            2.0,
            Some(DriveDemand::Torque(-2.0 - c.breakaway_friction_nm * 0.9)),
            20.0,
        );
        assert_eq!(r.speed_rad_s(), 0.0);
        // Beyond breakaway it reels in.
        run(&mut r, 0.5, Some(DriveDemand::Torque(-2.5)), 20.0);
        assert!(r.speed_rad_s() < 0.0 && r.length_m() < 5.0);
    }

    #[test]
    fn reversal_stops_without_chatter() {
        let mut r = reel();
        run(&mut r, 0.5, Some(DriveDemand::Torque(1.0)), 0.0);
        assert!(r.speed_rad_s() > 0.0);
        // Drive off, no tension: friction brings it to rest and it stays exactly at rest.
        let mut sign_changes = 0;
        let mut previous = r.speed_rad_s();
        for _ in 0..5000 {
            r.step(H, None, 0.0);
            if r.speed_rad_s() * previous < 0.0 {
                sign_changes += 1;
            }
            previous = r.speed_rad_s();
        }
        assert_eq!(sign_changes, 0);
        assert_eq!(r.speed_rad_s(), 0.0);
    }

    #[test]
    fn current_limit_saturates_torque() {
        let mut r = reel();
        r.step(H, Some(DriveDemand::Torque(100.0)), 0.0);
        let m = MotorConfig::default();
        assert!((r.drive_output().current_a - m.max_current_a).abs() < 1e-12);
        let mut r = reel();
        r.step(H, Some(DriveDemand::Voltage(1000.0)), 0.0);
        assert!(r.drive_output().voltage_v <= m.max_voltage_v + 1e-9);
    }

    #[test]
    fn length_stays_within_capacity() {
        let mut r = Reel::new(&ReelConfig::default(), &MotorConfig::default(), 0.2);
        run(&mut r, 2.0, Some(DriveDemand::Voltage(-20.0)), 0.0);
        assert_eq!(r.length_m(), 0.0);
        assert_eq!(r.speed_rad_s(), 0.0);
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    fn demand() -> impl Strategy<Value = Option<DriveDemand>> {
        prop_oneof![
            Just(None),
            (-100.0..100.0f64).prop_map(|v| Some(DriveDemand::Voltage(v))),
            (-20.0..20.0f64).prop_map(|t| Some(DriveDemand::Torque(t))),
        ]
    }

    proptest! {
        #[test]
        fn speed_never_exceeds_the_limit_while_driven(
            demands in proptest::collection::vec((demand(), 0.0..60.0f64), 1..40),
        ) {
            let mut r = Reel::new(&ReelConfig::default(), &MotorConfig::default(), 50.0);
            let limit = r.max_speed_rad_s();
            for (d, tension) in demands {
                for _ in 0..50 {
                    r.step(1e-3, d, tension);
                    prop_assert!(r.speed_rad_s().is_finite() && r.length_m().is_finite());
                    // Undriven, 60 N can spin the spool past the limit; driven, the drive holds it.
                    if d.is_some() && r.drive_output().current_a.abs() < MotorConfig::default().max_current_a {
                        prop_assert!(r.speed_rad_s().abs() <= limit * (1.0 + 1e-12));
                    }
                    prop_assert!((0.0..=100.0).contains(&r.length_m()));
                }
            }
        }

        #[test]
        fn a_stuck_spool_holds_any_torque_inside_the_breakaway_band(
            torque in -0.9..0.9f64, tension in 0.0..30.0f64,
        ) {
            let c = ReelConfig::default();
            let mut r = Reel::new(&c, &MotorConfig::default(), 5.0);
            // Balance the tension and add a torque inside the band.
            let t = -c.drum_radius_m * tension + torque * c.breakaway_friction_nm;
            for _ in 0..500 {
                r.step(1e-3, Some(DriveDemand::Torque(t)), tension);
            }
            prop_assert_eq!(r.speed_rad_s(), 0.0);
            prop_assert_eq!(r.length_m(), 5.0);
        }
    }
}
