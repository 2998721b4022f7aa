//! The wave profile file format.
//!
//! A profile is a CSV file with the header `t_s,heave_m,pitch_deg,roll_deg` and any number of
//! leading `#` lines of metadata (generator, parameters, seed, the command that regenerates it).
//! `heave_m` is the platform's height about its neutral height (m, z up); `pitch_deg` and
//! `roll_deg` are the platform attitude in degrees (R = Rz(yaw)·Ry(pitch)·Rx(roll); yaw is the
//! mechanism's parasitic motion and is not commanded). Times are seconds from the start of the
//! profile, strictly increasing. Inside the program angles are radians ([`ProfileSample`]).
//!
//! Reading validates the whole file: a missing or misnamed column, a non-numeric or non-finite
//! value, a value beyond [`LIMITS`], a time that does not increase by at least [`MIN_STEP_S`], or
//! a file without samples is a [`ProfileError::Parse`] naming `file:line` and the reason.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The exact header line of a profile file.
pub const HEADER: &str = "t_s,heave_m,pitch_deg,roll_deg";

/// The largest magnitude of each column, in the file's units (s, m, deg, deg). No wave profile
/// comes near them (the mechanism moves about a metre and twenty degrees); they keep every
/// quantity derived from a profile finite: ranges, rates, accelerations and spectra (with
/// [`MIN_STEP_S`], |rate| ≤ 2e9 per second and |acceleration| ≤ 4e15 per second squared).
pub const LIMITS: [f64; 4] = [1.0e9, 1.0e3, 360.0, 360.0];

/// The smallest time step between rows (s): the format's resolution (times are written to 1 µs).
pub const MIN_STEP_S: f64 = 1.0e-6;

/// One commanded platform state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfileSample {
    /// Time since the start of the profile (s).
    pub t_s: f64,
    /// Platform height about its neutral height (m, z up).
    pub heave_m: f64,
    /// Platform pitch (rad), rotation about the world y axis.
    pub pitch_rad: f64,
    /// Platform roll (rad), rotation about the world x axis.
    pub roll_rad: f64,
}

/// A whole wave profile: metadata and samples.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Profile {
    /// The leading `#` lines, without the `#` and one following space.
    pub metadata: Vec<String>,
    /// The samples, strictly increasing in time.
    pub samples: Vec<ProfileSample>,
}

/// Why a profile file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The content is malformed.
    #[error("{path}:{line}: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

impl Profile {
    /// Reads and validates a profile file.
    pub fn read(path: &Path) -> Result<Profile, ProfileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Profile::parse(&text, path)
    }

    /// Parses profile text; `path` is used only in error messages.
    pub fn parse(text: &str, path: &Path) -> Result<Profile, ProfileError> {
        let err = |line: usize, reason: String| ProfileError::Parse {
            path: path.to_owned(),
            line,
            reason,
        };
        let mut profile = Profile::default();
        let mut header_seen = false;
        let mut last_line = 0;
        for (index, raw) in crate::csv_columns::strip_bom(text).lines().enumerate() {
            let line_no = index + 1;
            last_line = line_no;
            let line = raw.trim_end_matches('\r');
            if !header_seen {
                if let Some(meta) = line.strip_prefix('#') {
                    profile
                        .metadata
                        .push(meta.strip_prefix(' ').unwrap_or(meta).to_owned());
                    continue;
                }
                check_header(line).map_err(|reason| err(line_no, reason))?;
                header_seen = true;
                continue;
            }
            if line.trim().is_empty() {
                continue;
            }
            let sample = parse_row(line).map_err(|reason| err(line_no, reason))?;
            if let Some(previous) = profile.samples.last() {
                if sample.t_s <= previous.t_s {
                    return Err(err(
                        line_no,
                        format!(
                            "time {} s does not increase (previous row {} s)",
                            sample.t_s, previous.t_s
                        ),
                    ));
                }
                if sample.t_s - previous.t_s < MIN_STEP_S {
                    return Err(err(
                        line_no,
                        format!(
                            "time {} s is less than 1 µs after the previous row ({} s), the format's resolution",
                            sample.t_s, previous.t_s
                        ),
                    ));
                }
            }
            profile.samples.push(sample);
        }
        if !header_seen {
            return Err(err(
                last_line.max(1),
                format!("no header line; expected `{HEADER}`"),
            ));
        }
        if profile.samples.is_empty() {
            return Err(err(last_line.max(1), "the profile has no samples".into()));
        }
        Ok(profile)
    }

    /// Writes the profile: metadata lines, header, then one row per sample (angles in degrees).
    pub fn write(&self, path: &Path) -> Result<(), ProfileError> {
        std::fs::write(path, self.to_csv()).map_err(|source| ProfileError::Io {
            path: path.to_owned(),
            source,
        })
    }

    /// The file's text.
    pub fn to_csv(&self) -> String {
        let mut out = String::with_capacity(40 * (self.samples.len() + self.metadata.len() + 1));
        for meta in &self.metadata {
            let _ = writeln!(out, "# {meta}");
        }
        out.push_str(HEADER);
        out.push('\n');
        for s in &self.samples {
            let _ = writeln!(
                out,
                "{},{:.6},{:.6},{:.6}",
                trim_float(s.t_s),
                s.heave_m,
                s.pitch_rad.to_degrees(),
                s.roll_rad.to_degrees()
            );
        }
        out
    }

    /// The profile as its file reads back: every value rounded the way [`Profile::to_csv`] writes
    /// it (heave to 1 µm, angles to 1e-6°, times to 1 µs). Generators compute their statistics on
    /// this, so that the statistics in a file's header are those of the file.
    pub fn as_stored(&self) -> Profile {
        Profile::parse(&self.to_csv(), Path::new("<generated>")).unwrap_or_else(|_| self.clone())
    }

    /// Duration from the first to the last sample (s).
    pub fn duration_s(&self) -> f64 {
        match (self.samples.first(), self.samples.last()) {
            (Some(a), Some(b)) => b.t_s - a.t_s,
            _ => 0.0,
        }
    }

    /// The commanded state at time `t_s`, linearly interpolated between samples and held at the
    /// first and last sample outside the profile's time span. `None` only for an empty profile.
    pub fn at(&self, t_s: f64) -> Option<ProfileSample> {
        let samples = &self.samples;
        let first = samples.first()?;
        let last = samples.last()?;
        if t_s <= first.t_s {
            return Some(ProfileSample { t_s, ..*first });
        }
        if t_s >= last.t_s {
            return Some(ProfileSample { t_s, ..*last });
        }
        let upper = samples.partition_point(|s| s.t_s <= t_s);
        let (a, b) = (&samples[upper - 1], &samples[upper]);
        let w = (t_s - a.t_s) / (b.t_s - a.t_s);
        let lerp = |x: f64, y: f64| x + w * (y - x);
        Some(ProfileSample {
            t_s,
            heave_m: lerp(a.heave_m, b.heave_m),
            pitch_rad: lerp(a.pitch_rad, b.pitch_rad),
            roll_rad: lerp(a.roll_rad, b.roll_rad),
        })
    }
}

/// Prints times without trailing zeros (`0.01`, `12.5`, `3`).
fn trim_float(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_owned()
    }
}

fn check_header(line: &str) -> Result<(), String> {
    let columns = crate::csv_columns::Columns::from_line(line).map_err(|e| e.to_string())?;
    let expected: Vec<&str> = HEADER.split(',').collect();
    if columns.names() == expected.as_slice() {
        return Ok(());
    }
    for want in &expected {
        if columns.find(want).is_none() {
            return Err(format!(
                "missing column `{want}`; the header must be `{HEADER}`, found `{line}`"
            ));
        }
    }
    Err(format!(
        "columns out of order or extra; the header must be `{HEADER}`, found `{line}`"
    ))
}

fn parse_row(line: &str) -> Result<ProfileSample, String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 4 {
        return Err(format!("expected 4 fields, found {}", fields.len()));
    }
    let mut values = [0.0; 4];
    for (((value, field), name), limit) in values
        .iter_mut()
        .zip(&fields)
        .zip(HEADER.split(','))
        .zip(LIMITS)
    {
        let parsed: f64 = field
            .parse()
            .map_err(|_| format!("column `{name}`: `{field}` is not a number"))?;
        if !parsed.is_finite() {
            return Err(format!("column `{name}`: `{field}` is not finite"));
        }
        if parsed.abs() > limit {
            return Err(format!(
                "column `{name}`: `{field}` is beyond ±{limit}: no profile goes that far, and what is derived from it (ranges, rates, spectra) would overflow"
            ));
        }
        *value = parsed;
    }
    Ok(ProfileSample {
        t_s: values[0],
        heave_m: values[1],
        pitch_rad: values[2].to_radians(),
        roll_rad: values[3].to_radians(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Profile, ProfileError> {
        Profile::parse(text, Path::new("p.csv"))
    }

    #[test]
    fn reads_metadata_and_samples() {
        let p = parse("# generator: still\n# seed: 1\nt_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n0.5,0.1,2,-3\n")
            .unwrap();
        assert_eq!(p.metadata, ["generator: still", "seed: 1"]);
        assert_eq!(p.samples.len(), 2);
        assert!((p.samples[1].pitch_rad - 2f64.to_radians()).abs() < 1e-15);
        assert!((p.samples[1].roll_rad + 3f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn round_trips_through_text() {
        let p =
            parse("# g\nt_s,heave_m,pitch_deg,roll_deg\n0,0.25,1.5,-2.25\n0.01,0.5,3,4\n").unwrap();
        let q = parse(&p.to_csv()).unwrap();
        assert_eq!(p.metadata, q.metadata);
        for (a, b) in p.samples.iter().zip(&q.samples) {
            assert!((a.heave_m - b.heave_m).abs() < 1e-9);
            assert!((a.pitch_rad - b.pitch_rad).abs() < 1e-9);
        }
    }

    fn line_and_reason(text: &str) -> (usize, String) {
        match parse(text) {
            Err(ProfileError::Parse { line, reason, .. }) => (line, reason),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn names_the_line_and_reason_of_bad_input() {
        let (line, reason) = line_and_reason("t_s,heave_m,pitch_deg\n0,0,0\n");
        assert_eq!(line, 1);
        assert!(reason.contains("roll_deg"), "{reason}");
        let (line, reason) = line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n1,x,0,0\n");
        assert_eq!(line, 3);
        assert!(reason.contains("heave_m"), "{reason}");
        let (line, reason) =
            line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n1,NaN,0,0\n");
        assert_eq!(line, 3);
        assert!(reason.contains("not finite"), "{reason}");
        let (line, reason) = line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n0,0,0,0\n");
        assert_eq!(line, 3);
        assert!(reason.contains("does not increase"), "{reason}");
        let (line, reason) =
            line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n1,1e308,0,0\n");
        assert_eq!(line, 3);
        assert!(
            reason.contains("`heave_m`: `1e308` is beyond ±1000"),
            "{reason}"
        );
        let (line, reason) = line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n0,0,-400,0\n");
        assert_eq!(line, 2);
        assert!(reason.contains("`pitch_deg`"), "{reason}");
        let (line, reason) = line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n-2e9,0,0,0\n");
        assert_eq!(line, 2);
        assert!(reason.contains("`t_s`"), "{reason}");
        let (line, reason) =
            line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n0.0000001,0,0,0\n");
        assert_eq!(line, 3);
        assert!(reason.contains("less than 1 µs"), "{reason}");
        assert!(
            parse("t_s,heave_m,pitch_deg,roll_deg\n-1,1000,-360,360\n0.000001,0,0,0\n").is_ok()
        );
        let (_, reason) = line_and_reason("t_s,heave_m,pitch_deg,roll_deg\n");
        assert!(reason.contains("no samples"), "{reason}");
        let (_, reason) = line_and_reason("");
        assert!(reason.contains("no header"), "{reason}");
    }

    #[test]
    fn a_byte_order_mark_is_accepted() {
        let p = parse("\u{feff}# g\nt_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n").unwrap();
        assert_eq!(p.metadata, ["g"]);
        let p = parse("\u{feff}t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n").unwrap();
        assert_eq!(p.samples.len(), 1);
    }

    #[test]
    fn a_duplicate_column_is_refused() {
        let (line, reason) = line_and_reason("t_s,heave_m,pitch_deg,roll_deg,t_s\n0,0,0,0,0\n");
        assert_eq!(line, 1);
        assert!(
            reason.contains("`t_s` appears twice (columns 1 and 5)"),
            "{reason}"
        );
    }

    #[test]
    fn as_stored_rounds_like_the_file() {
        let p = Profile {
            metadata: vec![],
            samples: vec![ProfileSample {
                t_s: 0.0,
                heave_m: 0.123_456_789,
                pitch_rad: 0.1,
                roll_rad: -0.2,
            }],
        };
        let q = p.as_stored();
        assert_eq!(q.samples[0].heave_m, 0.123457);
        assert_eq!(q.samples[0].pitch_rad, 5.729578f64.to_radians());
        assert_eq!(q.to_csv(), p.to_csv());
    }

    #[test]
    fn interpolates_and_holds_the_ends() {
        let p = parse("t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n1,1,10,0\n").unwrap();
        assert_eq!(p.at(-1.0).unwrap().heave_m, 0.0);
        assert!((p.at(0.25).unwrap().heave_m - 0.25).abs() < 1e-15);
        assert_eq!(p.at(5.0).unwrap().heave_m, 1.0);
        assert_eq!(p.duration_s(), 1.0);
    }
}
