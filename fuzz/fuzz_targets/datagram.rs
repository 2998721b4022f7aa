//! Surrogate datagram decoder and sequence tracker: arbitrary datagrams; no panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rig::link::datagram::SequenceTracker;

fuzz_target!(|data: &[u8]| {
    let mut t = SequenceTracker::new();
    for chunk in data.chunks(40) {
        let _ = t.receive(chunk);
    }
});
