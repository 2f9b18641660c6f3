//! The data rows of a delimited trace, parsed fast: the body is read in blocks of whole lines,
//! blocks are parsed in parallel (rayon) while the next ones are read (and hashed, upstream),
//! fields are found with `memchr` and numbers parsed correctly rounded by `fast-float2`. Only
//! the kept columns are stored, so memory is the kept columns plus one batch of blocks.
//!
//! The rules are those of the header detection ([`super::Dialect`]): one row per line, `\r\n`
//! or `\n`, lines that start with `#` and blank lines skipped, every row with the width of the
//! first data row. A line holding a double quote is split by the `csv` crate (quoted fields);
//! a quoted field cannot span lines. It does not detect the dialect or read the header.

use super::{sanitize, Dialect, Header, InputError, InputResult, Location, MAX_LINE_BYTES};
use crate::trace::buffer::column;
use rayon::prelude::*;
use std::io::{BufRead, Read};

/// Bytes per block (whole lines are added to reach a line end).
const BLOCK_BYTES: u64 = 1 << 20;
/// Blocks read per batch: parsed in parallel while the next batch is read.
const BATCH_BLOCKS: usize = 4;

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

/// Blocks read together, and whether a too-long line follows them.
#[derive(Default)]
struct Batch {
    blocks: Vec<Vec<u8>>,
    long_line: bool,
}

/// One block parsed: its kept columns and where its rows are, or the first error in it.
struct Block {
    cols: Vec<Vec<f64>>,
    /// Data rows in the block.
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
    pub(super) fn read(
        &self,
        mut input: impl BufRead + Send,
        rows_hint: usize,
    ) -> InputResult<(Vec<Vec<f64>>, Lines)> {
        let mut cols: Vec<Vec<f64>> = self.kept.iter().map(|_| column(rows_hint)).collect();
        let mut lines = Lines(Vec::new());
        let (mut line, mut samples) = (self.first_line, 0);
        // Buffers are reused from batch to batch (fresh memory costs a page fault per page).
        let mut spare_bytes: Vec<Vec<u8>> = Vec::new();
        let mut spare_cols: Vec<Vec<Vec<f64>>> = Vec::new();
        let mut batch = self.read_batch(&mut input, &mut spare_bytes)?;
        while !batch.blocks.is_empty() || batch.long_line {
            let sets: Vec<Vec<Vec<f64>>> = (0..batch.blocks.len())
                .map(|_| {
                    spare_cols
                        .pop()
                        .unwrap_or_else(|| vec![Vec::new(); self.kept.len()])
                })
                .collect();
            let (parsed, next) = if batch.blocks.len() < BATCH_BLOCKS {
                (self.parse_all(&batch.blocks, sets), Ok(Batch::default()))
            } else {
                rayon::join(
                    || self.parse_all(&batch.blocks, sets),
                    || self.read_batch(&mut input, &mut spare_bytes),
                )
            };
            for block in parsed {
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
                let mut set = block.cols;
                for (col, part) in cols.iter_mut().zip(set.iter_mut()) {
                    col.extend_from_slice(part);
                    part.clear();
                }
                spare_cols.push(set);
                line += block.lines;
                samples += block.rows;
            }
            spare_bytes.extend(batch.blocks.into_iter().map(|mut b| {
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
        cols.iter_mut().for_each(|c| c.shrink_to_fit());
        Ok((cols, lines))
    }

    /// Parses `blocks`, each into one set of (empty) column buffers from `sets`.
    fn parse_all(&self, blocks: &[Vec<u8>], sets: Vec<Vec<Vec<f64>>>) -> Vec<Block> {
        if blocks.len() == 1 {
            sets.into_iter()
                .map(|cols| self.parse_block(&blocks[0], cols))
                .collect()
        } else {
            blocks
                .par_iter()
                .zip(sets)
                .map(|(b, cols)| self.parse_block(b, cols))
                .collect()
        }
    }

    /// Up to [`BATCH_BLOCKS`] blocks of whole lines; none at the end of the input. A line
    /// longer than [`MAX_LINE_BYTES`] ends the batch (the blocks before it are returned).
    fn read_batch(&self, input: &mut impl BufRead, spare: &mut Vec<Vec<u8>>) -> InputResult<Batch> {
        let mut batch = Batch::default();
        let read_err = |e: std::io::Error| {
            InputError::new(
                self.file,
                None,
                format!("read error: {}", sanitize(&e.to_string())),
                "check the file",
            )
        };
        while batch.blocks.len() < BATCH_BLOCKS {
            let mut block = spare
                .pop()
                .unwrap_or_else(|| Vec::with_capacity(self.block_capacity()));
            while (block.len() as u64) < BLOCK_BYTES {
                let buf = input.fill_buf().map_err(read_err)?;
                if buf.is_empty() {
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
                let start = block.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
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

    /// Parses the lines of one block into `cols` (one empty buffer per kept column).
    fn parse_block(&self, b: &[u8], mut cols: Vec<Vec<f64>>) -> Block {
        let rows = b.len() / (16 * self.width).max(1);
        cols.iter_mut().for_each(|c| c.reserve(rows));
        let mut block = Block {
            cols,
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
                self.quoted_row(l, &slot, &mut block.cols)
            } else {
                self.row(l, &slot, &mut block.cols)
            };
            if let Err((message, fix)) = row {
                block.err = Some((at, message, fix));
                return block;
            }
            block.rows += 1;
        }
        block
    }

    /// One unquoted row: fields between separators, the kept ones parsed into `cols`.
    fn row(
        &self,
        l: &[u8],
        slot: &[Option<usize>],
        cols: &mut [Vec<f64>],
    ) -> Result<(), (String, &'static str)> {
        let (sep, fast) = (self.d.sep, !self.d.decimal_comma);
        let mut start = 0;
        let mut n = 0;
        loop {
            let slot = slot.get(n).copied().flatten();
            // Fused scan and parse: a number running up to the separator (or the line end)
            // needs no separate search; anything else takes the general path.
            let quick = match (slot, fast) {
                (Some(_), true) => crate::trace::number::prefix(&l[start..])
                    .map(|(v, len)| (v, start + len))
                    .filter(|&(_, end)| end == l.len() || l[end] == sep),
                _ => None,
            };
            let end = match (quick, slot) {
                (Some((v, end)), Some(i)) => {
                    cols[i].push(v);
                    end
                }
                (_, slot) => {
                    let end = memchr::memchr(sep, &l[start..]).map_or(l.len(), |i| start + i);
                    if let Some(i) = slot {
                        cols[i].push(self.number_in(&l[start..end], self.kept[i])?);
                    }
                    end
                }
            };
            n += 1;
            if end == l.len() {
                break;
            }
            start = end + 1;
        }
        self.check_width(n)
    }

    /// A row with double quotes, split by the `csv` crate.
    fn quoted_row(
        &self,
        l: &[u8],
        slot: &[Option<usize>],
        cols: &mut [Vec<f64>],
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
                cols[*i].push(self.number_in(field, c)?);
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
