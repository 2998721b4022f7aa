//! Boat response tables (response amplitude operators): per degree of freedom, the gain and phase
//! of the boat's motion per metre of wave amplitude, over frequency.
//!
//! File format (CSV, leading `#` lines are comments):
//!
//! ```text
//! f_hz,heave_gain_m_per_m,heave_phase_deg,pitch_gain_deg_per_m,pitch_phase_deg,roll_gain_deg_per_m,roll_phase_deg
//! ```
//!
//! Frequencies in Hz, strictly increasing; gains ≥ 0 (heave in m/m, pitch and roll in deg/m); phases
//! in degrees, the lead of the motion over the wave elevation at the boat, unwrapped (continuous
//! over frequency) so that linear interpolation between rows is meaningful. Between rows gain and
//! phase are interpolated linearly; outside the table the end rows hold.
//!
//! The default table, [`DEFAULT_TABLE`] (stored as `profiles/response/small-boat.csv`), is a
//! documented model of a small (≈10 m) patrol boat in quartering seas; see `docs/profiles.md`.

use std::path::Path;

/// The default response table's text (`profiles/response/small-boat.csv`).
pub const DEFAULT_TABLE: &str = include_str!("../../../profiles/response/small-boat.csv");

/// The default table's name in metadata.
pub const DEFAULT_NAME: &str = "built-in small-boat (profiles/response/small-boat.csv)";

/// The header line of a response table.
pub const HEADER: &str = "f_hz,heave_gain_m_per_m,heave_phase_deg,pitch_gain_deg_per_m,pitch_phase_deg,roll_gain_deg_per_m,roll_phase_deg";

/// The file name looked for when `--response` names a directory.
pub const FILE_IN_DIR: &str = "small-boat.csv";

/// One degree of freedom of a boat: the response at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rao {
    /// Gain (m/m for heave, deg/m for pitch and roll).
    pub gain: f64,
    /// Phase lead (deg).
    pub phase_deg: f64,
}

/// A boat's response table.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponseTable {
    /// Frequencies (Hz), strictly increasing.
    pub f_hz: Vec<f64>,
    /// Heave, pitch and roll response at each frequency.
    pub rows: Vec<[Rao; 3]>,
}

/// Which degree of freedom.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dof {
    /// Heave (m/m).
    Heave = 0,
    /// Pitch (deg/m).
    Pitch = 1,
    /// Roll (deg/m).
    Roll = 2,
}

impl ResponseTable {
    /// The built-in default table.
    pub fn default_table() -> ResponseTable {
        ResponseTable::parse(DEFAULT_TABLE, FILE_IN_DIR).expect("the built-in table is valid")
    }

    /// Reads a table from a file, or from `DIR/small-boat.csv` when `path` is a directory.
    pub fn read(path: &Path) -> Result<ResponseTable, String> {
        let file = if path.is_dir() {
            path.join(FILE_IN_DIR)
        } else {
            path.to_owned()
        };
        let text =
            std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        ResponseTable::parse(&text, &file.display().to_string())
    }

    /// Parses a table; `name` is used in error messages (`name:line: reason`).
    pub fn parse(text: &str, name: &str) -> Result<ResponseTable, String> {
        let mut table = ResponseTable {
            f_hz: Vec::new(),
            rows: Vec::new(),
        };
        let mut header_seen = false;
        for (index, line) in crate::csv_columns::strip_bom(text).lines().enumerate() {
            let line = line.trim_end_matches('\r');
            let at = |reason: String| format!("{name}:{}: {reason}", index + 1);
            if line.starts_with('#') || line.trim().is_empty() {
                continue;
            }
            if !header_seen {
                if line.trim() != HEADER {
                    return Err(at(format!("the header must be `{HEADER}`")));
                }
                header_seen = true;
                continue;
            }
            let values = parse_row(line).map_err(at)?;
            if let Some(&last) = table.f_hz.last()
                && values[0] <= last
            {
                return Err(at(format!("f_hz {} does not increase", values[0])));
            }
            table.f_hz.push(values[0]);
            table.rows.push([1, 3, 5].map(|c| Rao {
                gain: values[c],
                phase_deg: values[c + 1],
            }));
        }
        if table.f_hz.is_empty() {
            return Err(format!("{name}: the response table has no rows"));
        }
        Ok(table)
    }

    /// The response of one degree of freedom at `f_hz`: linear interpolation, ends held.
    pub fn at(&self, dof: Dof, f_hz: f64) -> Rao {
        let d = dof as usize;
        let upper = self.f_hz.partition_point(|&f| f <= f_hz);
        if upper == 0 {
            return self.rows[0][d];
        }
        if upper == self.f_hz.len() {
            return self.rows[upper - 1][d];
        }
        let (fa, fb) = (self.f_hz[upper - 1], self.f_hz[upper]);
        let (a, b) = (self.rows[upper - 1][d], self.rows[upper][d]);
        let w = (f_hz - fa) / (fb - fa);
        Rao {
            gain: a.gain + w * (b.gain - a.gain),
            phase_deg: a.phase_deg + w * (b.phase_deg - a.phase_deg),
        }
    }
}

fn parse_row(line: &str) -> Result<[f64; 7], String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 7 {
        return Err(format!("expected 7 fields, found {}", fields.len()));
    }
    let mut values = [0.0; 7];
    for ((v, field), column) in values.iter_mut().zip(&fields).zip(HEADER.split(',')) {
        let parsed: f64 = field
            .parse()
            .map_err(|_| format!("column `{column}`: `{field}` is not a number"))?;
        *v = parsed;
        if !parsed.is_finite() {
            return Err(format!("column `{column}`: `{field}` is not finite"));
        }
    }
    if values[0] < 0.0 {
        return Err(format!("f_hz {} is negative", values[0]));
    }
    for c in [1, 3, 5] {
        if values[c] < 0.0 {
            return Err(format!("a gain is negative ({})", values[c]));
        }
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented model of the default table, evaluated independently of the stored file.
    fn second_order(r: f64, zeta: f64) -> (f64, f64) {
        let re = 1.0 - r * r;
        let im = 2.0 * zeta * r;
        (1.0 / re.hypot(im), -im.atan2(re).to_degrees())
    }

    fn model(f: f64) -> [(f64, f64); 3] {
        let g = 9.80665;
        let slope_deg_per_m =
            (2.0 * std::f64::consts::PI * f).powi(2) / g * 180.0 / std::f64::consts::PI;
        let heave = second_order(f / 0.30, 0.5);
        let pitch = second_order(f / 0.25, 0.6);
        let roll = second_order(f / 0.16, 0.1);
        let c = std::f64::consts::FRAC_1_SQRT_2;
        [
            heave,
            (c * slope_deg_per_m * pitch.0, 90.0 + pitch.1),
            (c * slope_deg_per_m * roll.0, 90.0 + roll.1),
        ]
    }

    #[test]
    fn default_table_is_the_documented_model() {
        let t = ResponseTable::default_table();
        assert!(t.f_hz.len() >= 50);
        for (f, row) in t.f_hz.iter().zip(&t.rows) {
            for (ours, (gain, phase)) in row.iter().zip(model(*f)) {
                assert!((ours.gain - gain).abs() < 1e-6 * gain.max(1.0), "f {f}");
                assert!((ours.phase_deg - phase).abs() < 1e-6, "f {f}");
            }
        }
        // Heave follows the surface in long waves; roll peaks at its resonance.
        assert!((t.at(Dof::Heave, 0.01).gain - 1.0).abs() < 0.01);
        let roll_peak = t
            .f_hz
            .iter()
            .zip(&t.rows)
            .max_by(|a, b| a.1[2].gain.total_cmp(&b.1[2].gain))
            .unwrap();
        assert!((roll_peak.0 - 0.16).abs() < 0.015, "{}", roll_peak.0);
    }

    #[test]
    fn interpolates_and_holds_the_ends() {
        let t = ResponseTable::parse(
            &format!("# x\n{HEADER}\n0.1,1,0,2,10,3,20\n0.2,0.5,-90,4,30,5,40\n"),
            "t.csv",
        )
        .unwrap();
        let r = t.at(Dof::Pitch, 0.15);
        assert!((r.gain - 3.0).abs() < 1e-12 && (r.phase_deg - 20.0).abs() < 1e-12);
        assert_eq!(t.at(Dof::Heave, 0.0).gain, 1.0);
        assert_eq!(t.at(Dof::Roll, 9.0).phase_deg, 40.0);
    }

    #[test]
    fn reads_the_stored_table_from_its_folder() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/response"));
        assert_eq!(
            ResponseTable::read(dir).unwrap(),
            ResponseTable::default_table()
        );
        let e = ResponseTable::read(&dir.join("missing.csv")).unwrap_err();
        assert!(e.contains("missing.csv"), "{e}");
    }

    proptest::proptest! {
        /// Arbitrary text never panics the parser: a table or an error naming the input.
        #[test]
        fn parser_never_panics(body in "[0-9a-z.,#\\-\n ]{0,200}") {
            let text = format!("{HEADER}\n{body}");
            match ResponseTable::parse(&text, "p.csv") {
                Ok(t) => {
                    proptest::prop_assert!(t.f_hz.windows(2).all(|w| w[0] < w[1]));
                    let r = t.at(Dof::Roll, 0.1);
                    proptest::prop_assert!(r.gain >= 0.0);
                }
                Err(e) => proptest::prop_assert!(e.starts_with("p.csv"), "{}", e),
            }
        }
    }

    #[test]
    fn bad_tables_name_the_line() {
        let e = ResponseTable::parse("f_hz,gain\n", "t.csv").unwrap_err();
        assert!(e.starts_with("t.csv:1:"), "{e}");
        let e = ResponseTable::parse(
            &format!("{HEADER}\n0.1,1,0,2,10,3,20\n0.1,1,0,2,10,3,20\n"),
            "t.csv",
        )
        .unwrap_err();
        assert!(
            e.starts_with("t.csv:3:") && e.contains("does not increase"),
            "{e}"
        );
        let e =
            ResponseTable::parse(&format!("{HEADER}\n0.1,-1,0,2,10,3,x\n"), "t.csv").unwrap_err();
        assert!(e.contains("roll_phase_deg"), "{e}");
        let e = ResponseTable::parse(&format!("{HEADER}\n"), "t.csv").unwrap_err();
        assert!(e.contains("no rows"), "{e}");
    }
}
