//! Whole-plant tests: determinism, sensor rates and latencies, gravity at rest, reel equilibria.

use super::sensors::GRAVITY_MPS2;
use super::*;
use crate::msg::{Actuation, DgpsSample, ImuSample, MocapSample, SensorBatch};
use crate::psr::{Mechanism, PlatformTarget};
use crate::rigfile::RigConfig;
use ::reel::control::SpoolCommand;

const TICK_S: f64 = 0.01;

/// The mechanism of the stored `profiles/rig.toml`.
pub(super) fn mechanism() -> Mechanism {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml"));
    RigConfig::load(path).unwrap().mechanism(path).unwrap()
}

/// A tether 3 % longer than the chord at the initial pose: slack, a few newtons.
fn initial_length_m(m: &Mechanism, config: &PlantConfig) -> f64 {
    let site = Site::place(m, &config.site).unwrap();
    let exit = m.reel_exit_world_m(&m.inverse(&PlatformTarget::default()).unwrap().pose);
    let a = site.attachment_m;
    1.03 * ((a[0] - exit.x).powi(2) + (a[1] - exit.y).powi(2) + (a[2] - exit.z).powi(2)).sqrt()
}

fn plant_with(config: &PlantConfig, seed: u64) -> Plant {
    let m = mechanism();
    let setup = PlantSetup {
        mechanism: &m,
        config,
        initial_target: PlatformTarget::default(),
        initial_length_m: initial_length_m(&m, config),
    };
    Plant::new(&setup, seed).unwrap()
}

fn plant(seed: u64) -> Plant {
    plant_with(&PlantConfig::default(), seed)
}

/// Holds the platform where it started and the spool with a constant torque.
fn hold(p: &Plant, newton_metres: f64) -> Actuation {
    Actuation {
        slider_setpoints_m: p.truth().sliders_m,
        spool: SpoolCommand::Torque { newton_metres },
    }
}

/// A heaving command at time t (sliders move together).
fn heave(p0: [f64; 3], t: f64) -> Actuation {
    let dz = 0.3 * (std::f64::consts::TAU * t / 6.0).sin();
    Actuation {
        slider_setpoints_m: p0.map(|s| s + dz),
        spool: SpoolCommand::Voltage { volts: 0.0 },
    }
}

#[derive(Default)]
struct Log {
    batches: Vec<String>,
    surrogate: usize,
    mocap: Vec<MocapSample>,
    dgps: usize,
    imu1: Vec<ImuSample>,
    imu2: usize,
}

fn run(p: &mut Plant, seconds: f64, mut command: impl FnMut(f64) -> Actuation) -> Log {
    let mut log = Log::default();
    let mut batch = SensorBatch::default();
    for _ in 0..(seconds / TICK_S).round() as usize {
        let c = command(p.time_s());
        p.advance(TICK_S, &c, &mut batch).unwrap();
        log.batches.push(format!("{batch:?}"));
        log.surrogate += batch.surrogate.len();
        log.mocap.extend_from_slice(&batch.mocap);
        log.dgps += batch.dgps.len();
        log.imu1.extend_from_slice(&batch.imu1);
        log.imu2 += batch.imu2.len();
    }
    log
}

#[test]
fn same_seed_same_streams_other_seed_other_streams() {
    let (mut a, mut b, mut c) = (plant(11), plant(11), plant(12));
    let p0 = a.truth().sliders_m;
    let la = run(&mut a, 3.0, |t| heave(p0, t));
    let lb = run(&mut b, 3.0, |t| heave(p0, t));
    let lc = run(&mut c, 3.0, |t| heave(p0, t));
    assert_eq!(la.batches, lb.batches);
    assert_eq!(a.truth(), b.truth());
    assert_ne!(la.batches, lc.batches);
    // The physics does not depend on the seed; only the sensors do.
    assert_eq!(a.truth(), c.truth());
}

#[test]
fn changing_one_sensor_leaves_the_others_alone() {
    let mut noisy = PlantConfig::default();
    noisy.imu1.noise_mps2 = 1.0;
    noisy.mocap.rate_hz = 240.0;
    let (mut a, mut b) = (plant(5), plant_with(&noisy, 5));
    let p0 = a.truth().sliders_m;
    let la = run(&mut a, 2.0, |t| heave(p0, t));
    let lb = run(&mut b, 2.0, |t| heave(p0, t));
    assert_ne!(la.imu1, lb.imu1);
    assert_eq!(la.imu2, lb.imu2);
    assert_eq!(la.surrogate, lb.surrogate);
}

#[test]
fn sensor_rates_and_latencies() {
    let mut p = plant(1);
    let hold_torque = hold(&p, 0.0);
    let log = run(&mut p, 10.0, |_| hold_torque);
    // Samples scheduled in [0, 10 s] that have arrived by t = 10 s.
    assert_eq!(log.surrogate, 999); // 100 Hz from 0.01 s, 1 ms latency: t = 10.00 s not yet arrived
    assert_eq!(log.imu1.len(), 1000); // 100 Hz, no latency: t = 0.01 … 10 s
    assert_eq!(log.imu2, 1000);
    assert_eq!(log.mocap.len(), 1199); // 120 Hz, 7 ms latency: t = 10 s not yet arrived
    let missed = 39 - log.dgps; // 4 Hz, 20 ms latency: 0.25 … 9.75 s arrive, minus misses
    assert!(missed <= 3, "{}", log.dgps);
    for (k, m) in log.mocap.iter().enumerate() {
        assert!((m.capture_time_s - (k + 1) as f64 / 120.0).abs() < 1e-9);
        assert!((m.arrival_time_s - m.capture_time_s - 0.007).abs() < 1e-12);
    }
    for (k, s) in log.imu1.iter().enumerate() {
        assert!((s.t_s - (k + 1) as f64 * 0.01).abs() < 1e-9);
    }
}

#[test]
fn mocap_frames_arrive_in_the_tick_after_their_latency() {
    let mut p = plant(1);
    let c = hold(&p, 0.0);
    let mut batch = SensorBatch::default();
    for _ in 0..100 {
        p.advance(TICK_S, &c, &mut batch).unwrap();
        let now = p.time_s();
        for m in &batch.mocap {
            assert!(m.arrival_time_s <= now + 1e-9 && m.arrival_time_s > now - TICK_S - 1e-9);
        }
    }
}

#[test]
fn accelerometers_read_gravity_when_level_and_at_rest() {
    let mut p = plant(2);
    let c = hold(&p, 0.0);
    let log = run(&mut p, 2.0, |_| c);
    let config = PlantConfig::default();
    let n = log.imu1.len() as f64;
    let mean: [f64; 3] = [0, 1, 2].map(|k| {
        log.imu1
            .iter()
            .map(|s| s.specific_force_mps2[k])
            .sum::<f64>()
            / n
    });
    let tolerance = 4.0 * config.imu1.noise_mps2 / n.sqrt();
    assert!(
        (mean[2] - GRAVITY_MPS2 - config.imu1.bias_mps2[2]).abs() < tolerance,
        "{mean:?}"
    );
    assert!(
        (mean[0] - config.imu1.bias_mps2[0]).abs() < tolerance,
        "{mean:?}"
    );
}

#[test]
fn reel_at_rest_under_tension_below_breakaway_does_not_creep() {
    let mut p = plant(3);
    let t = p.truth().tension_bottom_n;
    let r = PlantConfig::default().reel.drum_radius_m;
    assert!(
        r * t < PlantConfig::default().reel.breakaway_friction_nm,
        "{t}"
    );
    let length = p.truth().length_m;
    let c = hold(&p, 0.0);
    run(&mut p, 5.0, |_| c);
    assert_eq!(p.truth().length_m, length);
    assert_eq!(p.truth().spool_speed_mps, 0.0);
}

#[test]
fn taut_torque_mode_reaches_equilibrium() {
    // Reel in with a constant torque: the tether tightens until r·T balances the torque (within
    // the friction band) and the spool stops.
    let mut p = plant(4);
    let torque = -3.0;
    let c = hold(&p, torque);
    run(&mut p, 6.0, |_| c);
    let t = p.truth();
    let reel = PlantConfig::default().reel;
    let balance = t.motor_torque_nm + reel.drum_radius_m * t.tension_bottom_n;
    assert!(t.spool_speed_mps.abs() < 1e-3, "{}", t.spool_speed_mps);
    assert!(
        balance.abs() <= reel.breakaway_friction_nm + 1e-9,
        "{balance}"
    );
    assert!(
        t.tension_bottom_n > 25.0 && t.stretched_length_m > t.length_m,
        "{t:?}"
    );
}

#[test]
fn spool_drive_fault_zeroes_the_torque_and_raises_the_flag() {
    let mut p = plant(5);
    let c = hold(&p, -3.0);
    let mut batch = SensorBatch::default();
    p.advance(TICK_S, &c, &mut batch).unwrap();
    assert!(!batch.reel.drive_fault);
    p.inject(InjectedFault::SpoolDriveFault);
    p.advance(TICK_S, &c, &mut batch).unwrap();
    assert!(batch.reel.drive_fault && p.truth().spool_drive_fault);
    assert_eq!(p.truth().motor_torque_nm, 0.0);
}

#[test]
fn dropouts_and_corruption() {
    let mut p = plant(6);
    let c = hold(&p, 0.0);
    let mut batch = SensorBatch::default();
    p.advance(TICK_S, &c, &mut batch).unwrap();
    p.inject(InjectedFault::SensorDropout {
        sensor: SensorId::Imu2,
        duration_s: 0.495,
    });
    p.inject(InjectedFault::SurrogateCorruption { count: 3 });
    let (mut imu2, mut surrogate, mut corrupted) = (0, 0, 0);
    for _ in 0..50 {
        p.advance(TICK_S, &c, &mut batch).unwrap();
        imu2 += batch.imu2.len();
        surrogate += batch.surrogate.len();
        corrupted += batch.surrogate_corrupted;
    }
    assert_eq!(imu2, 1); // t = 0.02 … 0.50 s dropped, 0.51 s delivered
    assert_eq!(corrupted, 3);
    assert_eq!(surrogate, 47);
    p.advance(TICK_S, &c, &mut batch).unwrap();
    assert_eq!(batch.imu2.len(), 1);
}

#[test]
fn bad_steps_and_commands_are_refused() {
    let mut p = plant(7);
    let mut batch = SensorBatch::default();
    let mut c = hold(&p, 0.0);
    assert!(matches!(
        p.advance(0.0, &c, &mut batch),
        Err(PlantError::BadStep(_))
    ));
    c.slider_setpoints_m[1] = f64::NAN;
    assert!(matches!(
        p.advance(TICK_S, &c, &mut batch),
        Err(PlantError::BadCommand(_))
    ));
    assert_eq!(p.time_s(), 0.0);
}

#[test]
fn setup_errors_are_reported() {
    let m = mechanism();
    let config = PlantConfig::default();
    let setup = PlantSetup {
        mechanism: &m,
        config: &config,
        initial_target: PlatformTarget::default(),
        initial_length_m: -1.0,
    };
    assert!(matches!(Plant::new(&setup, 1), Err(PlantError::Setup(_))));
    let mut bad = PlantConfig::default();
    bad.tether.ea_n = 0.0;
    let setup = PlantSetup {
        config: &bad,
        initial_length_m: 5.0,
        ..setup
    };
    let e = Plant::new(&setup, 1).unwrap_err().to_string();
    assert!(e.contains("plant.tether.ea_n"), "{e}");
}

#[test]
fn dgps_misses_about_1_35_percent_of_epochs_in_a_long_run() {
    let mut p = plant(8);
    let c = hold(&p, 0.0);
    let mut batch = SensorBatch::default();
    let (mut delivered, mut stale, mut jumps) = (0usize, 0usize, 0usize);
    let mut last: Option<DgpsSample> = None;
    for _ in 0..60_000 {
        p.advance(TICK_S, &c, &mut batch).unwrap();
        for m in &batch.dgps {
            delivered += 1;
            if let Some(previous) = last {
                stale += usize::from(m.itow_ms == previous.itow_ms);
                let d = [0, 1, 2].map(|k| m.rel_ned_m[k] - previous.rel_ned_m[k]);
                jumps += usize::from((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() > 1.0);
            }
            last = Some(*m);
        }
    }
    // 600 s at 4 Hz: epochs t = 0.25 … 599.75 s have arrived (600 s has 20 ms latency).
    let missed = 2399 - delivered;
    // Expected 32.4 misses, σ ≈ 5.6.
    assert!((10..=55).contains(&missed), "{missed}");
    assert!(stale > 0 && jumps > 0, "{stale} {jumps}");
}

#[test]
fn accelerometer_follows_the_heave_acceleration() {
    let mut config = PlantConfig::default();
    config.imu2.noise_mps2 = 0.0;
    config.imu2.bias_mps2 = [0.0; 3];
    let mut p = plant_with(&config, 9);
    let p0 = p.truth().sliders_m;
    let mut batch = SensorBatch::default();
    let mut heights = Vec::new();
    let mut readings = Vec::new();
    for _ in 0..800 {
        let c = heave(p0, p.time_s());
        p.advance(TICK_S, &c, &mut batch).unwrap();
        heights.push(p.truth().reel_exit_m[2]);
        readings.push(batch.imu2[0].specific_force_mps2[2]);
    }
    // The boxcar mean acceleration over one sample interval ≈ the second difference of the
    // height over the ticks around it (they differ by O(T·jerk)).
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for k in 50..heights.len() {
        // readings[k]: mean over (kT, (k+1)T]; heights[k]: z((k+1)T).
        let a = (heights[k] - 2.0 * heights[k - 1] + heights[k - 2]) / (TICK_S * TICK_S);
        worst = worst.max((readings[k] - GRAVITY_MPS2 - a).abs());
        peak = peak.max(a.abs());
    }
    assert!(peak > 0.2, "{peak}");
    assert!(worst < 0.01, "{worst}");
}

#[test]
fn the_stored_rig_file_holds_the_documented_defaults() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml"));
    let rig = RigConfig::load(path).unwrap();
    assert_eq!(rig.plant, PlantConfig::default());
}

#[test]
fn site_placement_from_the_stored_mechanism() {
    let m = mechanism();
    let site = Site::place(&m, &PlantConfig::default().site).unwrap();
    assert!((site.bottom_dr_m / site.bottom_dz_m - 0.46).abs() < 1e-12);
    // The platform at its neutral height puts Δz about 1.1 m lower than at the bottom.
    let p = plant(1);
    assert!(
        (site.bottom_dz_m - p.truth().dz_m - 1.1).abs() < 0.05,
        "{site:?} {}",
        p.truth().dz_m
    );
    println!(
        "site: {site:?}; neutral dz {} dr {}",
        p.truth().dz_m,
        p.truth().dr_m
    );
}

#[test]
fn taut_baseline_under_heave_stays_bounded() {
    // Constant reel-in torque while the platform heaves ±0.3 m: the spool pays out and reels in
    // as the tension demands; the tether stays taut with a bounded tension, nothing diverges.
    let mut p = plant(10);
    let p0 = p.truth().sliders_m;
    let mut batch = SensorBatch::default();
    let (mut low, mut high, mut sum, mut n) = (f64::INFINITY, 0.0f64, 0.0, 0.0);
    for k in 0..2000 {
        let mut c = heave(p0, p.time_s());
        c.spool = SpoolCommand::Torque {
            newton_metres: -3.0,
        };
        p.advance(TICK_S, &c, &mut batch).unwrap();
        if k > 300 {
            let t = p.truth().tension_bottom_n;
            (low, high, sum, n) = (low.min(t), high.max(t), sum + t, n + 1.0);
        }
    }
    // On average r·T balances the 3 N·m (30 N at the drum), within the friction band; the
    // stick-slip of the spool on the stiff tether (a lightly damped ≈ 14 Hz mode) swings it
    // widely, as the paper's taut runs did (55.7 N peak to peak), but it stays taut and bounded.
    let mean = sum / n;
    assert!((mean - 30.0).abs() < 3.0, "mean {mean}");
    assert!(low > 0.0 && high < 150.0, "{low} … {high}");
}

/// Tension statistics (sd, p-p) at the reel exit under heave with a constant reel-in torque.
fn taut_heave_tension(config: &PlantConfig) -> (f64, f64) {
    let mut p = plant_with(config, 10);
    let p0 = p.truth().sliders_m;
    let mut batch = SensorBatch::default();
    let mut tensions = Vec::new();
    for k in 0..2000 {
        let mut c = heave(p0, p.time_s());
        c.spool = SpoolCommand::Torque {
            newton_metres: -3.0,
        };
        p.advance(TICK_S, &c, &mut batch).unwrap();
        if k > 300 {
            tensions.push(p.truth().tension_bottom_n);
        }
    }
    let n = tensions.len() as f64;
    let mean = tensions.iter().sum::<f64>() / n;
    let sd = (tensions.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n).sqrt();
    let (low, high) = tensions
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), t| (l.min(*t), h.max(*t)));
    (sd, high - low)
}

#[test]
fn the_axial_dashpot_damps_the_spool_tether_mode() {
    // The quasi-static tether alone leaves the ≈ 14 Hz spool–tether mode with ζ ≈ 0.002; the
    // Kelvin–Voigt dashpot (default τ = 1 ms) must take the swings down, and τ = 0 must be the
    // undamped plant.
    let mut undamped = PlantConfig::default();
    undamped.tether.axial_damping_s = 0.0;
    let (sd_undamped, pp_undamped) = taut_heave_tension(&undamped);
    let (sd_damped, pp_damped) = taut_heave_tension(&PlantConfig::default());
    assert!(
        sd_damped < 0.9 * sd_undamped && pp_damped < pp_undamped,
        "damped sd {sd_damped} p-p {pp_damped} vs undamped sd {sd_undamped} p-p {pp_undamped}"
    );
}

#[test]
fn a_negative_axial_damping_is_refused() {
    let mut config = PlantConfig::default();
    config.tether.axial_damping_s = -1e-3;
    let error = crate::config::Validate::validate(&config)
        .unwrap_err()
        .to_string();
    assert!(error.contains("plant.tether.axial_damping_s"), "{error}");
}
