//! Experiments: experiment and campaign files, the lock-step runner, logging, results folders.
//!
//! | module | what |
//! |---|---|
//! | [`assembly`] | the models both backends share (IK, controller, filter, gate, hold, theory), built once |
//! | [`spec`] | experiment files (TOML): controller, feedback, duration, seed, limits, faults, overrides |
//! | [`campaign`] | campaign files: a list or a product of experiments, with repeats |
//! | [`seams`] | the traits between the tick and what it drives (backend, kinematics, filter, controller) |
//! | [`runner`] | the tick loop: a list of stage calls |
//! | [`tick`] | the tick's owned stages: faults, pose, estimation, control, stop sequencer, sink |
//! | [`feedback`] | readings → feedback and filter inputs |
//! | [`supervisor`] | safety limits and stop reasons |
//! | [`ticks`] | scheduling on integer ticks |
//! | [`stop`] | the stop's motion (deceleration, ramp to neutral) and the reel in a stop |
//! | [`hw`] | the hardware backend over a devices file (real time) |
//! | [`sample`] | the `samples.csv` schema, row and formatting |
//! | [`row`] | the tick's row and its theory columns (solved on the logger thread) |
//! | [`logger`] | the logger thread (`samples.csv`, `events.csv`) |
//! | [`results`] | results folders, provenance |
//!
//! Units: SI and radians inside; the `_deg` columns of `samples.csv` are degrees. World frame z
//! up; Δ = UAV attachment − reel tether exit (Δz up, Δr horizontal ≥ 0). Positive spool
//! voltage/torque pays out. See docs/experiments.md for the file formats and the CLI.

pub mod assembly;
pub mod campaign;
pub mod execute;
pub mod feedback;
pub mod hw;
pub mod logger;
pub mod results;
pub mod row;
pub mod runner;
pub mod sample;
pub mod seams;
pub mod sim;
pub mod spec;
pub mod stop;
pub mod supervisor;
pub mod tick;
pub mod ticks;

pub use campaign::{CampaignFile, PlannedRun};
pub use spec::{ControllerKind, ExperimentFile, FeedbackKind};
pub use supervisor::StopReason;

#[cfg(test)]
mod runner_tests;
