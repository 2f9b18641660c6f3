//! The two written campaign descriptions (docs/audit.md):
//!
//! - a **manifest** (TOML, `schema = "gfmcheck.campaign/1"`): campaign-wide `rules`,
//!   `conditions` and `map`; `[plants.<name>]` groups of shared defaults; `[[tests]]` entries,
//!   each a trace path or glob with its own `conditions` (a file, an inline table of the
//!   conditions-file schema, or a list of both), `rules` and `map`;
//! - a **case sheet** (CSV, one row per test): the columns `trace` (required), `id`, `plant`,
//!   `conditions`, `rules`, and any conditions-file key, bare (`scr`, `dtheta_deg`) or with its
//!   section (`network.scr`, `trace.map.p_poi`, or `map.p_poi`).
//!
//! Layers apply in order (campaign, plant, test; files before inline tables); every inline
//! declaration is parsed here, so a typo is an error naming the manifest or the sheet row.

use super::campaign::{check_id, within_root, Campaign, TestSpec};
use crate::declaration::Declaration;
use crate::error::{InputError, Location};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The manifest schema string this version reads.
pub const SCHEMA: &str = "gfmcheck.campaign/1";

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    schema: Option<String>,
    rules: Option<String>,
    conditions: Option<toml::Value>,
    map: Option<BTreeMap<String, String>>,
    #[serde(default)]
    plants: BTreeMap<String, Group>,
    #[serde(default)]
    tests: Vec<Entry>,
}

/// Settings shared by several tests (the campaign's, a plant's).
#[derive(Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
struct Group {
    rules: Option<String>,
    conditions: Option<toml::Value>,
    map: Option<BTreeMap<String, String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    id: Option<String>,
    plant: Option<String>,
    trace: String,
    rules: Option<String>,
    conditions: Option<toml::Value>,
    map: Option<BTreeMap<String, String>>,
}

impl Manifest {
    fn defaults(&self) -> Group {
        Group {
            rules: self.rules.clone(),
            conditions: self.conditions.clone(),
            map: self.map.clone(),
        }
    }
}

impl Entry {
    fn own(&self) -> Group {
        Group {
            rules: self.rules.clone(),
            conditions: self.conditions.clone(),
            map: self.map.clone(),
        }
    }
}

/// Loads a manifest (`.toml`) or a case sheet (any other extension is read as CSV).
pub fn load(path: &Path) -> Result<Campaign, InputError> {
    let name = path.display().to_string();
    let loaded = crate::trace::source::load(path)?;
    let text = String::from_utf8(loaded.bytes).map_err(|e| {
        InputError::new(
            &name,
            Some(Location::Byte(e.utf8_error().valid_up_to() as u64)),
            "not UTF-8 text",
            "a manifest or case sheet is UTF-8 text",
        )
    })?;
    let root = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let is_toml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    Ok(Campaign {
        tests: parse(&root, &name, &text, is_toml)?,
        root,
        source: path.to_path_buf(),
    })
}

/// The tests a manifest (`is_toml`) or a case sheet named `name` describes, paths resolved
/// against `root`.
pub fn parse(
    root: &Path,
    name: &str,
    text: &str,
    is_toml: bool,
) -> Result<Vec<TestSpec>, InputError> {
    if is_toml {
        manifest_tests(root, name, text)
    } else {
        sheet_tests(root, name, text)
    }
}

/// A group's conditions and map as layers: file paths and inline TOML texts.
fn layers(
    g: &Group,
    root: &Path,
    file: &str,
    at: &str,
) -> Result<(Vec<PathBuf>, Vec<String>), InputError> {
    let (mut files, mut inline) = (Vec::new(), Vec::new());
    let items: Vec<&toml::Value> = match &g.conditions {
        Some(toml::Value::Array(a)) => a.iter().collect(),
        Some(v) => vec![v],
        None => Vec::new(),
    };
    for v in items {
        match v {
            toml::Value::String(s) => files.push(within_root(root, s, file, at)?),
            toml::Value::Table(t) => inline.push(checked(&toml::Value::Table(t.clone()), file, at)?),
            _ => {
                return Err(InputError::new(
                    file,
                    None,
                    "`conditions` must be a file path, a table or a list of those",
                    "e.g. conditions = \"plant/defaults.toml\" or conditions = { test = { i_max_pu = 1.5 } }",
                )
                .at_key(at))
            }
        }
    }
    if let Some(map) = &g.map {
        let mut trace = toml::Table::new();
        let map: toml::Table = map
            .iter()
            .map(|(k, v)| (k.clone(), toml::Value::String(v.clone())))
            .collect();
        trace.insert("map".into(), toml::Value::Table(map));
        let mut doc = toml::Table::new();
        doc.insert("trace".into(), toml::Value::Table(trace));
        inline.push(checked(&toml::Value::Table(doc), file, at)?);
    }
    Ok((files, inline))
}

/// An inline declaration as TOML text, parsed once to report a typo where it was written.
fn checked(v: &toml::Value, file: &str, at: &str) -> Result<String, InputError> {
    let text = toml::to_string(v).map_err(|e| {
        InputError::new(
            file,
            None,
            format!("cannot write the table back: {e}"),
            "simplify it",
        )
        .at_key(at)
    })?;
    Declaration::parse(&format!("{file} ({at})"), &text)?;
    Ok(text)
}

fn manifest_tests(root: &Path, file: &str, text: &str) -> Result<Vec<TestSpec>, InputError> {
    let m: Manifest = toml::from_str(text).map_err(|e| {
        let spans = crate::toml_spans::Spans::parse(text);
        spans.error(file, &e, "see the manifest schema in docs/audit.md")
    })?;
    if let Some(s) = m.schema.as_deref().filter(|s| *s != SCHEMA) {
        return Err(InputError::new(
            file,
            None,
            format!("schema `{s}` is not one this version reads"),
            format!("use schema = \"{SCHEMA}\""),
        )
        .at_key("schema"));
    }
    let (camp_files, camp_inline) = layers(&m.defaults(), root, file, "conditions")?;
    let mut tests = Vec::new();
    for (k, e) in m.tests.iter().enumerate() {
        let at = format!("tests[{k}]");
        let plant_name = e.plant.clone().unwrap_or_default();
        let plant = match e.plant.as_deref() {
            Some(p) => Some(m.plants.get(p).ok_or_else(|| {
                InputError::new(
                    file,
                    None,
                    format!("plant `{p}` has no [plants.{p}] table"),
                    "add the table (it may be empty) or fix the name",
                )
                .at_key(format!("{at}.plant"))
            })?),
            None => None,
        };
        let (p_files, p_inline) = match plant {
            Some(g) => layers(g, root, file, &format!("plants.{plant_name}"))?,
            None => Default::default(),
        };
        let (t_files, t_inline) = layers(&e.own(), root, file, &at)?;
        let rules = e
            .rules
            .clone()
            .or_else(|| plant.and_then(|g| g.rules.clone()))
            .or_else(|| m.rules.clone())
            .map(|r| pack_arg(root, &r));
        let traces = expand(root, &e.trace, file, &format!("{at}.trace"))?;
        let glob = traces.len() != 1 || is_glob(&e.trace);
        for trace in traces {
            // A glob's matches are named by their path under the root (without extension),
            // so that `plant/*/trace.csv` gives distinct ids.
            let stem = if glob {
                trace
                    .strip_prefix(root)
                    .unwrap_or(&trace)
                    .with_extension("")
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join("/")
            } else {
                trace
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            };
            let id = match (&e.id, glob) {
                (Some(id), false) => id.clone(),
                (Some(id), true) => format!("{id}/{stem}"),
                (None, _) if plant_name.is_empty() => stem,
                (None, _) => format!("{plant_name}/{stem}"),
            };
            check_id(&id, file).map_err(|x| x.at_key(format!("{at}.id")))?;
            tests.push(TestSpec {
                id,
                plant: plant_name.clone(),
                trace,
                conditions_files: [&camp_files, &p_files, &t_files]
                    .into_iter()
                    .flatten()
                    .cloned()
                    .collect(),
                inline: [&camp_inline, &p_inline, &t_inline]
                    .into_iter()
                    .flatten()
                    .cloned()
                    .collect(),
                rules: rules.clone(),
                declared_at: format!("{file} ({at})"),
                problem: None,
            });
        }
    }
    Ok(tests)
}

fn is_glob(s: &str) -> bool {
    s.contains(['*', '?', '['])
}

/// A trace path, or every file a glob matches (sorted), inside the root.
fn expand(root: &Path, pattern: &str, file: &str, at: &str) -> Result<Vec<PathBuf>, InputError> {
    if !is_glob(pattern) {
        return Ok(vec![within_root(root, pattern, file, at)?]);
    }
    within_root(root, pattern, file, at)?;
    let full = root.join(pattern).display().to_string();
    let bad = |why: String| {
        InputError::new(file, None, why, "write a glob such as \"plant-a/*.csv\"").at_key(at)
    };
    let paths = glob::glob(&full).map_err(|e| bad(format!("`{pattern}` is no glob: {e}")))?;
    let mut out = Vec::new();
    for p in paths.flatten().filter(|p| p.is_file()) {
        let rel = p.strip_prefix(root).unwrap_or(&p).display().to_string();
        out.push(within_root(root, &rel, file, at)?);
    }
    out.sort();
    if out.is_empty() {
        return Err(bad(format!("the glob `{pattern}` matches no file")));
    }
    Ok(out)
}

/// A pack argument: a path relative to the root when it names a file there, else as given
/// (a built-in id).
fn pack_arg(root: &Path, r: &str) -> String {
    let p = root.join(r);
    if p.is_file() {
        p.display().to_string()
    } else {
        r.to_string()
    }
}

/// Bare case-sheet columns and the conditions-file section each belongs to.
const SECTIONS: &[(&str, &[&str])] = &[
    (
        "test",
        &[
            "dtheta_deg",
            "jump_time_s",
            "i_max_pu",
            "i_th_pu",
            "measurement_point",
        ],
    ),
    (
        "network",
        &["scr", "xr", "l2_pu", "r2_pu", "zg", "f_nom_hz"],
    ),
    (
        "operating_point",
        &["p_pre_pu", "q_pre_pu", "pq_ref", "p_ref", "q_ref"],
    ),
    (
        "trace",
        &[
            "p_unit",
            "i_unit",
            "p_base_mw",
            "i_base_ka",
            "peak_base",
            "i_values_peak",
            "sign",
            "filter_ms",
            "vendor_filtered",
            "no_current",
        ],
    ),
];

/// The section path of a case-sheet column (`scr` → `network.scr`, `map.p_poi` →
/// `trace.map.p_poi`), `None` for an unknown bare name.
fn column_path(col: &str) -> Option<Vec<String>> {
    if let Some(ch) = col.strip_prefix("map.") {
        return Some(vec!["trace".into(), "map".into(), ch.into()]);
    }
    if col.contains('.') {
        return Some(col.split('.').map(str::to_string).collect());
    }
    SECTIONS
        .iter()
        .find(|(_, keys)| keys.contains(&col))
        .map(|(s, _)| vec![s.to_string(), col.to_string()])
}

fn sheet_tests(root: &Path, file: &str, text: &str) -> Result<Vec<TestSpec>, InputError> {
    let mut rd = csv::ReaderBuilder::new()
        .flexible(false)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let err = |line: Option<u64>, msg: String, fix: &str| {
        InputError::new(file, line.map(|l| Location::Line(l as usize)), msg, fix)
    };
    let headers = rd
        .headers()
        .map_err(|e| {
            err(
                Some(1),
                format!("cannot read the header: {e}"),
                "a case sheet is CSV with a header row",
            )
        })?
        .clone();
    let fixed = ["trace", "id", "plant", "conditions", "rules"];
    if !headers.iter().any(|h| h == "trace") {
        return Err(err(
            Some(1),
            "no `trace` column".into(),
            "add a `trace` column: the trace file of each test, relative to the sheet",
        ));
    }
    let mut paths = Vec::new();
    for h in headers.iter().filter(|h| !fixed.contains(h)) {
        paths.push(column_path(h).ok_or_else(|| {
            err(
                Some(1),
                format!("column `{h}` is no conditions key"),
                "use a conditions-file key, bare (scr, dtheta_deg, i_max_pu, p_pre_pu, …) or with its section (network.scr, trace.map.p_poi); see docs/audit.md",
            )
        })?);
    }
    let mut tests = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line());
            err(
                line,
                format!("unreadable row: {e}"),
                "every row has the header's columns",
            )
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        let at = format!("row at line {line}");
        let get = |k: &str| {
            headers
                .iter()
                .position(|h| h == k)
                .and_then(|i| rec.get(i))
                .filter(|v| !v.is_empty())
        };
        let trace_rel = get("trace").ok_or_else(|| {
            err(
                Some(line),
                "empty `trace`".into(),
                "name the test's trace file",
            )
        })?;
        let trace = within_root(root, trace_rel, file, &at)?;
        let plant = get("plant").unwrap_or("").to_string();
        let stem = trace
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let id = match get("id") {
            Some(id) => id.to_string(),
            None if plant.is_empty() => stem,
            None => format!("{plant}/{stem}"),
        };
        check_id(&id, file).map_err(|e| e.at_key(at.clone()))?;
        let mut doc = toml::Table::new();
        let columns = headers.iter().filter(|h| !fixed.contains(h));
        for ((h, path), v) in columns.zip(&paths).map(|(h, p)| ((h, p), get(h))) {
            let Some(v) = v else { continue };
            insert(&mut doc, path, typed(h, v));
        }
        let inline = if doc.is_empty() {
            Vec::new()
        } else {
            vec![checked(&toml::Value::Table(doc), file, &at)?]
        };
        let conditions_files = match get("conditions") {
            Some(c) => vec![within_root(root, c, file, &at)?],
            None => Vec::new(),
        };
        tests.push(TestSpec {
            id,
            plant,
            trace,
            conditions_files,
            inline,
            rules: get("rules").map(|r| pack_arg(root, r)),
            declared_at: format!("{file} ({at})"),
            problem: None,
        });
    }
    Ok(tests)
}

/// A cell as a TOML value: channel names stay strings; numbers are floats; `true`/`false`.
fn typed(column: &str, v: &str) -> toml::Value {
    if column.starts_with("map.") || column.starts_with("trace.map.") {
        return toml::Value::String(v.into());
    }
    match v {
        "true" => toml::Value::Boolean(true),
        "false" => toml::Value::Boolean(false),
        _ => match v.parse::<f64>() {
            Ok(x) => toml::Value::Float(x),
            Err(_) => toml::Value::String(v.into()),
        },
    }
}

fn insert(doc: &mut toml::Table, path: &[String], v: toml::Value) {
    match path {
        [] => {}
        [last] => {
            doc.insert(last.clone(), v);
        }
        [head, rest @ ..] => {
            let e = doc
                .entry(head.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let toml::Value::Table(t) = e {
                insert(t, rest, v);
            }
        }
    }
}
