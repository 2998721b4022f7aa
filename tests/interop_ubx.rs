//! Interop: our UBX-NAV-RELPOSNED codec (`rig::link::ubx`) against the independent peer pyubx2
//! (pinned in tests/peers/requirements.txt), driven through `tests/peers/ubx_peer.py`.
//!
//! 1. Our encoder → pyubx2: seeded random messages over the whole field ranges (negative values,
//!    i32/u32 limits, high-precision parts at ±99, every flag bit, versions 0 and 1) are encoded
//!    with `encode_relposned` into a file; pyubx2's `UBXReader` decodes it and prints every field;
//!    each is compared exactly at the message's resolution (0.1 mm, 1e-5 deg, 1 ms).
//! 2. pyubx2 → our decoder: the peer builds NAV-RELPOSNED frames with `UBXMessage(..., GET, ...)`
//!    from seeded raw values, interleaved with NAV-PVT/NAV-STATUS/NAV-POSLLH and NMEA sentences;
//!    our streaming decoder, fed in random chunks, must deliver exactly the expected events.
//!
//! pyubx2's units: relPosN/E/D/Length in cm with the HP part added (`cm + hp·0.01`), accuracies
//! in mm (`raw·0.1`), headings in degrees (`raw·1e-5`), every scaled value rounded to 12 decimals.
//!
//! Skips (prints "SKIPPED: pyubx2 not available" and passes) when python3 or pyubx2 is missing,
//! unless RIG_REQUIRE_PEERS=1. Every peer run has a timeout.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rig::link::ubx::{RelPosNed, RelPosNedV1, UbxDecoder, UbxEvent, encode_relposned};
use serde_json::Value;

const MESSAGES: usize = 400;
const PEER_TIMEOUT: Duration = Duration::from_secs(15);

fn peer_available() -> bool {
    common::require_peer("pyubx2, pynmeagps", "pyubx2")
}

/// Runs the peer with `args`, stdout to `out` (a file: no pipe to deadlock), bounded in time;
/// returns stdout's JSON lines.
fn run_peer(args: &[&str], out: &Path) -> Vec<Value> {
    let script = common::repo_root().join("tests/peers/ubx_peer.py");
    let mut child = Command::new("python3")
        .arg(script)
        .args(args)
        .stdout(Stdio::from(std::fs::File::create(out).unwrap()))
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 starts");
    let end = Instant::now() + PEER_TIMEOUT;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("ubx_peer.py {args:?} did not finish within {PEER_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "ubx_peer.py {args:?} failed: {err}");
    std::fs::read_to_string(out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("peer prints JSON lines"))
        .collect()
}

/// Raw wire integers of one message (what both directions compare against).
#[derive(Debug, Clone, Copy, Default)]
struct Raw {
    version: u8,
    ref_station_id: u16,
    itow_ms: u32,
    /// relPosN/E/D/Length, cm.
    cm: [i32; 4],
    /// relPosHPN/E/D/Length, 0.1 mm.
    hp: [i8; 4],
    /// accN/E/D/Length, 0.1 mm.
    acc: [u32; 4],
    /// relPosHeading, 1e-5 deg.
    heading: i32,
    /// accHeading, 1e-5 deg.
    acc_heading: u32,
    flags: u32,
}

impl Raw {
    /// relPos in 0.1 mm (cm and HP part combined).
    fn pos_units(&self, i: usize) -> i64 {
        i64::from(self.cm[i]) * 100 + i64::from(self.hp[i])
    }
}

/// Mostly uniform over the whole range, one time in five a limit (or 0, ±1).
fn pick_i32(rng: &mut ChaCha8Rng, limits: &[i32]) -> i32 {
    if rng.random_range(0..5) == 0 {
        limits[rng.random_range(0..limits.len())]
    } else {
        rng.random()
    }
}

fn pick_u32(rng: &mut ChaCha8Rng) -> u32 {
    match rng.random_range(0..10) {
        0 => 0,
        1 => u32::MAX,
        2 => 1,
        _ => rng.random(),
    }
}

fn pick_hp(rng: &mut ChaCha8Rng) -> i8 {
    match rng.random_range(0..5) {
        0 => [-99, 99, -1, 0, 1][rng.random_range(0..5)],
        _ => rng.random_range(-99..=99),
    }
}

fn random_raw(rng: &mut ChaCha8Rng, version: u8) -> Raw {
    let cm_limits = [i32::MIN, i32::MAX, -1, 0, 1];
    let mut raw = Raw {
        version,
        ref_station_id: rng.random(),
        itow_ms: pick_u32(rng),
        heading: pick_i32(rng, &[i32::MIN, i32::MAX, -18_000_000, 36_000_000]),
        acc_heading: pick_u32(rng),
        flags: rng.random_range(0..if version == 1 { 1 << 10 } else { 1 << 8 }),
        ..Raw::default()
    };
    for i in 0..4 {
        raw.cm[i] = pick_i32(rng, &cm_limits);
        // The encoder writes both parts with one sign: draw the HP part with the cm part's sign
        // so that the limits ±99 reach the wire as drawn (also at i32::MIN/MAX cm).
        let hp = pick_hp(rng);
        raw.hp[i] = if raw.cm[i] < 0 {
            -hp.abs()
        } else if raw.cm[i] > 0 {
            hp.abs()
        } else {
            hp
        };
        raw.acc[i] = pick_u32(rng);
    }
    raw
}

fn metres(raw: &Raw, i: usize) -> f64 {
    (f64::from(raw.cm[i]) + f64::from(raw.hp[i]) * 0.01) / 100.0
}

fn deg_1e5_to_rad(v: f64) -> f64 {
    (v * 1e-5).to_radians()
}

/// The message our encoder is given for the raw values.
fn message(raw: &Raw) -> RelPosNed {
    let bit = |n: u32| raw.flags & (1 << n) != 0;
    RelPosNed {
        version: raw.version,
        ref_station_id: raw.ref_station_id,
        itow_ms: raw.itow_ms,
        rel_n_m: metres(raw, 0),
        rel_e_m: metres(raw, 1),
        rel_d_m: metres(raw, 2),
        acc_n_m: f64::from(raw.acc[0]) / 10_000.0,
        acc_e_m: f64::from(raw.acc[1]) / 10_000.0,
        acc_d_m: f64::from(raw.acc[2]) / 10_000.0,
        gnss_fix_ok: bit(0),
        diff_soln: bit(1),
        rel_pos_valid: bit(2),
        carr_soln: ((raw.flags >> 3) & 0b11) as u8,
        is_moving: bit(5),
        ref_pos_miss: bit(6),
        ref_obs_miss: bit(7),
        v1: (raw.version == 1).then(|| RelPosNedV1 {
            rel_length_m: metres(raw, 3),
            rel_heading_rad: deg_1e5_to_rad(f64::from(raw.heading)),
            acc_length_m: f64::from(raw.acc[3]) / 10_000.0,
            acc_heading_rad: deg_1e5_to_rad(f64::from(raw.acc_heading)),
            heading_valid: bit(8),
            normalized: bit(9),
        }),
    }
}

/// A float pyubx2 printed as its repr string.
fn float(v: &Value, key: &str) -> f64 {
    let s = v[key]
        .as_str()
        .unwrap_or_else(|| panic!("{key} not a float string in {v}"));
    s.parse()
        .unwrap_or_else(|_| panic!("{key}={s:?} is not a float"))
}

fn int(v: &Value, key: &str) -> i64 {
    v[key]
        .as_i64()
        .unwrap_or_else(|| panic!("{key} not an integer in {v}"))
}

/// pyubx2's scaled value back in raw units (`value / scale`, rounded).
fn units(v: &Value, key: &str, per_unit: f64) -> i64 {
    (float(v, key) * per_unit).round() as i64
}

/// Compares pyubx2's decoding of one of our messages with the raw values it was built from.
fn check_pyubx2_fields(k: usize, raw: &Raw, v: &Value) {
    let ctx = format!("message {k} ({raw:?}) decoded by pyubx2 as {v}");
    assert_eq!(int(v, "version"), i64::from(raw.version), "{ctx}");
    assert_eq!(
        int(v, "refStationID"),
        i64::from(raw.ref_station_id),
        "{ctx}"
    );
    assert_eq!(int(v, "iTOW"), i64::from(raw.itow_ms), "{ctx}");
    let axes = if raw.version == 1 { 4 } else { 3 };
    for (i, axis) in ["N", "E", "D", "Length"].iter().enumerate().take(axes) {
        let got = units(v, &format!("relPos{axis}"), 100.0);
        assert_eq!(got, raw.pos_units(i), "relPos{axis}: {ctx}");
        let got = units(v, &format!("acc{axis}"), 10.0);
        assert_eq!(got, i64::from(raw.acc[i]), "acc{axis}: {ctx}");
    }
    if raw.version == 1 {
        assert_eq!(
            units(v, "relPosHeading", 1e5),
            i64::from(raw.heading),
            "{ctx}"
        );
        assert_eq!(
            units(v, "accHeading", 1e5),
            i64::from(raw.acc_heading),
            "{ctx}"
        );
    }
    for reserved in ["reserved0", "reserved1", "reserved2"] {
        if !v[reserved].is_null() {
            assert_eq!(int(v, reserved), 0, "{reserved}: {ctx}");
        }
    }
    let flags = [
        ("gnssFixOK", 0, 1),
        ("diffSoln", 1, 1),
        ("relPosValid", 2, 1),
        ("carrSoln", 3, 2),
        ("isMoving", 5, 1),
        ("refPosMiss", 6, 1),
        ("refObsMiss", 7, 1),
        ("relPosHeadingValid", 8, 1),
        ("relPosNormalized", 9, 1),
    ];
    for (name, shift, width) in flags {
        let want = i64::from((raw.flags >> shift) & ((1 << width) - 1));
        assert_eq!(int(v, name), want, "{name}: {ctx}");
    }
}

#[test]
fn pyubx2_decodes_our_encoder() {
    if !peer_available() {
        return;
    }
    let dir = common::scratch("interop_ubx_encode");
    let mut rng = ChaCha8Rng::seed_from_u64(0xB562);
    let raws: Vec<Raw> = (0..MESSAGES)
        .map(|k| random_raw(&mut rng, (k % 2) as u8))
        .collect();
    let bytes: Vec<u8> = raws
        .iter()
        .flat_map(|r| encode_relposned(&message(r)))
        .collect();
    let file = dir.join("ours.ubx");
    std::fs::write(&file, &bytes).unwrap();
    let decoded = run_peer(
        &["decode", file.to_str().unwrap()],
        &dir.join("pyubx2.jsonl"),
    );
    assert_eq!(
        decoded.len(),
        raws.len(),
        "pyubx2 decoded a different number of messages"
    );
    for (k, (raw, v)) in raws.iter().zip(&decoded).enumerate() {
        check_pyubx2_fields(k, raw, v);
    }
    // Every flag bit was exercised both ways, and both versions.
    for bit in 0..10 {
        assert!(
            raws.iter().any(|r| r.flags & (1 << bit) != 0),
            "bit {bit} never set"
        );
        assert!(
            raws.iter().any(|r| r.flags & (1 << bit) == 0),
            "bit {bit} never clear"
        );
    }
}

/// The raw values of one expected NAV-RELPOSNED event the peer printed.
fn raw_of(v: &Value) -> Raw {
    let field = |k: &str| int(v, k);
    let mut raw = Raw {
        version: field("version") as u8,
        ref_station_id: field("refStationID") as u16,
        itow_ms: field("iTOW") as u32,
        flags: field("flags") as u32,
        ..Raw::default()
    };
    let axes = if raw.version == 1 { 4 } else { 3 };
    for (i, axis) in ["N", "E", "D", "Length"].iter().enumerate().take(axes) {
        raw.cm[i] = field(&format!("relPos{axis}")) as i32;
        raw.hp[i] = field(&format!("relPosHP{axis}")) as i8;
        raw.acc[i] = field(&format!("acc{axis}")) as u32;
    }
    if raw.version == 1 {
        raw.heading = field("relPosHeading") as i32;
        raw.acc_heading = field("accHeading") as u32;
    }
    raw
}

fn round_units(value: f64, per_unit: f64) -> i64 {
    (value * per_unit).round() as i64
}

/// Compares what our decoder delivered with the raw values pyubx2 encoded.
fn check_our_fields(k: usize, raw: &Raw, m: &RelPosNed) {
    let ctx = format!("message {k}: pyubx2 encoded {raw:?}, we decoded {m:?}");
    assert_eq!(m.version, raw.version, "{ctx}");
    assert_eq!(m.ref_station_id, raw.ref_station_id, "{ctx}");
    assert_eq!(m.itow_ms, raw.itow_ms, "{ctx}");
    let mut pos = vec![m.rel_n_m, m.rel_e_m, m.rel_d_m];
    let mut acc = vec![m.acc_n_m, m.acc_e_m, m.acc_d_m];
    if let Some(v1) = &m.v1 {
        pos.push(v1.rel_length_m);
        acc.push(v1.acc_length_m);
        let heading = round_units(v1.rel_heading_rad.to_degrees(), 1e5);
        assert_eq!(heading, i64::from(raw.heading), "relPosHeading: {ctx}");
        let acc_heading = round_units(v1.acc_heading_rad.to_degrees(), 1e5);
        assert_eq!(acc_heading, i64::from(raw.acc_heading), "accHeading: {ctx}");
        assert_eq!(v1.heading_valid, raw.flags & (1 << 8) != 0, "{ctx}");
        assert_eq!(v1.normalized, raw.flags & (1 << 9) != 0, "{ctx}");
    }
    assert_eq!(m.v1.is_some(), raw.version == 1, "{ctx}");
    for (i, (p, a)) in pos.iter().zip(&acc).enumerate() {
        assert_eq!(round_units(*p, 1e4), raw.pos_units(i), "relPos[{i}]: {ctx}");
        assert_eq!(
            round_units(*a, 1e4),
            i64::from(raw.acc[i]),
            "acc[{i}]: {ctx}"
        );
    }
    let bits = [
        m.gnss_fix_ok,
        m.diff_soln,
        m.rel_pos_valid,
        m.is_moving,
        m.ref_pos_miss,
        m.ref_obs_miss,
    ];
    for (bit, got) in [0, 1, 2, 5, 6, 7].into_iter().zip(bits) {
        assert_eq!(got, raw.flags & (1 << bit) != 0, "flag bit {bit}: {ctx}");
    }
    assert_eq!(
        u32::from(m.carr_soln),
        (raw.flags >> 3) & 0b11,
        "carrSoln: {ctx}"
    );
}

/// Feeds `bytes` to a fresh decoder in seeded random chunks of 1–200 bytes.
fn decode_in_chunks(bytes: &[u8], seed: u64) -> (Vec<UbxEvent>, rig::link::ubx::UbxCounters) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut decoder = UbxDecoder::new();
    let mut events = Vec::new();
    let mut sink = |e: UbxEvent| events.push(e);
    let mut at = 0;
    while at < bytes.len() {
        let n = rng.random_range(1..=200).min(bytes.len() - at);
        decoder.push(&bytes[at..at + n], &mut sink);
        at += n;
    }
    decoder.finish(&mut sink);
    (events, decoder.counters())
}

#[test]
fn our_decoder_reads_pyubx2_frames_among_other_traffic() {
    if !peer_available() {
        return;
    }
    let dir = common::scratch("interop_ubx_generate");
    let file = dir.join("pyubx2.ubx");
    let count = MESSAGES.to_string();
    let args = ["generate", "20261213", &count, file.to_str().unwrap()];
    let expected = run_peer(&args, &dir.join("expected.jsonl"));
    let bytes = std::fs::read(&file).unwrap();
    let (events, counters) = decode_in_chunks(&bytes, 7);

    let kind = |v: &Value| v["kind"].as_str().unwrap().to_owned();
    let nmea = expected.iter().filter(|v| kind(v) == "nmea").count() as u64;
    let frames: Vec<&Value> = expected.iter().filter(|v| kind(v) != "nmea").collect();
    assert_eq!(counters.nmea_sentences, nmea, "{counters:?}");
    assert_eq!(counters.relposned, MESSAGES as u64, "{counters:?}");
    assert!(
        counters.other_messages > 0 && nmea > 0,
        "no interleaved traffic: {counters:?}"
    );
    for (what, n) in [
        ("garbage", counters.garbage_bytes),
        ("bad checksums", counters.bad_checksums),
        ("truncated", counters.truncated),
        ("oversize", counters.oversize),
        ("bad relposned", counters.bad_relposned),
    ] {
        assert_eq!(n, 0, "{what}: {counters:?}");
    }
    assert_eq!(events.len(), frames.len(), "{counters:?}");
    for (k, (event, want)) in events.iter().zip(&frames).enumerate() {
        match (event, kind(want).as_str()) {
            (UbxEvent::RelPosNed(m), "relposned") => check_our_fields(k, &raw_of(want), m),
            (UbxEvent::Other { class, id }, "ubx") => {
                assert_eq!(
                    (i64::from(*class), i64::from(*id)),
                    (int(want, "class"), int(want, "id"))
                );
            }
            (got, _) => panic!("event {k}: got {got:?}, expected {want}"),
        }
    }
}
