//! The plant's parameters: the `[plant]` tables of `profiles/rig.toml` (and of an experiment's plant
//! overrides). Every field has a documented default (see `docs/plant.md` for why each was chosen);
//! unknown keys are rejected. SI units and radians throughout, as the field names say.

use serde::Deserialize;

use crate::config::{InvalidValue, Validate, non_negative, positive};

/// Every parameter of the simulated plant.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Internal integration rate [Hz]; the caller's `dt` is split into sub-steps of 1/rate.
    pub substep_rate_hz: f64,
    /// Slider drive dynamics.
    pub slider: SliderConfig,
    /// Spool, drum and friction.
    pub reel: ReelConfig,
    /// The spool motor and its drive.
    pub motor: MotorConfig,
    /// Tether properties.
    pub tether: TetherConfig,
    /// Where the surrogate hangs.
    pub site: SiteConfig,
    /// UAV-surrogate sensors (load cell, arrival angle).
    pub surrogate: SurrogateConfig,
    /// Motion capture.
    pub mocap: MocapConfig,
    /// RTK dGPS and its fault process.
    pub dgps: DgpsConfig,
    /// Accelerometer 1 (MPU-9250 on the BeagleBone Blue).
    pub imu1: ImuConfig,
    /// Accelerometer 2 (MicroStrain 3DM-GX5-25).
    pub imu2: ImuConfig,
    /// The reel's own sensors (encoder, current, guide arm).
    pub reel_sensors: ReelSensorConfig,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            substep_rate_hz: 1000.0,
            slider: SliderConfig::default(),
            reel: ReelConfig::default(),
            motor: MotorConfig::default(),
            tether: TetherConfig::default(),
            site: SiteConfig::default(),
            surrogate: SurrogateConfig::default(),
            mocap: MocapConfig::default(),
            dgps: DgpsConfig::default(),
            imu1: ImuConfig::mpu9250(),
            imu2: ImuConfig::gx5_25(),
            reel_sensors: ReelSensorConfig::default(),
        }
    }
}

/// Slider drives: each slider tracks its rate-limited setpoint through a first-order lag.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SliderConfig {
    /// Time constant of the first-order lag between the rate-limited setpoint and the slider [s].
    pub lag_time_constant_s: f64,
}

impl Default for SliderConfig {
    fn default() -> Self {
        SliderConfig {
            lag_time_constant_s: 0.02,
        }
    }
}

/// The spool: drum, inertia, friction, speed limit.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReelConfig {
    /// Drum radius [m]: L = L0 + r·θ.
    pub drum_radius_m: f64,
    /// Tether capacity of the drum [m]; the paid-out length stays within [0, capacity].
    pub capacity_m: f64,
    /// Inertia of drum, tether and gear train referred to the spool shaft [kg·m²].
    pub inertia_kg_m2: f64,
    /// Coulomb (sliding) friction torque [N·m].
    pub coulomb_friction_nm: f64,
    /// Breakaway (static) friction torque [N·m], ≥ the Coulomb torque.
    pub breakaway_friction_nm: f64,
    /// Viscous friction coefficient [N·m·s/rad].
    pub viscous_friction_nm_s_per_rad: f64,
    /// Spool speed limit held by the drive [rpm].
    pub max_speed_rpm: f64,
}

impl Default for ReelConfig {
    fn default() -> Self {
        ReelConfig {
            drum_radius_m: 0.10,
            capacity_m: 100.0,
            inertia_kg_m2: 0.03,
            coulomb_friction_nm: 0.10,
            breakaway_friction_nm: 0.15,
            viscous_friction_nm_s_per_rad: 0.01,
            max_speed_rpm: 100.0,
        }
    }
}

/// The DC spool motor (SmartMotor-like) behind a gearbox, and its drive's saturations.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorConfig {
    /// Motor revolutions per spool revolution.
    pub gear_ratio: f64,
    /// Winding resistance [Ω].
    pub resistance_ohm: f64,
    /// Torque constant at the motor shaft [N·m/A] (equal to the back-EMF constant in V·s/rad).
    pub torque_constant_nm_per_a: f64,
    /// Drive supply: the voltage command saturates at ±this [V].
    pub max_voltage_v: f64,
    /// Drive current limit: the current saturates at ±this [A] in both modes.
    pub max_current_a: f64,
}

impl Default for MotorConfig {
    fn default() -> Self {
        MotorConfig {
            gear_ratio: 10.0,
            resistance_ohm: 0.6,
            torque_constant_nm_per_a: 0.1,
            max_voltage_v: 48.0,
            max_current_a: 10.0,
        }
    }
}

impl MotorConfig {
    /// Torque constant referred to the spool shaft [N·m/A] (= back-EMF constant [V·s/rad]).
    pub fn spool_torque_constant_nm_per_a(&self) -> f64 {
        self.gear_ratio * self.torque_constant_nm_per_a
    }
}

/// Tether properties (elastic catenary).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TetherConfig {
    /// Weight per unit length [N/m] (4.5 mm coax: 0.40).
    pub weight_n_per_m: f64,
    /// Axial stiffness EA [N].
    pub ea_n: f64,
    /// Axial damping: the Kelvin–Voigt retardation time τ [s] of the tether material, a dashpot
    /// EA·τ on the strain rate in parallel with EA (T_d = EA·τ·ε̇; 0 = undamped). Default 1 ms:
    /// a loss factor ωτ ≈ 0.09 (damping ratio ≈ 4 %) at the ≈ 14 Hz spool–tether mode, within
    /// the 0.05–0.2 loss factors of polyethylene-insulated, polymer-jacketed cable (see
    /// docs/plant.md); the stiffness-proportional damping it adds rises with frequency.
    pub axial_damping_s: f64,
}

impl Default for TetherConfig {
    fn default() -> Self {
        TetherConfig {
            weight_n_per_m: 0.40,
            ea_n: 1e5,
            axial_damping_s: 1e-3,
        }
    }
}

/// Where the surrogate's tether attachment is, relative to the mechanism.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SiteConfig {
    /// Height of the attachment above the floor [m] (just under a 7 m ceiling).
    pub attachment_height_m: f64,
    /// Heave of the platform at the bottom of its range [m] (level), where Δr/Δz is set.
    pub bottom_heave_m: f64,
    /// Δr/Δz at the bottom of the range (the paper's recommended 0.46).
    pub dr_over_dz_at_bottom: f64,
    /// Direction of the attachment from the reel exit, from world +x towards +y [rad].
    pub azimuth_rad: f64,
}

impl Default for SiteConfig {
    fn default() -> Self {
        SiteConfig {
            attachment_height_m: 6.8,
            bottom_heave_m: -1.1,
            dr_over_dz_at_bottom: 0.46,
            azimuth_rad: 0.0,
        }
    }
}

/// UAV-surrogate sensors, 100 Hz.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurrogateConfig {
    /// Sample rate [Hz].
    pub rate_hz: f64,
    /// Phase of the first sample after t = 0 [s].
    pub phase_s: f64,
    /// Delay from sampling to the sample reaching the runner [s].
    pub latency_s: f64,
    /// Offset of the surrogate's clock: sender time = t + offset [s].
    pub clock_offset_s: f64,
    /// Load-cell gain (reading per newton of vertical tension).
    pub load_gain: f64,
    /// Load-cell offset [N].
    pub load_offset_n: f64,
    /// Load-cell noise standard deviation [N].
    pub load_noise_n: f64,
    /// Arrival-angle potentiometer offset [rad] (the paper saw 2.1° ≈ 0.0367 rad).
    pub angle_offset_rad: f64,
    /// Arrival-angle potentiometer noise standard deviation [rad].
    pub angle_noise_rad: f64,
}

impl Default for SurrogateConfig {
    fn default() -> Self {
        SurrogateConfig {
            rate_hz: 100.0,
            phase_s: 0.0,
            latency_s: 0.001,
            clock_offset_s: 0.0,
            load_gain: 1.0,
            load_offset_n: 0.0,
            load_noise_n: 0.02,
            angle_offset_rad: 0.0,
            angle_noise_rad: 0.5_f64.to_radians(),
        }
    }
}

/// Motion capture: two rigid bodies (UAV attachment, reel exit), 120 Hz.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MocapConfig {
    /// Frame rate [Hz].
    pub rate_hz: f64,
    /// Phase of the first frame after t = 0 [s].
    pub phase_s: f64,
    /// Delay from capture to arrival [s].
    pub latency_s: f64,
    /// Position noise standard deviation per axis [m].
    pub noise_m: f64,
}

impl Default for MocapConfig {
    fn default() -> Self {
        MocapConfig {
            rate_hz: 120.0,
            phase_s: 0.0,
            latency_s: 0.007,
            noise_m: 0.0002,
        }
    }
}

/// RTK dGPS (UAV − mast antenna, NED) and the fault process of sec. 4.4.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DgpsConfig {
    /// Solution rate [Hz].
    pub rate_hz: f64,
    /// Phase of the first solution after t = 0 [s].
    pub phase_s: f64,
    /// Delay from the epoch to the message's arrival [s].
    pub latency_s: f64,
    /// Position noise standard deviation per axis [m].
    pub noise_m: f64,
    /// GPS time of week at t = 0 [ms].
    pub start_itow_ms: u32,
    /// Probability that a message is missed.
    pub miss_probability: f64,
    /// Duration of the recovery after a missed message [s].
    pub recovery_s: f64,
    /// Probability that a message inside a recovery is stale (old iTOW and value repeated).
    pub stale_probability: f64,
    /// Probability that a message inside a recovery is erroneous (a jump of metres).
    pub erroneous_probability: f64,
    /// Smallest jump of an erroneous message [m].
    pub error_min_m: f64,
    /// Largest jump of an erroneous message [m].
    pub error_max_m: f64,
}

impl Default for DgpsConfig {
    fn default() -> Self {
        DgpsConfig {
            rate_hz: 4.0,
            phase_s: 0.0,
            latency_s: 0.02,
            noise_m: 0.01,
            start_itow_ms: 388_800_000,
            miss_probability: 0.0135,
            recovery_s: 1.0,
            stale_probability: 0.5,
            erroneous_probability: 0.15,
            error_min_m: 1.5,
            error_max_m: 5.0,
        }
    }
}

/// One accelerometer on the reel platform.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// Sample rate [Hz].
    pub rate_hz: f64,
    /// Phase of the first sample after t = 0 [s].
    pub phase_s: f64,
    /// Mounting point in the platform frame [m].
    pub position_m: [f64; 3],
    /// Constant bias per platform axis [m/s²].
    pub bias_mps2: [f64; 3],
    /// White-noise standard deviation per axis at the sample rate [m/s²].
    pub noise_mps2: f64,
}

impl Default for ImuConfig {
    fn default() -> Self {
        ImuConfig::mpu9250()
    }
}

impl ImuConfig {
    /// InvenSense MPU-9250: 300 µg/√Hz over a ≈ 45 Hz bandwidth (≈ 0.02 m/s²), zero-g offsets of a
    /// few tens of mg.
    pub fn mpu9250() -> Self {
        ImuConfig {
            rate_hz: 100.0,
            phase_s: 0.0,
            position_m: [0.15, 0.0, 0.05],
            bias_mps2: [0.25, -0.20, 0.30],
            noise_mps2: 0.02,
        }
    }

    /// MicroStrain 3DM-GX5-25: 100 µg/√Hz over ≈ 45 Hz (≈ 0.0066 m/s²), initial bias ±2 mg.
    pub fn gx5_25() -> Self {
        ImuConfig {
            rate_hz: 100.0,
            phase_s: 0.0,
            position_m: [-0.15, 0.0, 0.05],
            bias_mps2: [0.015, -0.010, 0.020],
            noise_mps2: 0.0066,
        }
    }
}

/// The reel's own sensors.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReelSensorConfig {
    /// Spool encoder counts per spool revolution (the length reading is quantised to this).
    pub encoder_counts_per_rev: u32,
    /// Spool speed reading noise [m/s].
    pub speed_noise_mps: f64,
    /// Motor current reading noise [A].
    pub current_noise_a: f64,
    /// Guide-arm encoder offset [rad].
    pub departure_offset_rad: f64,
    /// Guide-arm encoder noise [rad].
    pub departure_noise_rad: f64,
    /// Dead band of the follower on reversal [rad] (the paper saw 20°; 0 turns it off).
    pub departure_dead_band_rad: f64,
}

impl Default for ReelSensorConfig {
    fn default() -> Self {
        ReelSensorConfig {
            encoder_counts_per_rev: 4096,
            speed_noise_mps: 0.001,
            current_noise_a: 0.02,
            departure_offset_rad: 0.0,
            departure_noise_rad: 0.2_f64.to_radians(),
            departure_dead_band_rad: 0.0,
        }
    }
}

fn probability(key: &str, value: f64) -> Result<(), InvalidValue> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(InvalidValue::new(
            key,
            format!("must be a probability in [0, 1], got {value}"),
        ))
    }
}

fn finite(key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidValue::new(
            key,
            format!("must be a finite number, got {value}"),
        ))
    }
}

fn finite_all(key: &str, values: &[f64]) -> Result<(), InvalidValue> {
    values.iter().try_for_each(|&v| finite(key, v))
}

impl Validate for PlantConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.substep_rate_hz", self.substep_rate_hz)?;
        positive(
            "plant.slider.lag_time_constant_s",
            self.slider.lag_time_constant_s,
        )?;
        self.reel.validate()?;
        self.motor.validate()?;
        positive("plant.tether.weight_n_per_m", self.tether.weight_n_per_m)?;
        positive("plant.tether.ea_n", self.tether.ea_n)?;
        non_negative("plant.tether.axial_damping_s", self.tether.axial_damping_s)?;
        self.site.validate()?;
        self.surrogate.validate()?;
        self.mocap.validate()?;
        self.dgps.validate()?;
        self.imu1.validate("plant.imu1")?;
        self.imu2.validate("plant.imu2")?;
        self.reel_sensors.validate()
    }
}

impl ReelConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.reel.drum_radius_m", self.drum_radius_m)?;
        positive("plant.reel.capacity_m", self.capacity_m)?;
        positive("plant.reel.inertia_kg_m2", self.inertia_kg_m2)?;
        non_negative("plant.reel.coulomb_friction_nm", self.coulomb_friction_nm)?;
        non_negative(
            "plant.reel.breakaway_friction_nm",
            self.breakaway_friction_nm,
        )?;
        if self.breakaway_friction_nm < self.coulomb_friction_nm {
            return Err(InvalidValue::new(
                "plant.reel.breakaway_friction_nm",
                format!(
                    "must be ≥ coulomb_friction_nm ({}), got {}",
                    self.coulomb_friction_nm, self.breakaway_friction_nm
                ),
            ));
        }
        non_negative(
            "plant.reel.viscous_friction_nm_s_per_rad",
            self.viscous_friction_nm_s_per_rad,
        )?;
        positive("plant.reel.max_speed_rpm", self.max_speed_rpm)
    }
}

impl MotorConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.motor.gear_ratio", self.gear_ratio)?;
        positive("plant.motor.resistance_ohm", self.resistance_ohm)?;
        positive(
            "plant.motor.torque_constant_nm_per_a",
            self.torque_constant_nm_per_a,
        )?;
        positive("plant.motor.max_voltage_v", self.max_voltage_v)?;
        positive("plant.motor.max_current_a", self.max_current_a)
    }
}

impl SiteConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.site.attachment_height_m", self.attachment_height_m)?;
        finite("plant.site.bottom_heave_m", self.bottom_heave_m)?;
        positive("plant.site.dr_over_dz_at_bottom", self.dr_over_dz_at_bottom)?;
        finite("plant.site.azimuth_rad", self.azimuth_rad)
    }
}

impl SurrogateConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.surrogate.rate_hz", self.rate_hz)?;
        non_negative("plant.surrogate.phase_s", self.phase_s)?;
        non_negative("plant.surrogate.latency_s", self.latency_s)?;
        finite("plant.surrogate.clock_offset_s", self.clock_offset_s)?;
        finite("plant.surrogate.load_gain", self.load_gain)?;
        finite("plant.surrogate.load_offset_n", self.load_offset_n)?;
        non_negative("plant.surrogate.load_noise_n", self.load_noise_n)?;
        finite("plant.surrogate.angle_offset_rad", self.angle_offset_rad)?;
        non_negative("plant.surrogate.angle_noise_rad", self.angle_noise_rad)
    }
}

impl MocapConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.mocap.rate_hz", self.rate_hz)?;
        non_negative("plant.mocap.phase_s", self.phase_s)?;
        non_negative("plant.mocap.latency_s", self.latency_s)?;
        non_negative("plant.mocap.noise_m", self.noise_m)
    }
}

impl DgpsConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("plant.dgps.rate_hz", self.rate_hz)?;
        non_negative("plant.dgps.phase_s", self.phase_s)?;
        non_negative("plant.dgps.latency_s", self.latency_s)?;
        non_negative("plant.dgps.noise_m", self.noise_m)?;
        if self.start_itow_ms >= super::dgps::WEEK_MS {
            return Err(InvalidValue::new(
                "plant.dgps.start_itow_ms",
                format!(
                    "must be < {} (one week), got {}",
                    super::dgps::WEEK_MS,
                    self.start_itow_ms
                ),
            ));
        }
        probability("plant.dgps.miss_probability", self.miss_probability)?;
        non_negative("plant.dgps.recovery_s", self.recovery_s)?;
        probability("plant.dgps.stale_probability", self.stale_probability)?;
        probability(
            "plant.dgps.erroneous_probability",
            self.erroneous_probability,
        )?;
        if self.stale_probability + self.erroneous_probability > 1.0 {
            return Err(InvalidValue::new(
                "plant.dgps.erroneous_probability",
                "stale_probability + erroneous_probability must be ≤ 1",
            ));
        }
        non_negative("plant.dgps.error_min_m", self.error_min_m)?;
        if !(self.error_max_m.is_finite() && self.error_max_m >= self.error_min_m) {
            return Err(InvalidValue::new(
                "plant.dgps.error_max_m",
                format!(
                    "must be ≥ error_min_m ({}), got {}",
                    self.error_min_m, self.error_max_m
                ),
            ));
        }
        Ok(())
    }
}

impl ImuConfig {
    fn validate(&self, table: &str) -> Result<(), InvalidValue> {
        positive(&format!("{table}.rate_hz"), self.rate_hz)?;
        non_negative(&format!("{table}.phase_s"), self.phase_s)?;
        finite_all(&format!("{table}.position_m"), &self.position_m)?;
        finite_all(&format!("{table}.bias_mps2"), &self.bias_mps2)?;
        non_negative(&format!("{table}.noise_mps2"), self.noise_mps2)
    }
}

impl ReelSensorConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        if self.encoder_counts_per_rev == 0 {
            return Err(InvalidValue::new(
                "plant.reel_sensors.encoder_counts_per_rev",
                "must be ≥ 1, got 0",
            ));
        }
        non_negative("plant.reel_sensors.speed_noise_mps", self.speed_noise_mps)?;
        non_negative("plant.reel_sensors.current_noise_a", self.current_noise_a)?;
        finite(
            "plant.reel_sensors.departure_offset_rad",
            self.departure_offset_rad,
        )?;
        non_negative(
            "plant.reel_sensors.departure_noise_rad",
            self.departure_noise_rad,
        )?;
        non_negative(
            "plant.reel_sensors.departure_dead_band_rad",
            self.departure_dead_band_rad,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_toml;
    use std::path::Path;

    #[test]
    fn defaults_validate() {
        PlantConfig::default().validate().unwrap();
    }

    #[test]
    fn empty_table_gives_defaults() {
        let c: PlantConfig = parse_toml("", Path::new("p.toml")).unwrap();
        assert_eq!(c, PlantConfig::default());
    }

    #[test]
    fn partial_tables_keep_other_defaults() {
        let c: PlantConfig =
            parse_toml("[reel]\ninertia_kg_m2 = 0.05\n", Path::new("p.toml")).unwrap();
        assert_eq!(c.reel.inertia_kg_m2, 0.05);
        assert_eq!(c.reel.drum_radius_m, 0.10);
        assert_eq!(c.imu2, ImuConfig::gx5_25());
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = parse_toml::<PlantConfig>("[reel]\nradius = 1\n", Path::new("p.toml")).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut c = PlantConfig::default();
        c.reel.breakaway_friction_nm = 0.01;
        assert_eq!(
            c.validate().unwrap_err().key,
            "plant.reel.breakaway_friction_nm"
        );
        let mut c = PlantConfig::default();
        c.dgps.miss_probability = 1.5;
        assert_eq!(c.validate().unwrap_err().key, "plant.dgps.miss_probability");
        let mut c = PlantConfig::default();
        c.imu2.noise_mps2 = f64::NAN;
        assert_eq!(c.validate().unwrap_err().key, "plant.imu2.noise_mps2");
        let c = PlantConfig {
            substep_rate_hz: 0.0,
            ..PlantConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "plant.substep_rate_hz");
    }
}
