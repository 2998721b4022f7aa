//! The tick's `samples.csv` row ([`build_row`]) and its theory columns ([`fill_theory`]).
//!
//! The tick copies what it measured, estimated and commanded into a [`SampleRow`], with the
//! relative position the theory is compared at ([`SampleRow::theory_reference`]: the plant's truth, or on
//! hardware the latest MoCap Δ) but without solving anything. The logger thread then calls
//! [`fill_theory`] on every row, in tick order, before formatting it: the paper's reference
//! length and the elastic catenary at the UAV (a Newton solve, warm-started from the previous
//! row's solution). Same solver, same warm-start sequence as when the tick solved it, so the
//! values written are the same; only the tick no longer waits for the solve.

use super::feedback::TickFeedback;
use super::sample::{Mode, SampleRow};
use super::seams::{AltitudeState, ControlInput, ControlReport, IkGeometry, PlatformTarget};
use super::seams::{GroundTruth, Readings, TheoryModel};
use crate::frame::RelativePosition;

/// What one tick hands to [`build_row`].
#[derive(Debug, Clone, Copy)]
pub struct RowInputs<'a> {
    /// The tick's start (s).
    pub t_s: f64,
    /// The commanded pose.
    pub pose: &'a PlatformTarget,
    /// The inverse kinematics of the pose (slider set-points).
    pub geometry: &'a IkGeometry,
    /// What the sensors saw at the end of the tick.
    pub readings: &'a Readings,
    /// The plant's truth (simulation only).
    pub truth: Option<&'a GroundTruth>,
    /// The latest MoCap Δ, for the theory columns when there is no truth (hw runs).
    pub mocap_reference: Option<RelativePosition>,
    /// The feedback derived this tick.
    pub fb: &'a TickFeedback,
    /// The filter's estimate (once it runs).
    pub est: Option<&'a AltitudeState>,
    /// The first-order hold's Δz (m).
    pub foh: Option<f64>,
    /// The controller's inputs this tick (when it has feedback).
    pub control_in: Option<&'a ControlInput>,
    /// The controller's report (on its ticks).
    pub report: Option<&'a ControlReport>,
    /// The run's mode.
    pub mode: Mode,
    /// How late the tick started (s).
    pub lateness: f64,
}

/// The row of one tick, theory columns still empty (see the module docs).
pub fn build_row(i: RowInputs<'_>) -> SampleRow {
    let deg = f64::to_degrees;
    let r = i.readings;
    let truth = i.truth;
    let report = i.report;
    let theory_reference = truth
        .map(GroundTruth::relative_position)
        .or(i.mocap_reference);
    SampleRow {
        t_s: i.t_s,
        cmd_heave_m: i.pose.heave_m,
        cmd_pitch_deg: deg(i.pose.pitch_rad),
        cmd_roll_deg: deg(i.pose.roll_rad),
        slider_set_m: i.geometry.sliders_m,
        slider_m: r.sliders_m,
        true_dz_m: truth.map(|t| t.dz_m),
        true_dr_m: truth.map(|t| t.dr_m),
        true_dz_dot_mps: truth.map(|t| t.dz_dot_mps),
        length_m: r.reel.length_m,
        spool_speed_mps: r.reel.spool_speed_mps,
        motor_voltage_v: truth.map(|t| t.motor_voltage_v),
        motor_torque_nm: truth.map(|t| t.motor_torque_nm),
        motor_current_a: r.reel.motor_current_a,
        load_n: r.surrogate.map(|s| s.load_n),
        arrival_angle_deg: r.surrogate.map(|s| deg(s.arrival_angle_rad)),
        tension_n: i.fb.tension_sample_n,
        true_tension_top_n: truth.map(|t| t.tension_top_n),
        true_tension_bottom_n: truth.map(|t| t.tension_bottom_n),
        true_arrival_angle_deg: truth.map(|t| deg(t.arrival_angle_rad)),
        true_departure_angle_deg: truth.map(|t| deg(t.departure_angle_rad)),
        mocap_dz_m: i.fb.mocap.map(|d| d.dz_m),
        mocap_dr_m: i.fb.mocap.map(|d| d.dr_m),
        dgps_raw_dz_m: i.fb.dgps_raw_dz_m,
        dgps_gate: i.fb.dgps_gate,
        dgps_dz_m: i.fb.filter_sample_dz_m,
        acc1_mps2: i.fb.acc1_mps2,
        acc2_mps2: i.fb.acc2_mps2,
        est_dz_m: i.est.map(|e| e.dz_m),
        est_dz_dot_mps: i.est.map(|e| e.dz_dot_mps),
        est_dz_ddot_mps2: i.est.map(|e| e.dz_ddot_mps2),
        est_mu1_mps2: i.est.map(|e| e.mu1_mps2),
        est_mu2_mps2: i.est.map(|e| e.mu2_mps2),
        foh_dz_m: i.foh,
        feedback_dz_m: i.control_in.map(|c| c.dz_m),
        feedback_dz_dot_mps: i.control_in.map(|c| c.dz_dot_mps),
        feedback_dr_m: i.control_in.map(|c| c.dr_m),
        ref_length_m: report.and_then(|c| c.reference_length_m),
        cmd_length_m: report.and_then(|c| c.commanded_length_m),
        length_error_m: report.and_then(|c| c.length_error_m),
        alpha: report.and_then(|c| c.alpha),
        low_pass_active: report.and_then(|c| c.low_pass_active),
        kp: report.and_then(|c| c.kp),
        kd: report.and_then(|c| c.kd),
        theory_reference,
        model_length_m: None,
        theory_tension_n: None,
        theory_arrival_angle_deg: None,
        geometric_angle_deg: None,
        mode: i.mode,
        tick_lateness_s: i.lateness,
    }
}

/// Fills the theory columns of `row` from its [`SampleRow::theory_reference`] and `length_m`
/// (on the logger thread, every row in tick order: `theory` warm-starts from the last solve).
/// Without a reference all four stay empty; with a non-finite one only the geometric angle is
/// written (as a non-finite value, i.e. an empty cell that is counted).
pub fn fill_theory(row: &mut SampleRow, theory: &mut dyn TheoryModel) {
    let Some(reference) = row.theory_reference else {
        return;
    };
    if reference.is_finite() {
        row.model_length_m = theory.reference_length_m(reference);
        let solved = theory.catenary_at_uav(reference, row.length_m);
        row.theory_tension_n = solved.map(|t| t.0);
        row.theory_arrival_angle_deg = solved.map(|t| t.1.to_degrees());
    }
    row.geometric_angle_deg = Some(reference.dz_m.atan2(reference.dr_m).to_degrees());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts its solves; tension = the length, angle = atan2(Δz, Δr).
    #[derive(Default)]
    struct Counting(u32);
    impl TheoryModel for Counting {
        fn reference_length_m(&self, d: RelativePosition) -> Option<f64> {
            Some(d.dz_m.hypot(d.dr_m))
        }
        fn catenary_at_uav(&mut self, d: RelativePosition, l: f64) -> Option<(f64, f64)> {
            self.0 += 1;
            Some((l, d.dz_m.atan2(d.dr_m)))
        }
    }

    #[test]
    fn theory_is_filled_from_the_reference() {
        let mut theory = Counting::default();
        let mut row = SampleRow {
            length_m: 5.5,
            theory_reference: Some(RelativePosition {
                dr_m: 3.0,
                dz_m: 4.0,
            }),
            ..SampleRow::default()
        };
        fill_theory(&mut row, &mut theory);
        assert_eq!(row.model_length_m, Some(5.0));
        assert_eq!(row.theory_tension_n, Some(5.5));
        let angle = 4f64.atan2(3.0).to_degrees();
        assert_eq!(row.theory_arrival_angle_deg, Some(angle));
        assert_eq!(row.geometric_angle_deg, Some(angle));
        assert_eq!(theory.0, 1);
    }

    #[test]
    fn no_reference_no_theory_and_no_solve() {
        let mut theory = Counting::default();
        let mut row = SampleRow::default();
        fill_theory(&mut row, &mut theory);
        assert_eq!(row, SampleRow::default());
        // A non-finite reference: no solve, the geometric angle is NaN (written empty, counted).
        row.theory_reference = Some(RelativePosition {
            dr_m: f64::NAN,
            dz_m: 1.0,
        });
        fill_theory(&mut row, &mut theory);
        assert_eq!(theory.0, 0);
        assert!((row.model_length_m, row.theory_tension_n) == (None, None));
        assert!(row.geometric_angle_deg.is_some_and(f64::is_nan));
    }
}
