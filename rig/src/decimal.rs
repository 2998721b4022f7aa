//! Fast float text, byte-identical to the standard library's `Display` (`format!("{x}")`) and to
//! `ryu::Buffer::format_finite`.
//!
//! Both forms are the shortest digits that read back to the same `f64`; [`zmij`] computes them
//! (a Schubfach variant several times faster than `core::fmt`'s Grisu and than ryu). They differ
//! only in notation: `Display` is always positional (`0.0000001`, `100000000000000000000`, `1`,
//! `-0`), ryu and zmij switch to an exponent outside about 1e-5 ..= 1e16 (`1e-7`, `1.5e20`) and
//! keep `.0` on whole numbers; zmij writes a positive exponent's sign (`1e+16`), ryu does not.
//!
//! One more difference: when the value lies exactly halfway between the two nearest shortest
//! candidates (e.g. `11345.869750976563` = 11345.8697509765625 exactly), `Display` rounds the
//! last digit up and zmij to even. [`may_tie`] finds every such value cheaply and
//! [`Decimal::push_display`] lets `core::fmt` write those few. ryu rounds ties like zmij.
//!
//! Both functions take finite values; writing NaN or infinities is the caller's decision.

use std::io::Write as _;

/// A reusable float formatter (zmij's scratch buffer).
#[derive(Default)]
pub struct Decimal {
    buffer: zmij::Buffer,
}

impl std::fmt::Debug for Decimal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Decimal")
    }
}

impl Decimal {
    /// Appends finite `x` to `out` exactly as `format!("{x}")` writes it.
    pub fn push_display(&mut self, out: &mut Vec<u8>, x: f64) {
        if may_tie(x) {
            // Vec's `Write` never fails.
            let _ = write!(out, "{x}");
            return;
        }
        let text = self.buffer.format_finite(x).as_bytes();
        let Some(e) = exponent_at(text) else {
            // Positional already: only a whole number's `.0` goes.
            out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
            return;
        };
        let (mantissa, exponent) = (&text[..e], parse_exponent(&text[e + 1..]));
        let mantissa = match mantissa.split_first() {
            Some((b'-', rest)) => {
                out.push(b'-');
                rest
            }
            _ => mantissa,
        };
        // The digits d0 d1 d2 … of d0.d1d2… × 10^exponent (at most 17).
        let mut digits = [0u8; 24];
        let mut n = 0;
        for &b in mantissa.iter().filter(|&&b| b != b'.') {
            digits[n] = b;
            n += 1;
        }
        let digits = &digits[..n];
        if exponent >= 0 {
            let whole = exponent.unsigned_abs() as usize + 1;
            if n <= whole {
                out.extend_from_slice(digits);
                out.resize(out.len() + whole - n, b'0');
            } else {
                out.extend_from_slice(&digits[..whole]);
                out.push(b'.');
                out.extend_from_slice(&digits[whole..]);
            }
        } else {
            out.extend_from_slice(b"0.");
            out.resize(out.len() + exponent.unsigned_abs() as usize - 1, b'0');
            out.extend_from_slice(digits);
        }
    }

    /// Appends finite `x` to `out` exactly as `ryu::Buffer::format_finite` writes it.
    pub fn push_shortest(&mut self, out: &mut Vec<u8>, x: f64) {
        let text = self.buffer.format_finite(x).as_bytes();
        match exponent_at(text).filter(|&e| text.get(e + 1) == Some(&b'+')) {
            Some(e) => {
                out.extend_from_slice(&text[..=e]);
                out.extend_from_slice(&text[e + 2..]);
            }
            None => out.extend_from_slice(text),
        }
    }
}

/// Where zmij's `e` is, if it wrote an exponent: always 3 to 5 bytes from the end (`e-7`,
/// `e+16`, `e-308`), so only those three places are looked at.
fn exponent_at(text: &[u8]) -> Option<usize> {
    let n = text.len();
    (3..=5)
        .filter_map(|back| n.checked_sub(back))
        .find(|&i| text[i] == b'e')
}

/// The decimal exponent written after `e` (`+17`, `-7`, `308`).
fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, text),
    };
    sign * digits
        .iter()
        .fold(0i32, |acc, &d| acc * 10 + i32::from(d.wrapping_sub(b'0')))
}

/// Whether finite `x` may lie exactly halfway between its two nearest shortest decimal
/// candidates (where `Display` and zmij round differently).
///
/// A tie needs an exact decimal expansion one digit longer than the shortest, so at most 18
/// significant digits. `x = j·2^-t` with `j` odd has exactly the digits of `j·5^t`; with more
/// than 31 fraction bits that is more than 18 digits (5^32 alone has 23), and every integer
/// below 2^53 is its own shortest form. Conservative: it also says yes for short exact values
/// such as 2.5, which `Display` then writes itself.
pub fn may_tie(x: f64) -> bool {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // Zero or subnormal (more than a thousand fraction bits): never a tie.
        return false;
    }
    let m = (bits & ((1 << 52) - 1)) | (1 << 52);
    let zeros = m.trailing_zeros() as i32;
    let shift = biased - 1075 + zeros;
    if shift >= 0 {
        return x.abs() >= 9_007_199_254_740_992.0;
    }
    let t = shift.unsigned_abs();
    if t > 31 {
        return false;
    }
    let exact = u128::from(m >> zeros) * 5u128.pow(t);
    exact.ilog10() < 18
}

#[cfg(test)]
// The tie values are written out exactly (dyadic): their full precision is the point.
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;

    fn display(x: f64) -> String {
        let mut out = Vec::new();
        Decimal::default().push_display(&mut out, x);
        String::from_utf8(out).unwrap()
    }

    fn shortest(x: f64) -> String {
        let mut out = Vec::new();
        Decimal::default().push_shortest(&mut out, x);
        String::from_utf8(out).unwrap()
    }

    /// xorshift64: a fixed, dependency-free stream of test values.
    fn values(n: usize) -> impl Iterator<Item = f64> {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        (0..n).map(move |i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let unit = (s >> 11) as f64 / (1u64 << 53) as f64;
            match i % 5 {
                0 => f64::from_bits(s),
                1 => unit * 1000.0 - 500.0,
                2 => (s >> 40) as f64 * 0.01,
                // Short dyadic fractions at every magnitude: where ties live.
                3 => ((s >> 20) >> (s % 50)) as f64 * 2f64.powi(-((s % 40) as i32)),
                _ => (unit - 0.5) * 10f64.powi((s % 40) as i32 - 20),
            }
        })
    }

    #[test]
    fn display_matches_core_fmt() {
        for x in values(400_000).filter(|x| x.is_finite()) {
            assert_eq!(display(x), format!("{x}"), "{x:e}");
            assert_eq!(display(-x), format!("{}", -x), "{x:e}");
        }
    }

    #[test]
    fn shortest_matches_ryu() {
        let mut ryu = ryu::Buffer::new();
        for x in values(400_000).filter(|x| x.is_finite()) {
            assert_eq!(shortest(x), ryu.format_finite(x), "{x:e}");
        }
    }

    #[test]
    fn edge_values() {
        let mut ryu = ryu::Buffer::new();
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1 + 0.2,
            1e-5,
            9.999_999_999_999_999e-6,
            1e15,
            1e16,
            9_007_199_254_740_993.0,
            1e21,
            1e23,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            // A tie: Display writes …563, zmij alone would write …562.
            11_345.869_750_976_562_5,
            155.976_837_158_203_125,
        ] {
            assert_eq!(display(x), format!("{x}"), "{x:e}");
            assert_eq!(shortest(x), ryu.format_finite(x), "{x:e}");
        }
        assert_eq!(display(-0.0), "-0");
        assert_eq!(display(240.0), "240");
        assert_eq!(
            display(-2.647_801_812_259_617e-7),
            "-0.0000002647801812259617"
        );
    }

    #[test]
    fn ties_are_found() {
        assert!(may_tie(11_345.869_750_976_562_5));
        assert!(may_tie(2.5));
        assert!(!may_tie(0.1));
        assert!(!may_tie(240.0));
        assert!(!may_tie(0.0));
        assert!(may_tie(1e300));
    }
}
