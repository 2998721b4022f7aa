//! Wave profiles: the file format, validation, generators and playback.
//!
//! See [`format`] for the file format. Heave is metres about the platform's neutral height (z up);
//! pitch and roll are radians inside the program and degrees in files.

pub mod format;

pub use format::{Profile, ProfileError, ProfileSample};
