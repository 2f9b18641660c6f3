//! Opening inputs: every file the user names (trace, companions, conditions, rule pack) is
//! opened here, read-only, once.
//!
//! A regular file is either loaded whole ([`load`]) or streamed ([`Stream`]); in both cases
//! its SHA-256 is computed from the very bytes that are parsed, so the traceability hash in a
//! report can never describe other bytes than the verdict does (a pipe reopened, a file
//! replaced between two reads). A caller that reports no hash (`inspect`) can open a stream
//! without one ([`Stream::open_with`]), which saves about a third of a CSV read's CPU. A pipe
//! or FIFO (`<(cat trace.csv)`, `mkfifo`) is read fully into memory up to [`PIPE_CAP_BYTES`]
//! and refused beyond, with the reason. Directories, devices (`/dev/zero`, `/dev/stdin` of a
//! terminal) and sockets are refused before a byte is read, so an endless source cannot
//! exhaust memory. Symbolic links are followed.
//!
//! It does not detect formats or parse (that is [`super::read`] and the readers), and it
//! never writes.

use crate::error::{sanitize, InputError, InputResult};
use sha2::{Digest, Sha256};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// Largest input read from a pipe or FIFO (bytes, 1 GiB): a pipe has no length to check in
/// advance, so it is read into memory and refused beyond this. Write larger inputs to a file.
pub const PIPE_CAP_BYTES: u64 = 1 << 30;

/// What a path names.
enum Kind {
    /// A regular file of this many bytes.
    File(u64),
    /// A pipe or FIFO.
    Pipe,
}

fn cannot_read(path: &Path, e: std::io::Error) -> InputError {
    InputError::new(
        &path.display().to_string(),
        None,
        format!("cannot read: {}", sanitize(&e.to_string())),
        "check the path and permissions",
    )
}

/// Classifies `path` (following links); directories, devices and sockets are errors.
fn kind(path: &Path) -> InputResult<Kind> {
    let meta = std::fs::metadata(path).map_err(|e| cannot_read(path, e))?;
    let ft = meta.file_type();
    if ft.is_file() {
        return Ok(Kind::File(meta.len()));
    }
    let file = path.display().to_string();
    if ft.is_dir() {
        return Err(InputError::new(
            &file,
            None,
            "is a directory, not a file",
            "name the file itself (a trace, conditions file or rule pack)",
        ));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return Ok(Kind::Pipe);
        }
        let what = if ft.is_char_device() || ft.is_block_device() {
            "is a device, not a file (a device can be endless)"
        } else if ft.is_socket() {
            "is a socket, not a file"
        } else {
            "is not a regular file"
        };
        Err(InputError::new(
            &file,
            None,
            what,
            "save the data to a regular file and name that",
        ))
    }
    #[cfg(not(unix))]
    Err(InputError::new(
        &file,
        None,
        "is not a regular file",
        "save the data to a regular file and name that",
    ))
}

/// The whole content of an input and the SHA-256 of exactly these bytes.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The bytes read.
    pub bytes: Vec<u8>,
    /// Their SHA-256, lowercase hex (`None` only from a stream opened without hashing).
    pub sha256: Option<String>,
}

impl From<Vec<u8>> for Loaded {
    /// Bytes already in memory (a test, an embedded file), hashed here.
    fn from(bytes: Vec<u8>) -> Self {
        let sha256 = Some(sha256_hex(&bytes));
        Self { bytes, sha256 }
    }
}

/// SHA-256 of `bytes`, lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

/// Reads the whole of `path` (a regular file, or a pipe up to [`PIPE_CAP_BYTES`]), hashed.
pub fn load(path: &Path) -> InputResult<Loaded> {
    load_with(path, true)
}

/// [`load`], hashed only when `sha256` is set.
pub fn load_with(path: &Path, sha256: bool) -> InputResult<Loaded> {
    Stream::open_with(path, sha256)?.into_loaded()
}

/// A reader that hashes every byte it passes on, when it has a hasher (the inside of a
/// [`Stream`]).
pub struct Hashing {
    inner: Box<dyn Read + Send>,
    hasher: Option<Sha256>,
}

impl Read for Hashing {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if let Some(h) = &mut self.hasher {
            h.update(&buf[..n]);
        }
        Ok(n)
    }
}

/// An input read front to back, hashed as it is read (unless opened without). Parse from
/// [`Stream::reader`], then call [`Stream::finish`] for the hash (it reads and hashes
/// whatever the parser left).
pub struct Stream {
    /// Buffered reader over the input; every byte it yields is hashed once.
    pub reader: BufReader<Hashing>,
    /// Length in bytes (of the file, or of the pipe's content once read).
    pub len: u64,
    /// Whether the input is a pipe (then it was read into memory first).
    pub piped: bool,
    path: std::path::PathBuf,
}

impl Stream {
    /// Opens `path` for streaming, hashed: a regular file directly, a pipe after reading it
    /// into memory (refused beyond [`PIPE_CAP_BYTES`]).
    pub fn open(path: &Path) -> InputResult<Stream> {
        Self::open_with(path, true)
    }

    /// [`Stream::open`], hashed only when `sha256` is set.
    pub fn open_with(path: &Path, sha256: bool) -> InputResult<Stream> {
        let open = || std::fs::File::open(path).map_err(|e| cannot_read(path, e));
        let (inner, len, piped): (Box<dyn Read + Send>, u64, bool) = match kind(path)? {
            Kind::File(len) => (Box::new(open()?), len, false),
            Kind::Pipe => {
                let mut bytes = Vec::new();
                open()?
                    .take(PIPE_CAP_BYTES + 1)
                    .read_to_end(&mut bytes)
                    .map_err(|e| cannot_read(path, e))?;
                if bytes.len() as u64 > PIPE_CAP_BYTES {
                    return Err(InputError::new(
                        &path.display().to_string(),
                        None,
                        format!(
                            "a pipe holding more than {} MiB: a pipe is read into memory and \
                             capped there",
                            PIPE_CAP_BYTES >> 20
                        ),
                        "write the data to a regular file and name that (files are streamed)",
                    ));
                }
                let len = bytes.len() as u64;
                (Box::new(std::io::Cursor::new(bytes)), len, true)
            }
        };
        Ok(Stream {
            reader: BufReader::with_capacity(
                1 << 16,
                Hashing {
                    inner,
                    hasher: sha256.then(Sha256::new),
                },
            ),
            len,
            piped,
            path: path.to_path_buf(),
        })
    }

    /// The first bytes (up to 64 KiB), without consuming them: for format detection.
    pub fn head(&mut self) -> InputResult<&[u8]> {
        let path = self.path.clone();
        self.reader.fill_buf().map_err(|e| cannot_read(&path, e))
    }

    /// Reads the rest of the input (hashing it) and returns the SHA-256 of all its bytes
    /// (`None` when opened without hashing; then nothing more is read).
    pub fn finish(mut self) -> InputResult<Option<String>> {
        if self.reader.get_ref().hasher.is_none() {
            return Ok(None);
        }
        std::io::copy(&mut self.reader, &mut std::io::sink())
            .map_err(|e| cannot_read(&self.path, e))?;
        Ok(self
            .reader
            .into_inner()
            .hasher
            .map(|h| format!("{:x}", h.finalize())))
    }

    /// The whole input in memory with its hash (for formats parsed from bytes).
    pub fn into_loaded(mut self) -> InputResult<Loaded> {
        let mut bytes = Vec::with_capacity(usize::try_from(self.len).unwrap_or(0).min(1 << 30));
        let path = self.path.clone();
        self.reader
            .read_to_end(&mut bytes)
            .map_err(|e| cannot_read(&path, e))?;
        let sha256 = self.finish()?;
        Ok(Loaded { bytes, sha256 })
    }
}
