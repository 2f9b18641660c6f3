//! Choosing channels: the built-in alias lists that propose a mapping when none is declared,
//! and the errors that list what was found.

pub(super) use super::expr::Channels;
use super::*;
use std::borrow::Cow;

pub(super) const P_ALIASES: &[&str] = &[
    "p_poi", "ppoi", "p_poi_pu", "p_pu", "p", "pgen", "p_pcc", "p pcc", "ppcc", "pmeas", "p_meas",
    "m:p:bus", "s:p",
];
pub(super) const I_ALIASES: &[&str] = &[
    "i2", "i2_pu", "i_poi", "ipoi", "i_mag", "imag", "i_pu", "irms", "i", "m:i1:bus", "s:i1",
];

pub(super) fn err(file: &str, msg: impl Into<String>, hint: impl Into<String>) -> InputError {
    InputError::new(file, None, msg, hint)
}

/// Name without a trailing unit and without case, for alias matching.
pub(super) fn stem(name: &str) -> String {
    let n = name.split(['[', '(']).next().unwrap_or(name);
    let n = n.rsplit_once(" in ").map_or(n, |(a, _)| a);
    n.trim().trim_start_matches('/').to_ascii_lowercase()
}

/// Channels whose names match the alias list of `key` (`p_poi` or `i2`): the proposed mapping.
pub fn propose(trace: &Trace, key: &str) -> Vec<String> {
    let aliases = if key == "p_poi" { P_ALIASES } else { I_ALIASES };
    trace
        .channels
        .iter()
        .filter(|c| {
            let s = stem(&c.name);
            let last = s.rsplit(['.', '/', ':']).next().unwrap_or(&s).to_string();
            aliases
                .iter()
                .any(|a| *a == s || *a == last || (a.contains(':') && s.starts_with(a)))
        })
        .map(|c| c.name.clone())
        .collect()
}

/// The one channel the alias list proposes for `key`, or an error listing the candidates.
pub(super) fn single(
    file: &str,
    trace: &Trace,
    key: &str,
    prov: &mut Vec<String>,
) -> InputResult<String> {
    match propose(trace, key).as_slice() {
        [one] => {
            prov.push(format!(
                "{key} mapped to '{}' by name (alias list)",
                sanitize(one)
            ));
            Ok(one.clone())
        }
        [] => Err(err(
            file,
            format!("no channel looks like {key}"),
            format!(
                "pass `map` {key}=COLUMN; channels found: {}",
                trace.channel_list()
            ),
        )),
        many => Err(err(
            file,
            format!(
                "{key} is ambiguous: {}",
                many.iter()
                    .map(|s| sanitize(s))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            format!("pass `map` {key}=COLUMN"),
        )),
    }
}

/// The `n` comma-separated channels (or expressions) of `expr` for mapping key `key`, in
/// the order [`order`] gives.
pub(super) fn columns<'t>(
    file: &str,
    chans: &Channels<'t>,
    expr: &str,
    n: usize,
    key: &str,
) -> InputResult<Vec<Cow<'t, Chan>>> {
    let parts: Vec<&str> = expr.split(',').collect();
    if parts.len() != n {
        return Err(err(
            file,
            format!(
                "mapping {key} needs {n} comma-separated channels, in the order {}, got {}",
                order(key),
                parts.len()
            ),
            format!(
                "write `map` {key}={} with the file's channel names",
                order(key)
            ),
        ));
    }
    parts.into_iter().map(|p| chans.column(file, p)).collect()
}

/// The order of the channels of a list key.
pub(super) fn order(key: &str) -> &'static str {
    match key {
        "p_abc" | "v_abc,i_abc" => {
            "VA,VB,VC,IA,IB,IC (phase voltages a, b, c, then phase currents a, b, c)"
        }
        "p_dq" => "VD,VQ,ID,IQ (d and q voltage, then d and q current)",
        "i2_dq" => "ID,IQ (d then q current)",
        "v_abc" => "VA,VB,VC (phases a, b, c)",
        _ => "IA,IB,IC (phases a, b, c)",
    }
}
