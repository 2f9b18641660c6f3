//! Text traces with one sample per line (delimited CSV bodies, PSCAD `.out` files), read fast:
//! the input is read in blocks of whole lines (counted as they are read), blocks are parsed in
//! parallel (rayon) while the next ones are read (and hashed, upstream), each straight into its
//! own rows of the output columns (no merge). Memory is the output columns plus two batches of
//! blocks; a line longer than [`MAX_LINE_BYTES`] is refused, not buffered.
//!
//! What a line holds is the format's business ([`RowParser`]): this module only cuts the input
//! into blocks, gives each block the rows its lines could take, closes the gaps that comment
//! and blank lines leave, and turns a block's first error into one naming the file and line.

use super::delimited::MAX_LINE_BYTES;
use crate::error::{sanitize, InputError, InputResult, Location};
use crate::trace::buffer::zeroed_column;
use rayon::prelude::*;
use std::io::{BufRead, Read};

/// Bytes per block (whole lines are added to reach a line end): small enough to stay in the
/// core's cache between being read and being parsed, and for the blocks of a batch to share
/// out evenly between the threads.
const BLOCK_BYTES: u64 = 256 << 10;
/// Blocks read per batch: parsed in parallel while the next batch is read.
const BATCH_BLOCKS: usize = 16;
/// Blocks in the first batch, read before any parsing starts: few, so that parsing starts
/// soon.
const FIRST_BATCH_BLOCKS: usize = 2;

/// How the lines of one format become rows.
pub(crate) trait RowParser: Sync {
    /// Parses the lines of block `b` into `dst` (per output column, one slot per line of the
    /// block, rows written from slot 0 on). `first` is set for the first block of the input.
    fn parse_block(&self, b: &[u8], dst: &mut [&mut [f64]], first: bool) -> Block;
    /// The error for a line longer than [`MAX_LINE_BYTES`] at (1-based) `line`.
    fn long_line(&self, line: usize) -> InputError;
}

/// The error for a line of `file` longer than [`MAX_LINE_BYTES`] at (1-based) `line`, in a
/// format (`what`, "a PSCAD .out") that has one sample per line.
pub(crate) fn long_line(file: &str, line: usize, what: &str, fix: &'static str) -> InputError {
    InputError::new(
        file,
        Some(Location::Line(line)),
        format!(
            "line longer than {} MiB: {what} has one sample per line",
            MAX_LINE_BYTES >> 20
        ),
        fix,
    )
}

/// The input of [`read`]: the file it names, where it starts, how large it is.
pub(crate) struct Input<'a> {
    pub(crate) file: &'a str,
    /// Line number (1-based) of the first line of the input.
    pub(crate) first_line: usize,
    /// Size of the input in bytes (or an estimate): sizes the block buffers.
    pub(crate) len_hint: u64,
    /// Output columns.
    pub(crate) columns: usize,
}

/// Line numbers of the rows, stored as breakpoints: `(sample index, line)` where the
/// one-line-per-sample progression restarts (after blank or comment lines, at each block);
/// and the line left out at the end, if the input ended inside it.
pub(crate) struct Lines(Vec<(usize, usize)>, Option<usize>);

impl Lines {
    /// The (1-based) line of row `k`.
    pub(crate) fn line_of(&self, k: usize) -> usize {
        let i = self.0.partition_point(|&(s, _)| s <= k).saturating_sub(1);
        self.0.get(i).map_or(0, |&(s, l)| l + (k - s))
    }

    /// The warning for a last line without a line end, which was left out: a file cut while
    /// it was written ends so, and a number cut short still parses (`5.0915` of
    /// `5.0915e-1`).
    pub(crate) fn cut_warning(&self) -> Option<String> {
        self.1.map(|line| {
            format!(
                "line {line}, the last, has no line end and was left out: a file cut while \
                 written ends so, and a number cut short would still read (if the file is \
                 complete, end it with a line break)"
            )
        })
    }
}

/// One block parsed (into its rows of the output columns): where its rows are, or the first
/// error in it. A [`RowParser`] reports each line with [`Block::row`], [`Block::skip`] or
/// [`Block::fail`].
pub(crate) struct Block {
    /// Rows written (slots `0..rows` of the block's run in each column).
    pub(crate) rows: usize,
    /// Lines seen.
    lines: usize,
    /// `(local row, local line)` breakpoints.
    breaks: Vec<(usize, usize)>,
    /// Whether the next row starts a new breakpoint.
    restart: bool,
    /// First error: local line (0-based), message, fix.
    err: Option<(usize, String, &'static str)>,
}

impl Block {
    pub(crate) fn new() -> Self {
        Block {
            rows: 0,
            lines: 0,
            breaks: Vec::new(),
            restart: true,
            err: None,
        }
    }

    /// The next line held a row, written at slot [`Block::rows`].
    pub(crate) fn row(&mut self) {
        if self.restart {
            self.breaks.push((self.rows, self.lines));
            self.restart = false;
        }
        self.rows += 1;
        self.lines += 1;
    }

    /// The next line held no row (blank, comment).
    pub(crate) fn skip(&mut self) {
        self.lines += 1;
        self.restart = true;
    }

    /// The next line is bad: the block ends with this error.
    pub(crate) fn fail(mut self, message: String, fix: &'static str) -> Self {
        self.err = Some((self.lines, message, fix));
        self
    }
}

/// Blocks read together, the lines in each, whether a too-long line follows them, and
/// whether the input ends with them.
#[derive(Default)]
struct Batch {
    blocks: Vec<Vec<u8>>,
    lines: Vec<usize>,
    long_line: bool,
    end: bool,
    /// The input ended inside a line (not blank), which was left out.
    cut: bool,
}

/// Reads every row of `input` with `parser`: the output columns and the line of each row.
///
/// The columns start zeroed at `rows_hint` rows (fresh pages, first written by the threads
/// that parse them), grow when a batch holds more lines than are left, and are cut to the
/// rows read at the end. Each block writes its rows from the first row its lines could
/// take; a block with comment or blank lines leaves a gap, closed after it.
pub(crate) fn read(
    src: &Input,
    mut input: impl BufRead + Send,
    rows_hint: usize,
    parser: &impl RowParser,
) -> InputResult<(Vec<Vec<f64>>, Lines)> {
    let mut cols: Vec<Vec<f64>> = (0..src.columns).map(|_| zeroed_column(rows_hint)).collect();
    let mut lines = Lines(Vec::new(), None);
    let (mut line, mut samples) = (src.first_line, 0);
    // Buffers are reused from batch to batch (fresh memory costs a page fault per page).
    let mut spare: Vec<Vec<u8>> = Vec::new();
    let mut batch = read_batch(src, &mut input, &mut spare, FIRST_BATCH_BLOCKS)?;
    let mut first = true;
    while !batch.blocks.is_empty() || batch.long_line {
        let need = samples + batch.lines.iter().sum::<usize>();
        if need > cols.first().map_or(0, Vec::len) {
            let grown = need.max(need / 2 * 3);
            cols.iter_mut().for_each(|c| c.resize(grown, 0.0));
        }
        let regions = regions(&mut cols, samples, &batch.lines);
        let parse = || parse_all(parser, &batch.blocks, regions, first);
        let (parsed, next) = if batch.end {
            (parse(), Ok(Batch::default()))
        } else {
            rayon::join(parse, || {
                read_batch(src, &mut input, &mut spare, BATCH_BLOCKS)
            })
        };
        first = false;
        let mut start = samples;
        for (block, n_lines) in parsed.into_iter().zip(&batch.lines) {
            if let Some((at, message, fix)) = block.err {
                return Err(InputError::new(
                    src.file,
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
            return Err(parser.long_line(line));
        }
        if batch.cut {
            lines.1 = Some(line);
        }
        batch = next?;
    }
    if lines.0.is_empty() {
        lines.0.push((0, src.first_line));
    }
    cols.iter_mut().for_each(|c| {
        c.truncate(samples);
        c.shrink_to_fit();
    });
    Ok((cols, lines))
}

/// Parses `blocks`, each into its rows of the output columns (`regions`).
fn parse_all(
    parser: &impl RowParser,
    blocks: &[Vec<u8>],
    regions: Vec<Vec<&mut [f64]>>,
    first: bool,
) -> Vec<Block> {
    blocks
        .par_iter()
        .zip(regions)
        .enumerate()
        .map(|(k, (b, mut dst))| parser.parse_block(b, &mut dst, first && k == 0))
        .collect()
}

/// Up to `count` blocks of whole lines; none at the end of the input. A line longer than
/// [`MAX_LINE_BYTES`] ends the batch (the blocks before it are returned).
fn read_batch(
    src: &Input,
    input: &mut impl BufRead,
    spare: &mut Vec<Vec<u8>>,
    count: usize,
) -> InputResult<Batch> {
    let mut batch = Batch::default();
    let read_err = |e: std::io::Error| {
        InputError::new(
            src.file,
            None,
            format!("read error: {}", sanitize(&e.to_string())),
            "check the file",
        )
    };
    // A whole block for a large input, the input for a small one (a block grows past it
    // only to complete its last line).
    let capacity = usize::try_from(src.len_hint.min(BLOCK_BYTES)).unwrap_or(0) + 256;
    while batch.blocks.len() < count {
        let mut block = spare.pop().unwrap_or_else(|| Vec::with_capacity(capacity));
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
            } else if block.last() != Some(&b'\n') {
                // The input ends inside this line: a cut, unless it holds only spaces or DOS
                // end-of-file padding (Ctrl-Z), which hold nothing to read.
                let padding = |b: &u8| b.is_ascii_whitespace() || *b == 0x1a;
                batch.cut = !block[start..].iter().all(padding);
                block.truncate(start);
                batch.end = true;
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
