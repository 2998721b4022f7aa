//! Experiment files: the TOML that describes one run.
//!
//! ```toml
//! name = "heave-only-catenary"
//! profile = "../waves/heave-only.csv"   # relative to this file
//! rig = "../rig.toml"                   # default: ../rig.toml relative to this file
//! controller = "catenary"               # catenary | taut
//! feedback = "mocap"                    # mocap | mocap-derated-kf | dgps-kf
//! duration_s = 240.0                    # default: the profile's duration
//! seed = 1
//! backend = "sim"                       # sim | hw (hw: needs `rig run --devices FILE`)
//! [catenary]  # reel::control::CatenaryParams, every key optional
//! [taut]      # reel::control::TautParams
//! [filter]    # sigma_z, sigma_zdot, sigma_zddot, sigma_mu1, sigma_mu2, sigma_acc1, sigma_acc2, sigma_dgps
//! [gate]      # reel::estimate::GateParams
//! [safety]    # SafetyConfig
//! [rates]     # RatesConfig: tick 100 Hz, controller 50 Hz, de-rated MoCap 4 Hz
//! [plant]     # deep-merged over rig.toml's [plant]
//! [realtime]  # hw runs: sched_fifo, priority, lock_memory, timer slack, spin, phase lock
//!             # (one schema with `rig plant`: crate::rt::RealtimeOptions)
//! [[faults]]  # at_s, kind, duration_s, sensor, slider
//! ```
//!
//! Unknown keys are rejected everywhere. Tables owned by other modules (`[catenary]`, `[taut]`,
//! `[gate]`, `[plant]`) are kept as TOML tables here and deserialised into their typed structs
//! (with `deny_unknown_fields`) when the run is resolved, so their errors also name the file and
//! the table. Times are seconds, rates hertz, lengths metres, tensions newtons, voltages volts.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::{InvalidValue, Validate, non_negative, positive};

/// Which reel controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The catenary reference model with the gain-scheduled PD (paper sec. 2.2).
    Catenary,
    /// The taut baseline: constant spool torque.
    Taut,
}

impl ControllerKind {
    /// Whether the controller needs the relative position Δ (the catenary reference does; the
    /// taut torque does not): decides the stale-position watchdog and MoCap's frame requirement.
    pub fn uses_relative_position(self) -> bool {
        self == ControllerKind::Catenary
    }
}

/// Which relative-position feedback the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeedbackKind {
    /// The latest full-rate (120 Hz) MoCap sample.
    Mocap,
    /// MoCap de-rated to 4 Hz into the Kalman filter with the two accelerometers.
    MocapDeratedKf,
    /// dGPS (mast → reel exit corrected), gated, into the Kalman filter.
    DgpsKf,
}

/// Where the run happens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BackendKind {
    /// The simulated plant in lock step (default).
    #[default]
    Sim,
    /// Real devices in real time (`rig run --devices FILE`, see `experiment::hw`).
    Hw,
}

impl ControllerKind {
    /// The name used in files (`catenary`, `taut`).
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Catenary => "catenary",
            ControllerKind::Taut => "taut",
        }
    }
}

impl FeedbackKind {
    /// The name used in files (`mocap`, `mocap-derated-kf`, `dgps-kf`).
    pub fn as_str(self) -> &'static str {
        match self {
            FeedbackKind::Mocap => "mocap",
            FeedbackKind::MocapDeratedKf => "mocap-derated-kf",
            FeedbackKind::DgpsKf => "dgps-kf",
        }
    }
}

impl BackendKind {
    /// The name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            BackendKind::Sim => "sim",
            BackendKind::Hw => "hw",
        }
    }
}

/// `[filter]`: the Kalman filter's standard deviations, the same keys as `rig estimate --filter`.
/// A missing key takes the paper's tuned value (`reel::estimate::KalmanSigmas::default()`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSection {
    /// Process noise of Δz (m).
    pub sigma_z: Option<f64>,
    /// Process noise of Δż (m/s).
    pub sigma_zdot: Option<f64>,
    /// Process noise of Δz̈ (m/s²).
    pub sigma_zddot: Option<f64>,
    /// Process noise of accelerometer 1's bias (m/s²).
    pub sigma_mu1: Option<f64>,
    /// Process noise of accelerometer 2's bias (m/s²).
    pub sigma_mu2: Option<f64>,
    /// Measurement noise of accelerometer 1 (m/s²).
    pub sigma_acc1: Option<f64>,
    /// Measurement noise of accelerometer 2 (m/s²).
    pub sigma_acc2: Option<f64>,
    /// Measurement noise of a relative-altitude sample (m).
    pub sigma_dgps: Option<f64>,
}

impl Validate for FilterSection {
    fn validate(&self) -> Result<(), InvalidValue> {
        let keys = [
            ("sigma_z", self.sigma_z),
            ("sigma_zdot", self.sigma_zdot),
            ("sigma_zddot", self.sigma_zddot),
            ("sigma_mu1", self.sigma_mu1),
            ("sigma_mu2", self.sigma_mu2),
            ("sigma_acc1", self.sigma_acc1),
            ("sigma_acc2", self.sigma_acc2),
            ("sigma_dgps", self.sigma_dgps),
        ];
        for (key, value) in keys {
            if let Some(v) = value {
                positive(&format!("filter.{key}"), v)?;
            }
        }
        Ok(())
    }
}

/// `[safety]`: the supervisor's limits. Slider limits come from rig.toml.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyConfig {
    /// Above this measured tension the reel pays out (overrides the controller) (N).
    pub tension_limit_n: f64,
    /// Voltage commanded while paying out above the tension limit (V, > 0 pays out).
    pub payout_voltage_v: f64,
    /// Above this measured tension the run stops (N); must be ≥ `tension_limit_n`.
    pub tension_stop_n: f64,
    /// The paid-out length must stay at or above this (m).
    pub min_length_m: f64,
    /// The paid-out length must stay at or below this (m).
    pub max_length_m: f64,
    /// Spool line speed above this is an over-speed (m/s).
    pub max_spool_speed_mps: f64,
    /// Relative position older than this stops the run (s).
    pub relative_position_max_age_s: f64,
    /// Duration of the ramp to neutral in a controlled stop (s).
    pub stop_ramp_s: f64,
    /// Time logged at rest after the stop ramp (s).
    pub stopped_hold_s: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            tension_limit_n: 120.0,
            payout_voltage_v: 6.0,
            tension_stop_n: 200.0,
            min_length_m: 0.5,
            max_length_m: 95.0,
            max_spool_speed_mps: 1.25,
            relative_position_max_age_s: 2.0,
            stop_ramp_s: 4.0,
            stopped_hold_s: 0.5,
        }
    }
}

impl Validate for SafetyConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("safety.tension_limit_n", self.tension_limit_n)?;
        positive("safety.payout_voltage_v", self.payout_voltage_v)?;
        positive("safety.tension_stop_n", self.tension_stop_n)?;
        if self.tension_stop_n < self.tension_limit_n {
            return Err(InvalidValue::new(
                "safety.tension_stop_n",
                format!(
                    "must be ≥ safety.tension_limit_n ({}), got {}",
                    self.tension_limit_n, self.tension_stop_n
                ),
            ));
        }
        non_negative("safety.min_length_m", self.min_length_m)?;
        positive("safety.max_length_m", self.max_length_m)?;
        if self.max_length_m <= self.min_length_m {
            return Err(InvalidValue::new(
                "safety.max_length_m",
                format!("must be > safety.min_length_m ({})", self.min_length_m),
            ));
        }
        positive("safety.max_spool_speed_mps", self.max_spool_speed_mps)?;
        positive(
            "safety.relative_position_max_age_s",
            self.relative_position_max_age_s,
        )?;
        positive("safety.stop_ramp_s", self.stop_ramp_s)?;
        non_negative("safety.stopped_hold_s", self.stopped_hold_s)
    }
}

/// `[rates]`: the loop rates.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RatesConfig {
    /// The tick: plant step, Kalman filter, logging (Hz).
    pub tick_rate_hz: f64,
    /// The reel controller; the tick rate must be a whole multiple of it (Hz).
    pub controller_rate_hz: f64,
    /// MoCap de-rated to this rate for the Kalman filter (Hz).
    pub derated_mocap_rate_hz: f64,
}

impl Default for RatesConfig {
    fn default() -> Self {
        RatesConfig {
            tick_rate_hz: 100.0,
            controller_rate_hz: 50.0,
            derated_mocap_rate_hz: 4.0,
        }
    }
}

impl RatesConfig {
    /// Ticks per controller step.
    pub fn controller_divider(&self) -> u64 {
        (self.tick_rate_hz / self.controller_rate_hz)
            .round()
            .max(1.0) as u64
    }

    /// The tick period (s).
    pub fn tick_period_s(&self) -> f64 {
        1.0 / self.tick_rate_hz
    }
}

impl Validate for RatesConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        positive("rates.tick_rate_hz", self.tick_rate_hz)?;
        positive("rates.controller_rate_hz", self.controller_rate_hz)?;
        positive("rates.derated_mocap_rate_hz", self.derated_mocap_rate_hz)?;
        if self.tick_rate_hz > 10_000.0 {
            return Err(InvalidValue::new(
                "rates.tick_rate_hz",
                "must be ≤ 10000 Hz",
            ));
        }
        let ratio = self.tick_rate_hz / self.controller_rate_hz;
        if ratio < 1.0 || (ratio - ratio.round()).abs() > 1e-9 {
            return Err(InvalidValue::new(
                "rates.controller_rate_hz",
                format!(
                    "the tick rate ({} Hz) must be a whole multiple of it, got {}",
                    self.tick_rate_hz, self.controller_rate_hz
                ),
            ));
        }
        if self.derated_mocap_rate_hz > self.tick_rate_hz {
            return Err(InvalidValue::new(
                "rates.derated_mocap_rate_hz",
                format!("must be ≤ the tick rate ({} Hz)", self.tick_rate_hz),
            ));
        }
        Ok(())
    }
}

/// The kinds of injected fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The spool drive faults: motor torque → 0 and the drive's fault flag set.
    SpoolDrive,
    /// A slider drive faults (`slider` = 1, 2 or 3).
    SliderDrive,
    /// A sensor stops sending for `duration_s` (`sensor`).
    SensorDropout,
    /// A burst of stale and erroneous dGPS messages for `duration_s`.
    DgpsBurst,
    /// The surrogate's datagrams are corrupted for `duration_s`.
    SurrogateCorruption,
}

impl FaultKind {
    /// The name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::SpoolDrive => "spool-drive",
            FaultKind::SliderDrive => "slider-drive",
            FaultKind::SensorDropout => "sensor-dropout",
            FaultKind::DgpsBurst => "dgps-burst",
            FaultKind::SurrogateCorruption => "surrogate-corruption",
        }
    }
}

impl SensorName {
    /// The name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            SensorName::Surrogate => "surrogate",
            SensorName::Mocap => "mocap",
            SensorName::Dgps => "dgps",
            SensorName::Imu1 => "imu1",
            SensorName::Imu2 => "imu2",
        }
    }
}

/// The sensors a dropout can hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SensorName {
    /// The UAV surrogate (load cell and angle).
    Surrogate,
    /// Motion capture.
    Mocap,
    /// The dGPS.
    Dgps,
    /// Accelerometer 1 (MPU-9250).
    Imu1,
    /// Accelerometer 2 (3DM-GX5-25).
    Imu2,
}

/// One `[[faults]]` entry.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// When the fault starts (s since the run start).
    pub at_s: f64,
    /// What happens.
    pub kind: FaultKind,
    /// How long it lasts (s); required for dropouts, bursts and corruption.
    pub duration_s: Option<f64>,
    /// The sensor of a `sensor-dropout`.
    pub sensor: Option<SensorName>,
    /// The slider (1–3) of a `slider-drive` fault.
    pub slider: Option<u8>,
}

impl FaultSpec {
    fn validate_at(&self, index: usize) -> Result<(), InvalidValue> {
        let key = |k: &str| format!("faults[{index}].{k}");
        non_negative(&key("at_s"), self.at_s)?;
        if let Some(d) = self.duration_s {
            positive(&key("duration_s"), d)?;
        }
        let needs_duration = matches!(
            self.kind,
            FaultKind::SensorDropout | FaultKind::DgpsBurst | FaultKind::SurrogateCorruption
        );
        if needs_duration && self.duration_s.is_none() {
            return Err(InvalidValue::new(
                key("duration_s"),
                "required for this kind of fault",
            ));
        }
        match (self.kind, self.sensor, self.slider) {
            (FaultKind::SensorDropout, None, _) => Err(InvalidValue::new(
                key("sensor"),
                "required: surrogate, mocap, dgps, imu1 or imu2",
            )),
            (FaultKind::SliderDrive, _, None) => {
                Err(InvalidValue::new(key("slider"), "required: 1, 2 or 3"))
            }
            (FaultKind::SliderDrive, _, Some(s)) if !(1..=3).contains(&s) => Err(
                InvalidValue::new(key("slider"), format!("must be 1, 2 or 3, got {s}")),
            ),
            _ => Ok(()),
        }
    }
}

/// An experiment file as written (paths still relative to the file).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// The experiment's name (letters, digits, `-`, `_`, `.`): used in folder names.
    pub name: String,
    /// The wave profile, relative to the experiment file.
    pub profile: PathBuf,
    /// The rig file, relative to the experiment file (default `../rig.toml`).
    #[serde(default)]
    pub rig: Option<PathBuf>,
    /// The reel controller.
    pub controller: ControllerKind,
    /// The relative-position feedback.
    pub feedback: FeedbackKind,
    /// Run length (s), default the profile's duration.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// The plant's random seed.
    #[serde(default)]
    pub seed: u64,
    /// Where the run happens.
    #[serde(default)]
    pub backend: BackendKind,
    /// `reel::control::CatenaryParams` overrides.
    #[serde(default)]
    pub catenary: toml::Table,
    /// `reel::control::TautParams` overrides.
    #[serde(default)]
    pub taut: toml::Table,
    /// The Kalman filter's standard deviations.
    #[serde(default)]
    pub filter: FilterSection,
    /// `reel::estimate::GateParams` overrides.
    #[serde(default)]
    pub gate: toml::Table,
    /// The safety supervisor's limits.
    #[serde(default)]
    pub safety: SafetyConfig,
    /// Loop rates.
    #[serde(default)]
    pub rates: RatesConfig,
    /// Injected faults.
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Plant overrides, deep-merged over rig.toml's `[plant]`.
    #[serde(default)]
    pub plant: toml::Table,
    /// Real-time options of hw runs (`[realtime]`, the one schema of [`crate::rt::RealtimeOptions`]).
    #[serde(default)]
    pub realtime: crate::rt::RealtimeOptions,
}

/// The largest seed: TOML integers are 64-bit signed, and every run records its seed in
/// `config.toml`, so seeds are 0 ..= 2^63 − 1 (`rig run --seed`, experiment and campaign files,
/// and a campaign's repeats `seed + repeat` alike).
pub const MAX_SEED: u64 = i64::MAX as u64;

/// The seed of repeat `repeat` of a run seeded `seed` (`seed + repeat`), or `None` above
/// [`MAX_SEED`].
pub fn repeat_seed(seed: u64, repeat: u32) -> Option<u64> {
    seed.checked_add(u64::from(repeat))
        .filter(|&s| s <= MAX_SEED)
}

/// Checks that a run name is usable in a folder name.
pub fn check_name(key: &str, name: &str) -> Result<(), InvalidValue> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(InvalidValue::new(
            key,
            format!(
                "must be 1–100 characters of letters, digits, `-`, `_`, `.` (not starting with `.`), got {name:?}"
            ),
        ))
    }
}

impl Validate for ExperimentFile {
    fn validate(&self) -> Result<(), InvalidValue> {
        check_name("name", &self.name)?;
        if self.profile.as_os_str().is_empty() {
            return Err(InvalidValue::new("profile", "must name a profile file"));
        }
        if let Some(d) = self.duration_s {
            positive("duration_s", d)?;
        }
        self.filter.validate()?;
        self.safety.validate()?;
        self.rates.validate()?;
        self.realtime.validate()?;
        for (i, fault) in self.faults.iter().enumerate() {
            fault.validate_at(i)?;
        }
        Ok(())
    }
}

impl ExperimentFile {
    /// The profile path resolved against the experiment file's folder.
    pub fn profile_path(&self, experiment_file: &Path) -> PathBuf {
        relative_to(experiment_file, &self.profile)
    }

    /// The rig path resolved against the experiment file's folder (default `../rig.toml`).
    pub fn rig_path(&self, experiment_file: &Path) -> PathBuf {
        let rig = self
            .rig
            .clone()
            .unwrap_or_else(|| PathBuf::from("../rig.toml"));
        relative_to(experiment_file, &rig)
    }
}

/// `path` resolved against the folder holding `file` (absolute paths are kept).
pub fn relative_to(file: &Path, path: &Path) -> PathBuf {
    if path.is_absolute() {
        return path.to_owned();
    }
    let folder = file.parent().unwrap_or_else(|| Path::new(""));
    let joined = folder.join(path);
    normalise(&joined)
}

/// Removes `.` and resolvable `..` components (lexically) so that paths print readably.
fn normalise(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                _ => out.push(c),
            },
            other => out.push(other),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

/// Deep-merges `overrides` into `base`: tables merge key by key, anything else replaces.
pub fn deep_merge(base: &mut toml::Table, overrides: &toml::Table) {
    for (key, value) in overrides {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => deep_merge(b, o),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_toml;

    const MINIMAL: &str = r#"
name = "x"
profile = "../waves/still.csv"
controller = "catenary"
feedback = "mocap"
"#;

    fn parse(text: &str) -> Result<ExperimentFile, String> {
        let e: ExperimentFile = parse_toml(text, Path::new("e.toml")).map_err(|e| e.to_string())?;
        e.validate().map_err(|e| e.to_string())?;
        Ok(e)
    }

    #[test]
    fn minimal_file_takes_defaults() {
        let e = parse(MINIMAL).unwrap();
        assert_eq!(e.backend, BackendKind::Sim);
        assert_eq!(e.rates, RatesConfig::default());
        assert_eq!(e.safety, SafetyConfig::default());
        assert_eq!(e.seed, 0);
        assert!(e.faults.is_empty());
        let file = Path::new("profiles/experiments/x.toml");
        assert_eq!(
            e.profile_path(file),
            PathBuf::from("profiles/waves/still.csv")
        );
        assert_eq!(e.rig_path(file), PathBuf::from("profiles/rig.toml"));
    }

    #[test]
    fn unknown_keys_are_named() {
        let err = parse(&format!("{MINIMAL}speed = 3\n")).unwrap_err();
        assert!(err.contains("speed"), "{err}");
        let err = parse(&format!("{MINIMAL}[safety]\ntension_limit = 3\n")).unwrap_err();
        assert!(err.contains("tension_limit"), "{err}");
        let err = parse(&format!("{MINIMAL}[filter]\nsigma_q = 3\n")).unwrap_err();
        assert!(err.contains("sigma_q"), "{err}");
    }

    #[test]
    fn bad_values_are_named() {
        let cases = [
            ("duration_s = -1.0\n", "duration_s"),
            ("[rates]\ntick_rate_hz = 0.0\n", "rates.tick_rate_hz"),
            (
                "[rates]\ncontroller_rate_hz = 30.0\n",
                "rates.controller_rate_hz",
            ),
            ("[safety]\ntension_stop_n = 1.0\n", "safety.tension_stop_n"),
            ("[filter]\nsigma_z = 0.0\n", "filter.sigma_z"),
            (
                "[[faults]]\nat_s = 1.0\nkind = \"sensor-dropout\"\nduration_s = 1.0\n",
                "faults[0].sensor",
            ),
            (
                "[[faults]]\nat_s = 1.0\nkind = \"slider-drive\"\nslider = 4\n",
                "faults[0].slider",
            ),
            (
                "[[faults]]\nat_s = -1.0\nkind = \"spool-drive\"\n",
                "faults[0].at_s",
            ),
        ];
        for (extra, key) in cases {
            let err = parse(&format!("{MINIMAL}{extra}")).unwrap_err();
            assert!(err.contains(&format!("`{key}`")), "{extra}: {err}");
        }
        let err = parse(&MINIMAL.replace("\"x\"", "\"a b\"")).unwrap_err();
        assert!(err.contains("`name`"), "{err}");
        let err = parse(&MINIMAL.replace("\"mocap\"", "\"radar\"")).unwrap_err();
        assert!(err.contains("radar"), "{err}");
    }

    #[test]
    fn deep_merge_merges_tables_and_replaces_values() {
        let mut base: toml::Table =
            toml::from_str("a = 1\n[t]\nx = 1\ny = 2\n[t.u]\nz = 3\n").unwrap();
        let over: toml::Table = toml::from_str("b = 2\n[t]\ny = 5\n[t.u]\nw = 4\n").unwrap();
        deep_merge(&mut base, &over);
        let want: toml::Table =
            toml::from_str("a = 1\nb = 2\n[t]\nx = 1\ny = 5\n[t.u]\nz = 3\nw = 4\n").unwrap();
        assert_eq!(base, want);
    }

    #[test]
    fn paths_resolve_against_the_file() {
        assert_eq!(
            relative_to(Path::new("/a/b/c.toml"), Path::new("../d/e.csv")),
            PathBuf::from("/a/d/e.csv")
        );
        assert_eq!(
            relative_to(Path::new("c.toml"), Path::new("e.csv")),
            PathBuf::from("e.csv")
        );
        assert_eq!(
            relative_to(Path::new("x/c.toml"), Path::new("/abs.csv")),
            PathBuf::from("/abs.csv")
        );
    }
}
