//! `rig link gnss|surrogate|mocap` end to end: the binary against the golden UBX fixtures and
//! against datagrams sent over loopback by the test.

mod common;

use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use rig::link::{datagram, natnet, udp};

/// The fixture's bytes without its `#` comment lines.
fn fixture_data_bytes(name: &str) -> Vec<u8> {
    let text = std::fs::read(common::fixtures().join(name)).unwrap();
    let mut out = Vec::new();
    for line in text.split_inclusive(|&b| b == b'\n') {
        if !line.starts_with(b"#") {
            out.extend_from_slice(line);
        }
    }
    out
}

#[test]
fn gnss_file_csv_is_byte_identical_to_the_fixtures() {
    for name in ["relposned_clean", "relposned_faulty"] {
        let ubx = common::fixtures().join(format!("{name}.ubx"));
        let out = common::rig(&["link", "gnss", "--file", ubx.to_str().unwrap(), "--csv"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            out.stdout,
            fixture_data_bytes(&format!("{name}.csv")),
            "{name}"
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("ubx counters"), "{stderr}");
    }
}

#[test]
fn gnss_counters_name_the_damage() {
    let ubx = common::fixtures().join("relposned_faulty.ubx");
    let out = common::rig(&["link", "gnss", "--file", ubx.to_str().unwrap()]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains('{'),
        "counters as text, not Rust Debug: {stderr}"
    );
    for what in ["relposned: 234", "nmea_sentences: 9", "bad_checksums: 10"] {
        assert!(stderr.contains(what), "{what} in {stderr}");
    }
}

#[test]
fn gnss_missing_file_is_bad_input() {
    let out = common::rig(&["link", "gnss", "--file", "no/such/file.ubx"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/file.ubx"));
    let out = common::rig(&["link", "gnss"]);
    assert_eq!(out.status.code(), Some(2), "needs --serial or --file");
}

/// A free loopback UDP port (bound then released).
fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn spawn_rig(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(args)
        .current_dir(common::repo_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Sends `datagrams` to `to` repeatedly (the listener may not be bound yet) until `child` exits.
fn send_until_exit(child: Child, to: SocketAddr, rounds: &[Vec<u8>]) -> std::process::Output {
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    // Give the listener time to bind, then send each datagram once, in order.
    std::thread::sleep(Duration::from_millis(400));
    for d in rounds {
        tx.send_to(d, to).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    child.wait_with_output().unwrap()
}

fn surrogate(seq: u32) -> Vec<u8> {
    datagram::encode(&datagram::SurrogateSample {
        sequence: seq,
        sender_time_ns: 1_000 + u64::from(seq),
        load_n: 2.5 + f64::from(seq),
        arrival_angle_rad: 0.5,
        status: datagram::status::LOAD_OK | datagram::status::ANGLE_OK,
    })
    .to_vec()
}

#[test]
fn surrogate_listener_counts_gaps_duplicates_reordering_and_damage() {
    let port = free_port();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let child = spawn_rig(&[
        "link",
        "surrogate",
        "--listen",
        &addr.to_string(),
        "--duration",
        "3",
    ]);
    let mut bad_crc = surrogate(4);
    bad_crc[21] ^= 1;
    let stream = vec![
        surrogate(0),
        surrogate(1),
        surrogate(3), // gap: 2 missing
        surrogate(2), // late
        surrogate(3), // duplicate
        bad_crc,
        b"short".to_vec(),
        surrogate(5), // gap: 4 missing
    ];
    let out = send_until_exit(child, addr, &stream);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = stdout.lines().skip(1).collect();
    assert_eq!(rows.len(), 5, "{stdout}");
    assert!(rows[0] == "0,1000,2.5,0.5,0x03,in-order", "{}", rows[0]);
    assert!(
        rows[3].starts_with("2,") && rows[3].ends_with(",late"),
        "{}",
        rows[3]
    );
    assert!(rows[2].ends_with(",after-gap-1"), "{}", rows[2]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains('{'),
        "counters as text, not Rust Debug: {stderr}"
    );
    for what in [
        "accepted: 5",
        "lost: 1",
        "gaps: 2",
        "duplicates: 1",
        "reordered: 1",
        "bad_size: 1",
        "bad_crc: 1",
    ] {
        assert!(stderr.contains(what), "{what} in {stderr}");
    }
}

fn mocap_frame(n: i32) -> Vec<u8> {
    natnet::encode_with(
        &natnet::MocapFrame {
            frame_number: n,
            rigid_bodies: vec![natnet::RigidBody {
                id: 7,
                position_m: [0.5, 1.25, -2.0],
                orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
                mean_error_m: 0.0,
                tracking_valid: true,
            }],
            timestamp_s: 0.5,
            transmit_ticks: 1,
        },
        &natnet::FrameExtras {
            marker_sets: 1,
            labeled_markers: 2,
            ..Default::default()
        },
    )
}

#[test]
fn mocap_listener_unicast() {
    let port = free_port();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let child = spawn_rig(&[
        "link",
        "mocap",
        "--listen",
        &addr.to_string(),
        "--count",
        "3",
    ]);
    let mut malformed = mocap_frame(3);
    malformed.truncate(20);
    let stream = vec![
        mocap_frame(1),
        malformed,
        mocap_frame(2),
        mocap_frame(2),
        mocap_frame(4),
    ];
    let out = send_until_exit(child, addr, &stream);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = stdout.lines().skip(1).collect();
    assert_eq!(
        rows,
        vec![
            "1,0.5,7,0.5,1.25,-2,0,0,0,1,0,1",
            "2,0.5,7,0.5,1.25,-2,0,0,0,1,0,1",
            "4,0.5,7,0.5,1.25,-2,0,0,0,1,0,1",
        ]
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Honest about the frame: the rows are the stream's own coordinates, not the world's.
    assert!(stderr.contains("stream's own frame"), "{stderr}");
    for what in ["frames 3", "lost 1", "duplicates 1", "malformed 1"] {
        assert!(stderr.contains(what), "{what} in {stderr}");
    }
}

#[test]
fn mocap_listener_multicast_on_loopback() {
    let group = Ipv4Addr::new(239, 255, 42, 99);
    // Can this sandbox do loopback multicast at all? If not, say so and skip (fail in CI).
    let probe_port = free_port();
    let probe = udp::bind_multicast(group, probe_port, Ipv4Addr::LOCALHOST);
    let sender = udp::multicast_sender(Ipv4Addr::LOCALHOST);
    let (Ok(probe), Ok(sender)) = (probe, sender) else {
        common::skip("loopback multicast is not available here");
        return;
    };
    sender.send_to(b"probe", (group, probe_port)).unwrap();
    let mut buf = [0u8; 16];
    let deadline = std::time::Instant::now() + Duration::from_secs(1);
    if !matches!(udp::recv_until(&probe, &mut buf, deadline), Ok(Some(_))) {
        common::skip("loopback multicast datagrams are not delivered here");
        return;
    }
    let port = free_port();
    let child = spawn_rig(&[
        "link",
        "mocap",
        "--listen",
        &format!("0.0.0.0:{port}"),
        "--multicast",
        "239.255.42.99",
        "--interface",
        "127.0.0.1",
        "--count",
        "2",
        "--duration",
        "5",
    ]);
    std::thread::sleep(Duration::from_millis(400));
    for n in [10, 11] {
        sender.send_to(&mocap_frame(n), (group, port)).unwrap();
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 3, "{stdout}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("frames 2"));
}

#[test]
fn gnss_serial_over_a_pseudo_terminal() {
    use serialport::SerialPort;
    use std::io::Write;
    let (mut master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let name = slave.name().expect("the slave's device path");
    drop(slave);
    let child = spawn_rig(&[
        "link",
        "gnss",
        "--serial",
        &name,
        "--csv",
        "--count",
        "234",
        "--duration",
        "10",
    ]);
    std::thread::sleep(Duration::from_millis(500));
    let bytes = std::fs::read(common::fixtures().join("relposned_faulty.ubx")).unwrap();
    for chunk in bytes.chunks(97) {
        master.write_all(chunk).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(out.stdout, fixture_data_bytes("relposned_faulty.csv"));
}
