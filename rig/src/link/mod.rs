//! Device links and their wire codecs. Codecs are pure functions over bytes (no I/O); the few
//! socket helpers live in [`udp`].

pub mod can;
pub mod datagram;
pub mod fletcher;
pub mod loadstar;
pub mod mip;
pub mod natnet;
pub mod ubx;
pub mod ubx_csv;
pub mod udp;
