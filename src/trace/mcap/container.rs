//! The MCAP container: the magic at byte 0, then every message read through the `mcap` crate's
//! sans-IO reader with chunk, data-section and summary CRCs checked, the end magic required and
//! records capped in length, grouped by channel (topic) in order of first appearance. A
//! truncated or damaged file, or bytes after the end magic, is an error naming a byte offset.
//!
//! It does not decode message payloads (that is `json` and `proto`) and ignores attachments and
//! metadata records.

use crate::trace::{sanitize, InputError, InputResult, Location};
use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
use mcap::{McapError, Message, MAGIC};
use std::collections::HashMap;
use std::sync::Arc;

/// Largest record, or record inside a chunk, that is read (bytes): a damaged length cannot
/// make the reader allocate more.
const RECORD_LIMIT: usize = 256 << 20;
const HINT_DAMAGED: &str = "the file is damaged: copy or export it again";

/// Rejects a file that does not start with the MCAP magic (byte 0), or is cut inside it.
pub(super) fn check_magic(file: &str, bytes: &[u8]) -> InputResult<()> {
    if bytes.starts_with(MAGIC) {
        Ok(())
    } else if MAGIC.starts_with(bytes) {
        Err(truncated(file, bytes.len()))
    } else {
        Err(InputError::new(
            file,
            Some(Location::Byte(0)),
            "no MCAP magic (\\x89MCAP0\\r\\n) at the start of the file",
            "the file is not MCAP or is damaged; re-export it",
        ))
    }
}

fn truncated(file: &str, len: usize) -> InputError {
    InputError::new(
        file,
        Some(Location::Byte(len as u64)),
        "the file ends before the MCAP end magic: it is truncated (cut inside a record or \
         before the footer)",
        "copy or export the file again; the recording was cut short",
    )
}

/// The messages of one MCAP channel, in file order.
pub(super) struct Topic {
    pub(super) channel: Arc<mcap::Channel<'static>>,
    pub(super) messages: Vec<Message<'static>>,
}

/// Reads every message, grouped by channel in order of first appearance.
pub(super) fn read_topics(file: &str, bytes: &[u8]) -> InputResult<Vec<Topic>> {
    let options = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_check_finishes_after_end_magic(true)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = MessageReader::new_with_options(options);
    let mut topics: Vec<Topic> = Vec::new();
    let mut by_id: HashMap<u16, usize> = HashMap::new();
    let mut rest = bytes;
    while let Some(event) = reader.next_event() {
        let read = bytes.len() - rest.len();
        match event.map_err(|e| container_error(file, bytes.len(), read, &e))? {
            MessageReadEvent::ReadRequest(want) => {
                let n = want.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            MessageReadEvent::Message(message) => {
                let k = *by_id.entry(message.channel.id).or_insert_with(|| {
                    topics.push(Topic {
                        channel: message.channel.clone(),
                        messages: Vec::new(),
                    });
                    topics.len() - 1
                });
                topics[k].messages.push(message);
            }
        }
    }
    Ok(topics)
}

/// An error of the container, with the byte offset the reader had reached (`read`).
fn container_error(file: &str, len: usize, read: usize, e: &McapError) -> InputError {
    let at = |offset: usize| Some(Location::Byte(offset as u64));
    match e {
        McapError::UnexpectedEof => truncated(file, len),
        McapError::BadMagic => InputError::new(
            file,
            at(read.saturating_sub(MAGIC.len())),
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
