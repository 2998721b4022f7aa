//! Summarizing a 240 s run (24,000 rows at 100 Hz): the whole `summarize_dir` (read, metrics,
//! summary.json, summary.md, four SVG plots), and its parts.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use rig::report::run_info::{EndStatus, RunInfo};
use rig::report::{self, Samples, Summary};

/// A plausible 240 s catenary run: waves of 10 s period, noise-like ripples, dGPS at 4 Hz.
fn write_run(dir: &Path, rows: usize) {
    std::fs::create_dir_all(dir).unwrap();
    // The runner's own header: the bench file follows the contract by construction.
    let mut text = rig::experiment::sample::HEADER.to_owned() + "\n";
    for i in 0..rows {
        let t = i as f64 * 0.01;
        let w = (std::f64::consts::TAU * t / 10.0).sin();
        let ripple = (t * 37.0).sin() * 0.01;
        let dz = 5.0 + 0.8 * w;
        let model = 5.9 + 0.9 * w;
        let dgps = if i % 25 == 0 {
            format!("{:.5}", dz + ripple)
        } else {
            String::new()
        };
        let gate = if i % 25 == 0 { "accepted" } else { "" };
        let mocap = if i % 5 == 0 {
            format!("{dz:.5}")
        } else {
            String::new()
        };
        let mode = if i + 200 < rows { "run" } else { "stopping" };
        let v = |x: f64| format!("{x:.6}");
        let cells = [
            format!("{t:.2}"),
            v(0.8 * w),
            v(3.0 * w),
            v(2.0 * w),
            v(1.1),
            v(1.2),
            v(1.3),
            v(1.1),
            v(1.2),
            v(1.3),
            v(dz),
            v(2.3),
            v(0.5 * w),
            v(model + ripple),
            v(0.5 * w),
            v(2.0 * w),
            v(0.2),
            v(0.5),
            v(2.0 + ripple),
            v(58.0 + w),
            v(2.4 + 10.0 * ripple),
            v(2.4),
            v(2.6),
            v(58.5),
            v(-4.0),
            mocap.clone(),
            mocap,
            dgps.clone(),
            gate.into(),
            dgps,
            v(ripple),
            v(-ripple),
            v(dz + 0.3 * ripple),
            v(0.5 * w),
            v(0.1),
            v(0.0),
            v(0.0),
            v(dz + ripple),
            v(dz),
            v(0.5 * w),
            v(2.3),
            v(model),
            v(model),
            v(ripple),
            v(1.0),
            v(if w.abs() > 0.95 { 1.0 } else { 0.0 }),
            v(10.0),
            v(1.0),
            v(model),
            v(2.35),
            v(58.0),
            v(65.0),
            mode.into(),
            v(0.0),
        ];
        let _ = writeln!(text, "{}", cells.join(","));
    }
    std::fs::write(dir.join("samples.csv"), text).unwrap();
}

fn bench(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-report-240s");
    write_run(&dir, 24_000);
    let csv = dir.join("samples.csv");
    let samples = Samples::read(&csv).unwrap();
    let mut group = c.benchmark_group("report");
    group.sample_size(10);
    group.bench_function("summarize_dir 240 s (24,000 rows)", |b| {
        b.iter(|| report::summarize_dir(&dir).unwrap())
    });
    group.bench_function("read samples.csv 24,000 rows", |b| {
        b.iter(|| Samples::read(&csv).unwrap())
    });
    group.bench_function("csv records only (baseline)", |b| {
        b.iter(|| {
            let mut reader = csv::Reader::from_path(&csv).unwrap();
            let mut record = csv::ByteRecord::new();
            let mut cells = 0usize;
            while reader.read_byte_record(&mut record).unwrap() {
                cells += record.len();
            }
            cells
        })
    });
    group.bench_function("metrics 24,000 rows", |b| {
        b.iter(|| {
            Summary::compute(
                &samples,
                RunInfo::default(),
                EndStatus::Unknown,
                report::DEFAULT_SETTLING_S,
            )
        })
    });
    let plots = dir.join("plots");
    group.bench_function("four SVG plots 24,000 rows", |b| {
        b.iter(|| report::plots::write_run_plots(&samples, &plots).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
