//! The data rows of a delimited trace, parsed fast: the body is read in blocks of whole lines
//! (counted as they are read), blocks are parsed in parallel (rayon) while the next ones are
//! read (and hashed, upstream), each straight into its own rows of the output columns (no
//! merge), numbers parsed correctly rounded ([`crate::trace::number`], `fast-float2` beyond
//! its fast path). Only the kept columns are stored, so memory is the kept columns plus one
//! batch of blocks.
//!
//! The rules are those of the header detection ([`super::Dialect`]): one row per line, `\r\n`
//! or `\n`, lines that start with `#` and blank lines skipped, every row with the width of the
//! first data row. A line holding a double quote is split by the `csv` crate (quoted fields);
//! a quoted field cannot span lines. It does not detect the dialect or read the header.

use super::{sanitize, Dialect, Header, InputError, InputResult, Location, MAX_LINE_BYTES};
use crate::trace::buffer::zeroed_column;
use rayon::prelude::*;
use std::io::{BufRead, Read};

/// Bytes per block (whole lines are added to reach a line end): small enough that the
/// blocks of a batch share out evenly between the threads.
const BLOCK_BYTES: u64 = 256 << 10;
/// Blocks read per batch: parsed in parallel while the next batch is read.
const BATCH_BLOCKS: usize = 16;
/// Blocks in the first batch, read before any parsing starts: few, so that parsing starts
/// soon.
const FIRST_BATCH_BLOCKS: usize = 2;

/// Line numbers of the data rows, stored as breakpoints: `(sample index, line)` where the
/// one-line-per-sample progression restarts (after blank or comment lines, at each block).
pub(super) struct Lines(Vec<(usize, usize)>);

impl Lines {
    pub(super) fn line_of(&self, k: usize) -> usize {
        let i = self.0.partition_point(|&(s, _)| s <= k).saturating_sub(1);
        self.0.get(i).map_or(0, |&(s, l)| l + (k - s))
    }
}

/// The data rows of one file and how to read them.
pub(super) struct Body<'a> {
    pub(super) file: &'a str,
    /// Line number (1-based) of the first data row, where the input starts.
    pub(super) first_line: usize,
    pub(super) d: Dialect,
    pub(super) width: usize,
    /// Columns kept, ascending.
    pub(super) kept: &'a [usize],
    pub(super) header: &'a Header,
    /// Size of the input in bytes (or an estimate): sizes the block buffers.
    pub(super) len_hint: u64,
}

/// Blocks read together, the lines in each, whether a too-long line follows them, and
/// whether the input ends with them.
#[derive(Default)]
struct Batch {
    blocks: Vec<Vec<u8>>,
    lines: Vec<usize>,
    long_line: bool,
    end: bool,
}

/// One block parsed (into its rows of the output columns): where its rows are, or the first
/// error in it.
struct Block {
    /// Data rows in the block (its first `rows` rows of the output are written).
    rows: usize,
    /// Lines in the block.
    lines: usize,
    /// `(local sample, local line)` breakpoints.
    breaks: Vec<(usize, usize)>,
    /// First error: local line (0-based), message, fix.
    err: Option<(usize, String, &'static str)>,
}

impl Body<'_> {
    /// Parses every data row of `input`, keeping the `kept` columns.
    ///
    /// The columns start zeroed at `rows_hint` rows (fresh pages, first written by the
    /// threads that parse them), grow when a batch holds more lines than are left, and are
    /// cut to the rows read at the end. Each block writes its rows from the first row its
    /// lines could take; a block with comment or blank lines leaves a gap, closed after it.
    pub(super) fn read(
        &self,
        mut input: impl BufRead + Send,
        rows_hint: usize,
    ) -> InputResult<(Vec<Vec<f64>>, Lines)> {
        let mut cols: Vec<Vec<f64>> = self.kept.iter().map(|_| zeroed_column(rows_hint)).collect();
        let mut lines = Lines(Vec::new());
        let (mut line, mut samples) = (self.first_line, 0);
        // Buffers are reused from batch to batch (fresh memory costs a page fault per page).
        let mut spare: Vec<Vec<u8>> = Vec::new();
        let mut batch = self.read_batch(&mut input, &mut spare, FIRST_BATCH_BLOCKS)?;
        while !batch.blocks.is_empty() || batch.long_line {
            let need = samples + batch.lines.iter().sum::<usize>();
            if need > cols.first().map_or(0, Vec::len) {
                let grown = need.max(need / 2 * 3);
                cols.iter_mut().for_each(|c| c.resize(grown, 0.0));
            }
            let regions = regions(&mut cols, samples, &batch.lines);
            let (parsed, next) = if batch.end {
                (self.parse_all(&batch.blocks, regions), Ok(Batch::default()))
            } else {
                rayon::join(
                    || self.parse_all(&batch.blocks, regions),
                    || self.read_batch(&mut input, &mut spare, BATCH_BLOCKS),
                )
            };
            let mut start = samples;
            for (block, n_lines) in parsed.into_iter().zip(&batch.lines) {
                if let Some((at, message, fix)) = block.err {
                    return Err(InputError::new(
                        self.file,
                        Some(Location::Line(line + at)),
                        message,
                        fix,
                    ));
                }
                lines
                    .0
                    .extend(block.breaks.iter().map(|&(s, l)| (samples + s, line + l)));
                if start != samples {
                    cols.iter_mut()
                        .for_each(|c| c.copy_within(start..start + block.rows, samples));
                }
                // The parse meets the same line ends as the count did.
                debug_assert_eq!(block.lines, *n_lines);
                start += n_lines;
                line += block.lines;
                samples += block.rows;
            }
            spare.extend(batch.blocks.into_iter().map(|mut b| {
                b.clear();
                b
            }));
            if batch.long_line {
                return Err(super::long_line(self.file, line));
            }
            batch = next?;
        }
        if lines.0.is_empty() {
            lines.0.push((0, self.first_line));
        }
        cols.iter_mut().for_each(|c| {
            c.truncate(samples);
            c.shrink_to_fit();
        });
        Ok((cols, lines))
    }

    /// Parses `blocks`, each into its rows of the output columns (`regions`).
    fn parse_all(&self, blocks: &[Vec<u8>], regions: Vec<Vec<&mut [f64]>>) -> Vec<Block> {
        if blocks.len() == 1 {
            regions
                .into_iter()
                .map(|mut dst| self.parse_block(&blocks[0], &mut dst))
                .collect()
        } else {
            blocks
                .par_iter()
                .zip(regions)
                .map(|(b, mut dst)| self.parse_block(b, &mut dst))
                .collect()
        }
    }

    /// Up to `count` blocks of whole lines; none at the end of the input. A line longer than
    /// [`MAX_LINE_BYTES`] ends the batch (the blocks before it are returned).
    fn read_batch(
        &self,
        input: &mut impl BufRead,
        spare: &mut Vec<Vec<u8>>,
        count: usize,
    ) -> InputResult<Batch> {
        let mut batch = Batch::default();
        let read_err = |e: std::io::Error| {
            InputError::new(
                self.file,
                None,
                format!("read error: {}", sanitize(&e.to_string())),
                "check the file",
            )
        };
        while batch.blocks.len() < count {
            let mut block = spare
                .pop()
                .unwrap_or_else(|| Vec::with_capacity(self.block_capacity()));
            while (block.len() as u64) < BLOCK_BYTES {
                let buf = input.fill_buf().map_err(read_err)?;
                if buf.is_empty() {
                    batch.end = true;
                    break;
                }
                let n = buf.len().min(BLOCK_BYTES as usize - block.len());
                block.extend_from_slice(&buf[..n]);
                input.consume(n);
            }
            if block.is_empty() {
                break;
            }
            if block.last() != Some(&b'\n') {
                let start = memchr::memrchr(b'\n', &block).map_or(0, |i| i + 1);
                (&mut *input)
                    .take(MAX_LINE_BYTES + 1)
                    .read_until(b'\n', &mut block)
                    .map_err(read_err)?;
                if (block.len() - start) as u64 > MAX_LINE_BYTES {
                    block.truncate(start);
                    batch.long_line = true;
                }
            }
            if !block.is_empty() {
                let breaks = memchr::memchr_iter(b'\n', &block).count();
                batch
                    .lines
                    .push(breaks + usize::from(block.last() != Some(&b'\n')));
                batch.blocks.push(block);
            }
            if batch.long_line {
                break;
            }
        }
        Ok(batch)
    }

    /// Bytes to reserve for a block: a whole block for a large input, the input for a small
    /// one (a block grows past it only to complete its last line).
    fn block_capacity(&self) -> usize {
        usize::try_from(self.len_hint.min(BLOCK_BYTES)).unwrap_or(0) + 256
    }

    /// Parses the lines of one block into `dst` (per kept column, a row for each line).
    fn parse_block(&self, b: &[u8], dst: &mut [&mut [f64]]) -> Block {
        let mut block = Block {
            rows: 0,
            lines: 0,
            breaks: Vec::new(),
            err: None,
        };
        // Column → position in `kept`.
        let mut slot: Vec<Option<usize>> = vec![None; self.width];
        for (i, &c) in self.kept.iter().enumerate() {
            slot[c] = Some(i);
        }
        let mut pos = 0;
        let mut restart = true;
        while pos < b.len() {
            if let Some(next) = self.fast_row(b, pos, &slot, dst, block.rows) {
                if restart {
                    block.breaks.push((block.rows, block.lines));
                    restart = false;
                }
                block.rows += 1;
                block.lines += 1;
                pos = next;
                continue;
            }
            // Anything else (a comment, a blank line, quotes, spaces, a field that is not a
            // plain number, an error) is split line by line (over the fast path's partial row).
            let end = memchr::memchr(b'\n', &b[pos..]).map_or(b.len(), |i| pos + i);
            let raw = &b[pos..end];
            let l = raw.strip_suffix(b"\r").unwrap_or(raw);
            pos = end + 1;
            let at = block.lines;
            block.lines += 1;
            if l.first() == Some(&b'#') || l.iter().all(u8::is_ascii_whitespace) {
                restart = true;
                continue;
            }
            if restart {
                block.breaks.push((block.rows, at));
                restart = false;
            }
            let row = if memchr::memchr(b'"', l).is_some() {
                self.quoted_row(l, &slot, dst, block.rows)
            } else {
                self.row(l, &slot, dst, block.rows)
            };
            if let Err((message, fix)) = row {
                block.err = Some((at, message, fix));
                return block;
            }
            block.rows += 1;
        }
        block
    }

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

/// Splits rows `start..` of every column into consecutive runs of `lens` rows: for each block,
/// its run in each column.
fn regions<'c>(cols: &'c mut [Vec<f64>], start: usize, lens: &[usize]) -> Vec<Vec<&'c mut [f64]>> {
    let mut out: Vec<Vec<&mut [f64]>> = lens
        .iter()
        .map(|_| Vec::with_capacity(cols.len()))
        .collect();
    for col in cols.iter_mut() {
        let mut rest = &mut col[start..];
        for (runs, &n) in out.iter_mut().zip(lens) {
            let (run, tail) = std::mem::take(&mut rest).split_at_mut(n);
            runs.push(run);
            rest = tail;
        }
    }
    out
}
