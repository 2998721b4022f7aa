//! A 240 s closed-loop surrogate run on the simulated plant, logging included (the issue's
//! target: ≥ 300× faster than real time, i.e. < 0.8 s in release).
//!
//! `cargo bench -p rig-core --bench run -- --warm-up-time 1 --measurement-time 3`

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};
use rig::config::load_validated;
use rig::experiment::ExperimentFile;
use rig::experiment::campaign::PlannedRun;
use rig::experiment::execute::{ExecOptions, RigBuilder, execute, resolve};
use rig::experiment::sim::SimBuilder;

fn planned(file: &str) -> PlannedRun {
    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../profiles/experiments")
        .join(file);
    let mut experiment: ExperimentFile = load_validated(&source).expect("stored experiment");
    experiment.duration_s = Some(240.0);
    PlannedRun {
        run_name: experiment.name.clone(),
        source,
        experiment,
        repeat: 0,
    }
}

fn bench_run(c: &mut Criterion) {
    let out = std::env::temp_dir().join(format!("rig-bench-run-{}", std::process::id()));
    let stop = AtomicBool::new(false);
    let mut group = c.benchmark_group("run");
    group.sample_size(10);
    for file in [
        "heave-only-catenary.toml",
        "hpr-2-catenary-kf.toml",
        "heave-only-taut.toml",
    ] {
        let p = planned(file);
        let run = resolve(&p, None).expect("resolves");
        group.bench_function(format!("240 s {}", p.run_name), |b| {
            b.iter(|| {
                let prepared = SimBuilder.prepare(&run).expect("prepares");
                let options = ExecOptions {
                    out_dir: &out,
                    stamp: Some("bench"),
                    command_line: &[],
                    stop_flag: &stop,
                };
                let record = execute(&run, prepared, &options, &mut |_| {}).expect("runs");
                let _ = std::fs::remove_dir_all(&record.dir);
                record.result.ticks
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&out);
}

criterion_group!(benches, bench_run);
criterion_main!(benches);
