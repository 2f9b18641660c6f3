//! What a campaign is: its tests, each with a trace, its conditions layers and its pack, all
//! resolved against the campaign root. Three descriptions load into the same [`Campaign`]:
//! the directory convention (here), a TOML manifest and a CSV case sheet
//! ([`super::manifest`]). Loading checks the description (ids, paths, declarations); it reads
//! no trace and solves nothing. A test whose trace cannot be pinned down (no file, several
//! candidates) is still a test: its problem travels with it and becomes its result row.

use crate::declaration::Declaration;
use crate::error::InputError;
use serde::Serialize;
use std::path::{Component, Path, PathBuf};

/// The per-test conditions file of the directory convention (and a plant's shared defaults).
pub const CONDITIONS_FILE: &str = "conditions.toml";

/// One test of a campaign.
#[derive(Debug, Clone, Serialize)]
pub struct TestSpec {
    /// `<plant>/<test>` (directory convention) or the manifest's id; unique in the campaign.
    pub id: String,
    /// The plant (unit, model revision) the test belongs to; groups the summary.
    pub plant: String,
    /// The trace file (root-relative paths joined to the root).
    pub trace: PathBuf,
    /// Conditions files applied in order (shared defaults first).
    pub conditions_files: Vec<PathBuf>,
    /// Inline declarations (manifest tables, case-sheet columns) as TOML text, applied after
    /// the files.
    pub inline: Vec<String>,
    /// The rule pack: a path (resolved against the root) or a built-in id; `None`: the
    /// campaign's default.
    pub rules: Option<String>,
    /// Where the test was described (`MANIFEST:line`, a sheet row, a folder).
    pub declared_at: String,
    /// A problem found while describing the test (it becomes the test's error row).
    #[serde(skip)]
    pub problem: Option<InputError>,
}

impl TestSpec {
    /// The inline declarations, parsed (they were checked when the campaign was loaded).
    pub fn declarations(&self) -> Result<Vec<Declaration>, InputError> {
        self.inline
            .iter()
            .map(|t| Declaration::parse(&self.declared_at, t))
            .collect()
    }
}

/// A loaded campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// The root every relative path is resolved against.
    pub root: PathBuf,
    /// What described it (the folder, the manifest or the sheet).
    pub source: PathBuf,
    /// The tests, sorted by id.
    pub tests: Vec<TestSpec>,
}

impl Campaign {
    /// Loads `path`: a folder (the directory convention, or the `campaign.toml` /
    /// `campaign.csv` manifest it holds), a `.toml` manifest or a `.csv` case sheet.
    /// `exclude` is a folder never taken for a plant (the output folder).
    pub fn load(path: &Path, exclude: Option<&Path>) -> Result<Campaign, InputError> {
        let name = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| {
            InputError::new(
                &name,
                None,
                format!("cannot open the campaign: {e}"),
                "name a campaign folder, a manifest (.toml) or a case sheet (.csv)",
            )
        })?;
        let mut c = if meta.is_dir() {
            let manifest = ["campaign.toml", "campaign.csv"]
                .iter()
                .map(|f| path.join(f))
                .find(|p| p.is_file());
            match manifest {
                Some(m) => super::manifest::load(&m)?,
                None => from_folders(path, exclude)?,
            }
        } else {
            super::manifest::load(path)?
        };
        c.tests.sort_by(|a, b| a.id.cmp(&b.id));
        if let Some(w) = c.tests.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(InputError::new(
                &c.source.display().to_string(),
                None,
                format!(
                    "test id `{}` is used twice ({} and {})",
                    w[0].id, w[0].declared_at, w[1].declared_at
                ),
                "give each test its own id",
            ));
        }
        if c.tests.is_empty() {
            return Err(InputError::new(
                &name,
                None,
                "the campaign holds no test",
                "the directory convention is CAMPAIGN/<plant>/<test>/ holding one trace and \
                 conditions.toml (docs/audit.md)",
            ));
        }
        Ok(c)
    }

    /// The tests of shard `k` of `n` (1-based): every `n`-th test in id order, starting at
    /// the `k`-th. Deterministic: the same campaign gives the same shards on every machine.
    pub fn shard(&self, k: usize, n: usize) -> Vec<&TestSpec> {
        self.tests
            .iter()
            .enumerate()
            .filter(|(i, _)| i % n == k - 1)
            .map(|(_, t)| t)
            .collect()
    }
}

/// Resolves `rel` (as written in `file`) against `root`, refusing a path that leaves the
/// root (`..`, an absolute path elsewhere, a link pointing outside).
pub fn within_root(root: &Path, rel: &str, file: &str, key: &str) -> Result<PathBuf, InputError> {
    let escape = |why: &str| {
        InputError::new(
            file,
            None,
            format!("`{rel}` {why}"),
            "campaign paths are relative to the campaign root and stay inside it; move the \
             file into the campaign",
        )
        .at_key(key)
    };
    let p = Path::new(rel);
    if p.components().any(|c| matches!(c, Component::ParentDir)) {
        return Err(escape("leaves the campaign root (`..`)"));
    }
    let joined = if p.is_absolute() {
        p.to_path_buf()
    } else {
        root.join(p)
    };
    let root_c = root
        .canonicalize()
        .map_err(|_| escape("has no root to resolve in"))?;
    // A file that does not exist yet is the test's problem, found when it is read; a link
    // that exists is followed to see where it goes.
    if let Ok(real) = joined.canonicalize() {
        if !real.starts_with(&root_c) {
            return Err(escape(&format!(
                "resolves to {}, outside the campaign root {}",
                real.display(),
                root_c.display()
            )));
        }
    } else if p.is_absolute() && !p.starts_with(root) && !p.starts_with(&root_c) {
        return Err(escape("is outside the campaign root"));
    }
    Ok(joined)
}

/// Checks a test id: `/`-separated names, none empty, `.` or `..`, no control characters or
/// backslashes (the id names the test's report files).
pub fn check_id(id: &str, file: &str) -> Result<(), InputError> {
    let bad = id.is_empty()
        || id.len() > 512
        || id.split('/').any(|c| c.is_empty() || c == "." || c == "..")
        || id
            .chars()
            .any(|ch| ch.is_control() || ch == '\\' || ch == ':');
    if bad {
        return Err(InputError::new(
            file,
            None,
            format!("test id `{id}` cannot name a report file"),
            "use names of letters, digits, `-`, `_`, `.` and spaces, separated by `/`",
        )
        .at_key("id"));
    }
    Ok(())
}

/// File extensions that can be a test's trace, in the order one is preferred when a folder
/// holds a multi-file trace (`.inf` over its `.out`, `.cfg` over its `.dat`).
const TRACE_EXTENSIONS: &[&str] = &["inf", "cfg", "cff", "mcap", "csv", "txt", "out", "dat"];

/// The directory convention: `ROOT/<plant>/<test>/` holding one trace and `conditions.toml`,
/// with optional shared defaults in `ROOT/<plant>/conditions.toml`. Hidden folders and
/// `exclude` are skipped.
fn from_folders(root: &Path, exclude: Option<&Path>) -> Result<Campaign, InputError> {
    let exclude = exclude.and_then(planned_path);
    let refuse = |why: &str| {
        Err(InputError::new(
            &root.display().to_string(),
            None,
            why,
            "write the outputs elsewhere, or into a new subfolder of the campaign (-o CAMPAIGN/audit)",
        ))
    };
    if let (Some(e), Some(r)) = (&exclude, root.canonicalize().ok()) {
        match e.strip_prefix(&r).map(|rel| rel.components().count()) {
            Ok(0) => {
                return refuse(
                    "the output folder is the campaign folder: its reports would be read as plants",
                )
            }
            Ok(1) if holds_tests(e) => return refuse(
                "the output folder is a plant folder of the campaign: its tests would be skipped",
            ),
            Ok(2..) => {
                return refuse(
                    "the output folder is inside a plant or test folder of the campaign: those \
                     tests would be skipped, and a rerun would read the outputs as tests",
                )
            }
            _ => {}
        }
    }
    let skip = |p: &Path| {
        let hidden = p
            .file_name()
            .and_then(|n| n.to_str())
            .is_none_or(|n| n.starts_with('.'));
        hidden
            || exclude
                .as_deref()
                .is_some_and(|e| p.canonicalize().ok().as_deref() == Some(e))
    };
    let mut tests = Vec::new();
    for plant_dir in subfolders(root)?.into_iter().filter(|p| !skip(p)) {
        let plant = file_name(&plant_dir);
        let defaults = plant_dir.join(CONDITIONS_FILE);
        for test_dir in subfolders(&plant_dir)?.into_iter().filter(|p| !skip(p)) {
            let id = format!("{plant}/{}", file_name(&test_dir));
            let folder = test_dir.display().to_string();
            let own = test_dir.join(CONDITIONS_FILE);
            let conditions_files: Vec<PathBuf> = [&defaults, &own]
                .into_iter()
                .filter(|p| p.is_file())
                .cloned()
                .collect();
            let (trace, problem) = match pick_trace(&test_dir) {
                Ok(t) => (t, None),
                Err(e) => (test_dir.clone(), Some(e)),
            };
            let problem = problem.or_else(|| check_id(&id, &folder).err());
            tests.push(TestSpec {
                id,
                plant: plant.clone(),
                trace,
                conditions_files,
                inline: Vec::new(),
                rules: None,
                declared_at: folder,
                problem,
            });
        }
    }
    Ok(Campaign {
        root: root.to_path_buf(),
        source: root.to_path_buf(),
        tests,
    })
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The entries of `dir` that `keep` accepts, sorted.
fn entries(dir: &Path, keep: fn(&Path) -> bool) -> Result<Vec<PathBuf>, InputError> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| {
            InputError::new(
                &dir.display().to_string(),
                None,
                format!("cannot list the folder: {e}"),
                "check the campaign folder's permissions",
            )
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| keep(p))
        .collect();
    out.sort();
    Ok(out)
}

/// `p` made absolute with its links resolved, also when it does not exist yet (its nearest
/// existing ancestor resolved, the rest appended).
fn planned_path(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let (parent, name) = (p.parent()?, p.file_name()?);
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    Some(planned_path(parent)?.join(name))
}

/// A folder that is a plant's (shared conditions, or a test folder with its conditions) and
/// not a previous audit's output.
fn holds_tests(dir: &Path) -> bool {
    !dir.join(super::results::RESULTS_JSONL).is_file()
        && (dir.join(CONDITIONS_FILE).is_file()
            || subfolders(dir)
                .unwrap_or_default()
                .iter()
                .any(|t| t.join(CONDITIONS_FILE).is_file()))
}

fn subfolders(dir: &Path) -> Result<Vec<PathBuf>, InputError> {
    entries(dir, Path::is_dir)
}

/// The one trace in a test folder: files with a trace extension, a multi-file trace counted
/// once (its `.inf` or `.cfg`).
fn pick_trace(dir: &Path) -> Result<PathBuf, InputError> {
    let files = entries(dir, Path::is_file)?;
    let ext = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default()
    };
    let has = |e: &str| files.iter().any(|f| ext(f) == e);
    let candidates: Vec<&PathBuf> = files
        .iter()
        .filter(|f| TRACE_EXTENSIONS.contains(&ext(f).as_str()))
        .filter(|f| {
            let companion = (ext(f) == "out" && has("inf")) || (ext(f) == "dat" && has("cfg"));
            !companion
        })
        .collect();
    match candidates.as_slice() {
        [one] => Ok((*one).clone()),
        [] => Err(InputError::new(
            &dir.display().to_string(),
            None,
            "no trace in the test folder",
            format!(
                "put the test's trace (.{}) beside its conditions.toml",
                TRACE_EXTENSIONS.join(", .")
            ),
        )),
        many => Err(InputError::new(
            &dir.display().to_string(),
            None,
            format!(
                "{} candidate traces: {}",
                many.len(),
                many.iter()
                    .map(|p| file_name(p))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            "keep one trace per test folder, or describe the campaign with a manifest \
             (docs/audit.md)",
        )),
    }
}
