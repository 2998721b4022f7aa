//! The samples.csv writer and `rig estimate`: formatting 24 000 rows (a 240 s run) with the
//! logger's [`RowFormatter`], the float text itself ([`rig::decimal`] against `core::fmt`), and
//! `rig estimate` over 600 s (60 000 rows) as a whole process.

mod estimate_trace;

use std::hint::black_box;
use std::io::Write as _;

use criterion::{Criterion, criterion_group, criterion_main};
use rig::decimal::Decimal;
use rig::experiment::sample::{GateLabel, RowFormatter, SampleRow};
use rig::frame::RelativePosition;

/// A plausible simulated catenary row at tick `i` (every column filled as in a sim run).
fn row(i: usize) -> SampleRow {
    let t = i as f64 * 0.01;
    let w = (std::f64::consts::TAU * t / 10.0).sin();
    let some = |x: f64| Some(x);
    SampleRow {
        t_s: t,
        cmd_heave_m: 0.8 * w,
        cmd_pitch_deg: 0.0,
        cmd_roll_deg: 0.0,
        slider_set_m: [2.1 + 0.3 * w; 3],
        slider_m: [2.1 + 0.29 * w; 3],
        true_dz_m: some(5.0 + 0.8 * w),
        true_dr_m: some(3.0 + 0.01 * w),
        true_dz_dot_mps: some(0.5 * w),
        length_m: 5.9 + 0.9 * w,
        spool_speed_mps: 0.4 * w,
        motor_voltage_v: some(3.0 * w),
        motor_torque_nm: some(0.2 * w),
        motor_current_a: 1.5 * w,
        load_n: some(2.0 + 0.1 * w),
        arrival_angle_deg: some(60.0 + w),
        tension_n: some(2.1 + 0.1 * w),
        true_tension_top_n: some(2.0 + 0.1 * w),
        true_tension_bottom_n: some(1.5 + 0.1 * w),
        true_arrival_angle_deg: some(61.0 + w),
        true_departure_angle_deg: some(20.0 + w),
        mocap_dz_m: some(5.0 + 0.8 * w),
        mocap_dr_m: some(3.0),
        dgps_raw_dz_m: i.is_multiple_of(25).then_some(5.0 + 0.8 * w),
        dgps_gate: i.is_multiple_of(25).then_some(GateLabel::Accepted),
        dgps_dz_m: i.is_multiple_of(25).then_some(5.0 + 0.8 * w),
        acc1_mps2: some(-0.3 * w),
        acc2_mps2: some(-0.02 * w),
        est_dz_m: some(5.0 + 0.8 * w),
        est_dz_dot_mps: some(0.5 * w),
        est_dz_ddot_mps2: some(-0.3 * w),
        est_mu1_mps2: some(1e-5 * w),
        est_mu2_mps2: some(-3e-6 * w),
        foh_dz_m: some(5.0 + 0.8 * w),
        feedback_dz_m: some(5.0 + 0.8 * w),
        feedback_dz_dot_mps: some(0.5 * w),
        feedback_dr_m: some(3.0),
        ref_length_m: some(5.9 + 0.9 * w),
        cmd_length_m: some(5.9 + 0.9 * w),
        length_error_m: some(1e-4 * w),
        alpha: some(0.2),
        low_pass_active: Some(true),
        kp: some(240.0),
        kd: some(2.0),
        theory_reference: Some(RelativePosition {
            dr_m: 3.0,
            dz_m: 5.0 + 0.8 * w,
        }),
        model_length_m: some(5.9 + 0.9 * w),
        theory_tension_n: some(2.0 + 0.1 * w),
        theory_arrival_angle_deg: some(61.0 + w),
        geometric_angle_deg: some(59.0 + w),
        mode: Default::default(),
        tick_lateness_s: 0.0,
    }
}

fn bench_rows(c: &mut Criterion) {
    let rows: Vec<SampleRow> = (0..24_000).map(row).collect();
    let mut group = c.benchmark_group("samples.csv");
    group.sample_size(20);
    group.bench_function("format 24000 rows (240 s)", |b| {
        let mut f = RowFormatter::default();
        b.iter(|| {
            let mut bytes = 0;
            for r in &rows {
                bytes += f.format(black_box(r)).len();
            }
            bytes
        });
    });
    let values: Vec<f64> = rows.iter().map(|r| r.length_m).collect();
    group.bench_function("Decimal::push_display 24000 values", |b| {
        let (mut d, mut out) = (Decimal::default(), Vec::with_capacity(1 << 20));
        b.iter(|| {
            out.clear();
            for &x in &values {
                d.push_display(&mut out, black_box(x));
            }
            out.len()
        });
    });
    group.bench_function("core::fmt {} 24000 values", |b| {
        let mut out = Vec::with_capacity(1 << 20);
        b.iter(|| {
            out.clear();
            for &x in &values {
                let _ = write!(out, "{}", black_box(x));
            }
            out.len()
        });
    });
    group.finish();
}

fn bench_estimate(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("rig-bench-estimate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("trace.csv");
    std::fs::write(&input, estimate_trace::trace_600s()).unwrap();
    let output = dir.join("out.csv");
    let mut group = c.benchmark_group("rig estimate");
    group.sample_size(20);
    group.bench_function("600 s (60000 rows), whole process", |b| {
        b.iter(|| {
            let status = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
                .args(["estimate", "--input"])
                .arg(&input)
                .arg("--output")
                .arg(&output)
                .status()
                .unwrap();
            assert!(status.success());
        });
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_rows, bench_estimate);
criterion_main!(benches);
