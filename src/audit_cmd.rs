//! `gfmcheck audit`: flags to [`gfmcheck::audit`], progress on stderr (a bar on a terminal;
//! plain lines at most every 5 s when stderr is no terminal or `CI` is set), the closing
//! lines, the exit code.

use crate::cli::AuditArgs;
use anyhow::{bail, Context, Result};
use gfmcheck::audit::{self, AuditOptions, AuditOutcome, Campaign, Progress};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Most worker threads `--jobs` starts.
const MAX_JOBS: usize = 1024;

/// Runs the audit (or the merge); returns what to print on stdout and the exit code.
pub fn run(a: &AuditArgs) -> Result<(String, u8)> {
    if let Some(n) = a.jobs {
        if n == 0 {
            bail!("--jobs 0: give at least one worker thread");
        }
        if n > MAX_JOBS {
            bail!("--jobs {n}: at most {MAX_JOBS} worker threads (each holds a check's series; more than the cores only wait)");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("--jobs: the thread pool was already started")?;
    }
    let outcome = if !a.merge.is_empty() {
        audit::merge(&a.merge, &a.output)?
    } else {
        let Some(path) = &a.campaign else {
            bail!("name the campaign (a folder, a manifest .toml or a case sheet .csv), or --merge DIR…");
        };
        let mono = a.search.resolve();
        // The ranges of the search flags, before any test (each test also checks the ceiling
        // against its own I_th and declared I_max).
        mono.validate(gfmcheck::bound::BoundSettings::default().i_th_pu)?;
        let campaign = Campaign::load(path, Some(&a.output))?;
        let opts = AuditOptions {
            out_dir: a.output.clone(),
            formats: a.format.clone(),
            rules: a.rules.clone(),
            shard: a.shard.as_deref().map(parse_shard).transpose()?,
            force: a.force,
            mono,
        };
        let total = match opts.shard {
            Some((k, n)) if k >= 1 && k <= n => campaign.shard(k, n).len(),
            _ => campaign.tests.len(),
        };
        let reporter = Reporter::new(total);
        let out = audit::run(&campaign, &opts, &|p| reporter.report(p))?;
        reporter.finish();
        out
    };
    crate::output::note(&closing(&outcome, &a.output));
    Ok((counts(&outcome), outcome.exit_code))
}

/// `K/N` with 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let parsed = s
        .split_once('/')
        .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some((k, n)) if n >= 1 && k >= 1 && k <= n => Ok((k, n)),
        Some((0, n)) => bail!("--shard 0/{n}: K counts from 1 (for a 0-based index such as $JOB_COMPLETION_INDEX, pass $((JOB_COMPLETION_INDEX + 1))/{n})"),
        _ => bail!("--shard {s}: expected K/N with 1 ≤ K ≤ N, e.g. --shard 2/4"),
    }
}

fn counts(o: &AuditOutcome) -> String {
    let mut out = format!("{} tests\n", o.rows.len());
    for (c, n) in gfmcheck::audit::summary::counts(&o.rows) {
        out.push_str(&format!("{n:>6}  {c}\n"));
    }
    out
}

fn closing(o: &AuditOutcome, dir: &std::path::Path) -> String {
    let s = &o.stats;
    format!(
        "gfmcheck audit: {} tests: {} checked, {} unchanged (kept), {} errors; OCP solves {} \
         ({} from memory, {} from disk); {:.1} s (summed over threads: read {:.1} s, bound \
         {:.1} s, classify {:.1} s, render {:.1} s)\ngfmcheck audit: summary written to {}",
        s.tests,
        s.checked,
        s.unchanged,
        s.errors,
        s.cache.solved,
        s.cache.memory_hits,
        s.cache.disk_hits,
        s.wall_s,
        s.times.read_s,
        s.times.bound_s,
        s.times.classify_s,
        s.render_s,
        dir.join("summary.html").display()
    )
}

/// Progress on stderr: an indicatif bar on a terminal, else a line at most every 5 s.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    last: Mutex<Instant>,
}

impl Reporter {
    fn new(total: usize) -> Self {
        let terminal = std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
        let bar = terminal.then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} tests  {elapsed} elapsed, ~{eta} left  {msg}",
            ) {
                b.set_style(style);
            }
            b
        });
        Self {
            bar,
            last: Mutex::new(Instant::now()),
        }
    }

    fn report(&self, p: Progress) {
        if let Some(b) = &self.bar {
            b.set_position(p.done as u64);
            b.set_message(crate::output::for_terminal(&format!(
                "{}: {}",
                p.test_id, p.outcome
            )));
            return;
        }
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if p.done == p.total || last.elapsed() >= Duration::from_secs(5) {
            *last = Instant::now();
            crate::output::note(&format!(
                "gfmcheck audit: {}/{} tests ({}: {})",
                p.done, p.total, p.test_id, p.outcome
            ));
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
