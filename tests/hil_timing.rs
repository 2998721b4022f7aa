//! HIL timing over loopback: `rig plant` + `rig run --backend hw` with `[realtime]` asking for
//! SCHED_FIFO and a spin: the run applies it (granted, or refused with a warning event), its
//! clock locks its phase to the plant's 100 Hz surrogate stream, and provenance.json,
//! summary.json and summary.md carry the lateness percentiles, the `[realtime]` outcome and the
//! phase lock. Figures are reported, not asserted as timings (docs/realtime.md "Timing").

mod common;

#[test]
fn a_hw_run_applies_realtime_locks_to_the_surrogate_and_reports_its_timing() {
    let dir = common::scratch("hil_timing");
    let devices = dir.join("devices.toml");
    let plant = common::start_plant(&["--duration", "40"], &devices);
    common::widen_watchdogs(&devices);
    let root = common::repo_root();
    let text = format!(
        "name = \"hil-timing\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 5\nduration_s = 5.0\n\
         [realtime]\nsched_fifo = true\npriority = 20\nspin_us = 50\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let experiment = dir.join("hil.toml");
    std::fs::write(&experiment, text).unwrap();
    let out = dir.join("results");
    let run = common::run_hw(&experiment, &devices, &out, &[]);
    drop(plant);
    let run_dir = common::completed_run_dir(&run, &out);
    let provenance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("provenance.json")).unwrap())
            .unwrap();
    let timing = &provenance["timing"];
    let ticks = timing["ticks"].as_u64().unwrap();
    let lateness = &timing["tick_lateness"];
    assert_eq!(lateness["count"].as_u64(), Some(ticks), "{timing}");
    let (p50, p99, max) = (
        lateness["p50_s"].as_f64().unwrap(),
        lateness["p99_s"].as_f64().unwrap(),
        lateness["max_s"].as_f64().unwrap(),
    );
    assert!(p50 <= p99 && p99 <= max, "{lateness}");
    eprintln!("hil_timing: {ticks} ticks, lateness p50 {p50} s, p99 {p99} s, max {max} s");

    // [realtime] as asked for, and the outcome: granted, or refused with a warning event.
    let realtime = &timing["realtime"];
    assert_eq!(realtime["requested"]["priority"], 20);
    assert_eq!(realtime["requested"]["spin_us"], 50);
    let fifo = realtime["obtained"]["sched_fifo"]["outcome"]
        .as_str()
        .unwrap();
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    match fifo {
        "granted" => {}
        "not-permitted" | "failed" => {
            assert!(
                events.contains("realtime: SCHED_FIFO priority 20"),
                "{events}"
            )
        }
        other => panic!("sched_fifo outcome {other}"),
    }

    // The phase lock followed the plant's 100 Hz surrogate stream.
    let phase = &timing["phase_lock"];
    assert_eq!(phase["state"], "locked", "{phase}");
    let rate = phase["stream_rate_hz"].as_f64().unwrap();
    assert!((rate - 100.0).abs() < 2.0, "stream {rate} Hz");
    eprintln!("hil_timing: phase lock {phase}");
    assert!(events.contains("phase lock: locked"), "{events}");

    // The summary carries the record.
    let summary = std::fs::read_to_string(run_dir.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(
        summary["timing"]["recorded"]["phase_lock"]["state"],
        "locked"
    );
    let md = std::fs::read_to_string(run_dir.join("summary.md")).unwrap();
    assert!(md.contains("tick lateness (run clock)"), "{md}");
    assert!(md.contains("| SCHED_FIFO |"), "{md}");
    assert!(md.contains("surrogate datagram → spool command"), "{md}");
}
