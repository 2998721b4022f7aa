//! The per-tick sample row of `samples.csv` and its CSV formatting.
//!
//! [`SampleRow`] is a plain `Copy` struct built inside the tick without allocation and sent to
//! the logger thread, which formats it ([`SampleRow::write_csv`]). Columns follow the results
//! folder contract ([`HEADER`]): SI units except the `_deg` columns. `None` and any non-finite
//! value are written as an EMPTY cell (never `NaN`); the writer counts non-finite values so that
//! a run can report them.

use std::io::Write;

/// The exact header of `samples.csv` (the contract's column order).
pub const HEADER: &str = "t_s,cmd_heave_m,cmd_pitch_deg,cmd_roll_deg,\
slider1_set_m,slider2_set_m,slider3_set_m,slider1_m,slider2_m,slider3_m,\
true_dz_m,true_dr_m,true_dz_dot_mps,\
length_m,spool_speed_mps,motor_voltage_v,motor_torque_nm,motor_current_a,\
load_n,arrival_angle_deg,tension_n,\
true_tension_top_n,true_tension_bottom_n,true_arrival_angle_deg,true_departure_angle_deg,\
mocap_dz_m,mocap_dr_m,dgps_raw_dz_m,dgps_gate,dgps_dz_m,acc1_mps2,acc2_mps2,\
est_dz_m,est_dz_dot_mps,est_dz_ddot_mps2,est_mu1_mps2,est_mu2_mps2,foh_dz_m,\
feedback_dz_m,feedback_dz_dot_mps,feedback_dr_m,\
ref_length_m,cmd_length_m,length_error_m,alpha,low_pass_active,kp,kd,\
model_length_m,theory_tension_n,theory_arrival_angle_deg,geometric_angle_deg,\
mode,tick_lateness_s";

/// The run's mode in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Playing the profile (including the initial ramp from neutral).
    #[default]
    Run,
    /// Controlled stop: the platform ramps to neutral, the reel holds.
    Stopping,
    /// At rest after a stop.
    Stopped,
}

impl Mode {
    /// The CSV label.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Run => "run",
            Mode::Stopping => "stopping",
            Mode::Stopped => "stopped",
        }
    }
}

/// The dGPS gate's decision on a sample, as logged: `reel`'s own [`GateDecision`], whose
/// `as_str` is the CSV label (`accepted`, `stale`, `duplicate`, `jump`, `invalid`).
pub use reel::estimate::GateDecision as GateLabel;

/// One 100 Hz tick of every channel (see the module docs and docs/experiments.md).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[allow(missing_docs)] // every field is one column of the contract, named exactly as its column
pub struct SampleRow {
    pub t_s: f64,
    pub cmd_heave_m: f64,
    pub cmd_pitch_deg: f64,
    pub cmd_roll_deg: f64,
    pub slider_set_m: [f64; 3],
    pub slider_m: [f64; 3],
    pub true_dz_m: f64,
    pub true_dr_m: f64,
    pub true_dz_dot_mps: f64,
    pub length_m: f64,
    pub spool_speed_mps: f64,
    pub motor_voltage_v: f64,
    pub motor_torque_nm: f64,
    pub motor_current_a: f64,
    pub load_n: Option<f64>,
    pub arrival_angle_deg: Option<f64>,
    pub tension_n: Option<f64>,
    pub true_tension_top_n: f64,
    pub true_tension_bottom_n: f64,
    pub true_arrival_angle_deg: f64,
    pub true_departure_angle_deg: f64,
    pub mocap_dz_m: Option<f64>,
    pub mocap_dr_m: Option<f64>,
    pub dgps_raw_dz_m: Option<f64>,
    pub dgps_gate: Option<GateLabel>,
    pub dgps_dz_m: Option<f64>,
    pub acc1_mps2: Option<f64>,
    pub acc2_mps2: Option<f64>,
    pub est_dz_m: Option<f64>,
    pub est_dz_dot_mps: Option<f64>,
    pub est_dz_ddot_mps2: Option<f64>,
    pub est_mu1_mps2: Option<f64>,
    pub est_mu2_mps2: Option<f64>,
    pub foh_dz_m: Option<f64>,
    pub feedback_dz_m: Option<f64>,
    pub feedback_dz_dot_mps: Option<f64>,
    pub feedback_dr_m: Option<f64>,
    pub ref_length_m: Option<f64>,
    pub cmd_length_m: Option<f64>,
    pub length_error_m: Option<f64>,
    pub alpha: Option<f64>,
    pub low_pass_active: Option<bool>,
    pub kp: Option<f64>,
    pub kd: Option<f64>,
    pub model_length_m: Option<f64>,
    pub theory_tension_n: Option<f64>,
    pub theory_arrival_angle_deg: Option<f64>,
    pub geometric_angle_deg: f64,
    pub mode: Mode,
    pub tick_lateness_s: f64,
}

/// Formats rows into a reusable buffer, counting non-finite values written as empty cells.
#[derive(Debug, Default)]
pub struct RowFormatter {
    line: Vec<u8>,
    /// Values that were not finite and were written as empty cells.
    pub non_finite: u64,
}

impl RowFormatter {
    fn num(&mut self, x: f64) {
        if x.is_finite() {
            let _ = write!(self.line, "{x}");
        } else {
            self.non_finite += 1;
        }
        self.line.push(b',');
    }

    fn opt(&mut self, x: Option<f64>) {
        match x {
            Some(v) => self.num(v),
            None => self.line.push(b','),
        }
    }

    fn text(&mut self, s: &str) {
        self.line.extend_from_slice(s.as_bytes());
        self.line.push(b',');
    }

    /// Formats one row (with its newline) and returns the line's bytes.
    pub fn format(&mut self, r: &SampleRow) -> &[u8] {
        self.line.clear();
        for x in [r.t_s, r.cmd_heave_m, r.cmd_pitch_deg, r.cmd_roll_deg] {
            self.num(x);
        }
        for x in r.slider_set_m.into_iter().chain(r.slider_m) {
            self.num(x);
        }
        for x in [
            r.true_dz_m,
            r.true_dr_m,
            r.true_dz_dot_mps,
            r.length_m,
            r.spool_speed_mps,
            r.motor_voltage_v,
            r.motor_torque_nm,
            r.motor_current_a,
        ] {
            self.num(x);
        }
        for x in [r.load_n, r.arrival_angle_deg, r.tension_n] {
            self.opt(x);
        }
        for x in [
            r.true_tension_top_n,
            r.true_tension_bottom_n,
            r.true_arrival_angle_deg,
            r.true_departure_angle_deg,
        ] {
            self.num(x);
        }
        for x in [r.mocap_dz_m, r.mocap_dr_m, r.dgps_raw_dz_m] {
            self.opt(x);
        }
        self.text(r.dgps_gate.map_or("", GateLabel::as_str));
        for x in [
            r.dgps_dz_m,
            r.acc1_mps2,
            r.acc2_mps2,
            r.est_dz_m,
            r.est_dz_dot_mps,
            r.est_dz_ddot_mps2,
            r.est_mu1_mps2,
            r.est_mu2_mps2,
            r.foh_dz_m,
            r.feedback_dz_m,
            r.feedback_dz_dot_mps,
            r.feedback_dr_m,
            r.ref_length_m,
            r.cmd_length_m,
            r.length_error_m,
            r.alpha,
            r.low_pass_active.map(|b| if b { 1.0 } else { 0.0 }),
            r.kp,
            r.kd,
            r.model_length_m,
            r.theory_tension_n,
            r.theory_arrival_angle_deg,
        ] {
            self.opt(x);
        }
        self.num(r.geometric_angle_deg);
        self.text(r.mode.as_str());
        self.num(r.tick_lateness_s);
        // The last cell ends the line, not a comma.
        if let Some(last) = self.line.last_mut() {
            *last = b'\n';
        }
        &self.line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_rows_have_the_same_number_of_cells() {
        let columns = HEADER.split(',').count();
        assert_eq!(columns, 54);
        let mut f = RowFormatter::default();
        let row = SampleRow::default();
        let line = String::from_utf8(f.format(&row).to_vec()).unwrap();
        assert!(line.ends_with('\n'));
        assert_eq!(line.trim_end().split(',').count(), columns);
        let mut full = SampleRow {
            dgps_gate: Some(GateLabel::Jump),
            low_pass_active: Some(true),
            mode: Mode::Stopping,
            ..SampleRow::default()
        };
        full.kp = Some(1.5);
        let line = String::from_utf8(f.format(&full).to_vec()).unwrap();
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        let names: Vec<&str> = HEADER.split(',').collect();
        let cell = |name: &str| cells[names.iter().position(|n| *n == name).unwrap()];
        assert_eq!(cell("dgps_gate"), "jump");
        assert_eq!(cell("low_pass_active"), "1");
        assert_eq!(cell("kp"), "1.5");
        assert_eq!(cell("kd"), "");
        assert_eq!(cell("mode"), "stopping");
        assert_eq!(cell("tick_lateness_s"), "0");
    }

    #[test]
    fn non_finite_values_become_empty_cells_and_are_counted() {
        let mut f = RowFormatter::default();
        let row = SampleRow {
            true_dz_m: f64::NAN,
            tension_n: Some(f64::INFINITY),
            ..SampleRow::default()
        };
        let line = String::from_utf8(f.format(&row).to_vec()).unwrap();
        assert!(
            !line.to_lowercase().contains("nan") && !line.contains("inf"),
            "{line}"
        );
        assert_eq!(f.non_finite, 2);
    }

    #[test]
    fn floats_round_trip() {
        let mut f = RowFormatter::default();
        let row = SampleRow {
            t_s: 0.1 + 0.2,
            ..SampleRow::default()
        };
        let line = String::from_utf8(f.format(&row).to_vec()).unwrap();
        let first: f64 = line.split(',').next().unwrap().parse().unwrap();
        assert_eq!(first, 0.1 + 0.2);
    }
}
