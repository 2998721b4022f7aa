//! Device links and their wire codecs. Codecs are pure functions over bytes (no I/O); the few
//! socket helpers live in [`udp`].
//!
//! | module | device | wire units → delivered |
//! |---|---|---|
//! | [`ubx`] | u-blox moving-base dGPS, NAV-RELPOSNED | cm + 0.1 mm, NED (z **down**) → m, NED |
//! | [`mip`] | MicroStrain IMU, scaled accelerometer | g, sensor frame → m/s² |
//! | [`natnet`] | OptiTrack motion capture, rigid bodies | m and a quaternion, Motive's world frame (y up unless "Up Axis" = Z) |
//! | [`loadstar`] | load cell, ASCII lines | lb, kg or N → N |
//! | [`datagram`] | the UAV surrogate's own UDP datagram | SI: N and rad |
//!
//! Frames and signs are kept as each device sends them; the conversion into the world frame
//! (z up, Δ = UAV attachment − reel exit) is the caller's (a NED "down" is −Δz). The UBX and MIP
//! checksums share [`fletcher`]; [`ubx_csv`] writes decoded fixes exactly as the golden fixtures.
//! Decoders never panic on bytes: damaged or foreign input is counted and dropped.

pub mod can;
pub mod datagram;
pub mod fletcher;
pub mod loadstar;
pub mod mip;
pub mod natnet;
pub mod ubx;
pub mod ubx_csv;
pub mod udp;

/// Writes counters as `name: value, name: value, …` (their `Display`: what the lab reads at the
/// end of `rig link …`, `rig surrogate` and in run reports).
pub(crate) fn write_counts(
    f: &mut std::fmt::Formatter<'_>,
    counts: &[(&str, u64)],
) -> std::fmt::Result {
    for (i, (name, value)) in counts.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write!(f, "{name}: {value}")?;
    }
    Ok(())
}
