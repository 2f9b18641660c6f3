//! Decimal numbers as EMT tools write them (`-1.23456789e-01`, `0.5`, `12`), parsed exactly.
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

/// The number at the start of `s` and the bytes it spans, when the fast path applies.
pub(super) fn prefix(s: &[u8]) -> Option<(f64, usize)> {
    let mut i = 0;
    let neg = match s.first() {
        Some(b'-') => {
            i = 1;
            true
        }
        Some(b'+') => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut mant: u64 = 0;
    let mut digits = 0u32;
    let mut exp: i32 = 0;
    let int_start = i;
    while let Some(&b) = s.get(i).filter(|b| b.is_ascii_digit()) {
        mant = mant.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
        digits += 1;
        i += 1;
    }
    let mut any = i > int_start;
    if s.get(i) == Some(&b'.') {
        i += 1;
        let frac_start = i;
        while let Some(&b) = s.get(i).filter(|b| b.is_ascii_digit()) {
            mant = mant.wrapping_mul(10).wrapping_add(u64::from(b - b'0'));
            digits += 1;
            exp -= 1;
            i += 1;
        }
        any |= i > frac_start;
    }
    if !any || digits > 19 {
        return None;
    }
    if matches!(s.get(i), Some(b'e' | b'E')) {
        i += 1;
        let eneg = match s.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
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
    let v = if mant == 0 {
        0.0
    } else if mant > 1 << 53 || !(-22..=22).contains(&exp) {
        return None;
    } else if exp < 0 {
        mant as f64 / POW10[exp.unsigned_abs() as usize]
    } else {
        mant as f64 * POW10[exp as usize]
    };
    Some((if neg { -v } else { v }, i))
}
