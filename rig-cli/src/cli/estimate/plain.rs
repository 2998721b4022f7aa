//! The fast reading of a plain trace: one pass over the bytes, no per-row allocation, numbers
//! parsed straight from the byte slices.
//!
//! "Plain" means: no quote and no carriage return anywhere, no blank line, every row exactly as
//! wide as the header, every needed cell a finite number (`dgps_dz_m` may be empty). Anything else
//! makes [`plain_trace`] answer `None`, and the csv crate reads the file again and words the
//! problem (file, line, column), so both readers accept exactly the same files with the same
//! values.
//!
//! Numbers: [`fast_number`] takes the common cases of at most 19 digits and a decimal exponent
//! within ±22. With a mantissa of at most 2^53, `m · 10^e` (or `m / 10^-e`) is one correctly
//! rounded IEEE operation on two exact values; a longer mantissa (17 to 19 digits, as every
//! shortest round-trip text of a typical double has) with a negative exponent gets the division's
//! result corrected by exact 128-bit integer comparisons with the neighbouring midpoints. Either
//! way the result is the nearest double, ties to even: bitwise what `str::parse::<f64>` gives.
//! Every other cell goes to `str::parse` itself.

use reel::estimate::TwiddleTrace;

use super::{Columns, LoadedTrace};

/// What a header position holds.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Skip,
    Time,
    Dgps,
    Acc1,
    Acc2,
    Truth,
}

/// The trace in `text` (no byte-order mark), or `None` when it is not plain (see the module docs).
pub(super) fn plain_trace(text: &[u8], truth: bool) -> Option<LoadedTrace> {
    let mut at = skip_comments(text, 0)?;
    let header_end = line_end(text, at);
    let header = &text[at..header_end];
    if header.iter().any(|&b| b == b'"' || b == b'\r') {
        return None;
    }
    let roles = roles(header, truth)?;
    at = (header_end + 1).min(text.len());
    let rows = text.len() / 32;
    let mut out = LoadedTrace {
        t_s: Vec::with_capacity(rows),
        trace: TwiddleTrace {
            dgps_dz_m: Vec::with_capacity(rows),
            acc1_mps2: Vec::with_capacity(rows),
            acc2_mps2: Vec::with_capacity(rows),
            true_dz_m: Vec::with_capacity(if truth { rows } else { 0 }),
            dt_s: 0.0,
        },
    };
    while at < text.len() {
        match text[at] {
            b'#' => at = skip_comments(text, at)?,
            b'\n' => return None,
            _ => at = row(text, at, &roles, &mut out)?,
        }
    }
    Some(out)
}

/// The role of each header cell (names trimmed of ASCII blanks); `None` when a needed column is
/// missing or a name is given twice.
fn roles(header: &[u8], truth: bool) -> Option<Vec<Role>> {
    let names = header.split(|&b| b == b',').map(<[u8]>::trim_ascii);
    let columns = rig::csv_columns::Columns::new(names.clone()).ok()?;
    let cols = Columns {
        t: columns.find("t_s")?,
        dgps: columns.find("dgps_dz_m")?,
        acc1: columns.find("acc1_mps2")?,
        acc2: columns.find("acc2_mps2")?,
        truth: if truth {
            Some(columns.find("true_dz_m")?)
        } else {
            None
        },
    };
    let mut roles = vec![Role::Skip; names.count()];
    roles[cols.t] = Role::Time;
    roles[cols.dgps] = Role::Dgps;
    roles[cols.acc1] = Role::Acc1;
    roles[cols.acc2] = Role::Acc2;
    if let Some(i) = cols.truth {
        roles[i] = Role::Truth;
    }
    Some(roles)
}

/// Reads the row starting at `at` into `out`; returns where the next line starts.
fn row(text: &[u8], mut at: usize, roles: &[Role], out: &mut LoadedTrace) -> Option<usize> {
    let (mut t, mut dgps, mut acc1, mut acc2, mut true_dz) = (0.0, None, 0.0, 0.0, 0.0);
    for (i, role) in roles.iter().enumerate() {
        let end = if *role == Role::Skip {
            skip_cell(text, at)?
        } else {
            let (value, end) = number_cell(text, at)?;
            match (role, value) {
                (Role::Dgps, v) => dgps = v,
                (_, None) => return None,
                (Role::Time, Some(v)) => t = v,
                (Role::Acc1, Some(v)) => acc1 = v,
                (Role::Acc2, Some(v)) => acc2 = v,
                (_, Some(v)) => true_dz = v,
            }
            end
        };
        let last = i + 1 == roles.len();
        at = match text.get(end) {
            Some(b',') if !last => end + 1,
            Some(b'\n') if last => end + 1,
            None if last => end,
            _ => return None,
        };
    }
    out.t_s.push(t);
    out.trace.dgps_dz_m.push(dgps);
    out.trace.acc1_mps2.push(acc1);
    out.trace.acc2_mps2.push(acc2);
    if roles.contains(&Role::Truth) {
        out.trace.true_dz_m.push(true_dz);
    }
    Some(at)
}

/// ASCII blanks allowed around a cell (as `trim_ascii`, less the line terminators, which never
/// occur inside a plain cell).
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\x0c')
}

/// Where the line starting at `at` ends (its `\n`, or the end of the text).
fn line_end(text: &[u8], at: usize) -> usize {
    text[at..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(text.len(), |n| at + n)
}

/// Skips `#` comment lines from `at`; `None` when one holds a quote or a carriage return.
fn skip_comments(text: &[u8], mut at: usize) -> Option<usize> {
    while text.get(at) == Some(&b'#') {
        let end = line_end(text, at);
        if text[at..end].iter().any(|&b| b == b'"' || b == b'\r') {
            return None;
        }
        at = (end + 1).min(text.len());
    }
    Some(at)
}

/// The end (the `,` or `\n` after it, or the end of the text) of a cell that is not read;
/// `None` when it holds a quote or a carriage return.
fn skip_cell(text: &[u8], at: usize) -> Option<usize> {
    let n = text[at..]
        .iter()
        .position(|&b| matches!(b, b',' | b'\n' | b'"' | b'\r'))
        .unwrap_or(text.len() - at);
    match text.get(at + n) {
        Some(b'"' | b'\r') => None,
        _ => Some(at + n),
    }
}

/// The number in the cell starting at `at` (`None` inside when the cell is blank) and the cell's
/// end; `None` when the cell is not a finite number or holds a quote or a carriage return.
fn number_cell(text: &[u8], at: usize) -> Option<(Option<f64>, usize)> {
    let mut start = at;
    while text.get(start).copied().is_some_and(is_blank) {
        start += 1;
    }
    if let Some((v, mut end)) = fast_number(text, start) {
        while text.get(end).copied().is_some_and(is_blank) {
            end += 1;
        }
        if matches!(text.get(end), None | Some(b',' | b'\n')) {
            return Some((Some(v), end));
        }
    }
    let end = skip_cell(text, at)?;
    let cell = text[at..end].trim_ascii();
    if cell.is_empty() {
        return Some((None, end));
    }
    let v: f64 = std::str::from_utf8(cell).ok()?.parse().ok()?;
    v.is_finite().then_some((Some(v), end))
}

/// Exact powers of ten as `f64` (10^0 ..= 10^22, all exactly representable).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A decimal number (`[+-]digits[.digits][(e|E)[+-]digits]`, at least one mantissa digit)
/// starting at `at`, and where it ends, when it is one of the exact cases (see the module docs);
/// `None` otherwise (the caller then asks `str::parse`).
fn fast_number(text: &[u8], mut at: usize) -> Option<(f64, usize)> {
    let negative = match text.get(at) {
        Some(b'-') => {
            at += 1;
            true
        }
        Some(b'+') => {
            at += 1;
            false
        }
        _ => false,
    };
    let (mut mantissa, mut digits) = (0u64, 0usize);
    at = digit_run(text, at, &mut mantissa, &mut digits)?;
    let mut fraction = 0;
    if text.get(at) == Some(&b'.') {
        at += 1;
        if mantissa == 0 {
            // Zeros after the point of a number below 1 take no mantissa digit.
            while text.get(at) == Some(&b'0') {
                fraction += 1;
                at += 1;
            }
        }
        let whole = digits;
        at = digit_run(text, at, &mut mantissa, &mut digits)?;
        fraction += digits - whole;
    }
    if digits == 0 {
        return None;
    }
    let mut exponent = -(fraction as i32);
    if let Some(b'e' | b'E') = text.get(at) {
        let (value, end) = small_exponent(text, at + 1)?;
        exponent += value;
        at = end;
    }
    let v = magnitude(mantissa, exponent)?;
    Some((if negative { -v } else { v }, at))
}

/// The correctly rounded `mantissa · 10^exponent`, when that is cheap and exact: one IEEE
/// operation on exact operands (mantissa ≤ 2^53, |exponent| ≤ 22), or for a longer mantissa and
/// exponent in -22..0 the division's result corrected to the nearest double by exact integer
/// comparison ([`nearest`]).
fn magnitude(mantissa: u64, exponent: i32) -> Option<f64> {
    if !(-22..=22).contains(&exponent) {
        return None;
    }
    let m = mantissa as f64;
    if exponent >= 0 {
        return (mantissa <= 1 << 53).then(|| m * POW10[exponent as usize]);
    }
    let k = exponent.unsigned_abs() as usize;
    let v = m / POW10[k];
    if mantissa <= 1 << 53 {
        Some(v)
    } else {
        nearest(mantissa, k, v)
    }
}

/// The double nearest to `m / 10^k` (ties to even), starting from the estimate `v` (within a few
/// units in the last place); `None` if it does not settle in a few steps or the integers would
/// not fit (then `str::parse` decides).
fn nearest(m: u64, k: usize, mut v: f64) -> Option<f64> {
    use std::cmp::Ordering::{Equal, Greater, Less};
    for _ in 0..4 {
        let (below, above) = (v.next_down(), v.next_up());
        let low = compare(m, k, midpoint(below, v)?)?;
        let high = compare(m, k, midpoint(v, above)?)?;
        match (low, high) {
            (Less, _) => v = below,
            (_, Greater) => v = above,
            (Equal, _) => return Some(even(below, v)),
            (_, Equal) => return Some(even(v, above)),
            _ => return Some(v),
        }
    }
    None
}

/// Of two neighbouring doubles, the one with an even significand.
fn even(a: f64, b: f64) -> f64 {
    if a.to_bits() & 1 == 0 { a } else { b }
}

/// The exact midpoint of neighbouring positive normal doubles `a < b` as `(n, f)`: `n · 2^f`.
fn midpoint(a: f64, b: f64) -> Option<(u128, i32)> {
    let (ma, ea) = decode(a)?;
    let (mb, eb) = decode(b)?;
    // b's significand at a's exponent (b is at most one binade up).
    let mb = mb << (eb - ea);
    Some((u128::from(ma + mb), ea - 1))
}

/// A positive normal double as `(significand, exponent)`: `significand · 2^exponent`.
fn decode(x: f64) -> Option<(u64, i32)> {
    let bits = x.to_bits();
    let biased = (bits >> 52) as i32;
    // Sign bit clear, normal: a positive normal number.
    (1..0x7ff).contains(&biased).then(|| {
        let significand = (bits & ((1 << 52) - 1)) | (1 << 52);
        (significand, biased - 1075)
    })
}

/// How `m / 10^k` compares with `n · 2^f`, exactly: `m · 2^(-f-k)` against `n · 5^k`; `None`
/// if a side would not fit in 128 bits.
fn compare(m: u64, k: usize, (n, f): (u128, i32)) -> Option<std::cmp::Ordering> {
    let (mut lhs, mut rhs) = (u128::from(m), n.checked_mul(*POW5.get(k)?)?);
    let shift = -f - k as i32;
    if shift >= 0 {
        lhs = shift_left(lhs, shift.unsigned_abs())?;
    } else {
        rhs = shift_left(rhs, shift.unsigned_abs())?;
    }
    Some(lhs.cmp(&rhs))
}

/// Powers of five, 5^0 ..= 5^22.
const POW5: [u128; 23] = {
    let mut table = [1u128; 23];
    let mut i = 1;
    while i < table.len() {
        table[i] = table[i - 1] * 5;
        i += 1;
    }
    table
};

/// `x << s` when no bit is lost.
fn shift_left(x: u128, s: u32) -> Option<u128> {
    (s < x.leading_zeros()).then(|| x << s)
}

/// Appends the ASCII digits from `at` to `mantissa` (counting them in `digits`); returns where
/// they end. `None` when there are more than 19 digits (the mantissa might not fit in u64).
fn digit_run(text: &[u8], mut at: usize, mantissa: &mut u64, digits: &mut usize) -> Option<usize> {
    while *digits + 8 <= 19
        && let Some(chunk) = text.get(at..at + 8)
    {
        let word = u64::from_le_bytes(chunk.try_into().ok()?);
        if !all_digits(word) {
            break;
        }
        *mantissa = *mantissa * 100_000_000 + eight_digits(word);
        *digits += 8;
        at += 8;
    }
    while let Some(d) = text
        .get(at)
        .map(|b| b.wrapping_sub(b'0'))
        .filter(|&d| d <= 9)
    {
        if *digits == 19 {
            return None;
        }
        *mantissa = *mantissa * 10 + u64::from(d);
        *digits += 1;
        at += 1;
    }
    Some(at)
}

/// Whether the eight bytes of `word` (little-endian) are all ASCII digits.
fn all_digits(word: u64) -> bool {
    let high = word & 0xF0F0_F0F0_F0F0_F0F0;
    let carried = (word.wrapping_add(0x0606_0606_0606_0606) & 0xF0F0_F0F0_F0F0_F0F0) >> 4;
    high | carried == 0x3333_3333_3333_3333
}

/// The value of eight ASCII digits (first digit in the lowest byte), by pairwise combination.
fn eight_digits(word: u64) -> u64 {
    let v = word - 0x3030_3030_3030_3030;
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    let pairs_low = (v & 0x0000_00FF_0000_00FF).wrapping_mul(0x000F_4240_0000_0064);
    let pairs_high = ((v >> 16) & 0x0000_00FF_0000_00FF).wrapping_mul(0x0000_2710_0000_0001);
    u64::from((pairs_low.wrapping_add(pairs_high) >> 32) as u32)
}

/// The exponent after an `e`: `[+-]digits`, at most four digits; `None` otherwise.
fn small_exponent(text: &[u8], mut at: usize) -> Option<(i32, usize)> {
    let sign = match text.get(at) {
        Some(b'-') => {
            at += 1;
            -1
        }
        Some(b'+') => {
            at += 1;
            1
        }
        _ => 1,
    };
    let start = at;
    let mut value = 0i32;
    while let Some(d) = text
        .get(at)
        .map(|b| b.wrapping_sub(b'0'))
        .filter(|&d| d <= 9)
    {
        value = value * 10 + i32::from(d);
        at += 1;
        if at - start > 4 {
            return None;
        }
    }
    (at > start).then_some((sign * value, at))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What `str::parse` makes of `cell` (a finite value), for comparison.
    fn std_parse(cell: &str) -> Option<f64> {
        let v: f64 = cell.trim_ascii().parse().ok()?;
        v.is_finite().then_some(v)
    }

    /// The value [`number_cell`] reads from `cell` followed by a comma.
    fn ours(cell: &str) -> Option<f64> {
        let text = format!("{cell},");
        let (v, end) = number_cell(text.as_bytes(), 0)?;
        assert_eq!(end, cell.len(), "{cell:?}");
        v
    }

    #[test]
    fn cells_parse_bitwise_as_std() {
        let mut s: u64 = 0x2545_F491_4F6C_DD1D;
        let mut decimal = rig::decimal::Decimal::default();
        for i in 0..300_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let unit = (s >> 11) as f64 / (1u64 << 53) as f64;
            let x = match i % 4 {
                0 => f64::from_bits(s),
                1 => (unit - 0.5) * 10f64.powi((s % 50) as i32 - 25),
                2 => ((s >> 30) as f64) * 0.01,
                _ => (s >> 11) as f64,
            };
            if !x.is_finite() {
                continue;
            }
            let mut shortest = Vec::new();
            decimal.push_shortest(&mut shortest, x);
            for text in [
                format!("{x}"),
                String::from_utf8(shortest).unwrap(),
                format!("{x:e}"),
                format!("{x:.3}"),
                format!(" {x:.19} "),
            ] {
                let got = ours(&text).map(f64::to_bits);
                assert_eq!(got, std_parse(&text).map(f64::to_bits), "{text:?}");
            }
        }
    }

    #[test]
    fn odd_cells_parse_as_std() {
        for cell in [
            "0",
            "-0",
            "+1",
            ".5",
            "5.",
            "-.5",
            "1e5",
            "1E-5",
            "1e+22",
            "1e23",
            "1.e3",
            "9e-22",
            "1e-23",
            "9007199254740992",
            "9007199254740993",
            "12345678901234567890",
            "0.0000000000000000000000001",
            "00000000000000000000001.5",
            "1e99999",
            "1e-99999",
            "inf",
            "-inf",
            "NaN",
            "infinity",
            "",
            " ",
            "e5",
            ".",
            "-",
            "+",
            "1e",
            "1e+",
            "1.2.3",
            "1-2",
            "0x10",
            "1_000",
            "١",
            " 2.5\t",
            "1e0005",
        ] {
            let want = std_parse(cell);
            let got = ours(cell);
            if cell.trim_ascii().is_empty() {
                assert_eq!(got, None, "{cell:?}");
            } else {
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{cell:?}");
            }
        }
    }

    fn read(text: &str) -> Option<LoadedTrace> {
        plain_trace(text.as_bytes(), false)
    }

    #[test]
    fn plain_traces_are_read() {
        let t = read("# c\nx, t_s ,dgps_dz_m,acc1_mps2,acc2_mps2\na,0,1.5,2,3\n#m\nb,0.01,,4,5")
            .unwrap();
        assert_eq!(t.t_s, [0.0, 0.01]);
        assert_eq!(t.trace.dgps_dz_m, [Some(1.5), None]);
        assert_eq!(t.trace.acc1_mps2, [2.0, 4.0]);
        assert_eq!(t.trace.acc2_mps2, [3.0, 5.0]);
    }

    #[test]
    fn anything_not_plain_is_left_to_the_csv_reader() {
        let head = "t_s,dgps_dz_m,acc1_mps2,acc2_mps2,note\n";
        for body in [
            "0,1,2,3,x\n\n",     // blank line
            "0,1,2,3\n",         // short row
            "0,1,2,3,x,y\n",     // long row
            "0,1,2,3,\"a,b\"\n", // quoted cell
            "0,1,2,3,x\r\n",     // carriage return
            "0,1,,3,x\n",        // empty accelerometer
            "0,1,2,inf,x\n",     // not finite
            "0,1,2,3e999,x\n",   // overflows
            "0,1,2,3 4,x\n",     // two numbers
            "0,1,2,\u{e9},x\n",  // not a number
            "#\"\n0,1,2,3,x\n",  // quote in a comment
        ] {
            assert!(read(&format!("{head}{body}")).is_none(), "{body:?}");
        }
        assert!(read("t_s,dgps_dz_m,acc1_mps2\n0,1,2\n").is_none());
        assert!(read("t_s,t_s,dgps_dz_m,acc1_mps2,acc2_mps2\n0,0,1,2,3\n").is_none());
        assert!(read(&format!("{head}0,1,2,3,\u{e9}\n")).is_some());
    }
}
