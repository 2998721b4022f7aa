//! Decoder throughput (bytes per second) for UBX, MIP, NatNet and the surrogate datagram.
//! Run briefly: `cargo bench -p rig-core --bench decoders -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rig::link::{datagram, mip, natnet, ubx};

fn ubx_stream() -> Vec<u8> {
    let faulty = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/relposned_faulty.ubx"
    ))
    .expect("fixture readable");
    let clean = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/relposned_clean.ubx"
    ))
    .expect("fixture readable");
    let mut s = Vec::new();
    while s.len() < 1 << 20 {
        s.extend_from_slice(&clean);
        s.extend_from_slice(&faulty);
    }
    s
}

fn bench_ubx(c: &mut Criterion) {
    let stream = ubx_stream();
    let mut g = c.benchmark_group("ubx");
    g.throughput(Throughput::Bytes(stream.len() as u64));
    g.bench_function("fixtures_mixed_4k_chunks", |b| {
        b.iter(|| {
            let mut d = ubx::UbxDecoder::new();
            let mut n = 0u64;
            for chunk in stream.chunks(4096) {
                d.push(black_box(chunk), &mut |_| n += 1);
            }
            d.finish(&mut |_| n += 1);
            n
        })
    });
    g.finish();
}

fn bench_mip(c: &mut Criterion) {
    let mut stream = Vec::new();
    let mut k = 0.0;
    while stream.len() < 1 << 20 {
        stream.extend(mip::encode_accel([k, -k, 9.81]));
        k += 0.001;
    }
    let mut g = c.benchmark_group("mip");
    g.throughput(Throughput::Bytes(stream.len() as u64));
    g.bench_function("accel_4k_chunks", |b| {
        b.iter(|| {
            let mut d = mip::MipDecoder::new();
            let mut n = 0u64;
            for chunk in stream.chunks(4096) {
                d.push(black_box(chunk), &mut |_| n += 1);
            }
            n
        })
    });
    g.finish();
}

fn bench_natnet(c: &mut Criterion) {
    let frame = natnet::MocapFrame {
        frame_number: 1,
        rigid_bodies: (0..4)
            .map(|id| natnet::RigidBody {
                id,
                position_m: [0.1, 0.2, 0.3],
                orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
                mean_error_m: 0.0001,
                tracking_valid: true,
            })
            .collect(),
        timestamp_s: 1.0,
        transmit_ticks: 2,
    };
    let extras = natnet::FrameExtras {
        marker_sets: 2,
        labeled_markers: 12,
        ..Default::default()
    };
    let bytes = natnet::encode_with(&frame, &extras);
    let mut g = c.benchmark_group("natnet");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("frame_4_bodies", |b| {
        b.iter(|| natnet::decode(black_box(&bytes)).map(|f| f.rigid_bodies.len()))
    });
    g.finish();
}

fn bench_datagram(c: &mut Criterion) {
    let bytes = datagram::encode(&datagram::SurrogateSample {
        sequence: 1,
        sender_time_ns: 2,
        load_n: 3.0,
        arrival_angle_rad: 0.4,
        status: 3,
    });
    let mut g = c.benchmark_group("datagram");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("decode_and_track", |b| {
        let mut t = datagram::SequenceTracker::new();
        b.iter(|| t.receive(black_box(&bytes)).is_ok())
    });
    g.finish();
}

criterion_group!(benches, bench_ubx, bench_mip, bench_natnet, bench_datagram);
criterion_main!(benches);
