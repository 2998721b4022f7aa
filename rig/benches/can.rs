//! CAN benchmarks: SLCAN line decoding throughput and one SYNC cycle of the CANopen master with
//! the rig's four drives (spool + three sliders).
//!
//! `cargo bench -p rig-core --bench can -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use canopen::codec::{CobKind, SdoMessage, classify};
use canopen::{
    CanFrame, CanId, DriveRole, DriveScaling, Master, MasterConfig, Metres, NodeConfig, NodeId,
    PowerTarget, RadPerS, Setpoint,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rig::link::can::slcan::{SlcanDecoder, encode_frame};

fn slcan_stream() -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut i = 0u32;
    while bytes.len() < 1 << 20 {
        let f = match i % 4 {
            0 => CanFrame::standard(0x185, &[0x37, 0x02, 1, 2, 3, 4, 5, 6]),
            1 => CanFrame::standard(0x285, &i.to_le_bytes()),
            2 => CanFrame::new(CanId::Extended(0x1234_5678), &[1, 2, 3]).unwrap(),
            _ => CanFrame::standard(0x080, &[]),
        };
        encode_frame(&f, &mut bytes);
        i += 1;
    }
    bytes
}

fn bench_slcan(c: &mut Criterion) {
    let bytes = slcan_stream();
    let mut g = c.benchmark_group("slcan");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("decode_1MiB", |b| {
        b.iter(|| {
            let mut d = SlcanDecoder::new();
            let mut frames = 0u64;
            d.feed(black_box(&bytes), |_| frames += 1);
            frames
        })
    });
    g.finish();
}

/// A master whose four nodes have finished start-up (SDOs answered in place).
fn running_master() -> Master {
    let node = |id, role| NodeConfig {
        node_id: NodeId::new_const(id),
        role,
        scaling: DriveScaling::smartmotor_spool(),
        producer_heartbeat_ms: 100,
        heartbeat_timeout_s: 1e9,
    };
    let mut m = Master::new(MasterConfig {
        nodes: vec![
            node(1, DriveRole::SpoolVelocity),
            node(2, DriveRole::Slider),
            node(3, DriveRole::Slider),
            node(4, DriveRole::Slider),
        ],
        sdo_timeout_s: 1.0,
        sync_period_s: 0.001,
        malformed_limit: 0,
    })
    .unwrap();
    let mut out = Vec::new();
    m.start(0.0, &mut out);
    for _ in 0..40 {
        out.clear();
        m.poll(0.0, &mut out);
        for f in &out {
            let CobKind::SdoRequest(n) = classify(f) else {
                continue;
            };
            let Ok(n) = NodeId::new(n) else { continue };
            let reply = match SdoMessage::decode_request(f) {
                Ok(SdoMessage::UploadRequest { index, subindex }) => SdoMessage::UploadResponse {
                    index,
                    subindex,
                    value: 0xFFFFu32.to_le_bytes(),
                    len: 4,
                },
                Ok(SdoMessage::DownloadRequest {
                    index, subindex, ..
                }) => SdoMessage::DownloadResponse { index, subindex },
                _ => continue,
            };
            m.handle_frame(0.0, &reply.response_frame(n));
        }
    }
    for n in NodeId::all().take(4) {
        m.set_power_target(n, PowerTarget::Enabled);
        let setpoint = if n == NodeId::MIN {
            Setpoint::Velocity(RadPerS(0.1))
        } else {
            Setpoint::Position(Metres(0.1))
        };
        m.set_setpoint(n, setpoint).unwrap();
    }
    m.drain_events();
    m
}

fn bench_master(c: &mut Criterion) {
    let mut m = running_master();
    let tpdos: Vec<CanFrame> = (1..=4u16)
        .flat_map(|n| {
            [
                CanFrame::standard(0x180 + n, &[0x37, 0x02, 0xD2, 0x04, 0, 0, 10, 0]),
                CanFrame::standard(0x280 + n, &[0xCE, 0xFF, 0xFF, 0xFF, 20, 0]),
            ]
        })
        .collect();
    let mut out = Vec::with_capacity(16);
    let mut t = 0.0;
    c.bench_function("master_sync_cycle_4_drives", |b| {
        b.iter(|| {
            t += 0.001;
            for f in &tpdos {
                m.handle_frame(t, black_box(f));
            }
            out.clear();
            m.poll(t, &mut out);
            black_box(m.drain_events());
            out.len()
        })
    });
    assert_eq!(out.len(), 5, "4 RPDOs + SYNC per cycle");
}

criterion_group!(benches, bench_slcan, bench_master);
criterion_main!(benches);
