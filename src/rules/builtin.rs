//! The rule packs shipped inside the binary (`rules/*.toml`), by id. Nothing here parses them.

/// The packs shipped inside the binary: (id, file name, text).
const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "two-tier",
        "two-tier.toml",
        include_str!("../../rules/two-tier.toml"),
    ),
    (
        "ercot-ags-esr",
        "ercot-ags-esr.toml",
        include_str!("../../rules/ercot-ags-esr.toml"),
    ),
    (
        "aemo-gfm",
        "aemo-gfm.toml",
        include_str!("../../rules/aemo-gfm.toml"),
    ),
    (
        "miso-bpm015",
        "miso-bpm015.toml",
        include_str!("../../rules/miso-bpm015.toml"),
    ),
    (
        "rte-dycov-envelope",
        "rte-dycov-envelope.toml",
        include_str!("../../rules/rte-dycov-envelope.toml"),
    ),
];

/// A shipped pack by id: `(file name, TOML text)`; `None` for an unknown id.
pub fn builtin(id: &str) -> Option<(&'static str, &'static str)> {
    BUILTIN
        .iter()
        .find(|(i, _, _)| *i == id)
        .map(|(_, file, text)| (*file, *text))
}

/// Ids of the shipped packs, default first.
pub fn builtin_list() -> Vec<&'static str> {
    BUILTIN.iter().map(|(id, _, _)| *id).collect()
}
