//! The hardware backend's per-tick CAN work: one `CanActuators::tick` with the rig's four drives
//! (spool + three sliders) after start-up, over an in-memory bus. Each iteration first queues
//! what the drives send per SYNC (TPDO1 and TPDO2 of each drive) plus a heartbeat of each (more
//! than the real 20–50 ms heartbeat rate), so the tick handles 12 frames, sets 4 setpoints, sends
//! 4 RPDOs + SYNC and fills the readings. Queueing the 12 frames and draining the 5 sent ones
//! (the far end's work) is inside the measured iteration, so the figure is an upper bound.
//!
//! `cargo bench -p rig-core --bench hw_can -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use canopen::codec::{NmtState, heartbeat_frame, tpdo_cob_id};
use canopen::sim::SimDrive;
use canopen::{CanFrame, NodeId};
use criterion::{Criterion, criterion_group, criterion_main};
use rig::config::{Validate, parse_toml};
use rig::experiment::hw::can::{AnyBus, CanActuators, CanPlan, TickStamp};
use rig::experiment::seams::{Actuation, Readings, SpoolCommand};
use rig::experiment::spec::ControllerKind;
use rig::link::can::config::CanConfig;
use rig::link::can::{CanBus, MemoryBus};
use rig::rt::{Clock, MonotonicClock};

const DEVICES: &str = r#"
[can]
slcan = "/dev/null"
[[can.node]]
node_id = 1
role = "spool"
heartbeat_timeout_ms = 1000
[[can.node]]
node_id = 2
role = "slider"
rail = 1
heartbeat_timeout_ms = 1000
[[can.node]]
node_id = 3
role = "slider"
rail = 2
heartbeat_timeout_ms = 1000
[[can.node]]
node_id = 4
role = "slider"
rail = 3
heartbeat_timeout_ms = 1000
"#;

#[derive(serde::Deserialize)]
struct File {
    can: CanConfig,
}

/// Serves four SimDrives on `end` until `stop`; returns the end.
fn serve(mut end: MemoryBus, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<MemoryBus> {
    std::thread::spawn(move || {
        let mut drives: Vec<SimDrive> = NodeId::all()
            .take(4)
            .map(|i| SimDrive::new(i, 0x8C))
            .collect();
        let epoch = Instant::now();
        let mut out = Vec::new();
        while !stop.load(Ordering::Relaxed) {
            if let Ok(Some(f)) = end.receive(Duration::from_millis(1)) {
                for d in &mut drives {
                    d.handle(&f, &mut out);
                }
            }
            for d in &mut drives {
                d.tick(epoch.elapsed().as_secs_f64(), &mut out);
            }
            for f in out.drain(..) {
                let _ = end.send(&f);
            }
        }
        end
    })
}

fn bench_tick(c: &mut Criterion) {
    let file: File = parse_toml(DEVICES, std::path::Path::new("bench.toml")).unwrap();
    file.can.validate().unwrap();
    // A 2 µs tick: the SYNC (half a tick) is due on every iteration.
    let plan = CanPlan::new(&file.can, ControllerKind::Catenary, 2e-6).unwrap();
    let (master_end, drive_end) = MemoryBus::pair();
    let stop = Arc::new(AtomicBool::new(false));
    let server = serve(drive_end, stop.clone());
    let mut can =
        CanActuators::start(AnyBus::Memory(master_end), &plan, &mut |_, _| {}).expect("start-up");
    stop.store(true, Ordering::Relaxed);
    let drive_end = Mutex::new(server.join().unwrap());
    let feedback: Vec<CanFrame> = NodeId::all()
        .take(4)
        .flat_map(|n| {
            [
                CanFrame::standard(tpdo_cob_id(1, n), &[0x37, 0x02, 0xD2, 0x04, 0, 0, 10, 0]),
                CanFrame::standard(tpdo_cob_id(2, n), &[0xCE, 0xFF, 0xFF, 0xFF, 20, 0]),
            ]
        })
        .chain(
            NodeId::all()
                .take(4)
                .map(|n| heartbeat_frame(n, NmtState::Operational)),
        )
        .collect();
    let clock = MonotonicClock::new();
    let mut out = Readings::default();
    let command = Actuation {
        slider_setpoints_m: [0.1, 0.2, 0.3],
        spool: SpoolCommand::Voltage { volts: 2.0 },
    };
    c.bench_function("hw_can_tick_4_drives", |b| {
        b.iter(|| {
            let mut end = drive_end.lock().unwrap();
            for f in &feedback {
                end.send(f).unwrap();
            }
            let stamp = TickStamp {
                newest_datagram_ns: Some(clock.now()),
                clock: &clock,
            };
            can.tick(black_box(&command), stamp, &mut out, &mut |_, _| {});
            while let Ok(Some(f)) = end.receive(Duration::ZERO) {
                black_box(f);
            }
            out.reel.length_m
        })
    });
    assert!(!can.faulted(), "the drives stayed healthy during the bench");
}

criterion_group!(benches, bench_tick);
criterion_main!(benches);
