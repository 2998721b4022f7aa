//! The CSV form of decoded NAV-RELPOSNED messages, exactly as the golden fixtures
//! (`relposned_*.csv`) write them.
//!
//! Columns: `itow_ms,rel_n_m,rel_e_m,rel_d_m,acc_n_m,acc_e_m,acc_d_m,gnss_fix_ok,diff_soln,`
//! `rel_pos_valid,carr_soln,is_moving`; booleans as `0`/`1`; floats as Python's `repr` prints
//! them (shortest round-trip digits, `2.0` rather than `2`, exponent form `1e-05` below 1e-4 and
//! from 1e16 up), so that the output can be compared with the fixtures byte for byte.

use super::ubx::RelPosNed;

/// The header line (without newline).
pub const HEADER: &str = "itow_ms,rel_n_m,rel_e_m,rel_d_m,acc_n_m,acc_e_m,acc_d_m,gnss_fix_ok,\
diff_soln,rel_pos_valid,carr_soln,is_moving";

/// Formats a double as Python's `repr(float)` does.
pub fn python_float(x: f64) -> String {
    if !x.is_finite() {
        return match (x.is_nan(), x > 0.0) {
            (true, _) => "nan".into(),
            (false, true) => "inf".into(),
            (false, false) => "-inf".into(),
        };
    }
    let magnitude = x.abs();
    if x == 0.0 || (1e-4..1e16).contains(&magnitude) {
        let s = format!("{x}");
        return if s.contains('.') { s } else { s + ".0" };
    }
    // Rust's `{:e}` gives shortest round-trip digits as `1.5e-5`; Python writes `1.5e-05`.
    let s = format!("{x:e}");
    let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
    let (sign, digits) = match exponent.strip_prefix('-') {
        Some(d) => ('-', d),
        None => ('+', exponent),
    };
    format!("{mantissa}e{sign}{digits:0>2}")
}

/// One CSV row (without newline).
pub fn row(m: &RelPosNed) -> String {
    let b = |v: bool| if v { '1' } else { '0' };
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{}",
        m.itow_ms,
        python_float(m.rel_n_m),
        python_float(m.rel_e_m),
        python_float(m.rel_d_m),
        python_float(m.acc_n_m),
        python_float(m.acc_e_m),
        python_float(m.acc_d_m),
        b(m.gnss_fix_ok),
        b(m.diff_soln),
        b(m.rel_pos_valid),
        m.carr_soln,
        b(m.is_moving),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_repr_cases() {
        // Expected strings are what CPython 3 prints for repr() of the same literals.
        let cases = [
            (2.0, "2.0"),
            (-5.0, "-5.0"),
            (0.0, "0.0"),
            (-0.8013, "-0.8013"),
            (0.015, "0.015"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (1e16, "1e+16"),
            (1.2345e100, "1.2345e+100"),
            (123456789012345.0, "123456789012345.0"),
            (-0.8012999999999999, "-0.8012999999999999"),
        ];
        for (x, want) in cases {
            assert_eq!(python_float(x), want, "{x:?}");
        }
    }
}
