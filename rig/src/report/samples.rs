//! Reading a run's `samples.csv` (the results-folder contract, `docs/results.md`).
//!
//! Columns are found by header name, so the runner may append columns at the end. Only `t_s` and
//! `mode` must exist; a missing contract column reads as all-empty and is listed in
//! [`Samples::missing_columns`] (the summary's "no NaN / empty required" target then fails for a
//! required one). Numbers keep the file's units (metres, newtons, degrees where the column name
//! says `_deg`).
//!
//! A row is malformed — [`ReportError::Malformed`] naming `file:line` — when it has fewer cells
//! than the header, a cell is not a number, `t_s` is empty or not finite, `mode` is not
//! `run|stopping|stopped`, or `dgps_gate` is not empty or `accepted|stale|duplicate|jump`. A
//! non-finite number elsewhere (NaN, inf) breaks the contract but not the reading: it is counted
//! in [`Samples::non_finite_cells`], kept out of every statistic, and fails the data-quality target.

use std::path::Path;

use super::ReportError;
use crate::experiment::sample::{Select, column_names};

/// Every numeric column of the contract, in the contract's order (`mode` and `dgps_gate` are text):
/// derived from the schema, [`crate::experiment::sample::COLUMNS`].
pub const NUMERIC_COLUMNS: [&str; 52] = column_names(Select::Numeric);

/// The numeric columns that must hold a value in every row (plant truth, encoder, motor, model,
/// theory, timing). Sensor, estimator and controller channels may be empty in a tick: an empty
/// cell there is the contract's "no sample this tick" (e.g. the surrogate's 100 Hz load cell
/// drifts against the 100 Hz tick, so a tick occasionally receives none). Such a cell is left out
/// of the statistics without failing the data-quality target; a NaN in any column still fails it.
/// The schema's columns whose [`Need`](crate::experiment::sample::Need) is not `Optional`.
pub const REQUIRED_COLUMNS: [&str; 27] = column_names(Select::Required);

/// The required columns that only a backend with ground truth (the simulated plant) can fill:
/// left out of the data-quality count when no row of the run has any ground truth (hw runs).
/// The schema's `Need::Truth` columns.
pub const TRUTH_COLUMNS: [&str; 9] = column_names(Select::Truth);

/// The required columns that a hardware run fills from a device stream (the drives' feedback:
/// encoder, sliders, motor current; MoCap: the model and theory columns, which use the
/// MoCap-measured Δ). Tick 0 may come before a stream's first sample, so on a run without
/// ground truth the empty cells of such a column before its first value are not bad cells: they
/// are reported as a [`FirstSample`], and one later than [`LATE_FIRST_SAMPLE_S`] fails the
/// data-quality target. The other required columns (`t_s`, commands, setpoints, lateness) are
/// the rig's own and must be filled from row 0. The schema's `Need::Stream` columns.
pub const STREAM_COLUMNS: [&str; 10] = column_names(Select::Stream);

/// A stream column's first value later than this (s of run time) is a late first sample, a
/// data-quality failure: 100 ticks, ten times the VM's longest measured freeze (~110 ms) and far
/// above a live stream's first sample (MoCap at 120 Hz: 8 ms), well inside the 5 s settling.
pub const LATE_FIRST_SAMPLE_S: f64 = 1.0;

/// When a [`STREAM_COLUMNS`] column of a hardware run got its first value, if not in row 0.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FirstSample {
    /// The column.
    pub column: String,
    /// `t_s` of the first row holding a value (s).
    pub t_s: f64,
    /// Empty rows before it (not counted as bad cells).
    pub rows_before: usize,
}

/// The run phase of a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The experiment proper.
    Run,
    /// The controlled stop (ramping to neutral).
    Stopping,
    /// Stopped.
    Stopped,
}

/// The dGPS gate's decision on a sample received in a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gate {
    /// Fed to the filter.
    Accepted,
    /// Dropped: its time did not advance with the local clock.
    Stale,
    /// Dropped: a repeat of the previous message.
    Duplicate,
    /// Dropped: a jump of more than the allowed step.
    Jump,
}

/// The columns of one `samples.csv`, one entry per row (`None` = empty cell or non-finite).
#[derive(Clone, Debug, Default)]
pub struct Samples {
    /// `t_s` of every row (s).
    pub t_s: Vec<f64>,
    /// `mode` of every row.
    pub mode: Vec<Mode>,
    /// `dgps_gate` of every row.
    pub dgps_gate: Vec<Option<Gate>>,
    /// The numeric columns, indexed like [`NUMERIC_COLUMNS`].
    columns: Vec<Vec<Option<f64>>>,
    /// Contract columns absent from the header.
    pub missing_columns: Vec<String>,
    /// Cells that held NaN or ±inf.
    pub non_finite_cells: usize,
    /// Empty cells in [`REQUIRED_COLUMNS`] (a missing required column counts every row; the
    /// [`TRUTH_COLUMNS`] only when the run has ground truth; a non-finite cell is counted in
    /// [`Samples::non_finite_cells`] only, never here too).
    pub empty_required_cells: usize,
    /// On a run without ground truth: the [`STREAM_COLUMNS`] whose first value is not in row 0.
    pub first_samples: Vec<FirstSample>,
    /// (column index, row index) of every non-finite cell.
    non_finite_at: Vec<(usize, usize)>,
    /// Whether any row holds ground truth (`true_dz_m`): false for hw runs.
    pub ground_truth: bool,
    /// The first data-quality problem, as `line N: column: what`.
    pub first_problem: Option<String>,
}

impl Samples {
    /// Reads and checks a `samples.csv`.
    pub fn read(path: &Path) -> Result<Samples, ReportError> {
        let file = std::fs::File::open(path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => ReportError::MissingSamples {
                path: path.to_owned(),
            },
            _ => ReportError::Io {
                path: path.to_owned(),
                source,
            },
        })?;
        Samples::from_reader(std::io::BufReader::new(file), path)
    }

    /// Parses CSV text from `reader`; `path` names the file in errors.
    pub fn from_reader(reader: impl std::io::Read, path: &Path) -> Result<Samples, ReportError> {
        let malformed = |line: u64, reason: String| ReportError::Malformed {
            path: path.to_owned(),
            line,
            reason,
        };
        let mut csv = csv::ReaderBuilder::new().flexible(true).from_reader(reader);
        let header = csv
            .byte_headers()
            .map_err(|e| malformed(1, e.to_string()))?
            .clone();
        let columns = crate::csv_columns::Columns::new(header.iter())
            .map_err(|e| malformed(1, e.to_string()))?;
        let find = |name: &str| columns.find(name);
        let layout = Layout {
            numeric: NUMERIC_COLUMNS.iter().map(|c| find(c)).collect(),
            mode: find("mode").ok_or_else(|| malformed(1, "no `mode` column".into()))?,
            gate: find("dgps_gate"),
            width: header.len(),
        };
        if layout.numeric[0].is_none() {
            return Err(malformed(1, "no `t_s` column".into()));
        }
        let mut samples = Samples {
            columns: vec![Vec::new(); NUMERIC_COLUMNS.len()],
            ..Samples::default()
        };
        samples.missing_columns = NUMERIC_COLUMNS
            .iter()
            .zip(&layout.numeric)
            .filter(|(_, i)| i.is_none())
            .map(|(c, _)| c.to_string())
            .chain(layout.gate.is_none().then(|| "dgps_gate".to_string()))
            .collect();
        let mut record = csv::ByteRecord::new();
        loop {
            let more = csv.read_byte_record(&mut record).map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                malformed(line, e.to_string())
            })?;
            if !more {
                break;
            }
            let line = record.position().map_or(0, |p| p.line());
            samples
                .push_row(&record, &layout)
                .map_err(|reason| malformed(line, reason))?;
        }
        samples.count_missing_required();
        Ok(samples)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The values of a numeric contract column (all `None` when the file lacks it).
    ///
    /// # Panics
    /// When `name` is not one of [`NUMERIC_COLUMNS`] (a programming error, not bad input).
    pub fn col(&self, name: &str) -> &[Option<f64>] {
        &self.columns[column_index(name)]
    }

    fn push_row(&mut self, record: &csv::ByteRecord, layout: &Layout) -> Result<(), String> {
        if record.len() < layout.width {
            return Err(format!(
                "{} cells, the header has {}",
                record.len(),
                layout.width
            ));
        }
        let line = record.position().map_or(0, |p| p.line());
        for (k, index) in layout.numeric.iter().enumerate() {
            let value = match index {
                Some(i) => self.parse_number(&record[*i], k, line)?,
                None => None,
            };
            self.columns[k].push(value);
        }
        let t = self.columns[0].last().copied().flatten();
        self.t_s.push(t.ok_or("`t_s` is empty or not finite")?);
        self.mode.push(parse_mode(&record[layout.mode])?);
        let gate = match layout.gate {
            Some(i) => parse_gate(&record[i])?,
            None => None,
        };
        self.dgps_gate.push(gate);
        Ok(())
    }

    fn parse_number(&mut self, cell: &[u8], k: usize, line: u64) -> Result<Option<f64>, String> {
        let column = NUMERIC_COLUMNS[k];
        let text = std::str::from_utf8(cell)
            .map_err(|_| format!("`{column}`: not UTF-8"))?
            .trim();
        if text.is_empty() {
            return Ok(None);
        }
        let value: f64 = text
            .parse()
            .map_err(|_| format!("`{column}`: `{text}` is not a number"))?;
        if value.is_finite() {
            return Ok(Some(value));
        }
        self.non_finite_cells += 1;
        self.non_finite_at.push((k, self.t_s.len()));
        self.note(format!("line {line}: `{column}` is `{text}`"));
        Ok(None)
    }

    fn count_missing_required(&mut self) {
        // A run without any ground truth (the hw backend: no `true_dz_m` in any row) is not
        // required to fill the truth columns; a simulated run fills them in every row.
        // (A missing `true_dz_m` column is a broken file, not a hw run: still required.)
        self.ground_truth = self.is_empty()
            || self.missing_columns.iter().any(|c| c == "true_dz_m")
            || self.col("true_dz_m").iter().any(Option::is_some);
        for name in REQUIRED_COLUMNS {
            if !self.ground_truth && TRUTH_COLUMNS.contains(&name) {
                continue;
            }
            let empty = self.empty_cells(name);
            if empty > 0 {
                self.note(format!("`{name}`: {empty} empty cells"));
            }
            self.empty_required_cells += empty;
        }
    }

    /// The empty (not non-finite) cells of a required column, leaving out, on a run without
    /// ground truth, a stream column's rows before its first value (recorded in
    /// [`Samples::first_samples`]).
    fn empty_cells(&mut self, name: &str) -> usize {
        let k = column_index(name);
        let values = &self.columns[k];
        let non_finite_before = |row: usize| {
            self.non_finite_at
                .iter()
                .filter(|(c, r)| *c == k && *r < row)
                .count()
        };
        let empty = values.iter().filter(|v| v.is_none()).count() - non_finite_before(usize::MAX);
        let first = values.iter().position(Option::is_some);
        let Some(row) =
            first.filter(|&row| row > 0 && !self.ground_truth && STREAM_COLUMNS.contains(&name))
        else {
            return empty;
        };
        let rows_before = row - non_finite_before(row);
        if rows_before == 0 {
            return empty;
        }
        let t_s = self.t_s.get(row).copied().unwrap_or(0.0);
        self.first_samples.push(FirstSample {
            column: name.to_string(),
            t_s,
            rows_before,
        });
        empty - rows_before
    }

    fn note(&mut self, problem: String) {
        self.first_problem.get_or_insert(problem);
    }

    /// Builds samples from columns, for tests and benchmarks that synthesise data in memory.
    /// `columns` pairs contract column names with one value per row; absent columns are empty.
    pub fn from_columns(mode: Vec<Mode>, columns: &[(&str, Vec<Option<f64>>)]) -> Samples {
        let rows = mode.len();
        let mut samples = Samples {
            columns: vec![vec![None; rows]; NUMERIC_COLUMNS.len()],
            dgps_gate: vec![None; rows],
            mode,
            ..Samples::default()
        };
        for (name, values) in columns {
            if let Some(k) = NUMERIC_COLUMNS.iter().position(|c| c == name) {
                samples.columns[k] = values.clone();
                samples.columns[k].resize(rows, None);
            }
        }
        samples.t_s = samples.columns[0]
            .iter()
            .map(|v| v.unwrap_or(0.0))
            .collect();
        samples.count_missing_required();
        samples
    }
}

/// The index of a contract column in [`NUMERIC_COLUMNS`].
///
/// # Panics
/// When `name` is not one of them (a programming error, not bad input).
fn column_index(name: &str) -> usize {
    NUMERIC_COLUMNS
        .iter()
        .position(|c| *c == name)
        .unwrap_or_else(|| panic!("`{name}` is not a samples.csv column"))
}

/// Where each wanted column sits in the file.
struct Layout {
    numeric: Vec<Option<usize>>,
    mode: usize,
    gate: Option<usize>,
    width: usize,
}

fn parse_mode(cell: &[u8]) -> Result<Mode, String> {
    match cell {
        b"run" => Ok(Mode::Run),
        b"stopping" => Ok(Mode::Stopping),
        b"stopped" => Ok(Mode::Stopped),
        other => Err(format!(
            "`mode` is `{}`, expected run|stopping|stopped",
            String::from_utf8_lossy(other)
        )),
    }
}

fn parse_gate(cell: &[u8]) -> Result<Option<Gate>, String> {
    match cell {
        b"" => Ok(None),
        b"accepted" => Ok(Some(Gate::Accepted)),
        b"stale" => Ok(Some(Gate::Stale)),
        b"duplicate" => Ok(Some(Gate::Duplicate)),
        b"jump" => Ok(Some(Gate::Jump)),
        other => Err(format!(
            "`dgps_gate` is `{}`, expected empty or accepted|stale|duplicate|jump",
            String::from_utf8_lossy(other)
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Samples, ReportError> {
        Samples::from_reader(text.as_bytes(), Path::new("x/samples.csv"))
    }

    #[test]
    fn reads_by_name_with_extra_and_missing_columns() {
        let s =
            parse("t_s,mode,length_m,dgps_gate,extra\n0,run,5.5,accepted,9\n0.01,stopping,,,9\n")
                .unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.t_s, vec![0.0, 0.01]);
        assert_eq!(s.mode, vec![Mode::Run, Mode::Stopping]);
        assert_eq!(s.dgps_gate, vec![Some(Gate::Accepted), None]);
        assert_eq!(s.col("length_m"), &[Some(5.5), None]);
        assert!(s.col("tension_n").iter().all(Option::is_none));
        assert!(s.missing_columns.contains(&"tension_n".to_string()));
        // length_m empty once, and every other required column (26) missing in both rows.
        assert_eq!(s.empty_required_cells, 1 + 25 * 2);
        assert!(s.ground_truth);
    }

    #[test]
    fn a_run_without_any_ground_truth_need_not_fill_the_truth_columns() {
        let header = REQUIRED_COLUMNS.join(",") + ",mode";
        let row = |truth: &str| {
            REQUIRED_COLUMNS
                .iter()
                .map(|c| {
                    if TRUTH_COLUMNS.contains(c) {
                        truth
                    } else {
                        "1"
                    }
                })
                .collect::<Vec<_>>()
                .join(",")
                + ",run"
        };
        // No truth in any row (a hw run): only the other required columns count.
        let hw = parse(&format!("{header}\n{}\n{}\n", row(""), row(""))).unwrap();
        assert!(!hw.ground_truth);
        assert_eq!(hw.empty_required_cells, 0);
        // Truth in one row only (a simulated run with a gap): every gap counts.
        let gap = parse(&format!("{header}\n{}\n{}\n", row("2"), row(""))).unwrap();
        assert!(gap.ground_truth);
        assert_eq!(gap.empty_required_cells, TRUTH_COLUMNS.len());
    }

    /// Regression (issue #8 M): a hw run's tick 0 before the first MoCap frame left the
    /// MoCap-derived columns of row 0 empty, failing the data target by chance.
    #[test]
    fn a_hw_stream_column_is_checked_from_its_first_sample() {
        let header = REQUIRED_COLUMNS.join(",") + ",mode";
        // Row `i` with `empty` cells left empty; truth columns always empty (a hw run).
        let row = |i: usize, empty: &[&str]| {
            REQUIRED_COLUMNS
                .iter()
                .map(|c| match c {
                    &"t_s" => format!("{}", i as f64 * 0.01),
                    c if TRUTH_COLUMNS.contains(c) || empty.contains(c) => String::new(),
                    _ => "1".into(),
                })
                .collect::<Vec<_>>()
                .join(",")
                + ",run"
        };
        let theory = ["model_length_m", "theory_tension_n"];
        let text = format!(
            "{header}\n{}\n{}\n{}\n",
            row(0, &theory),
            row(1, &[]),
            row(2, &[])
        );
        let hw = parse(&text).unwrap();
        assert!(!hw.ground_truth);
        assert_eq!(hw.empty_required_cells, 0, "{:?}", hw.first_problem);
        assert_eq!(
            hw.first_samples,
            theory.map(|c| FirstSample {
                column: c.into(),
                t_s: 0.01,
                rows_before: 1
            })
        );
        // A gap after the first sample, and the rig's own columns, still count.
        let text = format!(
            "{header}\n{}\n{}\n{}\n",
            row(0, &["cmd_heave_m"]),
            row(1, &[]),
            row(2, &["model_length_m"])
        );
        let gap = parse(&text).unwrap();
        assert_eq!(gap.empty_required_cells, 2);
        assert!(gap.first_samples.is_empty());
        // A NaN in a required column is one non-finite cell, not also an empty one.
        let text =
            format!("{header}\n{}\n{}\n", row(0, &[]), row(1, &[])).replacen(",1,", ",NaN,", 1);
        let nan = parse(&text).unwrap();
        assert_eq!((nan.non_finite_cells, nan.empty_required_cells), (1, 0));
    }

    /// A row written by the logger's formatter reads back as the same values, column by column
    /// (every numeric column of the schema filled, labels included).
    #[test]
    fn a_written_row_round_trips_through_the_reader() {
        use crate::experiment::sample::{
            COLUMNS, GateLabel, HEADER, Mode as RowMode, RowFormatter, SampleRow, Value,
        };
        let mut row = SampleRow {
            dgps_gate: Some(GateLabel::Stale),
            low_pass_active: Some(true),
            mode: RowMode::Stopping,
            ..SampleRow::default()
        };
        // Distinct values everywhere (0.1 + 0.2 style: the shortest form matters).
        let mut k = 0.0;
        let mut next = || {
            k += 1.0;
            Some(k * 0.1 + 0.2)
        };
        row.t_s = 1.25;
        (row.cmd_heave_m, row.cmd_pitch_deg, row.cmd_roll_deg) = (-0.3, 1e-7, 12345.678);
        row.slider_set_m = [2.1, 2.2, 2.3];
        row.slider_m = [2.0999999999999996, 2.2, 2.3];
        row.length_m = 4.450538459892611;
        row.spool_speed_mps = -0.0011235210848771786;
        row.motor_current_a = -0.042;
        row.tick_lateness_s = 0.000044934;
        for field in [
            &mut row.true_dz_m,
            &mut row.true_dr_m,
            &mut row.true_dz_dot_mps,
            &mut row.motor_voltage_v,
            &mut row.motor_torque_nm,
            &mut row.load_n,
            &mut row.arrival_angle_deg,
            &mut row.tension_n,
            &mut row.true_tension_top_n,
            &mut row.true_tension_bottom_n,
            &mut row.true_arrival_angle_deg,
            &mut row.true_departure_angle_deg,
            &mut row.mocap_dz_m,
            &mut row.mocap_dr_m,
            &mut row.dgps_raw_dz_m,
            &mut row.dgps_dz_m,
            &mut row.acc1_mps2,
            &mut row.acc2_mps2,
            &mut row.est_dz_m,
            &mut row.est_dz_dot_mps,
            &mut row.est_dz_ddot_mps2,
            &mut row.est_mu1_mps2,
            &mut row.est_mu2_mps2,
            &mut row.foh_dz_m,
            &mut row.feedback_dz_m,
            &mut row.feedback_dz_dot_mps,
            &mut row.feedback_dr_m,
            &mut row.ref_length_m,
            &mut row.cmd_length_m,
            &mut row.length_error_m,
            &mut row.alpha,
            &mut row.kp,
            &mut row.kd,
            &mut row.model_length_m,
            &mut row.theory_tension_n,
            &mut row.theory_arrival_angle_deg,
            &mut row.geometric_angle_deg,
        ] {
            *field = next();
        }
        let mut f = RowFormatter::default();
        let text = format!("{HEADER}\n{}", String::from_utf8_lossy(f.format(&row)));
        let s = parse(&text).unwrap();
        assert_eq!(s.len(), 1);
        assert!(s.missing_columns.is_empty(), "{:?}", s.missing_columns);
        assert_eq!((s.empty_required_cells, s.non_finite_cells), (0, 0));
        for c in COLUMNS {
            if let Value::Number(get) = c.value {
                assert_eq!(s.col(c.name), &[get(&row)], "{}", c.name);
            }
        }
        assert_eq!(s.mode, [Mode::Stopping]);
        assert_eq!(s.dgps_gate, [Some(Gate::Stale)]);
    }

    #[test]
    fn malformed_rows_name_the_line() {
        let cases = [
            ("t_s,mode\n0,run\nx,run\n", 3, "not a number"),
            ("t_s,mode\n0,run\n0.01,walk\n", 3, "mode"),
            ("t_s,mode\n0,run\n,run\n", 3, "t_s"),
            ("t_s,mode,dgps_gate\n0,run,maybe\n", 2, "dgps_gate"),
            ("t_s,mode,length_m\n0,run,1\n0.01,run\n", 3, "cells"),
            ("t_s,length_m\n0,1\n", 1, "mode"),
        ];
        for (text, line, what) in cases {
            match parse(text) {
                Err(ReportError::Malformed {
                    line: l, reason, ..
                }) => {
                    assert_eq!(l, line, "{text}: {reason}");
                    assert!(reason.contains(what), "{text}: {reason}");
                }
                other => panic!("{text}: {other:?}"),
            }
        }
    }

    #[test]
    fn a_byte_order_mark_is_accepted() {
        let s = parse("\u{feff}t_s,mode,tension_n\n0,run,2\n").unwrap();
        assert_eq!(s.t_s, [0.0]);
        assert_eq!(s.col("tension_n"), &[Some(2.0)]);
    }

    #[test]
    fn a_duplicate_column_is_refused() {
        match parse("t_s,mode,tension_n,tension_n\n0,run,2,3\n") {
            Err(ReportError::Malformed { line, reason, .. }) => {
                assert_eq!(line, 1);
                assert!(
                    reason.contains("`tension_n` appears twice (columns 3 and 4)"),
                    "{reason}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn non_finite_values_are_counted_not_used() {
        let s = parse("t_s,mode,tension_n\n0,run,NaN\n0.01,run,inf\n0.02,run,2\n").unwrap();
        assert_eq!(s.non_finite_cells, 2);
        assert_eq!(s.col("tension_n"), &[None, None, Some(2.0)]);
        assert!(s.first_problem.unwrap().contains("line 2"));
    }

    /// Regression: a tick without a load-cell sample (the surrogate's 100 Hz drifts against the
    /// 100 Hz tick) is an empty `load_n` cell, the contract's "no sample", not a bad cell; a NaN
    /// in a sensor channel stays bad.
    #[test]
    fn empty_sensor_cell_is_no_sample_but_nan_is_bad() {
        let header = format!("{},mode\n", REQUIRED_COLUMNS.join(","));
        let full = vec!["1"; REQUIRED_COLUMNS.len()].join(",");
        let text = format!("{header}{full},run\n{full},run\n");
        let with_load = |cells: [&str; 2]| {
            let mut t = format!("load_n,{header}");
            for (line, cell) in text.lines().skip(1).zip(cells) {
                t += &format!("{cell},{line}\n");
            }
            parse(&t).unwrap()
        };
        let empty = with_load(["2.5", ""]);
        assert_eq!(empty.empty_required_cells, 0);
        assert_eq!(empty.non_finite_cells, 0);
        assert_eq!(empty.col("load_n"), &[Some(2.5), None]);
        let nan = with_load(["2.5", "NaN"]);
        assert_eq!(nan.non_finite_cells, 1);
        assert!(nan.first_problem.unwrap().contains("load_n"));
    }

    #[test]
    fn garbage_never_panics() {
        for text in [
            "",
            "\n",
            "t_s,mode\n\u{0}\u{1},,,,\n",
            "t_s,mode\n\"0,run\n",
            "t_s,mode\n1e999,run\n",
        ] {
            let _ = parse(text);
        }
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Any bytes after a valid header: an error or samples, never a panic.
            #[test]
            fn arbitrary_rows_never_panic(body in proptest::collection::vec(any::<u8>(), 0..400)) {
                let mut text = b"t_s,mode,length_m,dgps_gate\n".to_vec();
                text.extend(body);
                let _ = Samples::from_reader(&text[..], Path::new("p.csv"));
            }

            /// Rows written from values read back as the same values, empty cells as None.
            #[test]
            fn written_values_read_back(values in proptest::collection::vec(proptest::option::of(-1e6f64..1e6), 1..50)) {
                let mut text = String::from("t_s,mode,tension_n\n");
                for (i, v) in values.iter().enumerate() {
                    let cell = v.map_or(String::new(), |v| format!("{v}"));
                    text += &format!("{i},run,{cell}\n");
                }
                let s = Samples::from_reader(text.as_bytes(), Path::new("p.csv")).unwrap();
                prop_assert_eq!(s.col("tension_n"), &values[..]);
                prop_assert_eq!(s.len(), values.len());
            }
        }
    }
}
