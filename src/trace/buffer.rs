//! Output buffers of the readers. A reader's columns are large (8 MB per channel per million
//! samples) and written once, front to back. On Linux with transparent huge pages in `madvise`
//! mode (the default of most distributions, and of these machines), each 4 KiB page of a fresh
//! buffer costs a page fault on its first write: about 40 % of a COMTRADE FLOAT32 decode of
//! 1 M × 10 channels (69 ms; 41 ms with huge pages, `benches/readers.rs`). [`column()`] asks the
//! kernel to back a large buffer with huge pages (`madvise(MADV_HUGEPAGE)`, 512 times fewer
//! faults).
//!
//! This is advice only: the allocation, its contents and its lifetime are those of an ordinary
//! `Vec`, and when the kernel declines (THP `never`, a small buffer, another OS) nothing else
//! changes. It reads and decides nothing.

/// Huge-page size (2 MiB on x86-64 and on aarch64 with 4 KiB pages).
#[cfg(target_os = "linux")]
const HUGE_BYTES: usize = 2 << 20;

/// An empty `Vec` with room for `capacity` elements, backed by huge pages when it spans at
/// least two of them.
pub(crate) fn column<T>(capacity: usize) -> Vec<T> {
    let v = Vec::with_capacity(capacity);
    advise_huge(&v);
    v
}

/// `len` zeros, backed by huge pages when they span at least two: freshly mapped memory, so
/// a page is first touched (and faulted in) by whoever writes it first, and pages never
/// written (an estimate too large) cost no memory.
pub(crate) fn zeroed_column(len: usize) -> Vec<f64> {
    let v = vec![0.0; len];
    advise_huge(&v);
    v
}

#[cfg(target_os = "linux")]
fn advise_huge<T>(v: &Vec<T>) {
    let bytes = v.capacity().saturating_mul(std::mem::size_of::<T>());
    if bytes < 2 * HUGE_BYTES {
        return;
    }
    let start = v.as_ptr() as usize;
    // Only whole huge pages inside the buffer can be backed by huge pages; the range is
    // aligned to them, hence to the base page size too (as madvise requires).
    let first = start.next_multiple_of(HUGE_BYTES);
    let end = (start + bytes) / HUGE_BYTES * HUGE_BYTES;
    if end > first {
        // SAFETY: `[first, end)` lies inside the buffer this Vec owns, and MADV_HUGEPAGE only
        // changes how the kernel backs those pages: not their contents, protection or
        // lifetime, so no Rust invariant depends on it. A failure (EINVAL when THP is
        // compiled out) leaves ordinary pages and is ignored.
        unsafe {
            libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge<T>(_: &Vec<T>) {}

#[cfg(test)]
mod tests {
    use super::{column, zeroed_column};

    #[test]
    fn a_column_is_an_ordinary_empty_vec_with_the_capacity_asked() {
        for n in [0, 1, 1000, 3 << 20] {
            let mut v: Vec<f64> = column(n);
            assert!(v.is_empty() && v.capacity() >= n);
            v.extend((0..n).map(|k| k as f64));
            assert_eq!(v.len(), n);
            assert!(v.iter().enumerate().all(|(k, &x)| x == k as f64));
        }
    }

    #[test]
    fn a_zeroed_column_is_that_many_zeros() {
        for n in [0, 1, 1000, 3 << 20] {
            let v = zeroed_column(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x.to_bits() == 0));
        }
    }
}
