//! Loadstar line parser: arbitrary bytes; no panic, every reading finite.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rig::link::loadstar::{LoadUnit, LoadstarParser};

fuzz_target!(|data: &[u8]| {
    let mut p = LoadstarParser::new(LoadUnit::Lb);
    p.push(data, &mut |n| assert!(n.is_finite()));
});
