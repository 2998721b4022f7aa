//! The simulated backend: the plant in lock step, with the reel's controllers and estimator.
//! (Wired in as `rig::plant`, `rig::psr` and `reel::{control, estimate, tether}` land.)

use super::execute::{ExperimentError, PreparedRun, ResolvedRun, RigBuilder};

/// Builds simulated runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimBuilder;

impl RigBuilder for SimBuilder {
    fn prepare(&self, run: &ResolvedRun) -> Result<PreparedRun, ExperimentError> {
        Err(ExperimentError::Setup {
            path: run.experiment_path.clone(),
            reason: "the simulated plant is not in this build yet".into(),
        })
    }
}
