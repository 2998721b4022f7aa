//! UBX stream decoder: arbitrary bytes, split at an arbitrary point; no panic, nothing left over.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rig::link::ubx::UbxDecoder;

fuzz_target!(|data: &[u8]| {
    let cut = data.first().map_or(0, |&b| usize::from(b) % (data.len() + 1));
    let mut d = UbxDecoder::new();
    d.push(&data[..cut], &mut |_| {});
    d.push(&data[cut..], &mut |_| {});
    d.finish(&mut |_| {});
    assert_eq!(d.pending(), 0);
    assert_eq!(d.counters().bytes, data.len() as u64);
});
