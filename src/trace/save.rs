//! Writing a trace in any format the readers take, beside the `[trace]` lines of a
//! conditions file that map its P_poi and |i2| channels back (`gfmcheck simulate`, the
//! synthetic campaign). Each writer is its format module's own; this module only picks one
//! by the output's extension and names the channels the way that reader will.

use super::{comtrade, delimited, mcap, pscad, Trace};
use std::path::{Path, PathBuf};

/// Output formats, chosen by extension: `.csv`, `.inf` (PSCAD, with its `.out` files),
/// `.cfg` (COMTRADE 2013 FLOAT32 with its `.dat`), `.mcap` (JSON messages on topic `poi`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SaveFormat {
    /// Comma-separated text.
    Csv,
    /// PSCAD `.inf` + `.out`.
    Pscad,
    /// COMTRADE `.cfg` + `.dat`.
    Comtrade,
    /// MCAP with JSON messages.
    Mcap,
}

/// Topic of MCAP output.
pub const MCAP_TOPIC: &str = "poi";

impl SaveFormat {
    /// The format for `path`'s extension, `None` for any other.
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "csv" => Self::Csv,
            "inf" => Self::Pscad,
            "cfg" => Self::Comtrade,
            "mcap" => Self::Mcap,
            _ => return None,
        })
    }

    /// How the format's reader names channel `name` of unit `unit`.
    pub fn channel_ref(self, name: &str, unit: &str) -> String {
        match self {
            Self::Csv if !unit.is_empty() => format!("{name} [{unit}]"),
            Self::Csv | Self::Comtrade => name.to_string(),
            Self::Pscad => format!("Main:{name}"),
            Self::Mcap => format!("{MCAP_TOPIC}.{name}"),
        }
    }

    /// `[trace]` lines mapping each `(key, channels)` (all per unit, e.g. `("p_poi",
    /// "P_POI")`; a list key's channels comma-separated, `("v_abc", "VA,VB,VC")`), plus what
    /// the format needs to read back (MCAP carries no units and names its time field).
    pub fn trace_lines(self, channels: &[(&str, &str)]) -> String {
        let pairs: Vec<String> = channels
            .iter()
            .map(|(key, names)| {
                let refs: Vec<String> = names
                    .split(',')
                    .map(|n| self.channel_ref(n, "pu"))
                    .collect();
                format!("{key} = \"{}\"", refs.join(","))
            })
            .collect();
        let map = format!("map = {{ {} }}", pairs.join(", "));
        match self {
            Self::Mcap => {
                format!("{map}\np_unit = \"pu\"\ni_unit = \"pu\"\nmcap_time_field = \"t\"")
            }
            _ => map,
        }
    }
}

/// Writes `trace` to `path` in `format` (companion files beside it, named from its stem);
/// returns every file written.
pub fn save(path: &Path, trace: &Trace, format: SaveFormat) -> std::io::Result<Vec<PathBuf>> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("trace");
    let mut files = Vec::new();
    let mut put = |p: PathBuf, bytes: &[u8]| {
        std::fs::write(&p, bytes)?;
        files.push(p);
        Ok::<_, std::io::Error>(())
    };
    match format {
        SaveFormat::Csv => put(path.into(), delimited::write(trace, ',', false).as_bytes())?,
        SaveFormat::Pscad => {
            let (inf, outs) = pscad::write(trace, stem);
            put(path.into(), inf.as_bytes())?;
            for (name, text) in outs {
                put(dir.join(name), text.as_bytes())?;
            }
        }
        SaveFormat::Comtrade => {
            let (cfg, dat) = comtrade::write(trace, stem, comtrade::DatFormat::Float32);
            put(path.into(), cfg.as_bytes())?;
            put(path.with_extension("dat"), &dat)?;
        }
        SaveFormat::Mcap => put(path.into(), &mcap::write_json(trace, MCAP_TOPIC, true))?,
    }
    Ok(files)
}
