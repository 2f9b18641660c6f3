//! The lengths nested inside an MCAP record, checked against the record before the `mcap`
//! crate parses it: the crate allocates a string, byte field or map as long as its prefix says
//! (up to 4 GiB for a `u32`) before it finds the record too short, which aborts a process
//! under an address-space limit. Layouts from the MCAP specification; a record that does not
//! hold its fields is refused here, never allocated for.

use mcap::records::op;

/// A cursor over one record's bytes.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn skip(&mut self, n: usize) -> Option<()> {
        self.0 = self.0.get(n..)?;
        Some(())
    }

    fn u32(&mut self) -> Option<usize> {
        let (b, rest) = self.0.split_first_chunk::<4>()?;
        self.0 = rest;
        usize::try_from(u32::from_le_bytes(*b)).ok()
    }

    fn u64(&mut self) -> Option<usize> {
        let (b, rest) = self.0.split_first_chunk::<8>()?;
        self.0 = rest;
        usize::try_from(u64::from_le_bytes(*b)).ok()
    }

    /// A `u32`-prefixed string or byte array that the record holds.
    fn prefixed(&mut self) -> Option<()> {
        let n = self.u32()?;
        self.skip(n)
    }

    /// A `u32`-byte-prefixed map of strings to strings, every entry inside it.
    fn string_map(&mut self) -> Option<()> {
        let n = self.u32()?;
        let mut inner = Fields(self.0.get(..n)?);
        while !inner.0.is_empty() {
            inner.prefixed()?;
            inner.prefixed()?;
        }
        self.skip(n)
    }
}

/// Whether every length nested in a record of `opcode` fits in its `data`.
pub(super) fn fit(opcode: u8, data: &[u8]) -> bool {
    let mut f = Fields(data);
    let ok = match opcode {
        op::HEADER => f.prefixed().and_then(|_| f.prefixed()),
        op::SCHEMA => f
            .skip(2)
            .and_then(|_| f.prefixed())
            .and_then(|_| f.prefixed())
            .and_then(|_| f.prefixed()),
        op::CHANNEL => f
            .skip(4)
            .and_then(|_| f.prefixed())
            .and_then(|_| f.prefixed())
            .and_then(|_| f.string_map()),
        op::MESSAGE_INDEX => f.skip(2).and_then(|_| f.prefixed()),
        op::CHUNK_INDEX => f
            .skip(8 * 4)
            .and_then(|_| f.prefixed())
            .and_then(|_| f.skip(8))
            .and_then(|_| f.prefixed()),
        op::ATTACHMENT => f
            .skip(16)
            .and_then(|_| f.prefixed())
            .and_then(|_| f.prefixed())
            .and_then(|_| f.u64())
            .and_then(|n| f.skip(n)),
        op::ATTACHMENT_INDEX => f
            .skip(8 * 5)
            .and_then(|_| f.prefixed())
            .and_then(|_| f.prefixed()),
        op::STATISTICS => f.skip(8 + 2 + 4 * 4 + 16).and_then(|_| f.prefixed()),
        op::METADATA => f.prefixed().and_then(|_| f.string_map()),
        op::METADATA_INDEX => f.skip(16).and_then(|_| f.prefixed()),
        _ => Some(()),
    };
    ok.is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &str) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s.as_bytes());
        v
    }

    #[test]
    fn a_channel_holds_its_strings_or_is_refused() {
        let map: Vec<u8> = [string("k"), string("v")].concat();
        let good = [
            vec![1, 0, 1, 0],
            string("/poi"),
            string("json"),
            (map.len() as u32).to_le_bytes().to_vec(),
            map.clone(),
        ]
        .concat();
        assert!(fit(op::CHANNEL, &good));
        // The topic claiming 4 GiB in a 40-byte record.
        let mut long = good.clone();
        long[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(!fit(op::CHANNEL, &long));
        // A map entry longer than the map.
        let mut entry = good.clone();
        let at = good.len() - map.len();
        entry[at..at + 4].copy_from_slice(&1000u32.to_le_bytes());
        assert!(!fit(op::CHANNEL, &entry));
        // Cut short.
        assert!(!fit(op::CHANNEL, &good[..good.len() - 1]));
        // A message has no nested lengths.
        assert!(fit(op::MESSAGE, &[0; 22]));
    }
}
