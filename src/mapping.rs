//! Channel mapping: from a [`Trace`] to the per-unit quantities the checker needs.
//!
//! The checker needs P_poi (pu, generator convention) and |i2| (pu) on the trace's time axis.
//! Each comes from a mapping `KEY=EXPR` (`--map`, repeatable, or the conditions file):
//!
//! | key | expression | meaning |
//! |---|---|---|
//! | `p_poi` | `COL` or `COL+COL+…` | active power, or the sum of per-phase powers |
//! | `p_abc` | `VA,VB,VC,IA,IB,IC` | `p = Σ v·i` from instantaneous phase quantities |
//! | `p_dq` | `VD,VQ,ID,IQ` | `p = vd·id + vq·iq` |
//! | `i2` | `COL` | current magnitude |
//! | `i2_dq` | `ID,IQ` | `√(id² + iq²)` |
//! | `i2_abc` | `IA,IB,IC` | space-vector magnitude `(2/3)|ia + a ib + a² ic|` (= phase peak) |
//! | `time` | `COL` | use this channel as time (s) instead of the reader's time axis |
//! | `angle` | `COL` | grid-angle channel (deg) to detect the jump instant |
//!
//! Without a mapping, a built-in alias list proposes one; several candidates, or none, is an
//! error that lists what was found. Units: power in `MW`, `kW`, `W` (needs `p_base_mw`) or
//! `pu`; current in `kA`, `A` (needs `i_base_ka`, the rated RMS current) or `pu`. Instantaneous
//! abc/dq quantities are taken as peak-valued: `pu = value/(√2·base)` unless `peak_base` says the
//! base is already a peak. Every conversion is recorded in [`Measured::provenance`]. An optional
//! first-order low-pass (`filter_ms`) is applied exactly for any step; `vendor_filtered` records
//! that the vendor already filtered. This module makes no verdict.

use crate::error::{sanitize, InputError, InputResult};
use crate::series::{detect_jump, low_pass};
use crate::trace::Trace;
use serde::{Deserialize, Serialize};

/// Sign convention of the power channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum SignConvention {
    /// Positive = export to the grid (the checker's convention). Default.
    #[default]
    Generator,
    /// Positive = import: values are negated.
    Load,
}

/// How to turn a trace into measured quantities.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MappingSpec {
    /// `KEY=EXPR` pairs (see the module table).
    pub map: Vec<(String, String)>,
    /// Unit of the power channels when the file states none (`MW`, `kW`, `W`, `pu`).
    pub p_unit: Option<String>,
    /// Unit of the current channels when the file states none (`kA`, `A`, `pu`).
    pub i_unit: Option<String>,
    /// Power base (MW) for physical power units.
    pub p_base_mw: Option<f64>,
    /// Current base (kA, RMS unless `peak_base`) for physical current units.
    pub i_base_ka: Option<f64>,
    /// The current base is a peak value.
    pub peak_base: bool,
    /// A magnitude (`i2`) channel holds peak values (default: RMS).
    pub i_values_peak: bool,
    /// Sign convention of the file's power.
    pub sign: SignConvention,
    /// First-order low-pass time constant applied here (ms); `None` or 0 for none.
    pub filter_ms: Option<f64>,
    /// The vendor's data are already filtered (recorded; no filter is applied twice).
    pub vendor_filtered: bool,
    /// Jump instant (s); `None` detects it from the `angle` channel when mapped.
    pub jump_time_s: Option<f64>,
}

/// Per-unit quantities on one time axis, with how they were obtained.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    /// Time (s).
    pub time_s: Vec<f64>,
    /// P_poi (pu, generator convention).
    pub p_poi_pu: Vec<f64>,
    /// |i2| (pu).
    pub i2_pu: Vec<f64>,
    /// Jump instant (s), declared or detected; `None` when neither.
    pub jump_time_s: Option<f64>,
    /// Every choice and conversion, in order, as sentences.
    pub provenance: Vec<String>,
}

const P_ALIASES: &[&str] = &[
    "p_poi", "ppoi", "p_poi_pu", "p_pu", "p", "pgen", "p_pcc", "p pcc", "ppcc", "pmeas", "p_meas",
    "m:p:bus", "s:p",
];
const I_ALIASES: &[&str] = &[
    "i2", "i2_pu", "i_poi", "ipoi", "i_mag", "imag", "i_pu", "irms", "i", "m:i1:bus", "s:i1",
];

fn err(file: &str, msg: impl Into<String>, hint: impl Into<String>) -> InputError {
    InputError::new(file, None, msg, hint)
}

/// Name without a trailing unit and without case, for alias matching.
fn stem(name: &str) -> String {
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

type Chan = crate::trace::Channel;

impl MappingSpec {
    fn get(&self, key: &str) -> Option<&str> {
        self.map
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The declared expression for `key`, or the one channel the alias list proposes.
    fn chosen(
        &self,
        key: &str,
        file: &str,
        trace: &Trace,
        prov: &mut Vec<String>,
    ) -> InputResult<String> {
        match self.get(key) {
            Some(e) => {
                prov.push(format!("{key} mapped to '{}' (declared)", sanitize(e)));
                Ok(e.to_string())
            }
            None => single(file, trace, key, prov),
        }
    }

    /// Checks that every key is known.
    pub fn validate(&self, file: &str) -> InputResult<()> {
        const KEYS: &[&str] = &[
            "p_poi", "p_abc", "p_dq", "i2", "i2_dq", "i2_abc", "time", "angle",
        ];
        for (k, _) in &self.map {
            if !KEYS.contains(&k.as_str()) {
                return Err(err(
                    file,
                    format!("unknown mapping key '{}'", sanitize(k)),
                    format!("use one of {}", KEYS.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// Applies the mapping to `trace` (read from `file`).
    pub fn apply(&self, file: &str, trace: &Trace) -> InputResult<Measured> {
        self.validate(file)?;
        let mut prov = Vec::new();
        let col = |name: &str| -> InputResult<&Chan> {
            trace.channel(name.trim()).ok_or_else(|| {
                err(
                    file,
                    format!(
                        "mapped channel '{}' is not in the file",
                        sanitize(name.trim())
                    ),
                    format!("channels found: {}", trace.channel_list()),
                )
            })
        };
        let list = |expr: &str, n: usize, key: &str| -> InputResult<Vec<&Chan>> {
            let parts: Vec<&str> = expr.split(',').collect();
            if parts.len() != n {
                return Err(err(
                    file,
                    format!(
                        "mapping {key} needs {n} comma-separated channels, got {}",
                        parts.len()
                    ),
                    format!("write `map` {key}=A,B,…"),
                ));
            }
            parts.into_iter().map(col).collect()
        };
        let time_s = match self.get("time") {
            Some(t) => {
                let c = col(t)?;
                if c.values.windows(2).any(|w| w[1] <= w[0]) {
                    return Err(err(
                        file,
                        format!(
                            "mapped time channel '{}' is not strictly increasing",
                            sanitize(t)
                        ),
                        "map a time channel in seconds",
                    ));
                }
                prov.push(format!("time from channel '{}'", sanitize(t)));
                c.values.clone()
            }
            None => trace.time_s.clone(),
        };
        let n = time_s.len();
        let (p_raw, p_unit, p_inst) = if let Some(e) = self.get("p_abc") {
            let c = list(e, 6, "p_abc")?;
            let unit = product_unit(&c[0].unit, &c[3].unit);
            let f = if unit == "pu" { 2.0 / 3.0 } else { 1.0 };
            prov.push(format!(
                "P = {}Σ v·i over phases ({})",
                if unit == "pu" { "(2/3)·" } else { "" },
                sanitize(e)
            ));
            let v = (0..n)
                .map(|k| {
                    f * (0..3)
                        .map(|j| c[j].values[k] * c[j + 3].values[k])
                        .sum::<f64>()
                })
                .collect::<Vec<f64>>();
            (v, unit, true)
        } else if let Some(e) = self.get("p_dq") {
            let c = list(e, 4, "p_dq")?;
            let unit = product_unit(&c[0].unit, &c[2].unit);
            let f = if unit == "pu" { 1.0 } else { 1.5 };
            prov.push(format!(
                "P = {}(vd·id + vq·iq) ({})",
                if unit == "pu" { "" } else { "(3/2)·" },
                sanitize(e)
            ));
            let v = (0..n)
                .map(|k| f * (c[0].values[k] * c[2].values[k] + c[1].values[k] * c[3].values[k]))
                .collect();
            (v, unit, true)
        } else {
            let expr = self.chosen("p_poi", file, trace, &mut prov)?;
            let parts: Vec<&Chan> = expr.split('+').map(col).collect::<InputResult<_>>()?;
            if parts.len() > 1 {
                prov.push(format!("P = sum of {}", sanitize(&expr)));
            }
            let v = (0..n)
                .map(|k| parts.iter().map(|c| c.values[k]).sum())
                .collect();
            (v, parts[0].unit.clone(), false)
        };
        let p_unit = if p_unit.is_empty() {
            self.p_unit.clone().unwrap_or_default()
        } else {
            p_unit
        };
        let p_scale = power_scale(file, &p_unit, self.p_base_mw, p_inst, &mut prov)?;
        let sign = if self.sign == SignConvention::Load {
            prov.push("power negated: the file uses the load convention".into());
            -1.0
        } else {
            1.0
        };
        let mut p_poi_pu: Vec<f64> = p_raw.iter().map(|v| v * p_scale * sign).collect();
        let (i_raw, i_unit, i_inst) = if let Some(e) = self.get("i2_abc") {
            let c = list(e, 3, "i2_abc")?;
            prov.push(format!(
                "|i2| = (2/3)|ia + a·ib + a²·ic| from ({}): the phase peak",
                sanitize(e)
            ));
            let v = (0..n)
                .map(|k| space_vector(c[0].values[k], c[1].values[k], c[2].values[k]))
                .collect();
            (v, c[0].unit.clone(), true)
        } else if let Some(e) = self.get("i2_dq") {
            let c = list(e, 2, "i2_dq")?;
            prov.push(format!("|i2| = √(id² + iq²) from ({})", sanitize(e)));
            let v = (0..n)
                .map(|k| c[0].values[k].hypot(c[1].values[k]))
                .collect();
            (v, c[0].unit.clone(), true)
        } else {
            let name = self.chosen("i2", file, trace, &mut prov)?;
            let c = col(&name)?;
            (c.values.clone(), c.unit.clone(), self.i_values_peak)
        };
        let i_unit = if i_unit.is_empty() {
            self.i_unit.clone().unwrap_or_default()
        } else {
            i_unit
        };
        let i_scale = self.current_scale(file, &i_unit, i_inst, &mut prov)?;
        let mut i2_pu: Vec<f64> = i_raw.iter().map(|v| v * i_scale).collect();
        match (self.filter_ms.filter(|&t| t > 0.0), self.vendor_filtered) {
            (Some(ms), false) => {
                low_pass(&time_s, &mut p_poi_pu, ms * 1e-3);
                low_pass(&time_s, &mut i2_pu, ms * 1e-3);
                prov.push(format!(
                    "first-order low-pass, τ = {ms} ms, applied to P_poi and |i2|"
                ));
            }
            (Some(ms), true) => prov.push(format!(
                "vendor already filtered: the requested {ms} ms filter was not applied again"
            )),
            (None, true) => prov.push("vendor already filtered the data (declared)".into()),
            (None, false) => {}
        }
        let jump_time_s = match (self.jump_time_s, self.get("angle")) {
            (Some(t), _) => {
                prov.push(format!("jump at t = {t} s (declared)"));
                Some(t)
            }
            (None, Some(a)) => {
                let t = detect_jump(&time_s, &col(a)?.values);
                if let Some(t) = t {
                    prov.push(format!(
                        "jump at t = {t} s: the largest step of '{}'",
                        sanitize(a)
                    ));
                }
                t
            }
            (None, None) => None,
        };
        Ok(Measured {
            time_s,
            p_poi_pu,
            i2_pu,
            jump_time_s,
            provenance: prov,
        })
    }

    /// Factor from the current channel's unit to pu; `values_peak` says the values are peaks.
    fn current_scale(
        &self,
        file: &str,
        unit: &str,
        values_peak: bool,
        prov: &mut Vec<String>,
    ) -> InputResult<f64> {
        let Some(ka) = physical_factor(file, unit, &CURRENT_UNITS)? else {
            prov.push("current in pu: used as is".into());
            return Ok(1.0);
        };
        let base = positive_base(file, self.i_base_ka, &CURRENT_UNITS, unit)?;
        let r2 = std::f64::consts::SQRT_2;
        let factor = match (values_peak, self.peak_base) {
            (true, false) => r2,
            (false, true) => 1.0 / r2,
            _ => 1.0,
        };
        let kind = |peak: bool| if peak { "peak" } else { "RMS" };
        prov.push(format!(
            "current {} ({} values) → pu: ÷ ({factor:.6} × {base} kA {} base)",
            sanitize(unit),
            kind(values_peak),
            kind(self.peak_base)
        ));
        Ok(ka / (base * factor))
    }
}

/// The one channel the alias list proposes for `key`, or an error listing the candidates.
fn single(file: &str, trace: &Trace, key: &str, prov: &mut Vec<String>) -> InputResult<String> {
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

/// A quantity's physical units: name, flag, base flag and hint, and `(unit, factor)` pairs to
/// the base's unit (MW or kA).
struct Units {
    what: &'static str,
    flag: &'static str,
    base_hint: &'static str,
    table: &'static [(&'static str, f64)],
}

const POWER_UNITS: Units = Units {
    what: "power",
    flag: "`p_unit` MW|kW|W|pu",
    base_hint: "declare the plant rating with `p_base_mw`",
    table: &[("mw", 1.0), ("kw", 1e-3), ("w", 1e-6)],
};
const CURRENT_UNITS: Units = Units {
    what: "current",
    flag: "`i_unit` kA|A|pu",
    base_hint: "declare the rated current with `i_base_ka` (RMS)",
    table: &[("ka", 1.0), ("a", 1e-3)],
};

/// Factor from `unit` to the base's unit; `None` for pu; an error for no or unknown unit.
fn physical_factor(file: &str, unit: &str, u: &Units) -> InputResult<Option<f64>> {
    match normalize_unit(unit).as_str() {
        "pu" => Ok(None),
        "" => Err(err(
            file,
            format!("the {} channel states no unit", u.what),
            format!("declare it with {}", u.flag),
        )),
        n => u
            .table
            .iter()
            .find(|(k, _)| *k == n)
            .map(|&(_, f)| Some(f))
            .ok_or_else(|| {
                err(
                    file,
                    format!("unknown {} unit '{}'", u.what, sanitize(unit)),
                    format!(
                        "use {}",
                        u.flag
                            .trim_start_matches("`p_unit` ")
                            .trim_start_matches("`i_unit` ")
                    ),
                )
            }),
    }
}

/// The declared base, required positive for a physical unit.
fn positive_base(file: &str, base: Option<f64>, u: &Units, unit: &str) -> InputResult<f64> {
    base.filter(|b| *b > 0.0 && b.is_finite()).ok_or_else(|| {
        err(
            file,
            format!("{} in {} but no {} base", u.what, sanitize(unit), u.what),
            u.base_hint,
        )
    })
}

fn normalize_unit(u: &str) -> String {
    let u = u.trim().to_ascii_lowercase().replace(['.', ' '], "");
    if u == "pu" {
        "pu".into()
    } else {
        u
    }
}

fn product_unit(v: &str, i: &str) -> String {
    match (normalize_unit(v).as_str(), normalize_unit(i).as_str()) {
        ("pu", "pu") => "pu".into(),
        ("kv", "ka") => "MW".into(),
        ("kv", "a") => "kW".into(),
        ("v", "a") => "W".into(),
        _ => String::new(),
    }
}

fn power_scale(
    file: &str,
    unit: &str,
    base_mw: Option<f64>,
    inst: bool,
    prov: &mut Vec<String>,
) -> InputResult<f64> {
    let Some(mw) = physical_factor(file, unit, &POWER_UNITS)? else {
        let how = if inst {
            " (product of pu quantities)"
        } else {
            ""
        };
        prov.push(format!("power in pu{how}: used as is"));
        return Ok(1.0);
    };
    let base = positive_base(file, base_mw, &POWER_UNITS, unit)?;
    prov.push(format!("power {} → pu: ÷ {base} MW", sanitize(unit)));
    Ok(mw / base)
}

/// `(2/3)|ia + a ib + a² ic|`, `a = e^{j2π/3}`: the phase peak of a balanced set.
pub fn space_vector(ia: f64, ib: f64, ic: f64) -> f64 {
    let re = ia - 0.5 * (ib + ic);
    let im = (3f64.sqrt() / 2.0) * (ib - ic);
    (2.0 / 3.0) * re.hypot(im)
}
