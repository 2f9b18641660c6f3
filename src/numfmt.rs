//! The one number formatter of every report and message, in two documented styles:
//! [`sig`] (a fixed count of significant digits, trailing zeros kept: measured and computed
//! values, so that a column of them reads at one precision) and [`short`] (four significant
//! digits with trailing zeros trimmed: thresholds and declared values as a pack or a person
//! wrote them, `0.5 pu`, `1 cycle`). Both spell non-finite numbers out. Machine outputs (JSON,
//! CSV) go through [`tidy`] only: 15 significant digits, the decimal precision of an f64,
//! printed in the shortest form that reads back as the same number. That keeps every number
//! that came from a decimal source exactly as written (a time stamp `0.0598`, a declared
//! `1.4`) and drops the binary noise arithmetic leaves past it (`0.05980000000000002`,
//! `29.999999999999996`).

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

/// `x` rounded to 15 significant digits (`f64::DIGITS`): every decimal of at most 15
/// significant digits is unchanged, and the noise of binary arithmetic beyond them is gone.
/// Non-finite numbers and zero are returned as they are.
pub fn tidy(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{:.*e}", f64::DIGITS as usize - 1, x)
        .parse()
        .unwrap_or(x)
}

/// Every float of a JSON value through [`tidy`] (integers are left alone).
pub fn tidy_json(v: &mut serde_json::Value) {
    use serde_json::Value as J;
    match v {
        J::Number(n) if n.is_f64() => {
            if let Some(x) = n.as_f64().map(tidy).and_then(serde_json::Number::from_f64) {
                *n = x;
            }
        }
        J::Array(a) => a.iter_mut().for_each(tidy_json),
        J::Object(o) => o.values_mut().for_each(tidy_json),
        _ => {}
    }
}

/// `value` as pretty JSON with its floats [`tidy`].
pub fn to_json_pretty<T: serde::Serialize + ?Sized>(value: &T) -> serde_json::Result<String> {
    let mut v = serde_json::to_value(value)?;
    tidy_json(&mut v);
    serde_json::to_string_pretty(&v)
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
    use proptest::prelude::*;

    proptest! {
        /// A decimal of at most 15 significant digits comes back exactly; a value one ulp
        /// away from it (the noise of arithmetic) comes back as that decimal.
        #[test]
        fn tidy_keeps_decimals_and_drops_noise(m in -999_999_999_999_999i64..999_999_999_999_999, e in -20i32..20) {
            let x: f64 = format!("{m}e{e}").parse().unwrap();
            prop_assert_eq!(super::tidy(x), x);
            let noisy = f64::from_bits(x.to_bits() + 1);
            if x != 0.0 {
                prop_assert_eq!(super::tidy(noisy), x);
            }
        }
    }

    #[test]
    fn tidy_prints_what_was_meant() {
        assert_eq!(super::tidy(0.1 + 0.2).to_string(), "0.3");
        assert_eq!(super::tidy(29.999999999999996).to_string(), "30");
        assert_eq!(super::tidy(0.05980000000000002).to_string(), "0.0598");
        let mut v =
            serde_json::json!({"a": [1.4000000000000001, 3], "b": {"c": 0.20500000000000002}});
        super::tidy_json(&mut v);
        assert_eq!(v.to_string(), r#"{"a":[1.4,3],"b":{"c":0.205}}"#);
    }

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
