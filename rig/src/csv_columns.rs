//! Columns of a CSV header, found by name: the one rule of every file the program reads by its
//! header (profiles, `samples.csv`, `rig estimate`/`rig tune` traces, `rig tether solve` input).
//!
//! - A UTF-8 byte-order mark (`EF BB BF`, as spreadsheet programs write it) at the start of a file
//!   is not part of the first column's name: [`strip_bom`] removes it from a file's text, and
//!   [`Columns::new`] from the first name.
//! - Names are compared after trimming surrounding whitespace.
//! - A name that appears twice is refused ([`ColumnError::Duplicate`], naming the column and both
//!   1-based positions): which of the two a reader would use is a guess, and a wrong guess gives
//!   silently wrong results.
//!
//! The errors carry no file or line; callers add them (`FILE:LINE: reason`).

/// The UTF-8 byte-order mark.
pub const BOM: char = '\u{feff}';

/// The UTF-8 byte-order mark's bytes (`EF BB BF`).
const BOM_BYTES: &[u8] = "\u{feff}".as_bytes();

/// `text` without a leading UTF-8 byte-order mark.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix(BOM).unwrap_or(text)
}

/// `bytes` without a leading UTF-8 byte-order mark.
pub fn strip_bom_bytes(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BOM_BYTES).unwrap_or(bytes)
}

/// Consumes a leading UTF-8 byte-order mark from a buffered reader (before a CSV parser sees it,
/// so that a `#` comment on the first line is still a comment).
pub fn skip_bom(reader: &mut impl std::io::BufRead) -> std::io::Result<()> {
    if reader.fill_buf()?.starts_with(BOM_BYTES) {
        reader.consume(BOM_BYTES.len());
    }
    Ok(())
}

/// Why a header does not give the columns a reader needs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ColumnError {
    /// The same name twice.
    #[error("column `{name}` appears twice (columns {first} and {second}); names must be unique")]
    Duplicate {
        /// The name.
        name: String,
        /// The 1-based position of its first appearance.
        first: usize,
        /// The 1-based position of its second appearance.
        second: usize,
    },
    /// A required column is absent.
    #[error("missing column `{name}`")]
    Missing {
        /// The name.
        name: String,
    },
}

/// The column names of a header, unique, without a byte-order mark.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Columns {
    names: Vec<String>,
}

impl Columns {
    /// Reads a header's names (raw bytes of each field, e.g. a `csv::ByteRecord`); refuses a
    /// duplicate name.
    pub fn new<'a>(fields: impl IntoIterator<Item = &'a [u8]>) -> Result<Columns, ColumnError> {
        let mut names: Vec<String> = Vec::new();
        for (index, field) in fields.into_iter().enumerate() {
            let field = if index == 0 {
                strip_bom_bytes(field)
            } else {
                field
            };
            let name = String::from_utf8_lossy(field).trim().to_owned();
            if let Some(first) = names.iter().position(|n| *n == name) {
                return Err(ColumnError::Duplicate {
                    name,
                    first: first + 1,
                    second: index + 1,
                });
            }
            names.push(name);
        }
        Ok(Columns { names })
    }

    /// Splits a header line at commas (no quoting) and reads its names, see [`Columns::new`].
    pub fn from_line(line: &str) -> Result<Columns, ColumnError> {
        Columns::new(line.split(',').map(str::as_bytes))
    }

    /// The 0-based position of `name`, if present.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The 0-based position of `name`, or [`ColumnError::Missing`].
    pub fn require(&self, name: &str) -> Result<usize, ColumnError> {
        self.find(name).ok_or_else(|| ColumnError::Missing {
            name: name.to_owned(),
        })
    }

    /// The names in header order.
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_name() {
        let c = Columns::from_line("\u{feff}t_s, heave_m ,x").unwrap();
        assert_eq!(c.names(), ["t_s", "heave_m", "x"]);
        assert_eq!(c.require("t_s"), Ok(0));
        assert_eq!(c.find("heave_m"), Some(1));
        assert_eq!(strip_bom("\u{feff}# a"), "# a");
        assert_eq!(strip_bom("# a"), "# a");
        assert_eq!(strip_bom_bytes(b"\xef\xbb\xbfa"), b"a");
        let mut reader = std::io::BufReader::new(&b"\xef\xbb\xbf# c\n"[..]);
        skip_bom(&mut reader).unwrap();
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut reader, &mut rest).unwrap();
        assert_eq!(rest, "# c\n");
    }

    #[test]
    fn a_duplicate_name_is_refused_with_both_positions() {
        let e = Columns::from_line("a,dr_m,b,dr_m").unwrap_err();
        assert_eq!(
            e,
            ColumnError::Duplicate {
                name: "dr_m".into(),
                first: 2,
                second: 4
            }
        );
        assert_eq!(
            e.to_string(),
            "column `dr_m` appears twice (columns 2 and 4); names must be unique"
        );
        // Names are compared trimmed and after the byte-order mark.
        assert!(Columns::from_line("\u{feff}t_s,t_s ").is_err());
    }

    #[test]
    fn a_missing_name_is_named() {
        let c = Columns::from_line("a,b").unwrap();
        assert_eq!(
            c.require("c").unwrap_err().to_string(),
            "missing column `c`"
        );
        assert_eq!(c.names(), ["a", "b"]);
    }
}
