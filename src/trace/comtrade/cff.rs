//! The 2013 single-file `.cff` splitter: finds the `--- file type: CFG ---` section and the
//! `--- file type: DAT ASCII ---` or `--- file type: DAT BINARY|BINARY32|FLOAT32: <bytes> ---`
//! section, whose binary content is exactly `<bytes>` bytes after its header line (so header-like
//! bytes inside binary data are never taken for a header).
//!
//! It does not parse the sections (the CFG goes to `cfg`, the DAT to `dat`) and skips `INF`,
//! `HDR` and repeated sections. A missing CFG or DAT section, an unknown DAT type, a binary
//! header without a byte count, or a file shorter than that count is an error.

use super::cfg::{clean, line_error};
use super::DatFormat;
use crate::trace::{sanitize, InputError, InputResult, Location};

/// Where the parts of a `.cff` are.
pub(super) struct CffParts<'a> {
    pub(super) cfg_start: usize,
    pub(super) cfg_end: usize,
    pub(super) dat: &'a [u8],
    /// DAT section type and the line of its header.
    pub(super) dat_kind: (DatFormat, usize),
}

/// A `--- file type: … ---` header: section name, DAT type and byte count.
struct Header {
    section: String,
    kind: Option<String>,
    bytes: Option<String>,
}

/// A `.cff` section being read, from its first byte.
enum Open {
    Cfg(usize),
    Dat(usize),
}

fn header(line: &[u8]) -> Option<Header> {
    let text = std::str::from_utf8(line).ok()?;
    let inner = clean(clean(text).strip_prefix("---")?.strip_suffix("---")?);
    let rest = inner
        .get(..10)
        .filter(|p| p.eq_ignore_ascii_case("file type:"))
        .and(inner.get(10..))?;
    let (words, bytes) = match rest.split_once(':') {
        Some((w, n)) => (w, Some(clean(n).to_string())),
        None => (rest, None),
    };
    let mut words = words.split_whitespace();
    Some(Header {
        section: words.next()?.to_ascii_uppercase(),
        kind: words.next().map(str::to_string),
        bytes,
    })
}

pub(super) fn split_cff<'a>(file: &str, bytes: &'a [u8]) -> InputResult<CffParts<'a>> {
    let mut cfg: Option<(usize, usize)> = None;
    let mut dat: Option<(&'a [u8], DatFormat, usize)> = None;
    let mut open: Option<Open> = None;
    let (mut pos, mut line_no) = (0, 0);
    while let Some(rest) = bytes.get(pos..).filter(|r| !r.is_empty()) {
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i + 1);
        line_no += 1;
        let Some(h) = bytes.get(pos..end).and_then(header) else {
            pos = end;
            continue;
        };
        close_section(open.take(), pos, bytes, &mut cfg, &mut dat);
        pos = end;
        match h.section.as_str() {
            "CFG" if cfg.is_none() => open = Some(Open::Cfg(end)),
            "DAT" if dat.is_none() => {
                let kind = dat_section(file, line_no, &h)?;
                if kind == DatFormat::Ascii {
                    dat = Some((&[], kind, line_no));
                    open = Some(Open::Dat(end));
                } else {
                    let body = binary_section(file, line_no, &h, bytes, end)?;
                    dat = Some((body, kind, line_no));
                    pos = end + body.len();
                }
            }
            _ => {}
        }
    }
    close_section(open, bytes.len(), bytes, &mut cfg, &mut dat);
    match (cfg, dat) {
        (Some((cfg_start, cfg_end)), Some((dat, kind, line))) => Ok(CffParts {
            cfg_start,
            cfg_end,
            dat,
            dat_kind: (kind, line),
        }),
        (None, _) => Err(missing_section(file, "--- file type: CFG ---")),
        (_, None) => Err(missing_section(
            file,
            "--- file type: DAT ASCII ---' or '--- file type: DAT BINARY: <bytes> ---",
        )),
    }
}

/// Ends the open section at `end`: records the CFG range or the ASCII DAT bytes.
fn close_section<'a>(
    open: Option<Open>,
    end: usize,
    bytes: &'a [u8],
    cfg: &mut Option<(usize, usize)>,
    dat: &mut Option<(&'a [u8], DatFormat, usize)>,
) {
    match (open, dat.as_mut()) {
        (Some(Open::Cfg(start)), _) => *cfg = Some((start, end)),
        (Some(Open::Dat(start)), Some(d)) => d.0 = bytes.get(start..end).unwrap_or_default(),
        _ => {}
    }
}

fn dat_section(file: &str, line: usize, h: &Header) -> InputResult<DatFormat> {
    h.kind
        .as_deref()
        .and_then(DatFormat::from_name)
        .ok_or_else(|| {
            line_error(
                file,
                line,
                format!(
                    "DAT section type '{}' is not ASCII, BINARY, BINARY32 or FLOAT32",
                    sanitize(h.kind.as_deref().unwrap_or(""))
                ),
                "the header must read e.g. '--- file type: DAT BINARY: 1234 ---'",
            )
        })
}

fn binary_section<'a>(
    file: &str,
    line: usize,
    h: &Header,
    bytes: &'a [u8],
    start: usize,
) -> InputResult<&'a [u8]> {
    let Some(count) = h.bytes.as_deref().map(str::trim).filter(|c| !c.is_empty()) else {
        return Err(line_error(
            file,
            line,
            "binary DAT section header has no byte count".to_string(),
            "the header must read e.g. '--- file type: DAT BINARY: 1234 ---'",
        ));
    };
    let Ok(n) = count.parse::<usize>() else {
        let shown = crate::error::sanitize(&count.chars().take(40).collect::<String>());
        let why = if count.starts_with('-') {
            "is negative"
        } else if count.bytes().all(|b| b.is_ascii_digit()) {
            "is larger than any file this machine can address"
        } else {
            "is not a whole number"
        };
        return Err(line_error(
            file,
            line,
            format!("the binary DAT section's byte count '{shown}' {why}"),
            "the count is the DAT section's size in bytes, e.g. '--- file type: DAT BINARY: 1234 ---'; re-export the .cff",
        ));
    };
    start
        .checked_add(n)
        .and_then(|end| bytes.get(start..end))
        .ok_or_else(|| {
            InputError::new(
                file,
                Some(Location::Byte(bytes.len() as u64)),
                format!(
                    "the DAT section header (line {line}) announces {n} bytes from byte {start}, \
                     but the file ends after {} bytes",
                    bytes.len().saturating_sub(start)
                ),
                "the .cff is truncated; re-export it",
            )
        })
}

fn missing_section(file: &str, what: &str) -> InputError {
    InputError::new(
        file,
        None,
        format!("no '{what}' section"),
        "a .cff needs a CFG and a DAT section; check that this is a COMTRADE 2013 .cff",
    )
}
