use std::path::Path;

use super::*;
use crate::config::{ConfigError, parse_toml};

const FULL: &str = r#"
[surrogate]
listen = "0.0.0.0:9870"

[mocap]
listen = "0.0.0.0:1511"
multicast_group = "239.255.42.99"
interface = "192.168.1.20"
up_axis = "y"
rotation_deg = 90.0
offset_m = [1.0, 2.0, 0.0]

[dgps]
port = "/dev/ttyACM0"
baud = 38400

[imu2]
port = "/dev/ttyUSB0"
baud = 115200

[imu1]
path = "/sys/bus/iio/devices/iio:device1"

[can]
slcan = "/dev/ttyACM1"
bitrate = 1000000

[[can.node]]
node_id = 1
role = "spool_velocity"

[[can.node]]
node_id = 2
role = "slider"
rail = 1

[watchdog.dgps]
max_age_s = 2.0
"#;

fn parse(text: &str) -> Result<DevicesFile, ConfigError> {
    let path = Path::new("devices.toml");
    let d: DevicesFile = parse_toml(text, path)?;
    d.validate().map_err(|e| ConfigError::Invalid {
        path: path.to_owned(),
        key: e.key,
        reason: e.reason,
    })?;
    Ok(d)
}

fn error(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

#[test]
fn a_full_file_parses() {
    let d = parse(FULL).unwrap();
    assert_eq!(d.surrogate.unwrap().listen, "0.0.0.0:9870".parse().unwrap());
    let m = d.mocap.unwrap();
    assert_eq!(m.multicast_group, Some(Ipv4Addr::new(239, 255, 42, 99)));
    assert_eq!((m.uav_body_id, m.reel_body_id), (1, 2));
    assert_eq!(m.up_axis, Some(UpAxis::Y));
    // y up, then 90° of yaw, then the offset: stream (x, y, z) = (1, 3, 0) → world (1, 3, 3).
    let w = m
        .stream_to_world()
        .unwrap()
        .to_world(mocap_frame::StreamPosition::new([1.0, 3.0, 0.0]))
        .to_array();
    assert!(
        (w[0] - 1.0).abs() < 1e-12 && (w[1] - 3.0).abs() < 1e-12,
        "{w:?}"
    );
    assert!((w[2] - 3.0).abs() < 1e-12, "{w:?}");
    assert_eq!(d.dgps.unwrap().baud, 38400);
    let can = d.can.clone().unwrap();
    assert_eq!(can.slcan.as_deref(), Some("/dev/ttyACM1"));
    assert_eq!(can.nodes.len(), 2);
    // File value over the default, defaults elsewhere.
    assert_eq!(d.watchdog.limits(Stream::Dgps).max_age_ns, 2_000_000_000);
    assert_eq!(d.watchdog.limits(Stream::Dgps).garbage_limit, 1024);
    assert_eq!(d.watchdog.limits(Stream::Mocap).max_age_ns, 100_000_000);
}

#[test]
fn a_watchdog_from_the_file_uses_its_limits() {
    use crate::rt::{LostReason, StreamHealth};
    let d = parse(FULL).unwrap();
    let mut w = d.watchdog.watchdog(Stream::Dgps, 0);
    w.good(0);
    assert_eq!(w.check(2_000_000_000), StreamHealth::Good);
    assert_eq!(
        w.check(2_000_000_001),
        StreamHealth::Lost(LostReason::Stale {
            age_ns: 2_000_000_001
        })
    );
}

#[test]
fn it_round_trips_through_toml() {
    let d = parse(FULL).unwrap();
    let again = parse(&d.to_toml()).unwrap();
    assert_eq!(again, d);
}

#[test]
fn the_documented_example_parses() {
    let doc = include_str!("../../../docs/realtime.md");
    let start = doc
        .find("```toml\n# devices.toml")
        .expect("docs/realtime.md has the example");
    let body = &doc[start + "```toml\n".len()..];
    let end = body.find("```").unwrap();
    let d = parse(&body[..end]).unwrap();
    assert!(d.surrogate.is_some() && d.mocap.is_some() && d.can.is_some());
}

#[test]
fn an_empty_file_is_valid_and_require_names_the_section() {
    let d = parse("").unwrap();
    let e = d.require(Stream::Dgps).unwrap_err();
    assert_eq!(e.key, "dgps");
}

#[test]
fn unknown_keys_are_rejected_with_their_name() {
    let e = error("[dgps]\nport = \"/dev/x\"\nbaud = 9600\nparity = \"even\"\n");
    assert!(e.contains("parity"), "{e}");
    let e = error("[gps]\nport = \"/dev/x\"\n");
    assert!(e.contains("gps"), "{e}");
    let e = error("[watchdog.mocap]\nmax_age = 1.0\n");
    assert!(e.contains("max_age"), "{e}");
}

#[test]
fn bad_values_name_their_key() {
    let cases = [
        ("[dgps]\nport = \"\"\nbaud = 9600\n", "dgps.port"),
        ("[imu2]\nport = \"/dev/x\"\nbaud = 0\n", "imu2.baud"),
        (
            "[mocap]\nlisten = \"0.0.0.0:1511\"\nmulticast_group = \"10.0.0.1\"\ninterface = \"127.0.0.1\"\nup_axis = \"z\"\n",
            "mocap.multicast_group",
        ),
        (
            "[mocap]\nlisten = \"0.0.0.0:1511\"\nmulticast_group = \"239.255.42.99\"\nup_axis = \"z\"\n",
            "mocap.interface",
        ),
        ("[mocap]\nlisten = \"0.0.0.0:1511\"\n", "mocap.up_axis"),
        (
            "[mocap]\nlisten = \"0.0.0.0:1511\"\nup_axis = \"y\"\nrotation_deg = 400.0\n",
            "mocap.rotation_deg",
        ),
        (
            "[mocap]\nlisten = \"0.0.0.0:1511\"\nup_axis = \"y\"\noffset_m = [0.0, nan, 0.0]\n",
            "mocap.offset_m",
        ),
        (
            "[can]\nsocketcan = \"can0\"\n[[can.node]]\nnode_id = 0\nrole = \"slider\"\n",
            "can.node[0].node_id",
        ),
        (
            "[watchdog.surrogate]\nmax_age_s = -1.0\n",
            "watchdog.surrogate.max_age_s",
        ),
    ];
    for (text, key) in cases {
        let e = error(text);
        assert!(
            e.contains(&format!("`{key}`")),
            "expected key {key} in: {e}"
        );
        assert!(e.starts_with("devices.toml"), "{e}");
    }
}

#[test]
fn a_mocap_section_without_up_axis_says_why() {
    let e = error("[mocap]\nlisten = \"0.0.0.0:1511\"\n");
    assert!(
        e.starts_with("devices.toml: key `mocap.up_axis`: required") && e.contains("y-up"),
        "{e}"
    );
}

#[test]
fn an_unknown_up_axis_is_refused_naming_file_and_key() {
    let e = error("[mocap]\nlisten = \"0.0.0.0:1511\"\nup_axis = \"x\"\n");
    assert!(e.starts_with("devices.toml:"), "{e}");
    assert!(e.contains("up_axis") && e.contains("`x`"), "{e}");
    assert!(e.contains("`y`") && e.contains("`z`"), "{e}");
    let e = error("[mocap]\nlisten = \"0.0.0.0:1511\"\nup_axis = \"Y\"\n");
    assert!(e.contains("up_axis") && e.contains("`Y`"), "{e}");
}

#[test]
fn malformed_values_are_syntax_errors_naming_the_key() {
    let e = error("[surrogate]\nlisten = \"not an address\"\n");
    assert!(e.contains("listen"), "{e}");
    let e = error(
        "[can]\nslcan = \"/dev/x\"\nbackend = \"usb\"\n[[can.node]]\nnode_id = 1\nrole = \"slider\"\n",
    );
    assert!(e.contains("backend"), "{e}");
}

#[test]
fn write_is_atomic_and_loadable() {
    let dir = std::env::temp_dir().join(format!("rig-devices-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("devices.toml");
    let mut d = parse(FULL).unwrap();
    d.can = None;
    d.write(&path).unwrap();
    assert_eq!(DevicesFile::load(&path).unwrap(), d);
    assert!(!dir.join("devices.toml.tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
