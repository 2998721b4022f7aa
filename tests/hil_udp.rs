//! `rig surrogate` end to end on this machine: a pseudo-terminal plays the Loadstar load cell,
//! a temp file plays the IIO potentiometer, and a loopback UDP socket receives the datagrams.
//! Bounded: about two seconds of sending, then the program stops by itself (`--duration`).

mod common;

use std::io::{Read, Write};
use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rig::link::datagram::{self, Arrival, SequenceTracker, status};
use rig::link::loadstar;
use serialport::SerialPort;

#[test]
fn surrogate_sends_load_and_angle_at_100_hz() {
    let (mut master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let slave_name = slave.name().expect("the slave's device path");
    drop(slave);
    master.set_timeout(Duration::from_millis(20)).unwrap();

    let dir = common::scratch("hil_udp_surrogate");
    let iio = dir.join("in_voltage0_raw");
    std::fs::write(&iio, "3072\n").unwrap();

    let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    rx.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let to = rx.local_addr().unwrap().to_string();
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "surrogate",
            "--loadcell",
            &slave_name,
            "--unit",
            "n",
            "--angle-iio",
        ])
        .arg(&iio)
        .args([
            "--angle-offset-counts",
            "2048",
            "--angle-scale-rad-per-count",
            "0.001",
        ])
        .args(["--to", &to, "--rate", "100", "--duration", "2"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    // The load cell: answer the `WC` command with a stream of lines, including some garbage.
    let mut command = Vec::new();
    let mut tracker = SequenceTracker::new();
    let mut samples = Vec::new();
    let start = Instant::now();
    let mut buf = [0u8; 64];
    let mut line = 0u32;
    while start.elapsed() < Duration::from_secs(4) && samples.len() < 150 {
        if let Ok(n) = master.read(&mut buf) {
            command.extend_from_slice(&buf[..n]);
        }
        if command.starts_with(loadstar::CMD_STREAM) {
            line += 1;
            let text = if line.is_multiple_of(50) {
                "#garbage#\r\n".to_owned()
            } else {
                format!("  {:.3}\r\n", 12.5)
            };
            let _ = master.write_all(text.as_bytes());
        }
        let mut d = [0u8; 128];
        if let Ok((n, _)) = rx.recv_from(&mut d)
            && let Ok((s, arrival)) = tracker.receive(&d[..n])
        {
            assert_ne!(arrival, Arrival::Duplicate);
            samples.push((s, Instant::now()));
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        command.starts_with(b"WC\r"),
        "the surrogate sent {command:?}"
    );

    let c = tracker.counters();
    assert!(
        samples.len() >= 100,
        "only {} datagrams in ~2 s",
        samples.len()
    );
    assert_eq!(
        c.bad_crc + c.bad_size + c.bad_magic + c.bad_version,
        0,
        "{c:?}"
    );
    assert_eq!(c.lost, 0, "{c:?}");
    // Calibration: (3072 − 2048) counts × 0.001 rad/count.
    let fresh: Vec<_> = samples
        .iter()
        .filter(|(s, _)| s.status & status::LOAD_OK != 0)
        .collect();
    assert!(fresh.len() > samples.len() / 2, "load mostly fresh");
    for (s, _) in &fresh {
        assert_eq!(s.load_n, 12.5);
        assert!((s.arrival_angle_rad - 1.024).abs() < 1e-12);
        assert!(s.status & status::ANGLE_OK != 0);
    }
    // The rate: sequence numbers advance at 100 per second of sender time.
    let (first, last) = (&samples[0].0, &samples[samples.len() - 1].0);
    let span_s = (last.sender_time_ns - first.sender_time_ns) as f64 * 1e-9;
    let rate_hz = f64::from(last.sequence - first.sequence) / span_s;
    assert!((rate_hz - 100.0).abs() < 5.0, "rate {rate_hz} Hz");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad_lines"), "{stderr}");
    let _ = datagram::SIZE;
}
