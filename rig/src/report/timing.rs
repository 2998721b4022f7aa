//! The real-time runner's own timing record, read back from `provenance.json` (`timing`) for
//! `summary.json` and summary.md's timing section.
//!
//! Written by `experiment::execute` for `backend = "hw"` runs: the tick lateness from the run
//! clock's histogram, the backend's surrogate datagram → spool command latency, `[realtime]` as
//! asked for and obtained, and the phase lock's outcome. Every part is optional: lock-step runs,
//! older runs and runs from elsewhere have none of it, and a part that does not parse is left
//! out (the summary never fails on it). Times in seconds.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::rt::{LatencySummary, PhaseLockSummary, Privilege, RealtimeOptions, RealtimeOutcome};

/// `[realtime]` as asked for and as obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RealtimeApplied {
    /// As in the experiment file, defaults filled in.
    pub requested: RealtimeOptions,
    /// What the tick thread got.
    pub obtained: RealtimeOutcome,
}

/// The runner's timing record (provenance `timing`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordedTiming {
    /// Tick lateness from the run clock's histogram (s).
    #[serde(default)]
    pub tick_lateness: Option<LatencySummary>,
    /// Surrogate datagram → spool command latency, where the backend measures it (s).
    #[serde(default)]
    pub datagram_to_command: Option<LatencySummary>,
    /// `[realtime]` and its outcome.
    #[serde(default)]
    pub realtime: Option<RealtimeApplied>,
    /// What the phase lock did.
    #[serde(default)]
    pub phase_lock: Option<PhaseLockSummary>,
}

impl RecordedTiming {
    /// Whether there is anything to report.
    pub fn is_empty(&self) -> bool {
        *self == RecordedTiming::default()
    }
}

fn part<T: serde::de::DeserializeOwned>(timing: &Value, key: &str) -> Option<T> {
    serde_json::from_value(timing.get(key)?.clone()).ok()
}

/// Reads `dir/provenance.json`'s `timing` record; None when the file, the record or every part
/// of it is missing or unreadable.
pub fn read_recorded(dir: &Path) -> Option<RecordedTiming> {
    let text = std::fs::read_to_string(dir.join("provenance.json")).ok()?;
    let provenance: Value = serde_json::from_str(&text).ok()?;
    let timing = provenance.get("timing")?;
    let recorded = RecordedTiming {
        tick_lateness: part(timing, "tick_lateness"),
        datagram_to_command: part(timing, "datagram_to_command"),
        realtime: part(timing, "realtime"),
        phase_lock: part(timing, "phase_lock"),
    };
    (!recorded.is_empty()).then_some(recorded)
}

fn ms(s: f64) -> String {
    format!("{:.3}", s * 1e3)
}

fn latency_row(name: &str, l: &LatencySummary) -> Vec<String> {
    vec![
        format!("{name} p50 / p99 / max (ms)"),
        format!(
            "{} / {} / {} ({} values)",
            ms(l.p50_s),
            ms(l.p99_s),
            ms(l.max_s),
            l.count
        ),
    ]
}

fn privilege(p: &Privilege) -> &'static str {
    p.label()
}

/// The table rows of the timing section (quantity, value).
pub fn rows(t: &RecordedTiming) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    if let Some(l) = &t.tick_lateness {
        rows.push(latency_row("tick lateness (run clock)", l));
    }
    match &t.datagram_to_command {
        Some(l) => rows.push(latency_row("surrogate datagram → spool command", l)),
        None if t.realtime.is_some() => rows.push(vec![
            "surrogate datagram → spool command".into(),
            "not measured by this backend".into(),
        ]),
        None => {}
    }
    if let Some(r) = &t.realtime {
        let fifo = match r.requested.fifo_priority() {
            Some(p) => format!("priority {p}: {}", privilege(&r.obtained.sched_fifo)),
            None => privilege(&r.obtained.sched_fifo).into(),
        };
        rows.push(vec!["SCHED_FIFO".into(), fifo]);
        rows.push(vec![
            "mlockall".into(),
            privilege(&r.obtained.lock_memory).into(),
        ]);
        rows.push(vec![
            "timer slack (ns) / spin (µs)".into(),
            format!("{} / {}", r.obtained.timer_slack_ns, r.requested.spin_us),
        ]);
    }
    if let Some(p) = &t.phase_lock {
        rows.push(vec!["phase lock".into(), p.message.clone()]);
        if p.error.count > 0 {
            rows.push(latency_row("phase lock |error|", &p.error));
        }
    }
    rows
}

/// Sentences for what was refused (privileges, phase lock), for the summary's text.
pub fn warnings(t: &RecordedTiming) -> String {
    let mut out = String::new();
    if let Some(r) = &t.realtime {
        for w in r.obtained.warnings() {
            let _ = writeln!(out, "\n**Real time:** {w}");
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_round_trips_and_rows_show_it() {
        let l = LatencySummary {
            count: 100,
            mean_s: 1e-4,
            p50_s: 9e-5,
            p99_s: 4e-4,
            max_s: 2e-3,
        };
        let t = RecordedTiming {
            tick_lateness: Some(l),
            datagram_to_command: Some(LatencySummary { p99_s: 1.2e-3, ..l }),
            realtime: Some(RealtimeApplied {
                requested: RealtimeOptions::with_privileges(Some(80), true),
                obtained: RealtimeOutcome {
                    sched_fifo: Privilege::NotPermitted(
                        "SCHED_FIFO priority 80 not permitted".into(),
                    ),
                    lock_memory: Privilege::Granted,
                    timer_slack_ns: 1,
                },
            }),
            phase_lock: None,
        };
        let dir = std::env::temp_dir().join(format!("rig-timing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let provenance = serde_json::json!({ "seed": 1, "timing": t });
        std::fs::write(dir.join("provenance.json"), provenance.to_string()).unwrap();
        let back = read_recorded(&dir).unwrap();
        // serde_json's default float parser may be 1 ulp off: the floats to 1e-12 s.
        assert_eq!(back.realtime, t.realtime);
        let (a, b) = (back.tick_lateness.unwrap(), l);
        assert_eq!(a.count, b.count);
        assert!((a.p99_s - b.p99_s).abs() < 1e-12 && (a.max_s - b.max_s).abs() < 1e-12);
        assert!((back.datagram_to_command.unwrap().p99_s - 1.2e-3).abs() < 1e-12);
        let text: Vec<String> = rows(&t).into_iter().map(|r| r.join(": ")).collect();
        let text = text.join("\n");
        assert!(
            text.contains("tick lateness (run clock) p50 / p99 / max (ms): 0.090 / 0.400 / 2.000"),
            "{text}"
        );
        assert!(
            text.contains("datagram → spool command p50 / p99 / max (ms): 0.090 / 1.200"),
            "{text}"
        );
        assert!(text.contains("priority 80: NOT PERMITTED"), "{text}");
        assert!(warnings(&t).contains("not permitted"));
        // Without a timing record, or with one from a lock-step run: nothing.
        std::fs::write(dir.join("provenance.json"), r#"{"timing": {"ticks": 3}}"#).unwrap();
        assert_eq!(read_recorded(&dir), None);
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(read_recorded(&dir), None);
    }
}
