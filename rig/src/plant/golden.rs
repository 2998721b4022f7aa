//! The plant's trajectory against a stored run of the plant as it was before the performance work
//! (commit 9e6f64c: finite-difference forward-kinematics Jacobian, one rotation per use).
//!
//! A 20 s seeded run under heave, pitch and roll together (inside the paper's box, IK per tick
//! warm-started) with a proportional spool controller on the true length. Every 5th tick (20 Hz)
//! logs the whole ground truth, the last sample of every sensor stream and the reel reading.
//!
//! Tolerance: every value within 1e-9 of its channel's scale (the largest magnitude the channel
//! takes over the run), the accelerometers within 1e-8. The forward kinematics stops at
//! constraint residuals of 1e-13 m, so the pose may move by about that much when its solver
//! changes (observed: ≤ 1e-13 of scale, 5e-14 m); the states that follow from the pose move by
//! as little (observed ≤ 1e-10 of scale: the tether's dashpot differences the stretch over 1 ms).
//! The accelerometers difference the pose twice, over the 1 ms sub-step and over their 10 ms
//! sample period, which multiplies a pose error by 1e5 s⁻²: 1e-13 m becomes 1e-8 m/s², 1e-9 of
//! gravity, so their bound is ten times that (observed: ≤ 8.4e-10 of scale). Anything bigger is
//! a change of the model, not of a solver.
//!
//! `plant/golden/trajectory-20s.csv` was written by the pre-change code with
//! `RIG_WRITE_PLANT_GOLDEN=1 cargo test -p rig-core --lib plant::golden -- --ignored`; it is the
//! reference for performance changes and must not be rewritten to make a mismatch pass.

use super::tests::mechanism;
use super::*;
use crate::msg::{Actuation, GroundTruth, SensorBatch};
use crate::psr::{Mechanism, PlatformTarget, Pose};
use ::reel::control::SpoolCommand;

const TICK_S: f64 = 0.01;
const DURATION_S: f64 = 20.0;
const LOG_EVERY: usize = 5;
const SEED: u64 = 7;
/// Allowed difference as a fraction of the channel's scale.
const TOLERANCE: f64 = 1e-9;
/// The same for the accelerometer channels (`imu*`), which difference the pose twice.
const ACCELEROMETER_TOLERANCE: f64 = 1e-8;
const GOLDEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/src/plant/golden/trajectory-20s.csv"
);

/// The commanded motion at time t: three incommensurate sines inside the paper's box.
fn target(t_s: f64) -> PlatformTarget {
    let w = std::f64::consts::TAU;
    PlatformTarget {
        heave_m: 0.9 * (w * t_s / 7.0).sin(),
        pitch_rad: 15f64.to_radians() * (w * t_s / 5.3).sin(),
        roll_rad: 16f64.to_radians() * (w * t_s / 6.1 + 1.0).sin(),
    }
}

fn initial_length_m(m: &Mechanism, config: &PlantConfig) -> f64 {
    let site = Site::place(m, &config.site).unwrap();
    let exit = m.reel_exit_world_m(&m.inverse(&target(0.0)).unwrap().pose);
    let a = site.attachment_m;
    1.03 * ((a[0] - exit.x).powi(2) + (a[1] - exit.y).powi(2) + (a[2] - exit.z).powi(2)).sqrt()
}

/// The channels logged per row, in order.
fn header() -> Vec<String> {
    let mut h: Vec<String> = [
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "roll",
        "pitch",
        "yaw",
        "slider1",
        "slider2",
        "slider3",
        "exit_x",
        "exit_y",
        "exit_z",
        "mast_z",
        "dz",
        "dr",
        "dz_dot",
        "length",
        "stretched",
        "t_top",
        "t_bottom",
        "v_top",
        "arrival",
        "departure",
        "spool_speed",
        "torque",
        "voltage",
        "current",
    ]
    .map(String::from)
    .to_vec();
    for s in [
        "sur_load",
        "sur_angle",
        "mc_uav_z",
        "mc_exit_x",
        "mc_exit_y",
        "mc_exit_z",
        "gps_n",
        "gps_e",
        "gps_d",
        "imu1_x",
        "imu1_y",
        "imu1_z",
        "imu2_x",
        "imu2_y",
        "imu2_z",
        "reel_len",
        "reel_speed",
        "reel_current",
        "reel_departure",
    ] {
        h.push(s.to_string());
    }
    h
}

fn row(truth: &GroundTruth, last: &Last) -> Vec<f64> {
    let t = truth;
    let p: &Pose = &t.pose;
    let mut r = vec![
        t.t_s,
        p.x_m,
        p.y_m,
        p.z_m,
        p.roll_rad,
        p.pitch_rad,
        p.yaw_rad,
    ];
    r.extend_from_slice(&t.sliders_m);
    r.extend_from_slice(&t.reel_exit_m.to_array());
    r.extend_from_slice(&[
        t.mast_top_m.z(),
        t.dz_m,
        t.dr_m,
        t.dz_dot_mps,
        t.length_m,
        t.stretched_length_m,
        t.tension_top_n,
        t.tension_bottom_n,
        t.v_top_n,
        t.arrival_angle_rad,
        t.departure_angle_rad,
        t.spool_speed_mps,
        t.motor_torque_nm,
        t.motor_voltage_v,
        t.motor_current_a,
    ]);
    r.extend_from_slice(&last.values);
    r
}

/// The last sample of each stream so far.
struct Last {
    values: [f64; 19],
}

impl Last {
    fn update(&mut self, b: &SensorBatch) {
        let v = &mut self.values;
        if let Some(s) = b.surrogate.last() {
            v[0] = s.load_n;
            v[1] = s.arrival_angle_rad;
        }
        if let Some(m) = b.mocap.last() {
            v[2] = m.uav_m.z();
            v[3..6].copy_from_slice(&m.reel_exit_m.to_array());
        }
        if let Some(g) = b.dgps.last() {
            v[6..9].copy_from_slice(&g.rel_ned_m.to_array());
        }
        if let Some(s) = b.imu1.last() {
            v[9..12].copy_from_slice(&s.specific_force_mps2.to_array());
        }
        if let Some(s) = b.imu2.last() {
            v[12..15].copy_from_slice(&s.specific_force_mps2.to_array());
        }
        v[15] = b.reel.length_m;
        v[16] = b.reel.spool_speed_mps;
        v[17] = b.reel.motor_current_a;
        v[18] = b.reel.departure_angle_rad.unwrap_or(f64::NAN);
    }
}

/// Runs the seeded 20 s experiment and returns the logged rows.
fn trajectory() -> Vec<Vec<f64>> {
    let m = mechanism();
    let config = PlantConfig::default();
    let setup = PlantSetup {
        mechanism: &m,
        config: &config,
        initial_target: target(0.0),
        initial_length_m: initial_length_m(&m, &config),
    };
    let mut plant = Plant::new(&setup, SEED).unwrap();
    let mut batch = SensorBatch::default();
    let mut last = Last { values: [0.0; 19] };
    let mut previous = m.inverse(&target(0.0)).unwrap().pose;
    let mut rows = Vec::new();
    let ticks = (DURATION_S / TICK_S).round() as usize;
    for k in 1..=ticks {
        let ik = m
            .inverse_from(&target(k as f64 * TICK_S), &previous)
            .unwrap();
        previous = ik.pose;
        let t = plant.truth();
        let wanted_m = 1.03 * t.dr_m.hypot(t.dz_m);
        let command = Actuation {
            slider_setpoints_m: ik.sliders_m,
            spool: SpoolCommand::Voltage {
                volts: 40.0 * (wanted_m - t.length_m),
            },
        };
        plant.advance(TICK_S, &command, &mut batch).unwrap();
        last.update(&batch);
        if k % LOG_EVERY == 0 {
            rows.push(row(plant.truth(), &last));
        }
    }
    rows
}

fn read_golden() -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(GOLDEN).expect("golden trajectory file");
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn trajectory_matches_the_run_before_the_performance_work() {
    let (header_stored, stored) = read_golden();
    assert_eq!(header_stored, header());
    let now = trajectory();
    assert_eq!(now.len(), stored.len());
    let columns = header_stored.len();
    let scale: Vec<f64> = (0..columns)
        .map(|c| stored.iter().map(|r| r[c].abs()).fold(0.0, f64::max))
        .collect();
    let mut worst = vec![0.0f64; columns];
    for (i, (a, b)) in now.iter().zip(&stored).enumerate() {
        assert_eq!(a.len(), columns);
        for c in 0..columns {
            let error = (a[c] - b[c]).abs() / scale[c].max(f64::MIN_POSITIVE);
            worst[c] = worst[c].max(error);
            let tolerance = if header_stored[c].starts_with("imu") {
                ACCELEROMETER_TOLERANCE
            } else {
                TOLERANCE
            };
            assert!(
                error <= tolerance,
                "row {i} (t = {} s) {}: now {} stored {} ({error:.2e} of the channel's scale {})",
                b[0],
                header_stored[c],
                a[c],
                b[c],
                scale[c]
            );
        }
    }
    let report: Vec<String> = (0..columns)
        .map(|c| format!("{} {:.1e}", header_stored[c], worst[c]))
        .collect();
    eprintln!(
        "worst difference per channel (of its scale): {}",
        report.join(", ")
    );
}

/// Writes the reference file; run only on the code the reference is meant to capture.
#[test]
#[ignore = "writes the reference trajectory; see the module docs"]
fn write_golden_trajectory() {
    if std::env::var_os("RIG_WRITE_PLANT_GOLDEN").is_none() {
        return;
    }
    let mut text = header().join(",");
    text.push('\n');
    for r in trajectory() {
        let cells: Vec<String> = r.iter().map(|v| format!("{v:?}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    std::fs::create_dir_all(std::path::Path::new(GOLDEN).parent().unwrap()).unwrap();
    std::fs::write(GOLDEN, text).unwrap();
}
