//! NatNet frame decoder: arbitrary datagrams, and the same bytes with a consistent header.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rig::link::natnet;

fuzz_target!(|data: &[u8]| {
    let _ = natnet::decode(data);
    if data.len() >= 4 && data.len() <= 4 + usize::from(u16::MAX) {
        let mut b = data.to_vec();
        b[..2].copy_from_slice(&natnet::NAT_FRAMEOFDATA.to_le_bytes());
        b[2..4].copy_from_slice(&((data.len() - 4) as u16).to_le_bytes());
        let _ = natnet::decode(&b);
    }
});
