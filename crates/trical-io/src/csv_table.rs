//! The one CSV reader of trical (`docs/formats.md`, "CSV files"): every CSV input
//! (ball and point measurements, joint sets, nests, compensation targets, the campaign's
//! `measurements.csv` on resume) goes through [`CsvTable::parse`], so that every reader
//! accepts the same files and reports the same line numbers.
//!
//! Leniency, for files written by Excel and other tools: a UTF-8 byte-order mark, CRLF
//! line ends, quoted fields (`"1.5"`), surrounding spaces, blank lines, `#` comment lines,
//! and columns the reader does not know (a trailing `notes` column) are all accepted.
//! Columns are found by their header names, in any order.
//!
//! Line numbers are those of the file as an editor shows them: the first line is 1, the
//! header and comment lines count.

use std::fmt;

/// A CSV problem: the 1-based line of the file, the column it concerns (if one), and what
/// is wrong. Readers turn it into [`crate::IoError`] with the path.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvError {
    /// 1-based line number in the file (header and comments counted).
    pub line: usize,
    /// The column (header name) the problem is in, if it is in one.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl CsvError {
    /// A problem of a whole line (no single column to blame).
    pub fn line(line: usize, message: impl Into<String>) -> CsvError {
        CsvError {
            line,
            field: None,
            message: message.into(),
        }
    }

    /// A problem of one column of a line.
    pub fn field(line: usize, field: &str, message: impl Into<String>) -> CsvError {
        CsvError {
            line,
            field: Some(field.to_string()),
            message: message.into(),
        }
    }
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl From<CsvError> for (usize, String) {
    fn from(e: CsvError) -> (usize, String) {
        (e.line, e.message)
    }
}

/// One data row: its line number and its trimmed fields.
#[derive(Debug, Clone)]
pub struct CsvRow {
    /// 1-based line number of the row in the file.
    pub line: usize,
    fields: Vec<String>,
}

/// A parsed CSV file: the header's names and the data rows.
#[derive(Debug, Clone)]
pub struct CsvTable {
    header_line: usize,
    header: Vec<String>,
    rows: Vec<CsvRow>,
}

/// A column of a [`CsvTable`], found by name: its header name and index.
#[derive(Debug, Clone, Copy)]
pub struct Column<'a> {
    name: &'a str,
    index: usize,
}

/// Line numbers from byte offsets. The csv crate's own positions point at the end of the
/// previous record (before the blank and comment lines it skipped), and its line count
/// leaves comment lines out: count from the text instead.
struct Lines<'a> {
    text: &'a str,
    /// Byte offset of every newline.
    newlines: Vec<usize>,
}

impl Lines<'_> {
    /// The 1-based line of the first line at or after byte `offset` that is neither blank
    /// nor a comment: where the record read from `offset` starts.
    fn record_line(&self, offset: u64) -> usize {
        let offset = usize::try_from(offset).unwrap_or(usize::MAX);
        let mut k = self.newlines.partition_point(|&n| n < offset);
        while k < self.newlines.len() {
            // The part of the line from `offset` on: the offset may sit in the previous
            // record's line end (`\r\n`).
            let start = if k == 0 { 0 } else { self.newlines[k - 1] + 1 }.max(offset);
            let line = self.text.get(start..self.newlines[k]).unwrap_or("").trim();
            if !(line.is_empty() || line.starts_with('#')) {
                break;
            }
            k += 1;
        }
        k + 1
    }
}

fn is_blank_or_comment(rec: &csv::StringRecord) -> bool {
    rec.iter().all(str::is_empty) || rec.get(0).is_some_and(|f| f.starts_with('#'))
}

impl CsvTable {
    /// Parse CSV text: the first line that is neither blank nor a comment is the header.
    pub fn parse(text: &str) -> Result<CsvTable, CsvError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut header: Option<(usize, Vec<String>)> = None;
        let mut rows = Vec::new();
        let mut rec = csv::StringRecord::new();
        // The csv crate's own line count skips comment lines: count from byte offsets.
        let lines = Lines {
            text,
            newlines: text
                .bytes()
                .enumerate()
                .filter_map(|(i, b)| (b == b'\n').then_some(i))
                .collect(),
        };
        loop {
            match reader.read_record(&mut rec) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => {
                    let line = e.position().map_or(1, |p| lines.record_line(p.byte()));
                    return Err(CsvError::line(line, format!("not valid CSV: {e}")));
                }
            }
            if is_blank_or_comment(&rec) {
                continue;
            }
            let line = rec.position().map_or(1, |p| lines.record_line(p.byte()));
            let fields: Vec<String> = rec.iter().map(str::to_string).collect();
            if header.is_none() {
                header = Some((line, fields));
            } else {
                rows.push(CsvRow { line, fields });
            }
        }
        let Some((header_line, header)) = header else {
            return Err(CsvError::line(1, "empty file: a header line is required"));
        };
        Ok(CsvTable {
            header_line,
            header,
            rows,
        })
    }

    /// The header's line in the file.
    pub fn header_line(&self) -> usize {
        self.header_line
    }

    /// The data rows, in file order.
    pub fn rows(&self) -> &[CsvRow] {
        &self.rows
    }

    /// The column called `name`, or an error on the header's line listing the columns.
    pub fn column<'a>(&self, name: &'a str) -> Result<Column<'a>, CsvError> {
        self.optional_column(name).ok_or_else(|| {
            CsvError::field(
                self.header_line,
                name,
                format!(
                    "header has no column `{name}` (found: {})",
                    self.header.join(",")
                ),
            )
        })
    }

    /// The column called `name`, if the header has it.
    pub fn optional_column<'a>(&self, name: &'a str) -> Option<Column<'a>> {
        self.header
            .iter()
            .position(|h| h == name)
            .map(|index| Column { name, index })
    }

    /// Several columns at once, in the order asked.
    pub fn columns<'a, const N: usize>(
        &self,
        names: [&'a str; N],
    ) -> Result<[Column<'a>; N], CsvError> {
        let mut out = [Column { name: "", index: 0 }; N];
        for (slot, name) in out.iter_mut().zip(names) {
            *slot = self.column(name)?;
        }
        Ok(out)
    }
}

impl CsvRow {
    /// The text of column `c` (trimmed, quotes removed), or an error if the row is short.
    pub fn text(&self, c: Column<'_>) -> Result<&str, CsvError> {
        self.fields.get(c.index).map(String::as_str).ok_or_else(|| {
            CsvError::field(self.line, c.name, format!("missing column `{}`", c.name))
        })
    }

    /// The text of column `c`, `None` if the row is short or the cell empty.
    pub fn optional_text(&self, c: Column<'_>) -> Option<&str> {
        self.fields
            .get(c.index)
            .map(String::as_str)
            .filter(|s| !s.is_empty())
    }

    /// Column `c` as a finite number.
    pub fn number(&self, c: Column<'_>) -> Result<f64, CsvError> {
        let f = self.text(c)?;
        let v: f64 = f.parse().map_err(|_| {
            CsvError::field(
                self.line,
                c.name,
                format!("`{}` = `{f}` is not a number", c.name),
            )
        })?;
        if !v.is_finite() {
            return Err(CsvError::field(
                self.line,
                c.name,
                format!("`{}` = `{f}` is not finite", c.name),
            ));
        }
        Ok(v)
    }

    /// Column `c` as a finite number of magnitude at most `bound` (in the column's unit,
    /// named in the error as `unit`).
    pub fn bounded(&self, c: Column<'_>, bound: f64, unit: &str) -> Result<f64, CsvError> {
        let v = self.number(c)?;
        if v.abs() > bound {
            return Err(CsvError::field(
                self.line,
                c.name,
                format!(
                    "`{}` = {v} is outside the physical range ±{bound} {unit}",
                    c.name
                ),
            ));
        }
        Ok(v)
    }

    /// Several numbers at once, each bounded as [`CsvRow::bounded`].
    pub fn bounded_all<const N: usize>(
        &self,
        cols: &[Column<'_>; N],
        bound: f64,
        unit: &str,
    ) -> Result<[f64; N], CsvError> {
        let mut out = [0.0; N];
        for (v, c) in out.iter_mut().zip(cols) {
            *v = self.bounded(*c, bound, unit)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excel_style_file_reads_with_file_line_numbers() {
        // BOM, CRLF, quoted fields, a notes column with a comma inside quotes, comments
        // and blank lines: line numbers are the file's own.
        let text = "\u{feff}# exported\r\na,\"b\",notes\r\n\r\n1,\"2.5\",\"first, of two\"\r\n# skip\r\n 3 , 4 ,\r\n";
        let t = CsvTable::parse(text).unwrap();
        let [a, b] = t.columns(["a", "b"]).unwrap();
        let rows = t.rows();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].line, 4);
        assert_eq!(rows[1].line, 6);
        assert_eq!(rows[0].number(b).unwrap(), 2.5);
        assert_eq!(rows[1].number(a).unwrap(), 3.0);
        // The header's own line (2, after the comment) for a missing column.
        let e = t.column("c").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (2, Some("c")));
    }

    #[test]
    fn bad_values_name_line_and_field() {
        let t = CsvTable::parse("x,y\n1,2\n3,1e308\n5\n").unwrap();
        let [x, y] = t.columns(["x", "y"]).unwrap();
        let e = t.rows()[1].bounded(y, 1e5, "mm").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (3, Some("y")));
        assert!(e.message.contains("physical range"), "{e}");
        let e = t.rows()[2].number(y).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (4, Some("y")));
        assert_eq!(t.rows()[2].number(x).unwrap(), 5.0);
        assert!(CsvTable::parse("").is_err());
        assert!(CsvTable::parse("# only a comment\n\n").is_err());
    }
}
