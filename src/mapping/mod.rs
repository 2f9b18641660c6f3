//! Channel mapping: from a [`Trace`] to the per-unit quantities the checker needs.
//!
//! The checker needs P_poi (pu, generator convention) and |i2| (pu) on the trace's time axis.
//! Each comes from a mapping `KEY=EXPR` (`--map`, repeatable, or the conditions file):
//!
//! | key | expression | meaning |
//! |---|---|---|
//! | `p_poi` | `COL` or an expression (`Pa+Pb+Pc`, `2*P`, `P1-P2`, `P/1000`) | active power |
//! | `p_abc` | `VA,VB,VC,IA,IB,IC` | `p = Σ v·i` from instantaneous phase quantities |
//! | `p_dq` | `VD,VQ,ID,IQ` | `p = vd·id + vq·iq` |
//! | `i2` | `COL` | current magnitude |
//! | `i2_dq` | `ID,IQ` | `√(id² + iq²)` |
//! | `i2_abc` | `IA,IB,IC` | space-vector magnitude `(2/3)|ia + a ib + a² ic|` (= phase peak) |
//! | `q_poi` | `COL` or an expression | reactive power at the POI (Mvar, kvar, var or pu; the power base) |
//! | `v_poi` | `COL` | POI voltage magnitude (pu) |
//! | `v_abc`, `i_abc` | `VA,VB,VC` and `IA,IB,IC` | instantaneous phase voltages and currents at the POI: `p = Σ v·i`, `q = (1/√3)[(vb−vc)ia + (vc−va)ib + (va−vb)ic]` (each ×2/3 for peak-valued pu), `|i2|` and `|v|` their space-vector magnitudes `(2/3)|xa + a xb + a² xc|` (= phase peak), when not mapped otherwise; `v_abc` alone gives `|v|` and the voltage's angle (`jump_angle`), `i_abc` needs `v_abc` |
//! | `time` | `COL` | use this channel as time (s) instead of the reader's time axis (naming the reader's own time column keeps that axis) |
//! | `angle` | `COL` | grid-angle channel (deg) to detect the jump instant |
//!
//! A `COL` is a channel's full name or its description alone when unambiguous
//! ([`crate::trace::names`]); anywhere a channel is expected an expression of channels with
//! constant factors may stand (`src/mapping/expr.rs`). Phase lists are in the order of the table (the
//! error says it).
//!
//! Without a current channel (none declared and none proposed, or `no_current`), the trace is
//! power-only: `i2` is absent and every analysis that needs it says so.
//!
//! Without a mapping, a built-in alias list proposes one; several candidates, or none, is an
//! error that lists what was found. Units (the file's; else the declared `p_unit`/`i_unit`;
//! else one the name ends with, `_pu`, `[MW]`, `(kA)`, recorded): power in `MW`, `kW`, `W`
//! (needs `p_base_mw`) or `pu`; current in `kA`, `A` (needs `i_base_ka`, the rated RMS current) or `pu`. Instantaneous
//! abc/dq quantities are taken as peak-valued: `pu = value/(√2·base)` unless `peak_base` says the
//! base is already a peak. Every conversion is recorded in [`Measured::provenance`]. An optional
//! first-order low-pass (`filter_ms`) is applied exactly for any step; `vendor_filtered` records
//! that the vendor already filtered. This module makes no verdict.

use crate::error::{sanitize, InputError, InputResult};
use crate::series::{detect_jump, low_pass};
use crate::trace::Trace;
use serde::{Deserialize, Serialize};

mod channels;
mod expr;
mod poi;
mod units;

pub use channels::propose;
use channels::*;
pub use units::space_vector;
use units::*;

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
    /// The trace has no current channel (power-only submission), even if one looks like i2.
    pub no_current: bool,
}

/// Per-unit quantities on one time axis, with how they were obtained.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    /// Time (s), shared with the readings of the bound (never copied).
    pub time_s: std::sync::Arc<Vec<f64>>,
    /// P_poi (pu, generator convention), after gfmcheck's filter.
    pub p_poi_pu: Vec<f64>,
    /// P_poi before gfmcheck's filter (pu), when the filter was applied; empty otherwise
    /// (then it is `p_poi_pu`): read it through [`Measured::p_poi_raw`].
    pub p_poi_raw_pu: Vec<f64>,
    /// |i2| (pu), after the filter; `None` for a power-only trace.
    pub i2_pu: Option<Vec<f64>>,
    /// Q_poi (pu, generator convention) when mapped (unfiltered).
    pub q_poi_pu: Option<Vec<f64>>,
    /// |v_poi| (pu) when mapped (unfiltered).
    pub v_poi_pu: Option<Vec<f64>>,
    /// The α and β components of the POI voltage space vector (unfiltered, the file's unit:
    /// only the angle is used) when the phase voltages are mapped (`v_abc`, or `p_abc`).
    pub v_alpha_beta: Option<[Vec<f64>; 2]>,
    /// The α and β components of the grid-side current's space vector (unfiltered, the
    /// file's unit and sign) when the phase currents are mapped (`i_abc`, or `p_abc`).
    pub i_alpha_beta: Option<[Vec<f64>; 2]>,
    /// Jump instant (s), declared or detected; `None` when neither.
    pub jump_time_s: Option<f64>,
    /// Every choice and conversion, in order, as sentences.
    pub provenance: Vec<String>,
}

type Chan = crate::trace::Channel;

impl Measured {
    /// P_poi and |i2| on a time axis, nothing else mapped, the jump at `jump_time_s` (for
    /// tests of the readings made on them).
    #[cfg(test)]
    pub(crate) fn of_power(
        time_s: Vec<f64>,
        p_poi_pu: Vec<f64>,
        i2_pu: Option<Vec<f64>>,
        jump_time_s: f64,
    ) -> Self {
        Measured {
            time_s: std::sync::Arc::new(time_s),
            p_poi_pu,
            p_poi_raw_pu: Vec::new(),
            i2_pu,
            q_poi_pu: None,
            v_poi_pu: None,
            v_alpha_beta: None,
            i_alpha_beta: None,
            jump_time_s: Some(jump_time_s),
            provenance: Vec::new(),
        }
    }

    /// P_poi before gfmcheck's filter (pu): the jump detector reads the unfiltered step.
    pub fn p_poi_raw(&self) -> &[f64] {
        if self.p_poi_raw_pu.is_empty() {
            &self.p_poi_pu
        } else {
            &self.p_poi_raw_pu
        }
    }
}

/// Where a mapped series comes from: a channel of the trace (taken out of it at the end), or
/// computed.
enum Source {
    Channel(String),
    Owned(Vec<f64>),
}

impl Source {
    fn of(c: std::borrow::Cow<'_, Chan>) -> Self {
        match c {
            std::borrow::Cow::Borrowed(c) => Self::Channel(c.name.clone()),
            std::borrow::Cow::Owned(c) => Self::Owned(c.values),
        }
    }

    /// The values: a channel's moved out of `trace` (copied when `keep`: another series
    /// still takes it).
    fn take(self, trace: &mut Trace, keep: bool) -> Vec<f64> {
        match self {
            Self::Owned(v) => v,
            Self::Channel(name) => trace
                .channels
                .iter_mut()
                .find(|c| c.name == name)
                .map(|c| match keep {
                    true => c.values.clone(),
                    false => std::mem::take(&mut c.values),
                })
                .unwrap_or_default(),
        }
    }
}

impl MappingSpec {
    /// The filter this mapping applies to |i2| (ms): `filter_ms`, unless the vendor filtered
    /// the data (then |i2| is taken as recorded).
    pub fn current_filter_ms(&self) -> Option<f64> {
        self.filter_ms.filter(|&m| m > 0.0 && !self.vendor_filtered)
    }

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

    /// The unit of channel `c`: as the file states it, else the declared unit of its kind
    /// (`declared`: `p_unit` or `i_unit`), else the one its name ends with (recorded).
    fn unit_of(&self, c: &Chan, declared: &Option<String>, prov: &mut Vec<String>) -> String {
        if !c.unit.is_empty() {
            return c.unit.clone();
        }
        if let Some(d) = declared {
            return d.clone();
        }
        match unit_in_name(&c.name) {
            Some(u) => {
                prov.push(format!(
                    "unit of '{}' inferred from its name: {u}",
                    sanitize(&c.name)
                ));
                u.to_string()
            }
            None => String::new(),
        }
    }

    /// The unit of a product of instantaneous voltage and current channels: from their units,
    /// else the declared power unit (so the pu factor is chosen on the unit actually used).
    fn product_unit(&self, v: &str, i: &str) -> String {
        let u = product_unit(v, i);
        if u.is_empty() {
            let declared = self.p_unit.clone().unwrap_or_default();
            if normalize_unit(&declared) == "pu" {
                "pu".into()
            } else {
                declared
            }
        } else {
            u
        }
    }

    /// Checks every numeric setting against its range (NaN, ±inf and sign included), before
    /// any file is read: the one place where the mapping's numbers are validated.
    pub fn check_ranges(&self) -> crate::error::Result<()> {
        let positive = |v: Option<f64>| v.is_none_or(|v| v.is_finite() && v > 0.0);
        let checks: [(&'static str, Option<f64>, bool, &str); 4] = [
            (
                "filter_ms",
                self.filter_ms,
                self.filter_ms
                    .is_none_or(|ms| ms.is_finite() && (0.0..=100.0).contains(&ms)),
                "must be a filter time constant in [0, 100] ms (0: no filter; grid-code practice \
                 is about 1 ms)",
            ),
            (
                "jump_time_s",
                self.jump_time_s,
                self.jump_time_s.is_none_or(f64::is_finite),
                "must be a finite time on the trace's axis (s)",
            ),
            (
                "p_base_mw",
                self.p_base_mw,
                positive(self.p_base_mw),
                "must be the plant's rated power, a finite number > 0 MW",
            ),
            (
                "i_base_ka",
                self.i_base_ka,
                positive(self.i_base_ka),
                "must be the rated current, a finite number > 0 kA",
            ),
        ];
        for (field, value, ok, reason) in checks {
            if let (Some(value), false) = (value, ok) {
                return Err(crate::error::Error::Settings {
                    field,
                    value,
                    reason: reason.into(),
                });
            }
        }
        Ok(())
    }

    /// Checks that every key is known.
    pub fn validate(&self, file: &str) -> InputResult<()> {
        const KEYS: &[&str] = &[
            "p_poi", "p_abc", "p_dq", "i2", "i2_dq", "i2_abc", "q_poi", "v_poi", "v_abc", "i_abc",
            "time", "angle",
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

    /// Applies the mapping to `trace` (read from `file`), copying the columns it uses
    /// ([`MappingSpec::apply_owned`] moves them instead).
    pub fn apply(&self, file: &str, trace: &Trace) -> InputResult<Measured> {
        self.apply_owned(file, trace.clone())
    }

    /// Applies the mapping to `trace`, consuming it: the time axis and a plainly mapped P_poi
    /// or |i2| channel become the measured series in place (scaled where they lie), so a long
    /// trace is held once, not twice.
    pub fn apply_owned(&self, file: &str, mut owned: Trace) -> InputResult<Measured> {
        self.validate(file)?;
        let trace = &owned;
        let mut prov = Vec::new();
        let chans = Channels::new(trace);
        let col = |name: &str| chans.column(file, name);
        let list = |expr: &str, n: usize, key: &str| columns(file, &chans, expr, n, key);
        let own_axis = |t: &str| {
            let name = &trace.meta.time_name;
            trace.channel(t.trim()).is_none()
                && (t.trim() == name || t.trim().eq_ignore_ascii_case(name))
        };
        // The mapped time channel (owned), or `None` for the reader's own axis.
        let mapped_time = match self.get("time") {
            Some(t) if own_axis(t) => {
                prov.push(format!(
                    "time: the reader's own time axis '{}'",
                    sanitize(t.trim())
                ));
                None
            }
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
                Some(c.into_owned().values)
            }
            None => None,
        };
        let time_s: &[f64] = mapped_time.as_deref().unwrap_or(&trace.time_s);
        let n = time_s.len();
        // v_abc alone gives |v_poi| and the voltage's angle; with i_abc, P and Q as well.
        let abc = match (self.get("v_abc"), self.get("i_abc")) {
            (Some(v), Some(i)) => Some(format!("{v},{i}")),
            (_, None) => None,
            (None, Some(_)) => {
                return Err(err(
                    file,
                    "i_abc is mapped without v_abc (the powers need both)",
                    "map `map` v_abc=VA,VB,VC beside i_abc=IA,IB,IC",
                ))
            }
        };
        let p_abc = self.get("p_abc").map(str::to_string).or_else(|| {
            (self.get("p_dq").is_none() && self.get("p_poi").is_none())
                .then(|| abc.clone())
                .flatten()
        });
        let (p_source, p_unit, p_inst) = if let Some(e) = p_abc.as_deref() {
            let c = list(e, 6, "p_abc")?;
            let unit = self.product_unit(
                &self.unit_of(&c[0], &None, &mut prov),
                &self.unit_of(&c[3], &None, &mut prov),
            );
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
            (Source::Owned(v), unit, true)
        } else if let Some(e) = self.get("p_dq") {
            let c = list(e, 4, "p_dq")?;
            let unit = self.product_unit(
                &self.unit_of(&c[0], &None, &mut prov),
                &self.unit_of(&c[2], &None, &mut prov),
            );
            let f = if unit == "pu" { 1.0 } else { 1.5 };
            prov.push(format!(
                "P = {}(vd·id + vq·iq) ({})",
                if unit == "pu" { "" } else { "(3/2)·" },
                sanitize(e)
            ));
            let v = (0..n)
                .map(|k| f * (c[0].values[k] * c[2].values[k] + c[1].values[k] * c[3].values[k]))
                .collect();
            (Source::Owned(v), unit, true)
        } else {
            let expr = self.chosen("p_poi", file, trace, &mut prov)?;
            let c = col(&expr)?;
            let unit = self.unit_of(&c, &self.p_unit, &mut prov);
            (Source::of(c), unit, false)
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
        let q_poi_pu = self.reactive(file, &chans, time_s, abc.as_deref(), sign, &mut prov)?;
        let v_poi_pu = self.voltage(file, &chans, time_s, &mut prov)?;
        let v_alpha_beta = self.voltage_vector(file, &chans, n, &mut prov)?;
        let i_alpha_beta = self.current_vector(file, &chans, n)?;
        // i_abc gives |i2| only when no current is mapped otherwise.
        let i2_abc = self.get("i2_abc").or_else(|| {
            (self.get("i2_dq").is_none() && self.get("i2").is_none())
                .then(|| self.get("i_abc"))
                .flatten()
        });
        let power_only = self.no_current
            || (i2_abc.is_none()
                && self.get("i2_dq").is_none()
                && self.get("i2").is_none()
                && propose(trace, "i2").is_empty());
        let current = if power_only {
            prov.push(if self.no_current {
                "no current channel: power-only submission (declared)".to_string()
            } else {
                "no current channel found: power-only submission".to_string()
            });
            None
        } else if let Some(e) = i2_abc {
            let c = list(e, 3, "i2_abc")?;
            prov.push(format!(
                "|i2| = (2/3)|ia + a·ib + a²·ic| from ({}): the phase peak",
                sanitize(e)
            ));
            let v = (0..n)
                .map(|k| space_vector(c[0].values[k], c[1].values[k], c[2].values[k]))
                .collect();
            Some((
                Source::Owned(v),
                self.unit_of(&c[0], &self.i_unit, &mut prov),
                true,
            ))
        } else if let Some(e) = self.get("i2_dq") {
            let c = list(e, 2, "i2_dq")?;
            prov.push(format!("|i2| = √(id² + iq²) from ({})", sanitize(e)));
            let v = (0..n)
                .map(|k| c[0].values[k].hypot(c[1].values[k]))
                .collect();
            Some((
                Source::Owned(v),
                self.unit_of(&c[0], &self.i_unit, &mut prov),
                true,
            ))
        } else {
            let name = self.chosen("i2", file, trace, &mut prov)?;
            let c = col(&name)?;
            if let Some(k) = c.values.iter().position(|&v| v < 0.0) {
                return Err(InputError::new(
                    file,
                    Some(crate::error::Location::Record(k + 1)),
                    format!(
                        "channel '{}' is mapped as the current magnitude |i2| but holds {} at \
                         t = {} s: a magnitude is never negative",
                        sanitize(&name),
                        c.values[k],
                        time_s[k]
                    ),
                    "map a magnitude channel as i2, or the components with i2_dq=ID,IQ or \
                     i2_abc=IA,IB,IC",
                ));
            }
            let unit = self.unit_of(&c, &self.i_unit, &mut prov);
            Some((Source::of(c), unit, self.i_values_peak))
        };
        let current = match current {
            Some((source, i_unit, i_inst)) => {
                let i_unit = if i_unit.is_empty() {
                    self.i_unit.clone().unwrap_or_default()
                } else {
                    i_unit
                };
                Some((
                    source,
                    self.current_scale(file, &i_unit, i_inst, &mut prov)?,
                ))
            }
            None => None,
        };
        let jump_time_s = match (self.jump_time_s, self.get("angle")) {
            (Some(t), _) => {
                prov.push(format!("jump at t = {t} s (declared)"));
                Some(t)
            }
            (None, Some(a)) => {
                let t = detect_jump(time_s, &col(a)?.values);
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
        // Every lookup is done: the series are taken out of the trace (a channel both P_poi
        // and |i2| use is copied once) and scaled where they lie.
        let shared = matches!((&p_source, &current), (Source::Channel(a), Some((Source::Channel(b), _))) if a == b);
        let mut p_poi_pu = p_source.take(&mut owned, shared);
        p_poi_pu.iter_mut().for_each(|v| *v = *v * p_scale * sign);
        let mut i2_pu = current.map(|(source, scale)| {
            let mut v = source.take(&mut owned, false);
            v.iter_mut().for_each(|x| *x *= scale);
            v
        });
        let time_s = mapped_time.unwrap_or_else(|| std::mem::take(&mut owned.time_s));
        let mut p_poi_raw_pu = Vec::new();
        match (self.filter_ms.filter(|&t| t > 0.0), self.vendor_filtered) {
            (Some(ms), false) => {
                p_poi_raw_pu = p_poi_pu.clone();
                low_pass(&time_s, &mut p_poi_pu, ms * 1e-3);
                if let Some(i) = i2_pu.as_mut() {
                    low_pass(&time_s, i, ms * 1e-3);
                }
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
        Ok(Measured {
            time_s: std::sync::Arc::new(time_s),
            p_poi_pu,
            p_poi_raw_pu,
            i2_pu,
            q_poi_pu,
            v_poi_pu,
            v_alpha_beta,
            i_alpha_beta,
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
