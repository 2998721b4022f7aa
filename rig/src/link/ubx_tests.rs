use super::*;
use crate::link::ubx_csv;
use proptest::prelude::*;

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures")).join(name)
}

/// The fixture's data lines (header included), comments dropped.
fn fixture_rows(name: &str) -> Vec<String> {
    std::fs::read_to_string(fixture(name))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(str::to_owned)
        .collect()
}

fn decoded_rows(name: &str) -> (Vec<String>, UbxCounters) {
    let bytes = std::fs::read(fixture(name)).unwrap();
    let (fixes, counters) = UbxDecoder::decode_all(&bytes);
    let mut rows = vec![ubx_csv::HEADER.to_owned()];
    rows.extend(fixes.iter().map(ubx_csv::row));
    (rows, counters)
}

#[test]
fn clean_fixture_exactly() {
    let (rows, counters) = decoded_rows("relposned_clean.ubx");
    assert_eq!(rows, fixture_rows("relposned_clean.csv"));
    assert_eq!(counters.relposned, 80);
    assert_eq!(
        counters.garbage_bytes + counters.bad_checksums + counters.truncated,
        0
    );
}

#[test]
fn faulty_fixture_exactly() {
    let (rows, counters) = decoded_rows("relposned_faulty.ubx");
    let want = fixture_rows("relposned_faulty.csv");
    assert_eq!(rows.len(), want.len());
    for (i, (got, want)) in rows.iter().zip(&want).enumerate() {
        assert_eq!(got, want, "row {i}");
    }
    // The stream really is damaged in every way the fixture promises.
    assert!(counters.nmea_sentences > 0, "{counters:?}");
    assert!(counters.other_messages > 0, "{counters:?}");
    assert!(counters.bad_checksums > 0, "{counters:?}");
    assert!(counters.garbage_bytes > 0, "{counters:?}");
}

#[test]
fn faulty_fixture_in_any_chunking() {
    let bytes = std::fs::read(fixture("relposned_faulty.ubx")).unwrap();
    let (whole, _) = UbxDecoder::decode_all(&bytes);
    for chunk in [1, 2, 7, 48, 333] {
        let mut decoder = UbxDecoder::new();
        let mut fixes = Vec::new();
        let mut sink = |e: UbxEvent| {
            if let UbxEvent::RelPosNed(m) = e {
                fixes.push(m);
            }
        };
        for piece in bytes.chunks(chunk) {
            decoder.push(piece, &mut sink);
        }
        decoder.finish(&mut sink);
        assert_eq!(fixes, whole, "chunk {chunk}");
    }
}

/// A message as the decoder produces it (values on the wire's grid, in the decoder's arithmetic).
fn sample(itow_ms: u32) -> RelPosNed {
    wire_grid(RelPosNed {
        version: 0,
        ref_station_id: 7,
        itow_ms,
        rel_n_m: 2.0448,
        rel_e_m: -0.8013,
        rel_d_m: -5.3632,
        acc_n_m: 0.01,
        acc_e_m: 0.01,
        acc_d_m: 0.015,
        gnss_fix_ok: true,
        diff_soln: true,
        rel_pos_valid: true,
        carr_soln: 2,
        is_moving: true,
        ref_pos_miss: false,
        ref_obs_miss: true,
        v1: None,
    })
}

fn wire_grid(msg: RelPosNed) -> RelPosNed {
    decode_relposned(&encode_relposned_payload(&msg)).unwrap()
}

fn decode_one(bytes: &[u8]) -> Vec<RelPosNed> {
    UbxDecoder::decode_all(bytes).0
}

#[test]
fn truncated_frame_then_good_frame() {
    let good = encode_relposned(&sample(1000));
    let mut stream = good[..30].to_vec();
    stream.extend_from_slice(&good);
    let mut decoder = UbxDecoder::new();
    let mut got = Vec::new();
    // Delivered at once, without waiting for the end of the stream.
    decoder.push(&stream, &mut |e| got.push(e));
    assert_eq!(got, vec![UbxEvent::RelPosNed(sample(1000))]);
    // The cut frame's claimed length runs into the good frame: its checksum cannot match.
    assert_eq!(decoder.counters().bad_checksums, 1);
}

#[test]
fn long_cut_frame_does_not_delay_a_good_one() {
    // A header claiming 500 bytes, cut after 10, then a good frame: delivered without waiting
    // for 500 bytes to arrive.
    let mut stream = vec![0xB5, 0x62, 0x01, 0x35, 0xF4, 0x01, 1, 2, 3, 4];
    stream.extend(encode_relposned(&sample(3)));
    let mut decoder = UbxDecoder::new();
    let mut got = Vec::new();
    decoder.push(&stream, &mut |e| got.push(e));
    assert_eq!(got, vec![UbxEvent::RelPosNed(sample(3))]);
    assert_eq!(decoder.counters().truncated, 1);
}

#[test]
fn frame_cut_by_end_of_stream_is_counted() {
    let mut stream = encode_relposned(&sample(1));
    stream.extend(&encode_relposned(&sample(2))[..20]);
    let (fixes, c) = UbxDecoder::decode_all(&stream);
    assert_eq!(fixes, vec![sample(1)]);
    assert_eq!(c.truncated, 1);
}

#[test]
fn broken_checksum_is_dropped_and_counted() {
    let mut frame = encode_relposned(&sample(1000));
    let last = frame.len() - 1;
    frame[last] ^= 0x55;
    frame.extend(encode_relposned(&sample(1250)));
    let (fixes, counters) = UbxDecoder::decode_all(&frame);
    assert_eq!(fixes, vec![sample(1250)]);
    assert_eq!(counters.bad_checksums, 1);
    assert_eq!(counters.bad_frames_since_good, 0);
}

#[test]
fn garbage_since_good_grows_then_resets() {
    let mut d = UbxDecoder::new();
    d.push(&[0x11; 100], &mut |_| {});
    assert_eq!(d.counters().garbage_bytes_since_good, 100);
    d.push(&encode_relposned(&sample(5)), &mut |_| {});
    assert_eq!(d.counters().garbage_bytes_since_good, 0);
    assert_eq!(d.counters().garbage_bytes, 100);
}

#[test]
fn nmea_and_other_messages_skipped() {
    let mut stream =
        b"$GNGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n".to_vec();
    encode_frame_into(0x01, 0x07, &[0u8; 92], &mut stream);
    stream.extend(encode_relposned(&sample(9)));
    let (fixes, c) = UbxDecoder::decode_all(&stream);
    assert_eq!(fixes, vec![sample(9)]);
    assert_eq!(
        (c.nmea_sentences, c.other_messages, c.garbage_bytes),
        (1, 1, 0)
    );
}

#[test]
fn version_1_decodes() {
    let mut msg = sample(77);
    msg.version = 1;
    msg.v1 = Some(RelPosNedV1 {
        rel_length_m: 5.4321,
        rel_heading_rad: heading_rad(12_345_678),
        acc_length_m: 0.02,
        acc_heading_rad: heading_rad(50_000),
        heading_valid: true,
        normalized: false,
    });
    let msg = wire_grid(msg);
    assert_eq!(wire_grid(msg), msg);
    let frame = encode_relposned(&msg);
    assert_eq!(frame.len(), LEN_V1 + 8);
    assert_eq!(decode_one(&frame), vec![msg]);
}

#[test]
fn extreme_positions_keep_their_high_precision_part() {
    // relPos = i32::MIN/MAX cm with the 0.1 mm part at ∓99/+99 is on the wire's grid; the
    // encoder's saturation used to stop at ±i32::MAX cm and drop the HP part (found by the
    // pyubx2 interop test, tests/interop_ubx.rs).
    for (cm, hp) in [
        (i32::MAX, 99i8),
        (i32::MIN, -99),
        (i32::MAX, 0),
        (i32::MIN, -1),
    ] {
        let m = (f64::from(cm) + f64::from(hp) * 0.01) / 100.0;
        assert_eq!(split_metres(m), (cm, hp), "{m} m");
    }
    assert_eq!(split_metres(1e300), (i32::MAX, 99));
    assert_eq!(split_metres(-1e300), (i32::MIN, -99));
    assert_eq!(split_metres(-0.00016), (0, -2));
}

#[test]
fn wrong_length_for_version_is_refused() {
    let mut p = encode_relposned_payload(&sample(1));
    p[0] = 1; // claims version 1 in a 40-byte payload
    assert!(decode_relposned(&p).is_err());
    let mut frame = Vec::new();
    encode_frame_into(CLASS_NAV, ID_RELPOSNED, &p, &mut frame);
    let (fixes, c) = UbxDecoder::decode_all(&frame);
    assert!(fixes.is_empty());
    assert_eq!(c.bad_relposned, 1);
}

fn raw_payload() -> impl Strategy<Value = Vec<u8>> {
    // Canonical version-0 payloads: high-precision parts in −99..=99 with the sign of the cm part.
    (
        any::<u32>(),
        prop::array::uniform3(-2_000_000i32..2_000_000),
        prop::array::uniform3(0u32..10_000_000),
        0u32..0x100,
        any::<u16>(),
    )
        .prop_map(|(itow, tenth_mm, acc, flags, station)| {
            let mut p = vec![0u8; LEN_V0];
            p[2..4].copy_from_slice(&station.to_le_bytes());
            p[4..8].copy_from_slice(&itow.to_le_bytes());
            for (k, t) in tenth_mm.iter().enumerate() {
                let cm = t / 100;
                p[8 + 4 * k..12 + 4 * k].copy_from_slice(&cm.to_le_bytes());
                p[20 + k] = (t - cm * 100) as i8 as u8;
                p[24 + 4 * k..28 + 4 * k].copy_from_slice(&acc[k].to_le_bytes());
            }
            p[36..40].copy_from_slice(&(flags & !0x18 | 0x10).to_le_bytes());
            p
        })
}

proptest! {
    #[test]
    fn wire_bytes_round_trip(payload in raw_payload()) {
        let msg = decode_relposned(&payload).unwrap();
        prop_assert_eq!(encode_relposned_payload(&msg), payload);
        let frame = encode_relposned(&msg);
        prop_assert_eq!(decode_one(&frame), vec![msg]);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600), cut in 0usize..600) {
        let mut d = UbxDecoder::new();
        let cut = cut.min(bytes.len());
        d.push(&bytes[..cut], &mut |_| {});
        d.push(&bytes[cut..], &mut |_| {});
        d.finish(&mut |_| {});
        prop_assert_eq!(d.counters().bytes, bytes.len() as u64);
        prop_assert_eq!(d.pending(), 0);
    }

    #[test]
    fn good_frame_survives_surrounding_garbage(
        before in prop::collection::vec(any::<u8>(), 0..200),
        after in prop::collection::vec(any::<u8>(), 0..200),
    ) {
        // A good frame preceded by garbage that cannot hide it: the garbage holds no sync byte.
        let before: Vec<u8> = before.into_iter().filter(|&b| b != 0xB5).collect();
        let mut stream = before;
        stream.extend(encode_relposned(&sample(42)));
        stream.extend(after);
        let (fixes, _) = UbxDecoder::decode_all(&stream);
        prop_assert_eq!(fixes.first(), Some(&sample(42)));
    }
}

/// The million-case run (`cargo test -p rig-core --lib ubx -- --ignored`): seeded random streams,
/// pure garbage and damaged real frames mixed, in random chunking; no panic, bytes accounted.
#[test]
#[ignore]
fn million_random_streams() {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0b5);
    let good = encode_relposned(&sample(1));
    for _ in 0..1_000_000 {
        let len = rng.random_range(0..200);
        let mut bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        if rng.random_bool(0.5) {
            let at = rng.random_range(0..=bytes.len());
            let mut frame = good.clone();
            let flip = rng.random_range(0..frame.len());
            frame[flip] = rng.random();
            bytes.splice(at..at, frame);
        }
        let mut d = UbxDecoder::new();
        let cut = rng.random_range(0..=bytes.len());
        d.push(&bytes[..cut], &mut |_| {});
        d.push(&bytes[cut..], &mut |_| {});
        d.finish(&mut |_| {});
        assert_eq!(d.pending(), 0);
    }
}

#[test]
fn counters_read_as_text() {
    let c = UbxCounters {
        relposned: 234,
        bad_checksums: 10,
        ..UbxCounters::default()
    };
    let text = c.to_string();
    assert!(text.starts_with("bytes: 0, relposned: 234, "), "{text}");
    assert!(text.contains(", bad_checksums: 10, "), "{text}");
    assert!(!text.contains('{'), "{text}");
}
