//! Measurement settings a pack fixes ([`MeasureOverrides`]): collected from `[measurement]`
//! and the criteria's parameters, first value wins; a conflict at the pack's own nominal
//! frequency is a load error (reported by `validate`).

use super::*;

/// Measurement settings a pack asks for; apply them to the `MeasureSpec` (and the mapping)
/// before measuring, so that the metrics mean what the pack says. `None`: the pack says
/// nothing, keep the default.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct MeasureOverrides {
    /// `[measurement].pre_window_s` length (s) → `MeasureSpec::pre_window_s`.
    pub pre_window_s: Option<f64>,
    /// `opposing_direction.exempt_initial` (s) → `MeasureSpec::initial_window_s`.
    pub initial_window_s: Option<f64>,
    /// `opposing_direction`/`rise_time` `exempt_initial` (s) → `MeasureSpec::exempt_s`.
    pub exempt_s: Option<f64>,
    /// `peak_opposing_change.window` (s) → `MeasureSpec::peak_window_s`.
    pub peak_window_s: Option<f64>,
    /// `sustained_displacement.band_pu` → `MeasureSpec::displaced_band_pu`.
    pub displaced_band_pu: Option<f64>,
    /// `settles_to_pre.band_pu` → `MeasureSpec::settle_band_pu`.
    pub settle_band_pu: Option<f64>,
    /// `no_momentary_cessation.i_min_pu` → `MeasureSpec::cessation_pu`.
    pub cessation_pu: Option<f64>,
    /// `[measurement].filter`: `Some(0.0)` no filter, `Some(τ)` first-order low-pass (s) →
    /// `MappingSpec::filter_ms = τ·1000`.
    pub filter_tau_s: Option<f64>,
    /// `[measurement].t0`.
    pub t0: Option<T0Mode>,
    /// `[measurement].emt_delay_s` (s).
    pub emt_delay_s: Option<f64>,
}

impl MeasureOverrides {
    /// Writes the `MeasureSpec` fields this pack fixes.
    pub fn apply(&self, spec: &mut MeasureSpec) {
        use crate::declaration::set;
        set(&mut spec.pre_window_s, self.pre_window_s);
        set(&mut spec.initial_window_s, self.initial_window_s);
        set(&mut spec.exempt_s, self.exempt_s);
        set(&mut spec.peak_window_s, self.peak_window_s);
        set(&mut spec.displaced_band_pu, self.displaced_band_pu);
        set(&mut spec.settle_band_pu, self.settle_band_pu);
        set(&mut spec.cessation_pu, self.cessation_pu);
    }
}

/// The pack's measurement settings at `f_nom_hz`, first value wins; the second element is the
/// first conflict found: (criterion index, message).
pub(super) fn collect_overrides(
    doc: &PackFile,
    f_nom_hz: f64,
) -> (MeasureOverrides, Option<(usize, String)>) {
    let meas = &doc.measurement;
    let mut o = MeasureOverrides {
        pre_window_s: meas.pre_window_s.map(|[a, b]| b - a),
        filter_tau_s: meas.filter.map(|f| match f.kind {
            FilterKind::None => 0.0,
            FilterKind::Lowpass1 => f.tau_s.unwrap_or(0.0),
        }),
        t0: meas.t0,
        emt_delay_s: meas.emt_delay_s,
        ..MeasureOverrides::default()
    };
    let mut owners: HashMap<&'static str, usize> = HashMap::new();
    let mut conflict = None;
    let secs = |q: Option<Quantity>| q.and_then(|q| q.seconds(f_nom_hz));
    for (i, c) in doc.criteria.iter().enumerate() {
        let wants: Vec<(&'static str, Option<f64>)> = match c.metric {
            Metric::OpposingDirection => {
                let p = params_of::<DirectionParams>(c);
                vec![
                    ("initial_window_s", secs(p.exempt_initial)),
                    ("exempt_s", secs(p.exempt_initial)),
                ]
            }
            Metric::RiseTime => vec![("exempt_s", secs(params_of::<RiseParams>(c).exempt_initial))],
            Metric::PeakOpposingChange => {
                vec![("peak_window_s", secs(params_of::<PeakParams>(c).window))]
            }
            Metric::SustainedDisplacement => {
                vec![("displaced_band_pu", params_of::<SustainParams>(c).band_pu)]
            }
            Metric::SettlesToPre => vec![("settle_band_pu", params_of::<SettleParams>(c).band_pu)],
            Metric::NoMomentaryCessation => {
                vec![("cessation_pu", params_of::<CessationParams>(c).i_min_pu)]
            }
            _ => Vec::new(),
        };
        for (field, v) in wants {
            let Some(v) = v else { continue };
            let slot = override_slot(&mut o, field);
            match *slot {
                None => {
                    *slot = Some(v);
                    owners.insert(field, i);
                }
                Some(old) if (old - v).abs() > 1e-12 * old.abs().max(1.0) && conflict.is_none() => {
                    let first = owners
                        .get(field)
                        .map_or(String::new(), |&j| doc.criteria[j].id.clone());
                    conflict = Some((
                        i,
                        format!(
                            "criterion `{}` sets {field} = {} but criterion `{first}` set {}",
                            c.id,
                            num(v),
                            num(old)
                        ),
                    ));
                }
                Some(_) => {}
            }
        }
    }
    (o, conflict)
}

pub(super) fn override_slot<'a>(o: &'a mut MeasureOverrides, field: &str) -> &'a mut Option<f64> {
    match field {
        "initial_window_s" => &mut o.initial_window_s,
        "exempt_s" => &mut o.exempt_s,
        "peak_window_s" => &mut o.peak_window_s,
        "displaced_band_pu" => &mut o.displaced_band_pu,
        "settle_band_pu" => &mut o.settle_band_pu,
        _ => &mut o.cessation_pu,
    }
}

/// A criterion's typed parameters, defaults on error (only called after validation).
pub(super) fn params_of<T: serde::de::DeserializeOwned + Default>(c: &Criterion) -> T {
    toml::Value::Table(c.params.clone())
        .try_into()
        .unwrap_or_default()
}
