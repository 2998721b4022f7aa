use super::*;
use proptest::prelude::*;

/// A frame packed with Python's `struct` from the NatNet 3.1 layout (independent of the encoder):
/// frame 4711; one marker set "uav" (2 markers); 1 unlabeled marker; rigid bodies 1 (tracked,
/// at (0.5, 1.25, −2), identity, error 0.001) and 2 (untracked); a skeleton of one bone; one
/// labeled marker; one force plate (1 channel × 2 frames); no devices; timestamp 12.5 s;
/// transmit 123456789.
const HAND_PACKED: &str = "07002201671200000100000075617600020000000000803f0000004000004040000080400000a0400000c040010000000000e040000000410000104102000000010000000000003f0000a03f000000c00000000000000000000000000000803f6f12833a010002000000000040bf000040400000003e0000003f0000003f0000003f0000003f000000000000010000000900000001000000010001000000803f0000803f0000803f0000000000000000000000000000803f00000000010001000000030000000000803f00000040000040400ad7233c000017b7d138010000000000000001000000020000000000803f0000004000000000000000000000000000000000000029400100000000000000020000000000000015cd5b0700000000000000000000";

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

#[test]
fn hand_packed_frame() {
    let f = decode(&hex(HAND_PACKED)).unwrap();
    assert_eq!(f.frame_number, 4711);
    assert_eq!(f.timestamp_s, 12.5);
    assert_eq!(f.transmit_ticks, 123_456_789);
    assert_eq!(f.rigid_bodies.len(), 2);
    let rb = f.rigid_bodies[0];
    assert_eq!(rb.id, 1);
    assert_eq!(rb.position_m, [0.5, 1.25, -2.0]);
    assert_eq!(rb.orientation_xyzw, [0.0, 0.0, 0.0, 1.0]);
    assert_eq!(rb.mean_error_m, f64::from(0.001f32));
    assert!(rb.tracking_valid);
    assert_eq!(f.rigid_bodies[1].id, 2);
    assert!(!f.rigid_bodies[1].tracking_valid);
}

#[test]
fn every_cut_of_the_hand_packed_frame_is_an_error() {
    let bytes = hex(HAND_PACKED);
    // Re-label the length so that only the missing bytes are wrong.
    for cut in 4..bytes.len() - 4 {
        let mut b = bytes[..cut].to_vec();
        let len = (cut - 4) as u16;
        b[2..4].copy_from_slice(&len.to_le_bytes());
        assert!(decode(&b).is_err(), "cut at {cut}");
    }
}

fn frame(n: i32) -> MocapFrame {
    MocapFrame {
        frame_number: n,
        rigid_bodies: vec![RigidBody {
            id: 3,
            position_m: [0.25, -1.5, 4.0],
            orientation_xyzw: [0.0, 0.5, 0.5, 0.5],
            mean_error_m: 0.0005f32 as f64,
            tracking_valid: true,
        }],
        timestamp_s: 1.0 / 120.0,
        transmit_ticks: 99,
    }
}

#[test]
fn other_messages_and_bad_lengths() {
    let mut b = encode(&frame(1));
    b[0] = 8;
    assert_eq!(decode(&b), Err(NatNetError::NotFrame(8)));
    let b = encode(&frame(1));
    assert!(matches!(
        decode(&b[..b.len() - 1]),
        Err(NatNetError::BadLength { .. })
    ));
    assert!(matches!(decode(&[7]), Err(NatNetError::BadLength { .. })));
}

#[test]
fn hostile_count_is_refused_without_allocating() {
    let mut b = encode(&frame(1));
    // The marker-set count (payload bytes 4..8) set to i32::MAX.
    b[8..12].copy_from_slice(&i32::MAX.to_le_bytes());
    assert!(matches!(decode(&b), Err(NatNetError::BadCount { .. })));
    b[8..12].copy_from_slice(&(-1i32).to_le_bytes());
    assert!(matches!(decode(&b), Err(NatNetError::BadCount { .. })));
}

fn f32_grid(x: f64) -> f64 {
    f64::from(x as f32)
}

proptest! {
    #[test]
    fn round_trip_with_any_extra_sections(
        n in any::<i32>(),
        bodies in prop::collection::vec((any::<i32>(), prop::array::uniform3(-100.0f64..100.0), any::<bool>()), 0..8),
        ms in 0u8..4, um in 0u8..4, sk in 0u8..3, lm in 0u8..5, fp in 0u8..3,
        t in any::<f64>(), tx in any::<u64>(),
    ) {
        let f = MocapFrame {
            frame_number: n,
            rigid_bodies: bodies.iter().map(|&(id, p, ok)| RigidBody {
                id,
                position_m: p.map(f32_grid),
                orientation_xyzw: [0.0, 0.0, 0.6f32 as f64, 0.8f32 as f64],
                mean_error_m: 0.001f32 as f64,
                tracking_valid: ok,
            }).collect(),
            timestamp_s: t,
            transmit_ticks: tx,
        };
        let extras = FrameExtras { marker_sets: ms, unlabeled_markers: um, skeletons: sk, labeled_markers: lm, force_plates: fp };
        let d = decode(&encode_with(&f, &extras)).unwrap();
        prop_assert_eq!(d.frame_number, f.frame_number);
        prop_assert_eq!(&d.rigid_bodies, &f.rigid_bodies);
        prop_assert_eq!(d.timestamp_s.to_bits(), t.to_bits());
        prop_assert_eq!(d.transmit_ticks, tx);
    }

    #[test]
    fn arbitrary_bytes_never_panic(mut bytes in prop::collection::vec(any::<u8>(), 0..400), fix_header in any::<bool>()) {
        if fix_header && bytes.len() >= 4 {
            bytes[0] = 7;
            bytes[1] = 0;
            let len = (bytes.len() - 4) as u16;
            bytes[2..4].copy_from_slice(&len.to_le_bytes());
        }
        let _ = decode(&bytes);
    }

    #[test]
    fn damaged_real_frame_never_panics(at in 4usize..290, byte in any::<u8>()) {
        let mut b = hex(HAND_PACKED);
        let at = at.min(b.len() - 1);
        b[at] = byte;
        let _ = decode(&b);
    }
}

/// The million-case run (`cargo test -p rig-core --lib natnet -- --ignored`): random damage to a
/// real frame with its header kept consistent.
#[test]
#[ignore]
fn million_damaged_frames() {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1511);
    let good = hex(HAND_PACKED);
    for _ in 0..1_000_000 {
        let mut b = good.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(4..b.len());
            b[at] = rng.random();
        }
        b.truncate(rng.random_range(4..=b.len()));
        let len = (b.len() - 4) as u16;
        b[2..4].copy_from_slice(&len.to_le_bytes());
        let _ = decode(&b);
    }
}
