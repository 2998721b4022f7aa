//! The per-tick sample row of `samples.csv`, the file's schema and its CSV formatting.
//!
//! [`COLUMNS`] is the one definition of the file: every column's name, unit, when it must hold a
//! value, and how its cell is taken from a [`SampleRow`]. The header ([`HEADER`]), the writer
//! ([`RowFormatter`]) and the reader's column sets (`report::samples`: numeric, required, truth,
//! stream columns, via [`column_names`]) are all derived from it.
//!
//! [`SampleRow`] is a plain `Copy` struct built inside the tick without allocation and sent to
//! the logger thread, which fills the theory columns ([`crate::experiment::row::fill_theory`])
//! and formats it. SI units except the `_deg` columns. `None` is an EMPTY cell (never `NaN`);
//! a non-finite value is written as an empty cell too, and counted, so that a run can report it.

use crate::decimal::Decimal;
use crate::frame::RelativePosition;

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

/// When a column must hold a value (the report's data-quality rules, `docs/results.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// May be empty in a tick: a sensor without a sample, an estimator not started yet, a
    /// controller without a report.
    Optional,
    /// Every row from row 0: the rig's own values (time, commands, set-points, lateness).
    Always,
    /// Every row of a run with ground truth (the simulated plant); a hw run has none.
    Truth,
    /// Every row from the column's first value on a hw run (a device stream, or the MoCap Δ the
    /// theory uses); every row of a simulated run.
    Stream,
}

/// How a column's cell comes from a row.
#[derive(Debug, Clone, Copy)]
pub enum Value {
    /// A number (`None`: an empty cell).
    Number(fn(&SampleRow) -> Option<f64>),
    /// A label (`None`: an empty cell).
    Label(fn(&SampleRow) -> Option<&'static str>),
}

/// One column of `samples.csv`.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// The header name.
    pub name: &'static str,
    /// The unit of its numbers (`1`: dimensionless; `0/1`: a flag; empty for labels).
    pub unit: &'static str,
    /// When it must hold a value.
    pub need: Need,
    /// Its cell in a row.
    pub value: Value,
}

/// Which columns [`column_names`] selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Select {
    /// The numeric columns.
    Numeric,
    /// The numeric columns that must hold a value ([`Need::Always`], [`Need::Truth`],
    /// [`Need::Stream`]; `mode`, a label, is checked by the reader on every row anyway).
    Required,
    /// [`Need::Truth`].
    Truth,
    /// [`Need::Stream`].
    Stream,
}

impl Select {
    const fn takes(self, c: &Column) -> bool {
        match self {
            Select::Numeric => matches!(c.value, Value::Number(_)),
            Select::Required => {
                matches!(c.value, Value::Number(_)) && !matches!(c.need, Need::Optional)
            }
            Select::Truth => matches!(c.need, Need::Truth),
            Select::Stream => matches!(c.need, Need::Stream),
        }
    }
}

/// The names of the selected columns in file order; `N` must be their number (checked when
/// the constant that calls it is evaluated, i.e. at compile time).
pub const fn column_names<const N: usize>(select: Select) -> [&'static str; N] {
    let mut out = [""; N];
    let (mut i, mut n) = (0, 0);
    while i < COLUMNS.len() {
        if select.takes(&COLUMNS[i]) {
            assert!(n < N, "more columns selected than the array holds");
            out[n] = COLUMNS[i].name;
            n += 1;
        }
        i += 1;
    }
    assert!(n == N, "fewer columns selected than the array holds");
    out
}

/// Defines [`COLUMNS`] and [`HEADER`] from one list.
macro_rules! schema {
    ($($name:literal $unit:literal $need:ident $kind:ident $get:expr;)+) => {
        /// Every column of `samples.csv` in the file's order: the one definition of the schema.
        pub const COLUMNS: &[Column] = &[$(Column {
            name: $name,
            unit: $unit,
            need: Need::$need,
            value: Value::$kind($get),
        }),+];
        /// The exact header of `samples.csv` (the names of [`COLUMNS`], comma-separated).
        pub const HEADER: &str = schema!(@join $($name)+);
    };
    (@join $first:literal $($rest:literal)*) => { concat!($first $(, ",", $rest)*) };
}

fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

schema! {
    "t_s" "s" Always Number |r| Some(r.t_s);
    "cmd_heave_m" "m" Always Number |r| Some(r.cmd_heave_m);
    "cmd_pitch_deg" "deg" Always Number |r| Some(r.cmd_pitch_deg);
    "cmd_roll_deg" "deg" Always Number |r| Some(r.cmd_roll_deg);
    "slider1_set_m" "m" Always Number |r| Some(r.slider_set_m[0]);
    "slider2_set_m" "m" Always Number |r| Some(r.slider_set_m[1]);
    "slider3_set_m" "m" Always Number |r| Some(r.slider_set_m[2]);
    "slider1_m" "m" Stream Number |r| Some(r.slider_m[0]);
    "slider2_m" "m" Stream Number |r| Some(r.slider_m[1]);
    "slider3_m" "m" Stream Number |r| Some(r.slider_m[2]);
    "true_dz_m" "m" Truth Number |r| r.true_dz_m;
    "true_dr_m" "m" Truth Number |r| r.true_dr_m;
    "true_dz_dot_mps" "m/s" Truth Number |r| r.true_dz_dot_mps;
    "length_m" "m" Stream Number |r| Some(r.length_m);
    "spool_speed_mps" "m/s" Stream Number |r| Some(r.spool_speed_mps);
    "motor_voltage_v" "V" Truth Number |r| r.motor_voltage_v;
    "motor_torque_nm" "N·m" Truth Number |r| r.motor_torque_nm;
    "motor_current_a" "A" Stream Number |r| Some(r.motor_current_a);
    "load_n" "N" Optional Number |r| r.load_n;
    "arrival_angle_deg" "deg" Optional Number |r| r.arrival_angle_deg;
    "tension_n" "N" Optional Number |r| r.tension_n;
    "true_tension_top_n" "N" Truth Number |r| r.true_tension_top_n;
    "true_tension_bottom_n" "N" Truth Number |r| r.true_tension_bottom_n;
    "true_arrival_angle_deg" "deg" Truth Number |r| r.true_arrival_angle_deg;
    "true_departure_angle_deg" "deg" Truth Number |r| r.true_departure_angle_deg;
    "mocap_dz_m" "m" Optional Number |r| r.mocap_dz_m;
    "mocap_dr_m" "m" Optional Number |r| r.mocap_dr_m;
    "dgps_raw_dz_m" "m" Optional Number |r| r.dgps_raw_dz_m;
    "dgps_gate" "" Optional Label |r| r.dgps_gate.map(GateLabel::as_str);
    "dgps_dz_m" "m" Optional Number |r| r.dgps_dz_m;
    "acc1_mps2" "m/s²" Optional Number |r| r.acc1_mps2;
    "acc2_mps2" "m/s²" Optional Number |r| r.acc2_mps2;
    "est_dz_m" "m" Optional Number |r| r.est_dz_m;
    "est_dz_dot_mps" "m/s" Optional Number |r| r.est_dz_dot_mps;
    "est_dz_ddot_mps2" "m/s²" Optional Number |r| r.est_dz_ddot_mps2;
    "est_mu1_mps2" "m/s²" Optional Number |r| r.est_mu1_mps2;
    "est_mu2_mps2" "m/s²" Optional Number |r| r.est_mu2_mps2;
    "foh_dz_m" "m" Optional Number |r| r.foh_dz_m;
    "feedback_dz_m" "m" Optional Number |r| r.feedback_dz_m;
    "feedback_dz_dot_mps" "m/s" Optional Number |r| r.feedback_dz_dot_mps;
    "feedback_dr_m" "m" Optional Number |r| r.feedback_dr_m;
    "ref_length_m" "m" Optional Number |r| r.ref_length_m;
    "cmd_length_m" "m" Optional Number |r| r.cmd_length_m;
    "length_error_m" "m" Optional Number |r| r.length_error_m;
    "alpha" "1" Optional Number |r| r.alpha;
    "low_pass_active" "0/1" Optional Number |r| r.low_pass_active.map(flag);
    "kp" "V/m" Optional Number |r| r.kp;
    "kd" "V·s/m" Optional Number |r| r.kd;
    "model_length_m" "m" Stream Number |r| r.model_length_m;
    "theory_tension_n" "N" Stream Number |r| r.theory_tension_n;
    "theory_arrival_angle_deg" "deg" Stream Number |r| r.theory_arrival_angle_deg;
    "geometric_angle_deg" "deg" Stream Number |r| r.geometric_angle_deg;
    "mode" "" Always Label |r| Some(r.mode.as_str());
    "tick_lateness_s" "s" Always Number |r| Some(r.tick_lateness_s);
}

/// One 100 Hz tick of every channel (see the module docs and [`COLUMNS`]).
///
/// The theory columns (`model_length_m` … `geometric_angle_deg`) are `None` when the tick sends
/// the row; the logger thread fills them from [`SampleRow::theory_reference`] and `length_m`
/// ([`crate::experiment::row::fill_theory`]), so that no catenary is solved inside a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[allow(missing_docs)] // every other field is one column of the contract, named as its column
pub struct SampleRow {
    pub t_s: f64,
    pub cmd_heave_m: f64,
    pub cmd_pitch_deg: f64,
    pub cmd_roll_deg: f64,
    pub slider_set_m: [f64; 3],
    pub slider_m: [f64; 3],
    pub true_dz_m: Option<f64>,
    pub true_dr_m: Option<f64>,
    pub true_dz_dot_mps: Option<f64>,
    pub length_m: f64,
    pub spool_speed_mps: f64,
    pub motor_voltage_v: Option<f64>,
    pub motor_torque_nm: Option<f64>,
    pub motor_current_a: f64,
    pub load_n: Option<f64>,
    pub arrival_angle_deg: Option<f64>,
    pub tension_n: Option<f64>,
    pub true_tension_top_n: Option<f64>,
    pub true_tension_bottom_n: Option<f64>,
    pub true_arrival_angle_deg: Option<f64>,
    pub true_departure_angle_deg: Option<f64>,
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
    /// Where the theory columns are computed (not a column itself; `None`: no reference yet).
    pub theory_reference: Option<RelativePosition>,
    pub model_length_m: Option<f64>,
    pub theory_tension_n: Option<f64>,
    pub theory_arrival_angle_deg: Option<f64>,
    pub geometric_angle_deg: Option<f64>,
    pub mode: Mode,
    pub tick_lateness_s: f64,
}

/// Formats rows into a reusable buffer, counting non-finite values written as empty cells.
#[derive(Debug, Default)]
pub struct RowFormatter {
    line: Vec<u8>,
    decimal: Decimal,
    /// Values that were not finite and were written as empty cells.
    pub non_finite: u64,
}

impl RowFormatter {
    /// Formats one row (with its newline) and returns the line's bytes.
    pub fn format(&mut self, r: &SampleRow) -> &[u8] {
        self.line.clear();
        for column in COLUMNS {
            match column.value {
                Value::Number(get) => match get(r) {
                    Some(x) if x.is_finite() => self.decimal.push_display(&mut self.line, x),
                    Some(_) => self.non_finite += 1,
                    None => {}
                },
                Value::Label(get) => {
                    if let Some(text) = get(r) {
                        self.line.extend_from_slice(text.as_bytes());
                    }
                }
            }
            self.line.push(b',');
        }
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
            true_dz_m: Some(f64::NAN),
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

    /// The header and the column table of docs/results.md ("Columns") are this schema.
    #[test]
    fn docs_results_md_documents_this_schema() {
        let doc = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results.md"));
        assert!(doc.contains(&format!("```text\n{HEADER}\n```")), "header");
        for c in COLUMNS {
            let unit = if c.unit.is_empty() { "(label)" } else { c.unit };
            let need = match c.need {
                Need::Always => "every row",
                Need::Truth => "every row with ground truth (sim)",
                Need::Stream => "every row from its first value (hw) / every row (sim)",
                Need::Optional => "may be empty",
            };
            let line = format!("| `{}` | {unit} | {need} |", c.name);
            assert!(doc.contains(&line), "{line}");
        }
    }

    /// The header as it was written out by hand before the schema table (issue #9): the file
    /// contract does not change.
    #[test]
    fn the_header_is_the_contracts() {
        assert_eq!(
            HEADER,
            "t_s,cmd_heave_m,cmd_pitch_deg,cmd_roll_deg,\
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
mode,tick_lateness_s"
        );
    }

    /// A hw row: no ground truth and no theory reference yet are absent (`None`): empty cells,
    /// not counted as non-finite (they were NaN, 9 counted per hw row, before issue #9).
    #[test]
    fn absent_truth_is_empty_and_not_counted() {
        let mut f = RowFormatter::default();
        let row = SampleRow {
            t_s: 0.01,
            length_m: 4.45,
            ..SampleRow::default()
        };
        let line = String::from_utf8(f.format(&row).to_vec()).unwrap();
        let names: Vec<&str> = HEADER.split(',').collect();
        let cells: Vec<&str> = line.trim_end().split(',').collect();
        for c in COLUMNS.iter().filter(|c| c.need == Need::Truth) {
            let k = names.iter().position(|n| *n == c.name).unwrap();
            assert_eq!(cells[k], "", "{}", c.name);
        }
        assert_eq!(f.non_finite, 0);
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
