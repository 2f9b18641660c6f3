//! Units and bases of mapped channels: power (MW, kW, W, Mvar, kvar, var, or pu) over the
//! declared power base, current (kA, A, or pu) over the rated current, RMS or peak, and the
//! space-vector magnitude of a three-phase set. Every conversion is recorded in provenance.

use super::*;

/// A quantity's physical units: name, flag, base flag and hint, and `(unit, factor)` pairs to
/// the base's unit (MW or kA).
pub(super) struct Units {
    pub(super) what: &'static str,
    pub(super) flag: &'static str,
    pub(super) base_hint: &'static str,
    pub(super) table: &'static [(&'static str, f64)],
}

pub(super) const POWER_UNITS: Units = Units {
    what: "power",
    flag: "`p_unit` MW|kW|W|pu",
    base_hint: "declare the plant rating with `p_base_mw`",
    table: &[
        ("mw", 1.0),
        ("kw", 1e-3),
        ("w", 1e-6),
        ("mvar", 1.0),
        ("kvar", 1e-3),
        ("var", 1e-6),
    ],
};
pub(super) const CURRENT_UNITS: Units = Units {
    what: "current",
    flag: "`i_unit` kA|A|pu",
    base_hint: "declare the rated current with `i_base_ka` (RMS)",
    table: &[("ka", 1.0), ("a", 1e-3)],
};

/// Factor from `unit` to the base's unit; `None` for pu; an error for no or unknown unit.
pub(super) fn physical_factor(file: &str, unit: &str, u: &Units) -> InputResult<Option<f64>> {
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
pub(super) fn positive_base(
    file: &str,
    base: Option<f64>,
    u: &Units,
    unit: &str,
) -> InputResult<f64> {
    base.filter(|b| *b > 0.0 && b.is_finite()).ok_or_else(|| {
        err(
            file,
            format!("{} in {} but no {} base", u.what, sanitize(unit), u.what),
            u.base_hint,
        )
    })
}

/// Units a channel name may carry at its end, normalised, with their spelling.
const UNITS_IN_NAMES: &[(&str, &str)] = &[
    ("pu", "pu"),
    ("mw", "MW"),
    ("kw", "kW"),
    ("mvar", "Mvar"),
    ("kvar", "kvar"),
    ("ka", "kA"),
    ("kv", "kV"),
];

/// The unit a channel's name ends with: in brackets (`P [MW]`, `I (kA)`) or as a suffix after
/// `_`, `.` or a space (`P_poi_pu`, `Ia kA`). Bare `W`, `A`, `V` are never inferred (`_a` is
/// as often a phase as an ampere).
pub(super) fn unit_in_name(name: &str) -> Option<&'static str> {
    let n = name.trim();
    let bracket = n
        .strip_suffix(']')
        .and_then(|s| s.rsplit_once('['))
        .or_else(|| n.strip_suffix(')').and_then(|s| s.rsplit_once('(')))
        .map(|(_, u)| u);
    let suffix = n.rsplit_once(['_', ' ', '.']).map(|(_, u)| u);
    [bracket, suffix].into_iter().flatten().find_map(|u| {
        let u = normalize_unit(u);
        UNITS_IN_NAMES
            .iter()
            .find(|(k, _)| *k == u)
            .map(|(_, s)| *s)
    })
}

pub(super) fn normalize_unit(u: &str) -> String {
    let u = u.trim().to_ascii_lowercase().replace(['.', ' '], "");
    if u == "pu" {
        "pu".into()
    } else {
        u
    }
}

pub(super) fn product_unit(v: &str, i: &str) -> String {
    match (normalize_unit(v).as_str(), normalize_unit(i).as_str()) {
        ("pu", "pu") => "pu".into(),
        ("kv", "ka") => "MW".into(),
        ("kv", "a") => "kW".into(),
        ("v", "a") => "W".into(),
        _ => String::new(),
    }
}

pub(super) fn power_scale(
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
