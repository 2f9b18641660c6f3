//! The one number formatter of every report and message, in two documented styles:
//! [`sig`] (a fixed count of significant digits, trailing zeros kept: measured and computed
//! values, so that a column of them reads at one precision) and [`short`] (four significant
//! digits with trailing zeros trimmed: thresholds and declared values as a pack or a person
//! wrote them, `0.5 pu`, `1 cycle`). Both spell non-finite numbers out. Machine outputs (JSON,
//! CSV) never pass through here: they keep full precision.

/// `x` to `digits` significant digits: fixed notation for `1e-4 ≤ |x| < 1e6`, scientific
/// otherwise; `NaN`, `inf` and `-inf` spelled out.
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return non_finite(x);
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1);
    let sci = format!("{:.*e}", digits - 1, x);
    let exp: i32 = sci
        .rsplit('e')
        .next()
        .and_then(|e| e.parse().ok())
        .unwrap_or(0);
    if !(-4..6).contains(&exp) {
        return sci;
    }
    let decimals = (digits as i32 - 1 - exp).max(0) as usize;
    format!("{x:.decimals$}")
}

/// Four significant digits in fixed notation, trailing zeros and point trimmed (`1`, `0.5`,
/// `0.01667`, `12350`).
pub fn short(x: f64) -> String {
    if !x.is_finite() {
        return non_finite(x);
    }
    if x == 0.0 {
        return "0".into();
    }
    let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 9) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn non_finite(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn styles() {
        assert_eq!(sig(1.0, 4), "1.000");
        assert_eq!(sig(0.78441, 4), "0.7844");
        assert_eq!(sig(-5.24e-5, 4), "-5.240e-5");
        assert_eq!(short(1.0), "1");
        assert_eq!(short(1.0 / 60.0), "0.01667");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(f64::NEG_INFINITY), "-inf");
        assert_eq!(sig(f64::NAN, 4), "NaN");
    }
}
