//! The bound and I_mono settings a check ran with that are not the defaults
//! ([`BoundSettings::default`], [`MonoSettings::default`]), set by the conditions file's
//! `[bound]` section or by flags. The class rests on them (a `dip_tol_pu` of 0.5
//! hides every dip, a coarse `step_s` moves I_mono), so the verdict lists them as a finding
//! beside the class, for a reviewer to check they are justified. I_th is a test condition,
//! declared with the test, and is left out. This module classifies nothing.

use crate::bound::BoundSettings;
use crate::mono::MonoSettings;
use crate::verdict::{Finding, FindingKind};
use serde_json::Value;

/// The finding, `None` when every setting is its default.
pub(super) fn non_default(bound: &BoundSettings, mono: &MonoSettings) -> Option<Finding> {
    // The horizon as used (3·τ_sync when unset), so that stating the default is no change.
    let used = |b: &BoundSettings| BoundSettings {
        i_th_pu: bound.i_th_pu,
        horizon_s: Some(b.horizon()),
        ..b.clone()
    };
    let mut changed = differences(&used(bound), &used(&BoundSettings::default()));
    changed.extend(differences(mono, &MonoSettings::default()));
    (!changed.is_empty()).then(|| Finding {
        finding: FindingKind::NonDefaultSettings,
        text: format!(
            "the bound and its I_mono search ran with settings away from their defaults: {}. \
             The class rests on them: check that each is justified for this test.",
            changed.join(", ")
        ),
    })
}

/// `key = value (default d)` for every field of `a` that differs from `b`'s.
fn differences<T: serde::Serialize>(a: &T, b: &T) -> Vec<String> {
    let (Ok(Value::Object(a)), Ok(Value::Object(b))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    else {
        return Vec::new();
    };
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(*v))
        .map(|(k, v)| {
            let d = b
                .get(k)
                .map_or_else(|| "none".to_string(), Value::to_string);
            format!("{k} = {v} (default {d})")
        })
        .collect()
}
