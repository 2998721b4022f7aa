//! Wave profiles: the file format, generators, statistics and plots.
//!
//! See [`format`] for the file format. Heave is metres about the platform's neutral height (z up);
//! pitch and roll are radians inside the program and degrees in files.
//!
//! | module | what |
//! |---|---|
//! | [`format`] | the CSV profile file: read, validate, write, interpolate |
//! | [`spectrum`] | JONSWAP density (IEC TS 62600-2, as MHKiT), Welch PSD, moments |
//! | [`waves`] | random-phase sum of sinusoids, per-DOF responses, cosine ramps |
//! | [`jonswap`] | the heave-only generator |
//! | [`response`] | boat response tables (RAOs) and the built-in small-boat table |
//! | [`hpr`] | the heave-pitch-roll generator |
//! | [`still`] | stationary and minimal-motion profiles |
//! | [`stats`] | ranges, rates, Hs and peak period of a profile |
//! | [`plot`] | SVG plot of the time series and the heave amplitude spectrum |

pub mod format;
pub mod hpr;
pub mod jonswap;
pub mod plot;
pub mod response;
pub mod spectrum;
pub mod stats;
pub mod still;
pub mod waves;

pub use format::{Profile, ProfileError, ProfileSample};
