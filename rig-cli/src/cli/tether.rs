//! `rig tether solve --input FILE.csv --output FILE.csv`: batch elastic catenary; `rig tether
//! simulate` (the lumped-mass dynamics) is in [`super::tether_simulate`].
//!
//! `rig tether solve`:
//! Input: CSV with the columns `dr_m,dz_m,length_m,weight_n_per_m,ea_n` (any order, found by
//! name; other columns are ignored), `#` comment lines allowed anywhere. Output: the five input
//! columns as written, then `h_top_n,v_top_n,tension_top_n,arrival_angle_deg,tension_bottom_n,
//! departure_angle_deg,error` with the meanings of `tests/fixtures/catenary.csv`. A row whose
//! values are not numbers, are out of range or have no solution keeps its input columns, leaves the
//! outputs empty and says why in `error`; the other rows still come out. A malformed file (no
//! header, a missing column, a row with the wrong number of fields) is bad input: exit 2 with
//! `file:line`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Subcommand;
use reel::tether::{self, CatenarySolution, Span, TetherProperties};

use super::{bad_input, exit};

/// Tether subcommands.
#[derive(Debug, Subcommand)]
pub enum TetherCommand {
    /// Batch elastic catenary solve.
    Solve {
        /// Input CSV with `dr_m,dz_m,length_m,weight_n_per_m,ea_n`.
        #[arg(long)]
        input: PathBuf,
        /// Output CSV.
        #[arg(long)]
        output: PathBuf,
    },
    /// Lumped-mass tether dynamics with prescribed ends (MoorDyn's model).
    Simulate(super::tether_simulate::SimulateArgs),
}

/// The input columns, in output order.
pub const INPUT_COLUMNS: [&str; 5] = ["dr_m", "dz_m", "length_m", "weight_n_per_m", "ea_n"];
/// The columns added to the output.
pub const OUTPUT_COLUMNS: [&str; 7] = [
    "h_top_n",
    "v_top_n",
    "tension_top_n",
    "arrival_angle_deg",
    "tension_bottom_n",
    "departure_angle_deg",
    "error",
];

/// Runs a tether subcommand.
pub fn run(cmd: TetherCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        TetherCommand::Solve { input, output } => solve_file(&input, &output),
        TetherCommand::Simulate(args) => super::tether_simulate::run(&args),
    }
}

/// One data row of the input: its line and the five input fields as written.
struct InputRow {
    fields: [String; 5],
}

fn solve_file(input: &Path, output: &Path) -> anyhow::Result<ExitCode> {
    let text = std::fs::read_to_string(input)
        .with_context(|| format!("cannot read {}", input.display()))
        .map_err(|e| bad_input(format!("{e:#}")))?;
    let rows = parse(&text, input).map_err(bad_input)?;
    let mut writer = csv::Writer::from_path(output)
        .with_context(|| format!("cannot write {}", output.display()))?;
    writer.write_record(INPUT_COLUMNS.iter().chain(OUTPUT_COLUMNS.iter()))?;
    let mut failures = 0;
    for row in &rows {
        let result = solve_row(row);
        failures += usize::from(result.is_err());
        writer.write_record(row.fields.iter().cloned().chain(output_fields(result)))?;
    }
    writer
        .flush()
        .with_context(|| format!("cannot write {}", output.display()))?;
    tracing::info!(
        "{} rows solved, {failures} with an error, written to {}",
        rows.len() - failures,
        output.display()
    );
    Ok(ExitCode::from(exit::OK))
}

/// Splits the file into rows; errors name `file:line`.
fn parse(text: &str, path: &Path) -> Result<Vec<InputRow>, String> {
    read_rows(text, path, INPUT_COLUMNS)?
        .map(|row| {
            row.map(|(_, fields)| InputRow {
                fields: fields.map(str::to_owned),
            })
        })
        .collect()
}

/// The data rows of a CSV file with named columns, each with its 1-based line number and its
/// fields (trimmed) in the order of `columns`: comment (`#`) and blank lines are skipped, a
/// byte-order mark is accepted, a missing column (at once) or a row of the wrong width (when
/// the iterator reaches it) is an error that names `file:line`. Used by `rig tether solve` and
/// `rig tether simulate`.
pub(super) fn read_rows<'a, const N: usize>(
    text: &'a str,
    path: &Path,
    columns: [&str; N],
) -> Result<impl Iterator<Item = Result<(usize, [&'a str; N]), String>> + 'a, String> {
    let file = path.display().to_string();
    let at = move |line: usize, reason: String| format!("{file}:{line}: {reason}");
    let mut lines = rig::csv_columns::strip_bom(text)
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let Some((header_line, header)) = lines.next() else {
        return Err(at(text.lines().count().max(1), "no header line".into()));
    };
    let names = rig::csv_columns::Columns::from_line(header)
        .map_err(|e| at(header_line, format!("{e} (header: `{header}`)")))?;
    let mut index = [0usize; N];
    for (slot, column) in index.iter_mut().zip(columns) {
        *slot = names
            .require(column)
            .map_err(|e| at(header_line, format!("{e} (header: `{header}`)")))?;
    }
    let width = names.names().len();
    Ok(lines.map(move |(line_no, line)| {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != width {
            let reason = format!("{} fields, the header has {width}", fields.len());
            return Err(at(line_no, reason));
        }
        Ok((line_no, index.map(|i| fields[i])))
    }))
}

fn solve_row(row: &InputRow) -> Result<CatenarySolution, String> {
    let mut values = [0.0; 5];
    for ((value, field), name) in values.iter_mut().zip(&row.fields).zip(INPUT_COLUMNS) {
        *value = field
            .parse()
            .map_err(|_| format!("{name} is not a number: `{field}`"))?;
    }
    let [dr_m, dz_m, length_m, weight_n_per_m, ea_n] = values;
    let props = TetherProperties::new(weight_n_per_m, ea_n).map_err(|e| e.to_string())?;
    let span = Span {
        dr_m,
        dz_m,
        length_m,
    };
    tether::solve(&span, &props).map_err(|e| e.to_string())
}

fn output_fields(result: Result<CatenarySolution, String>) -> Vec<String> {
    match result {
        Ok(s) => [
            s.horizontal_tension_n,
            s.v_top_n,
            s.tension_top_n,
            s.arrival_angle_rad.to_degrees(),
            s.tension_bottom_n,
            s.departure_angle_rad.to_degrees(),
        ]
        .iter()
        .map(f64::to_string)
        .chain([String::new()])
        .collect(),
        Err(reason) => vec![String::new(); 6].into_iter().chain([reason]).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_errors_name_the_line() {
        let path = Path::new("in.csv");
        let err = parse("# c\n\ndr_m,dz_m,length_m,ea_n\n1,2,3,4\n", path)
            .err()
            .unwrap();
        assert!(
            err.starts_with("in.csv:3: missing column `weight_n_per_m`"),
            "{err}"
        );
        let err = parse("# only comments\n", path).err().unwrap();
        assert!(err.starts_with("in.csv:1: no header"), "{err}");
        let text = "dr_m,dz_m,length_m,weight_n_per_m,ea_n\n1,2,3,4,5\n1,2,3\n";
        let err = parse(text, path).err().unwrap();
        assert!(err.starts_with("in.csv:3: 3 fields"), "{err}");
    }

    #[test]
    fn a_byte_order_mark_is_accepted_and_a_duplicate_refused() {
        let path = Path::new("in.csv");
        let rows = parse(
            "\u{feff}dr_m,dz_m,length_m,weight_n_per_m,ea_n\n1,2,3,4,5\n",
            path,
        )
        .unwrap();
        assert_eq!(rows[0].fields[0], "1");
        let err = parse(
            "# c\ndr_m,dz_m,length_m,weight_n_per_m,ea_n,dr_m\n1,2,3,4,5,6\n",
            path,
        )
        .err()
        .unwrap();
        assert!(
            err.starts_with("in.csv:2: column `dr_m` appears twice (columns 1 and 6)"),
            "{err}"
        );
    }

    #[test]
    fn columns_are_found_by_name_and_bad_values_are_row_errors() {
        let text =
            "ea_n,dz_m,x,dr_m,length_m,weight_n_per_m\n1e5,5,0,2.3,6,0.4\n1e5,5,0,abc,6,0.4\n";
        let rows = parse(text, Path::new("in.csv")).unwrap();
        assert_eq!(
            rows[0].fields,
            ["2.3", "5", "6", "0.4", "1e5"].map(String::from)
        );
        assert!(solve_row(&rows[0]).is_ok());
        assert_eq!(
            solve_row(&rows[1]).err().unwrap(),
            "dr_m is not a number: `abc`"
        );
    }
}
