//! Loadstar load-cell interface (DI-100U/DI-1000U family) ASCII streaming, as `rig surrogate`
//! reads it.
//!
//! Commands (ASCII, terminated by carriage return): [`CMD_STREAM`] `WC\r` starts continuous weight
//! output; [`CMD_STOP`] (a bare `\r`) stops it.
//!
//! Assumed line format (documented in docs/protocols.md): optional spaces, a signed decimal number
//! (`12.345`, `-0.5`, `1e-3`), optionally one unit token (`lb`, `lbs`, `kg`, `N`), then `\r\n` (a
//! bare `\n` is accepted too). Without a unit token the configured [`LoadUnit`] applies. Readings
//! are delivered in newtons. Lines longer than [`MAX_LINE`] bytes, non-numeric or non-finite values
//! and unknown unit tokens are counted and dropped.

/// Start continuous weight output.
pub const CMD_STREAM: &[u8] = b"WC\r";
/// Stop continuous output.
pub const CMD_STOP: &[u8] = b"\r";
/// Longest line accepted, bytes (without the line end).
pub const MAX_LINE: usize = 64;
/// Newtons per pound-force.
pub const N_PER_LBF: f64 = 4.448_221_615_260_5;
/// Newtons per kilogram-force.
pub const N_PER_KGF: f64 = 9.806_65;

/// The unit the interface prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoadUnit {
    /// Pound-force (the interface's factory default).
    #[default]
    Lb,
    /// Kilogram-force.
    Kg,
    /// Newton.
    N,
}

impl LoadUnit {
    /// Newtons per unit.
    pub fn newtons_per_unit(self) -> f64 {
        match self {
            LoadUnit::Lb => N_PER_LBF,
            LoadUnit::Kg => N_PER_KGF,
            LoadUnit::N => 1.0,
        }
    }

    fn from_token(t: &str) -> Option<Self> {
        match t {
            "lb" | "lbs" | "LB" | "lbf" => Some(LoadUnit::Lb),
            "kg" | "KG" | "kgf" => Some(LoadUnit::Kg),
            "N" | "n" => Some(LoadUnit::N),
            _ => None,
        }
    }
}

/// Counters of the line parser.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoadstarCounters {
    /// Readings delivered.
    pub readings: u64,
    /// Empty lines (skipped, not an error).
    pub blank_lines: u64,
    /// Lines that are not a reading.
    pub bad_lines: u64,
    /// Lines longer than [`MAX_LINE`].
    pub overlong_lines: u64,
    /// Bad or overlong lines since the last reading.
    pub bad_lines_since_good: u64,
}

impl std::fmt::Display for LoadstarCounters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        super::write_counts(
            f,
            &[
                ("readings", self.readings),
                ("blank_lines", self.blank_lines),
                ("bad_lines", self.bad_lines),
                ("overlong_lines", self.overlong_lines),
                ("bad_lines_since_good", self.bad_lines_since_good),
            ],
        )
    }
}

/// Why a line is not a reading.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LineError {
    /// Not valid ASCII/UTF-8.
    #[error("line is not text")]
    NotText,
    /// No number or not a finite number.
    #[error("not a number: {0:?}")]
    NotNumber(String),
    /// An unknown unit token or extra tokens.
    #[error("unknown unit or extra text: {0:?}")]
    BadUnit(String),
}

/// Parses one line (without its line end) into newtons; `Ok(None)` for a blank line.
pub fn parse_line(line: &[u8], unit: LoadUnit) -> Result<Option<f64>, LineError> {
    let text = std::str::from_utf8(line).map_err(|_| LineError::NotText)?;
    let mut tokens = text.split_whitespace();
    let Some(number) = tokens.next() else {
        return Ok(None);
    };
    let value: f64 = number
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| LineError::NotNumber(number.to_owned()))?;
    let unit = match (tokens.next(), tokens.next()) {
        (None, _) => unit,
        (Some(t), None) => LoadUnit::from_token(t).ok_or_else(|| LineError::BadUnit(t.into()))?,
        (Some(_), Some(_)) => return Err(LineError::BadUnit(text.trim().to_owned())),
    };
    Ok(Some(value * unit.newtons_per_unit()))
}

/// The streaming line parser.
#[derive(Debug, Clone, Default)]
pub struct LoadstarParser {
    unit: LoadUnit,
    line: Vec<u8>,
    overlong: bool,
    counters: LoadstarCounters,
}

impl LoadstarParser {
    /// A parser for an interface printing `unit` (used when a line has no unit token).
    pub fn new(unit: LoadUnit) -> Self {
        Self {
            unit,
            line: Vec::with_capacity(MAX_LINE),
            overlong: false,
            counters: LoadstarCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> LoadstarCounters {
        self.counters
    }

    /// Feeds bytes; calls `out` with each reading in newtons.
    pub fn push(&mut self, bytes: &[u8], out: &mut impl FnMut(f64)) {
        for &b in bytes {
            match b {
                b'\n' => self.end_line(out),
                _ if self.line.len() < MAX_LINE + 1 => self.line.push(b),
                _ => self.overlong = true,
            }
        }
    }

    fn end_line(&mut self, out: &mut impl FnMut(f64)) {
        if self.line.last() == Some(&b'\r') {
            self.line.pop();
        }
        let c = &mut self.counters;
        if self.overlong || self.line.len() > MAX_LINE {
            c.overlong_lines += 1;
            c.bad_lines_since_good += 1;
        } else {
            match parse_line(&self.line, self.unit) {
                Ok(Some(n)) => {
                    c.readings += 1;
                    c.bad_lines_since_good = 0;
                    out(n);
                }
                Ok(None) => c.blank_lines += 1,
                Err(_) => {
                    c.bad_lines += 1;
                    c.bad_lines_since_good += 1;
                }
            }
        }
        self.line.clear();
        self.overlong = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn parse_all(bytes: &[u8], unit: LoadUnit) -> (Vec<f64>, LoadstarCounters) {
        let mut p = LoadstarParser::new(unit);
        let mut got = Vec::new();
        p.push(bytes, &mut |n| got.push(n));
        (got, p.counters())
    }

    #[test]
    fn lines_in_each_unit() {
        let (got, c) = parse_all(b"  12.345\r\n-0.5\r\n\r\n1 kg\r\n2 N\n", LoadUnit::Lb);
        assert_eq!(
            got,
            vec![12.345 * N_PER_LBF, -0.5 * N_PER_LBF, N_PER_KGF, 2.0]
        );
        assert_eq!((c.readings, c.blank_lines, c.bad_lines), (4, 1, 0));
    }

    #[test]
    fn garbage_is_counted() {
        let long = [b'1'; 100];
        let mut s = b"abc\r\nNaN\r\n1 furlong\r\n\xff\xfe\r\n".to_vec();
        s.extend_from_slice(&long);
        s.extend_from_slice(b"\r\n3.0\r\n");
        let (got, c) = parse_all(&s, LoadUnit::N);
        assert_eq!(got, vec![3.0]);
        assert_eq!(
            (c.bad_lines, c.overlong_lines, c.bad_lines_since_good),
            (4, 1, 0)
        );
    }

    #[test]
    fn pound_force_constant() {
        // 1 lbf = 0.45359237 kg × 9.80665 m/s² exactly.
        assert!((N_PER_LBF - 0.453_592_37 * 9.806_65).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
            let (got, _) = parse_all(&bytes, LoadUnit::Lb);
            prop_assert!(got.iter().all(|v| v.is_finite()));
        }

        #[test]
        fn printed_values_read_back(v in -1e4f64..1e4) {
            let (got, _) = parse_all(format!("{v:10.3}\r\n").as_bytes(), LoadUnit::N);
            prop_assert_eq!(got.len(), 1);
            prop_assert!((got[0] - v).abs() <= 0.0005 + 1e-12 * v.abs());
        }
    }

    /// The million-case run (`cargo test -p rig-core --lib loadstar -- --ignored`): random bytes with
    /// a bias towards digits, signs, units and line ends.
    #[test]
    #[ignore]
    fn million_random_lines() {
        use rand::SeedableRng;
        let alphabet = b"0123456789.-+eE \r\nlbkgN\xff$";
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x57);
        let mut p = LoadstarParser::new(LoadUnit::Lb);
        for _ in 0..1_000_000 {
            let len = rng.random_range(0..40);
            let bytes: Vec<u8> = (0..len)
                .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                .collect();
            p.push(&bytes, &mut |n| assert!(n.is_finite()));
        }
        assert!(p.counters().readings > 0);
    }
}
