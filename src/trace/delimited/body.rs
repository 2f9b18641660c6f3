//! The data rows of a delimited trace: how one line becomes a row ([`RowParser`] for
//! [`crate::trace::rows`], which reads the body in blocks parsed in parallel, each straight
//! into its rows of the output columns). A plain row (numbers in every kept field) is parsed
//! straight from the block, numbers correctly rounded ([`crate::trace::number`], `fast-float2`
//! beyond its fast path); any other line is split on its own.
//!
//! The rules are those of the header detection ([`super::Dialect`]): one row per line, `\r\n`
//! or `\n`, lines that start with `#` and blank lines skipped, every row with the width of the
//! first data row. A line holding a double quote is split by the `csv` crate (quoted fields);
//! a quoted field cannot span lines. It does not detect the dialect or read the header.

use super::{sanitize, Dialect, Header, InputError};
use crate::trace::rows::{Block, RowParser};

/// The data rows of one file and how to read them.
pub(super) struct Body<'a> {
    pub(super) file: &'a str,
    pub(super) d: Dialect,
    pub(super) width: usize,
    /// Columns kept, ascending.
    pub(super) kept: &'a [usize],
    pub(super) header: &'a Header,
}

impl RowParser for Body<'_> {
    /// Parses the lines of one block into `dst` (per kept column, a row for each line).
    fn parse_block(&self, b: &[u8], dst: &mut [&mut [f64]], _first: bool) -> Block {
        let mut block = Block::new();
        // Column → position in `kept`.
        let mut slot: Vec<Option<usize>> = vec![None; self.width];
        for (i, &c) in self.kept.iter().enumerate() {
            slot[c] = Some(i);
        }
        let mut pos = 0;
        while pos < b.len() {
            if let Some(next) = self.fast_row(b, pos, &slot, dst, block.rows) {
                block.row();
                pos = next;
                continue;
            }
            // Anything else (a comment, a blank line, quotes, spaces, a field that is not a
            // plain number, an error) is split line by line (over the fast path's partial row).
            let end = memchr::memchr(b'\n', &b[pos..]).map_or(b.len(), |i| pos + i);
            let raw = &b[pos..end];
            let l = raw.strip_suffix(b"\r").unwrap_or(raw);
            pos = end + 1;
            if l.first() == Some(&b'#') || l.iter().all(u8::is_ascii_whitespace) {
                block.skip();
                continue;
            }
            let row = if memchr::memchr(b'"', l).is_some() {
                self.quoted_row(l, &slot, dst, block.rows)
            } else {
                self.row(l, &slot, dst, block.rows)
            };
            match row {
                Ok(()) => block.row(),
                Err((message, fix)) => return block.fail(message, fix),
            }
        }
        block
    }

    fn long_line(&self, line: usize) -> InputError {
        super::long_line(self.file, line)
    }
}

impl Body<'_> {
    /// The row starting at `b[p..]` when it is the common case, plain numbers in every kept
    /// field and no quote, space or line break inside a field: parsed straight from the block
    /// (no search for the line end first), its values written to row `r` of `dst`, and the
    /// position after its line end returned. `None` hands the line to the general path
    /// (which also reports any error), with this row possibly half written.
    fn fast_row(
        &self,
        b: &[u8],
        mut p: usize,
        slot: &[Option<usize>],
        dst: &mut [&mut [f64]],
        r: usize,
    ) -> Option<usize> {
        let sep = self.d.sep;
        if self.d.decimal_comma
            || b.get(p)
                .is_none_or(|c| *c == b'#' || c.is_ascii_whitespace())
        {
            return None;
        }
        let last = slot.len().checked_sub(1)?;
        for (n, s) in slot.iter().enumerate() {
            let end = match s {
                Some(i) => {
                    let (v, len) = crate::trace::number::prefix(&b[p..])?;
                    dst[*i][r] = v;
                    p + len
                }
                None => {
                    let len = memchr::memchr3(sep, b'\n', b'"', &b[p..]).unwrap_or(b.len() - p);
                    p + len
                }
            };
            match (b.get(end), n == last) {
                (Some(&c), false) if c == sep => p = end + 1,
                (Some(b'\n'), true) => return Some(end + 1),
                (Some(b'\r'), true) if b.get(end + 1) == Some(&b'\n') => return Some(end + 2),
                (None, true) => return Some(end),
                _ => return None,
            }
        }
        None
    }

    /// One unquoted row: fields between separators, the kept ones parsed into row `r` of `dst`.
    fn row(
        &self,
        l: &[u8],
        slot: &[Option<usize>],
        dst: &mut [&mut [f64]],
        r: usize,
    ) -> Result<(), (String, &'static str)> {
        let mut n = 0;
        for field in l.split(|&c| c == self.d.sep) {
            if let Some(Some(i)) = slot.get(n) {
                dst[*i][r] = self.number_in(field, n)?;
            }
            n += 1;
        }
        self.check_width(n)
    }

    /// A row with double quotes, split by the `csv` crate, into row `r` of `dst`.
    fn quoted_row(
        &self,
        l: &[u8],
        slot: &[Option<usize>],
        dst: &mut [&mut [f64]],
        r: usize,
    ) -> Result<(), (String, &'static str)> {
        let mut rdr = ::csv::ReaderBuilder::new()
            .delimiter(self.d.sep)
            .has_headers(false)
            .flexible(true)
            .from_reader(l);
        let mut rec = ::csv::ByteRecord::new();
        match rdr.read_byte_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => return self.check_width(0),
            Err(e) => {
                return Err((
                    format!("unreadable row: {}", sanitize(&e.to_string())),
                    "check quoting in the file",
                ))
            }
        }
        self.check_width(rec.len())?;
        for (c, field) in rec.iter().enumerate() {
            if let Some(Some(i)) = slot.get(c) {
                dst[*i][r] = self.number_in(field, c)?;
            }
        }
        Ok(())
    }

    fn check_width(&self, n: usize) -> Result<(), (String, &'static str)> {
        if n == self.width {
            return Ok(());
        }
        Err((
            format!("{n} fields where the first data row has {}", self.width),
            "every row needs the same number of fields; the file may be truncated or mix separators",
        ))
    }

    /// The number in `field` of column `c` (general path), or the error naming the column.
    fn number_in(&self, field: &[u8], c: usize) -> Result<f64, (String, &'static str)> {
        self.d
            .number_bytes(field)
            .ok_or_else(|| self.not_a_number(field, c))
    }

    fn not_a_number(&self, field: &[u8], c: usize) -> (String, &'static str) {
        let cell = String::from_utf8_lossy(field).trim().to_string();
        let what = if cell.is_empty() {
            "blank value".to_string()
        } else {
            format!(
                "'{}' is not a number",
                sanitize(&cell.chars().take(40).collect::<String>())
            )
        };
        (
            format!("column '{}': {what}", sanitize(&self.header.names[c])),
            "fill or remove the row; numbers use '.' (or ',' with ';' separators)",
        )
    }
}
