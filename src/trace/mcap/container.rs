//! The MCAP container: the magic at byte 0, then every record streamed through the `mcap`
//! crate's sans-IO linear reader (chunks decompressed record by record) with chunk,
//! data-section and summary CRCs checked, the end magic required, records capped in length,
//! the lengths nested in each record checked before it is parsed (`lengths`), and the total
//! decompressed size capped relative to the file's; schemas and channels are collected as
//! they come, and a message after the data end record is refused. A truncated or damaged file, bytes after
//! the end magic, or a decompression bomb is an error naming a byte offset.
//!
//! It does not decode message payloads (that is `json` and `proto`) and ignores attachments and
//! metadata records.

use super::lengths;
use crate::trace::{sanitize, InputError, InputResult, Location};
use mcap::read::ChannelAccumulator;
use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{McapError, Message, MAGIC};
use std::borrow::Cow;
use std::io::Read;

/// Largest record, or record inside a chunk, that is read (bytes): a damaged length cannot
/// make the reader allocate more.
const RECORD_LIMIT: usize = 256 << 20;
const HINT_DAMAGED: &str = "the file is damaged: copy or export it again";

/// Rejects a file that does not start with the MCAP magic (byte 0), or is cut inside it.
pub(super) fn check_magic(file: &str, bytes: &[u8]) -> InputResult<()> {
    if bytes.starts_with(MAGIC) {
        Ok(())
    } else if MAGIC.starts_with(bytes) {
        Err(truncated(file, bytes.len() as u64))
    } else {
        Err(InputError::new(
            file,
            Some(Location::Byte(0)),
            "no MCAP magic (\\x89MCAP0\\r\\n) at the start of the file",
            "the file is not MCAP or is damaged; re-export it",
        ))
    }
}

fn truncated(file: &str, len: u64) -> InputError {
    InputError::new(
        file,
        Some(Location::Byte(len)),
        "the file ends before the MCAP end magic: it is truncated (cut inside a record or \
         before the footer)",
        "copy or export the file again; the recording was cut short",
    )
}

/// Decompressed bytes a file may expand to: [`MAX_EXPANSION`] times its own size, and at
/// least [`MIN_DECOMPRESSED_BYTES`]. Real recordings of numeric signals compress a few to a
/// few tens of times; a file beyond the cap is a decompression bomb or damaged, and is
/// refused before its content is held in memory.
pub const MAX_EXPANSION: u64 = 100;
/// The smallest decompression allowance (bytes, 32 MiB), for small files.
pub const MIN_DECOMPRESSED_BYTES: u64 = 32 << 20;

/// Bytes of a message record besides its data (opcode, length, channel id, sequence, times).
const MESSAGE_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

/// Streams every message of the MCAP file `input` (`len` bytes) to `on_message`, in file
/// order, without keeping any: memory is one record at a time. Records are capped at the
/// file's decompression allowance (and [`RECORD_LIMIT`]), and the message bytes in total.
pub(super) fn for_each_message(
    file: &str,
    mut input: impl Read,
    len: u64,
    mut on_message: impl FnMut(Message<'static>) -> InputResult<()>,
) -> InputResult<()> {
    let mut head = Vec::with_capacity(MAGIC.len());
    (&mut input)
        .take(MAGIC.len() as u64)
        .read_to_end(&mut head)
        .map_err(|e| read_error(file, 0, &e))?;
    check_magic(file, &head)?;
    let allowance = len
        .saturating_mul(MAX_EXPANSION)
        .max(MIN_DECOMPRESSED_BYTES);
    let options = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_check_finishes_after_end_magic(true)
        .with_record_length_limit(
            RECORD_LIMIT.min(usize::try_from(allowance).unwrap_or(RECORD_LIMIT)),
        );
    let mut reader = LinearReader::new_with_options(options.with_emit_chunks(false));
    let mut channels = ChannelAccumulator::default();
    let mut past_data_end = false;
    let mut fed = &head[..];
    let mut read = 0u64;
    let mut expanded = 0u64;
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| container_error(file, len, read, &e))? {
            LinearReadEvent::ReadRequest(want) => {
                let buf = reader.insert(want);
                let n = if fed.is_empty() {
                    input.read(buf).map_err(|e| read_error(file, read, &e))?
                } else {
                    let n = want.min(fed.len());
                    buf[..n].copy_from_slice(&fed[..n]);
                    fed = &fed[n..];
                    n
                };
                reader.notify_read(n);
                read += n as u64;
            }
            LinearReadEvent::Record { opcode, data } => {
                if !lengths::fit(opcode, data) {
                    return Err(InputError::new(
                        file,
                        Some(Location::Byte(read)),
                        format!(
                            "damaged MCAP data at or before this byte: a length inside the \
                             record (opcode 0x{opcode:02x}) runs past its end"
                        ),
                        HINT_DAMAGED,
                    ));
                }
                let bad = |e: McapError| container_error(file, len, read, &e);
                if opcode == op::DATA_END {
                    past_data_end = true;
                    continue;
                }
                let record = mcap::parse_record(opcode, data).map_err(bad)?;
                match record {
                    // The summary repeats schemas and channels: not checked again.
                    _ if past_data_end && opcode != op::MESSAGE => {}
                    Record::Message { .. } if past_data_end => {
                        return Err(InputError::new(
                            file,
                            Some(Location::Byte(read)),
                            "a message after the data end record",
                            HINT_DAMAGED,
                        ))
                    }
                    Record::Schema { header, data } => {
                        channels
                            .add_schema(header, Cow::Owned(data.into_owned()))
                            .map_err(bad)?;
                    }
                    Record::Channel(channel) => channels.add_channel(channel).map_err(bad)?,
                    Record::Message { header, data } => {
                        let channel = channels.get(header.channel_id).ok_or_else(|| {
                            bad(McapError::UnknownChannel(
                                header.sequence,
                                header.channel_id,
                            ))
                        })?;
                        expanded += data.len() as u64 + MESSAGE_OVERHEAD;
                        if expanded > allowance {
                            return Err(bomb(file, len, read, allowance));
                        }
                        on_message(Message {
                            channel,
                            sequence: header.sequence,
                            log_time: header.log_time,
                            publish_time: header.publish_time,
                            data: Cow::Owned(data.into_owned()),
                        })?;
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(())
}

fn read_error(file: &str, at: u64, e: &std::io::Error) -> InputError {
    InputError::new(
        file,
        Some(Location::Byte(at)),
        format!("read error: {}", sanitize(&e.to_string())),
        "check the file",
    )
}

fn bomb(file: &str, len: u64, read: u64, allowance: u64) -> InputError {
    InputError::new(
        file,
        Some(Location::Byte(read)),
        format!(
            "the messages decompress to more than {} MiB from a {len}-byte file (more than \
             {MAX_EXPANSION} times its size, or {} MiB): a decompression bomb or a damaged \
             chunk, refused before it fills memory",
            allowance >> 20,
            MIN_DECOMPRESSED_BYTES >> 20
        ),
        "if the recording is genuine, export the signals to CSV or re-record with less \
         redundant messages",
    )
}

/// An error of the container, with the byte offset the reader had reached (`read`).
fn container_error(file: &str, len: u64, read: u64, e: &McapError) -> InputError {
    let at = |offset: u64| Some(Location::Byte(offset));
    match e {
        McapError::UnexpectedEof => truncated(file, len),
        McapError::BadMagic => InputError::new(
            file,
            at(read.saturating_sub(MAGIC.len() as u64)),
            "no MCAP end magic after the footer",
            HINT_DAMAGED,
        ),
        McapError::BytesAfterEndMagic => {
            let end = read.saturating_sub(1);
            InputError::new(
                file,
                at(end),
                format!("{} byte(s) after the MCAP end magic", len - end),
                "the file has data appended after its end; copy or export it again",
            )
        }
        e => InputError::new(
            file,
            at(read),
            format!(
                "damaged MCAP data at or before this byte: {}",
                sanitize(&e.to_string())
            ),
            HINT_DAMAGED,
        ),
    }
}
