//! Decimal numbers as EMT tools write them (`-1.23456789e-01`, `0.5`, `12`,
//! `0.41500000000000E-02`), parsed exactly: the fast path of the CSV and PSCAD readers.
//!
//! [`prefix`] reads a number at the start of a field by Clinger's fast path: when the decimal
//! significand has at most 19 digits and is at most 2⁵³, and the decimal exponent is within
//! ±22, the significand and the power of ten are both exact `f64`s and one IEEE multiplication
//! or division gives the correctly rounded result. Anything else (more digits, larger
//! exponents, `inf`, `nan`, hex) returns `None`, and the caller uses the general correctly
//! rounded parser (`fast-float2`). Either way the value is the one the standard library's
//! parser gives, bit for bit (property-tested in `tests/trace_csv.rs`).

/// 10^0 … 10^22, all exact in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Reads the decimal digits at `s[*i..]` into `mant` (wrapping: the caller rejects more than
/// 19 digits), eight at a time where it can (SWAR), and returns how many there were.
fn digits_at(s: &[u8], i: &mut usize, mant: &mut u64) -> u32 {
    let start = *i;
    while let Some(chunk) = s.get(*i..*i + 8) {
        let v = u64::from_le_bytes(chunk.try_into().unwrap_or([0; 8]));
        if !eight_digits(v) {
            break;
        }
        *mant = mant.wrapping_mul(100_000_000).wrapping_add(eight_value(v));
        *i += 8;
    }
    while let Some(&b) = s.get(*i).filter(|b| b.is_ascii_digit()) {
        *mant = mant.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
        *i += 1;
    }
    (*i - start) as u32
}

/// Whether the eight bytes of `v` (little-endian) are all ASCII digits.
fn eight_digits(v: u64) -> bool {
    let a = v.wrapping_add(0x4646_4646_4646_4646);
    let b = v.wrapping_sub(0x3030_3030_3030_3030);
    (a | b) & 0x8080_8080_8080_8080 == 0
}

/// The value of eight ASCII digits (first digit in the lowest byte).
fn eight_value(v: u64) -> u64 {
    const MASK: u64 = 0x0000_00FF_0000_00FF;
    const MUL1: u64 = 100 + (1_000_000 << 32);
    const MUL2: u64 = 1 + (10_000 << 32);
    let v = v.wrapping_sub(0x3030_3030_3030_3030);
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    (((v & MASK).wrapping_mul(MUL1)).wrapping_add(((v >> 16) & MASK).wrapping_mul(MUL2))) >> 32
}

/// The number at the start of `s` and the bytes it spans, when the fast path applies.
#[inline(always)]
pub(crate) fn prefix(s: &[u8]) -> Option<(f64, usize)> {
    let first = *s.first()?;
    let neg = first == b'-';
    let mut i = usize::from(neg | (first == b'+'));
    let mut mant: u64 = 0;
    let int_start = i;
    let mut digits = digits_at(s, &mut i, &mut mant);
    let mut any = i > int_start;
    let mut exp: i32 = 0;
    if s.get(i) == Some(&b'.') {
        i += 1;
        let n = digits_at(s, &mut i, &mut mant);
        digits += n;
        exp -= n as i32;
        any |= n > 0;
    }
    if !any || digits > 19 {
        return None;
    }
    if matches!(s.get(i), Some(b'e' | b'E')) {
        let sign = s.get(i + 1).copied().unwrap_or(0);
        let eneg = sign == b'-';
        i += 1 + usize::from(eneg | (sign == b'+'));
        let e_start = i;
        let mut e: i32 = 0;
        while let Some(&b) = s.get(i).filter(|b| b.is_ascii_digit()) {
            if i - e_start >= 4 {
                return None;
            }
            e = e * 10 + i32::from(b - b'0');
            i += 1;
        }
        if i == e_start {
            return None;
        }
        exp += if eneg { -e } else { e };
    }
    if mant > 1 << 53 || !(-22..=22).contains(&exp) {
        return (mant == 0).then_some((if neg { -0.0 } else { 0.0 }, i));
    }
    // One of the two powers is 10^0, so the result is rounded once (Clinger), and the sign of
    // the exponent selects a table entry instead of a branch (data signs are random: a branch
    // on them mispredicts about every other number).
    let up = POW10[if exp > 0 { exp as usize } else { 0 }];
    let down = POW10[if exp < 0 {
        exp.unsigned_abs() as usize
    } else {
        0
    }];
    let v = mant as f64 * up / down;
    Some((if neg { -v } else { v }, i))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SWAR digit test and value against the byte-by-byte definition.
    #[test]
    fn eight_digit_blocks() {
        for text in ["12345678", "00000000", "99999999", "10000001"] {
            let v = u64::from_le_bytes(text.as_bytes().try_into().unwrap());
            assert!(eight_digits(v), "{text}");
            assert_eq!(eight_value(v), text.parse::<u64>().unwrap(), "{text}");
        }
        for text in [
            "1234567a", "/2345678", ":2345678", "1234 678", "-1234567", "1.345678",
        ] {
            let v = u64::from_le_bytes(text.as_bytes().try_into().unwrap());
            assert!(!eight_digits(v), "{text}");
        }
        for bytes in [
            *b"\xff2345678",
            *b"1234567\xba",
            *b"\x80\x9a345678",
            *b"12\x00\x005678",
        ] {
            assert!(!eight_digits(u64::from_le_bytes(bytes)), "{bytes:?}");
        }
        let mut i = 0;
        let mut m = 0;
        assert_eq!(digits_at(b"1234567890123e5", &mut i, &mut m), 13);
        assert_eq!((i, m), (13, 1_234_567_890_123));
    }
}
