//! The per-tick cost of `rig plant`'s CAN handling (`plant_process::DriveBus::service`): the
//! four simulated drives behind the SLCAN adapter, configured and enabled by our master.
//!
//! * `sync_cycle`: a tick that receives one SYNC cycle from the host (4 RPDO lines + SYNC,
//!   ≈ 110 bytes) and answers with 8 TPDO lines (+ heartbeats when due);
//! * `idle_tick`: a tick with no input (9 of 10 ticks at 1 kHz with a 10 ms SYNC).
//!
//! `cargo bench -p rig-core --bench plant_can -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use canopen::{CanFrame, Master, NodeId, PowerTarget};
use criterion::{Criterion, criterion_group, criterion_main};
use rig::link::can::slcan::{SlcanDecoder, SlcanLine, encode_frame};
use rig::plant::PlantConfig;
use rig::plant_process::{DriveBus, DriveState, DriveUnits};

/// The drives after our master's start-up and enable, and the bytes of one SYNC cycle.
fn running_bus() -> (DriveBus, Vec<u8>, DriveState) {
    let mut bus = DriveBus::new(DriveUnits::for_plant(&PlantConfig::default()));
    let config = bus.devices_section("bench").master_config().unwrap();
    let mut master = Master::new(config).unwrap();
    let state = DriveState {
        spool_position_rad: 60.0,
        sliders_m: [0.8, 0.9, 1.0],
        ..DriveState::default()
    };
    let mut out = Vec::new();
    bus.service(0.0, &state, b"S6\rO\r", &mut out);
    let mut frames: Vec<CanFrame> = Vec::new();
    master.start(0.0, &mut frames);
    for n in NodeId::all().take(4) {
        master.set_power_target(n, PowerTarget::Enabled);
    }
    let mut decoder = SlcanDecoder::new();
    let mut t = 0.0;
    let mut cycle = Vec::new();
    for _ in 0..2000 {
        master.poll(t, &mut frames);
        let mut bytes = Vec::new();
        for f in frames.drain(..) {
            encode_frame(&f, &mut bytes);
        }
        out.clear();
        bus.service(t, &state, &bytes, &mut out);
        decoder.feed(&out, |l| {
            if let SlcanLine::Frame(f, _) = l {
                master.handle_frame(t, &f);
            }
        });
        if bytes.windows(6).any(|w| w == b"t0800\r") {
            cycle = bytes; // the latest SYNC cycle (RPDOs + SYNC)
        }
        t += 0.001;
    }
    let text = String::from_utf8_lossy(&cycle).into_owned();
    for rpdo in ["t201", "t202", "t203", "t204"] {
        assert!(
            text.contains(rpdo),
            "a SYNC cycle with four RPDOs: {text:?}"
        );
    }
    (bus, cycle, state)
}

fn bench_ticks(c: &mut Criterion) {
    let (mut bus, cycle, state) = running_bus();
    let mut out = Vec::with_capacity(4096);
    let mut t = 10.0;
    let mut g = c.benchmark_group("plant_can");
    g.bench_function("sync_cycle", |b| {
        b.iter(|| {
            out.clear();
            t += 0.01;
            bus.service(t, &state, black_box(&cycle), &mut out);
            out.len()
        })
    });
    g.bench_function("idle_tick", |b| {
        b.iter(|| {
            out.clear();
            t += 0.001;
            bus.service(t, &state, black_box(&[]), &mut out);
            out.len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_ticks);
criterion_main!(benches);
