//! Command-line arguments (clap). The settings groups are the library's own declaration types
//! (`gfmcheck::declaration`, with clap derived behind the `cli` feature), so a flag and its
//! conditions-file key are one field; this module only adds what has no file counterpart.
//! Defaults live in the library and are only quoted in the help text. Arg ids are the library
//! field names, which is how error messages naming a field are mapped back to flags.

use crate::table::Format;
use clap::{Args, Parser, Subcommand};
use gfmcheck::declaration::{
    BoundSection, Declaration, NetworkSection, OperatingPointSection, ReadSection, Resolved,
    TestSection, TraceSection,
};
use gfmcheck::mono::MonoSettings;
use std::path::PathBuf;

const EXIT_CODES: &str = "Exit codes: 0 success (check: no finding against the unit, i.e. \
compliant, or physical_limitation, whose only misses are the Proposition-1 geometric dip); 1 check found something (insufficient_margin, control_deficiency, \
data_inconsistent, or a failed criterion); 2 bad input or usage (the message names the file or \
flag, the place and the fix); 3 the optimisation was not solved (its numbers are not reported), \
or a check is inconclusive (no verdict; the numbers it could read are reported).";

/// Help heading of the input, pack and report flags.
const IO: &str = "Input and output";

/// Examples of `gfmcheck check --help`.
const CHECK_EXAMPLES: &str = "Examples:
  gfmcheck check trace.csv --conditions test.toml --format html -o report.html
  gfmcheck check run.inf --i-max 1.3 --dtheta -25 --scr 3 --xr 6 --p-pre 1 --rules ercot-ags-esr
  gfmcheck check rec.cfg --conditions test.toml --keep PIBR1_2 --map i2=Ia_kA --i-unit ka
  gfmcheck check trace.csv --conditions test.toml --format json | jq .class

Channel mapping: docs/mapping.md; conditions files: docs/conditions.md; measurements:
docs/measurements.md; classes and exit codes: docs/verdicts.md.";

/// Examples of `gfmcheck simulate --help`.
const SIMULATE_EXAMPLES: &str = "Examples:
  gfmcheck simulate --model droop --i-max 1.3 --dtheta -25 -o droop.csv
  gfmcheck simulate --model vsm --i-max 1.4 --dtheta -25 --filter-ms 1 -o vsm.cfg
  gfmcheck simulate --model my-tuning.toml --i-max 2 --scr 5 --p-pre 0.5 -o run.inf
  gfmcheck check droop.csv --conditions droop.toml

Models: docs/models.md (droop, vsm and hybrid are built in; a model file overrides any of
their parameters).";

/// Audits grid-forming inverter phase-jump tests against the physical current-limit bound.
#[derive(Debug, Parser)]
#[command(name = "gfmcheck", version, about, after_help = EXIT_CODES)]
pub struct Cli {
    /// What to compute.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Proposition 1: geometric power step at the jump instant (terminal, POI, infinite bus).
    Dip(Common),
    /// Ideal frozen-voltage response: peak current, its time, and t_lim.
    Ideal {
        /// Shared flags.
        #[command(flatten)]
        common: Common,
        /// Write t, P_poi, P_g, P_c, |i2| of the frozen-voltage response to this CSV file.
        #[arg(long, value_name = "FILE.csv")]
        trajectory: Option<PathBuf>,
        /// End time of --trajectory (s).
        #[arg(long, default_value_t = 0.05, value_name = "S")]
        t_end: f64,
    },
    /// Phase-2 OCP bound at one current limit: P_min^ph2 and the optimal trajectory.
    Bound {
        /// Shared flags.
        #[command(flatten)]
        common: Common,
        /// Declared terminal current capability I_max (pu).
        #[arg(long = "i-max", value_name = "PU")]
        i_max_pu: f64,
        /// Write t, P_poi, |i2|, |vc|, angle(vc) of the whole trajectory to this CSV file.
        #[arg(long, value_name = "FILE.csv")]
        trajectory: Option<PathBuf>,
    },
    /// Minimum overload ratio I_max^mono (first crossing on a grid, then refined).
    Mono {
        /// Shared flags.
        #[command(flatten)]
        common: Common,
        /// Search flags.
        #[command(flatten)]
        search: SearchArgs,
        /// Also I_mono's band over the variations of `check`'s robustness study (SCR ±10 %,
        /// I_th ± 0.1 pu, each open convention flipped): `I_mono X pu (low–high)` and the
        /// variation that moves it most
        #[arg(long)]
        band: bool,
    },
    /// What a trace file holds: format, channels with units, sample rates, duration, and the
    /// proposed channel mapping. Exit 0 when every file reads, 2 when one does not.
    Inspect {
        /// Trace files (PSCAD: the .inf; COMTRADE: the .cfg or .cff).
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
        /// Reader flags.
        #[command(flatten)]
        read: ReadSection,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Check one vendor trace: measurements, the bound at the declared I_max, I_mono, the rule
    /// pack's criteria and the verdict class, rendered as Markdown, HTML or JSON.
    ///
    /// Exit codes: 0 no finding against the unit (compliant, or physical_limitation: its only
    /// misses are the Proposition-1 geometric dip, physics, not control); 1 a finding
    /// (insufficient_margin, control_deficiency, data_inconsistent, or a compliant class with a
    /// failed criterion);
    /// 2 bad input or usage; 3 inconclusive.
    #[command(after_help = CHECK_EXAMPLES)]
    Check(Box<CheckArgs>),
    /// Audit a whole test campaign: every test through `check` in parallel, each distinct OCP
    /// solved once, a rerun skipping unchanged tests; writes per-test reports,
    /// results.jsonl, results.csv, summary.md and summary.html under -o DIR (docs/audit.md).
    ///
    /// CAMPAIGN is a folder (CAMPAIGN/<plant>/<test>/ holding one trace and conditions.toml,
    /// optional CAMPAIGN/<plant>/conditions.toml of shared defaults; or a folder holding
    /// campaign.toml or campaign.csv), a manifest (.toml) or a case sheet (.csv).
    ///
    /// Exit codes: 2 a test's input could not be used (or bad usage), else 1 a test has a
    /// finding, else 3 a test is inconclusive or unsolved, else 0.
    Audit(Box<AuditArgs>),
    /// Simulate a reference GFM controller (droop, VSM, hybrid, or a model file) on the test
    /// circuit and write the trace (format by -o's extension: .csv, .inf, .cfg, .mcap) with a
    /// conditions file beside it (same name, .toml) that `check` reads as is (docs/models.md).
    #[command(after_help = SIMULATE_EXAMPLES)]
    Simulate(Box<SimulateArgs>),
    /// The paper's validation table on the reference models: for each, the smallest I_max
    /// with monotonic P_poi recovery beside the bound's, the gap in %, and the paper's
    /// figures; with -o DIR also trajectories.csv and validation.html (docs/models.md).
    Validate(Box<ValidateArgs>),
    /// Rule packs: list the built-in ones, show one, validate files.
    Rules {
        /// What to do.
        #[command(subcommand)]
        command: RulesCommand,
    },
    /// Runs `check` on the bundled example traces (one per verdict class) and writes their
    /// reports (Markdown, HTML, JSON) to a folder.
    Demo {
        /// Folder for the reports (created).
        #[arg(long, default_value = "gfmcheck-demo")]
        out: PathBuf,
        /// Instead, write a synthetic campaign for `gfmcheck audit` into --out: folders
        /// <plant>/<test>/ of synthetic traces (CSV, PSCAD, COMTRADE, MCAP in turn) of every
        /// class, with their conditions.toml.
        #[arg(long)]
        campaign: bool,
        /// Tests in the synthetic campaign.
        #[arg(long, default_value_t = 24, requires = "campaign", value_name = "N")]
        tests: usize,
        /// Distinct condition sets (Δθ × P_pre × SCR) the tests are spread over (≤ 48).
        #[arg(long, default_value_t = 6, requires = "campaign", value_name = "N")]
        condition_sets: usize,
        /// Plants the tests are spread over.
        #[arg(long, default_value_t = 2, requires = "campaign", value_name = "N")]
        plants: usize,
    },
    /// RTE DyCoV-style GFM phase-jump envelope (band of acceptable P_PCC) as CSV.
    Envelope(EnvelopeArgs),
    /// Shell completions on standard output, e.g. `gfmcheck completions bash >
    /// ~/.local/share/bash-completion/completions/gfmcheck`.
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: Shell,
    },
    /// The manual page (roff) on standard output, e.g. `gfmcheck man > gfmcheck.1 && man
    /// ./gfmcheck.1`.
    Man,
    /// I_mono (or P_min^ph2 with --i-max-list) over a grid of cases; default: the paper's sweep.
    Sweep {
        /// Shared flags.
        #[command(flatten)]
        common: Common,
        /// Search flags.
        #[command(flatten)]
        search: SearchArgs,
        /// Phase jumps (deg): `a,b,c` or `start:stop:step`. Default −10,−20,−25,−30,−40,−50,−60
        /// when no list is given at all.
        #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
        dtheta_list: Option<String>,
        /// I_th values (pu). Default 1.1,1.2,1.3 when no list is given at all.
        #[arg(long, value_name = "LIST")]
        i_th_list: Option<String>,
        /// Horizons as multiples of τ_sync. Default 3,6 when no list is given at all.
        #[arg(long, value_name = "LIST")]
        horizon_tau_list: Option<String>,
        /// SCR values.
        #[arg(long, value_name = "LIST")]
        scr_list: Option<String>,
        /// X/R values.
        #[arg(long, value_name = "LIST")]
        xr_list: Option<String>,
        /// P_pre values (pu).
        #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
        p_pre_list: Option<String>,
        /// Report P_min^ph2 at these current limits (pu) instead of I_mono.
        #[arg(long, value_name = "LIST")]
        i_max_list: Option<String>,
    },
}

/// Run settings of `simulate`.
#[derive(Debug, Args)]
#[command(next_help_heading = "Simulation")]
pub struct RunArgs {
    /// Integration step (s), 1–50 µs [default: 1e-5]
    #[arg(long = "step", id = "step_s", value_name = "S")]
    pub step_s: Option<f64>,
    /// Simulated time from 0 (s) [default: 2]
    #[arg(long = "duration", id = "duration_s", value_name = "S")]
    pub duration_s: Option<f64>,
    /// Jump instant (s, rounded to the step) [default: 0.2]
    #[arg(
        long = "jump-time",
        id = "t0_s",
        value_name = "S",
        allow_hyphen_values = true
    )]
    pub t0_s: Option<f64>,
    /// Recording step (s, a multiple of the step) [default: 5e-5]
    #[arg(long = "output-step", id = "output_step_s", value_name = "S")]
    pub output_step_s: Option<f64>,
}

impl RunArgs {
    /// These flags over `base`.
    pub fn resolve(&self, base: gfmcheck::sim::SimSettings) -> gfmcheck::sim::SimSettings {
        gfmcheck::sim::SimSettings {
            step_s: self.step_s.unwrap_or(base.step_s),
            duration_s: self.duration_s.unwrap_or(base.duration_s),
            t0_s: self.t0_s.unwrap_or(base.t0_s),
            output_step_s: self.output_step_s.unwrap_or(base.output_step_s),
        }
    }
}

/// `gfmcheck simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// `droop`, `vsm`, `hybrid` (built in) or a model file (.toml)
    #[arg(long, value_name = "MODEL")]
    pub model: String,
    /// Current limit of the controller = the declared I_max (pu)
    #[arg(long = "i-max", id = "i_max_pu", value_name = "PU")]
    pub i_max_pu: f64,
    /// The jump and I_th.
    #[command(flatten)]
    pub test: TestSection,
    /// Test network (the model's LC filter is used when none is declared).
    #[command(flatten)]
    pub network: NetworkSection,
    /// Operating point.
    #[command(flatten)]
    pub operating_point: OperatingPointSection,
    /// Run settings.
    #[command(flatten)]
    pub run: RunArgs,
    /// Pass P_POI and Q_POI through a first-order low-pass of this time constant (ms); the
    /// conditions file then declares vendor_filtered = true [default: unfiltered]
    #[arg(long = "filter-ms", id = "filter_ms", value_name = "MS", help_heading = IO)]
    pub filter_ms: Option<f64>,
    /// Trace to write: .csv, .inf (PSCAD, with .out files), .cfg (COMTRADE, with .dat) or
    /// .mcap; the conditions file is written beside it with the extension .toml
    #[arg(short = 'o', long = "output", value_name = "FILE", help_heading = IO)]
    pub output: PathBuf,
}

impl SimulateArgs {
    /// Defaults, then these flags.
    pub fn resolve(&self) -> Resolved {
        Declaration::resolve([&Declaration {
            test: self.test.clone(),
            network: self.network.clone(),
            operating_point: self.operating_point.clone(),
            ..Declaration::default()
        }])
    }
}

/// `gfmcheck validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Models, comma-separated: built-in names or model files [default: droop,vsm,hybrid]
    #[arg(long, value_name = "LIST")]
    pub models: Option<String>,
    /// Test conditions and bound conventions [default: the paper's base case].
    #[command(flatten)]
    pub settings: Settings,
    /// Search flags of the bound's I_mono.
    #[command(flatten)]
    pub search: SearchArgs,
    /// The models' sweep.
    #[command(flatten)]
    pub sweep: ValidateSweep,
    /// Output format of the table.
    #[arg(long, value_enum, default_value_t = Format::Text, help_heading = IO)]
    pub format: Format,
    /// Also write trajectories.csv, validation.html and validation.json into this folder
    #[arg(short = 'o', long = "out", value_name = "DIR", help_heading = IO)]
    pub out: Option<PathBuf>,
}

/// The models' sweep of `gfmcheck validate`.
#[derive(Debug, Args)]
#[command(next_help_heading = "Sweep")]
pub struct ValidateSweep {
    /// First I_max of the models' grid (pu) [default: 1.1]
    #[arg(long = "i-lo", id = "i_lo_pu", value_name = "PU")]
    pub i_lo_pu: Option<f64>,
    /// Last I_max of the models' grid (pu) [default: 3.0]
    #[arg(long = "i-hi", id = "i_hi_pu", value_name = "PU")]
    pub i_hi_pu: Option<f64>,
    /// Grid step (pu) [default: 0.05]
    #[arg(long = "i-step", id = "i_step_pu", value_name = "PU")]
    pub i_step_pu: Option<f64>,
    /// Width of each model's final bracket (pu) [default: 0.005]
    #[arg(long = "bracket", id = "bracket_pu", value_name = "PU")]
    pub bracket_pu: Option<f64>,
    /// First-order filter of P_poi on both sides of the table (ms; 0 = raw) [default: 1]
    #[arg(long = "filter-ms", id = "filter_ms", value_name = "MS")]
    pub filter_ms: Option<f64>,
}

/// The shells `gfmcheck completions` writes for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Shell {
    Bash,
    Zsh,
    Fish,
}

/// `gfmcheck rules …`.
#[derive(Debug, Subcommand)]
pub enum RulesCommand {
    /// The built-in packs.
    List,
    /// A pack's identity, the one code revision it transcribes, and every criterion with its
    /// source status (verbatim, paraphrase, interpretation, secondary, unverified).
    Show {
        /// Built-in id (e.g. `two-tier`) or path.
        pack: String,
        /// Print the pack's TOML text instead.
        #[arg(long)]
        toml: bool,
    },
    /// Load and validate pack files; exit 2 on the first invalid one.
    Validate {
        /// Pack files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
}

/// `gfmcheck check` flags. Every conditions-file field has a flag; flags override the file.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The trace (PSCAD .inf/.out, CSV, COMTRADE .cfg/.cff, MCAP).
    #[arg(value_name = "TRACE")]
    pub trace: PathBuf,
    /// Conditions file (TOML, schema gfmcheck.conditions/1; see docs/conditions.md).
    #[arg(long = "conditions", value_name = "FILE", help_heading = IO)]
    pub conditions_file: Option<PathBuf>,
    /// Rule pack: a built-in id (two-tier, ercot-ags-esr, aemo-gfm, miso-bpm015-h,
    /// miso-bpm015-i, neso-gfm, entsoe-tg-gfc, rte-dycov-1c548a69, rte-dycov-b7576cb0) or a
    /// path [default: two-tier]
    #[arg(long, value_name = "PACK", help_heading = IO)]
    pub rules: Option<String>,
    /// Report format.
    #[arg(long, value_enum, default_value_t = gfmcheck::report::ReportFormat::Md, help_heading = IO)]
    pub format: gfmcheck::report::ReportFormat,
    /// Write the report here instead of standard output.
    #[arg(short = 'o', long, value_name = "FILE", help_heading = IO)]
    pub output: Option<PathBuf>,
    /// Declared terminal current capability I_max (pu).
    #[arg(long = "i-max", value_name = "PU", help_heading = "Test conditions")]
    pub i_max_pu: Option<f64>,
    /// Jump instant in trace time (s).
    #[arg(
        long = "jump-time",
        value_name = "S",
        allow_hyphen_values = true,
        help_heading = "Test conditions"
    )]
    pub jump_time_s: Option<f64>,
    /// Channel mapping KEY=EXPR (repeatable): p_poi, p_abc, p_dq, i2, i2_dq, i2_abc, time, angle.
    #[arg(
        long = "map",
        value_name = "KEY=EXPR",
        help_heading = "Measurement: trace reading and channel mapping"
    )]
    pub map: Vec<String>,
    /// Trace reading and mapping.
    #[command(flatten)]
    pub trace_settings: TraceSection,
    /// Test conditions and conventions.
    #[command(flatten)]
    pub settings: Settings,
    /// The unit's own parameters for envelope packs.
    #[command(flatten)]
    pub unit: gfmcheck::declaration::UnitSection,
    /// I_mono search flags.
    #[command(flatten)]
    pub search: SearchArgs,
}

/// Envelope parameters (defaults: DyCoV `PCS_RTE-IGFM1` values where DyCoV has one).
#[derive(Debug, Args)]
pub struct EnvelopeArgs {
    /// Damping D of the reference swing equation (pu)
    #[arg(long)]
    pub d: f64,
    /// Inertia constant H (s)
    #[arg(long = "h")]
    pub h_s: f64,
    /// Effective reactance Xeff of the unit (pu)
    #[arg(long = "xeff")]
    pub xeff_pu: f64,
    /// Short-circuit ratio (Xgrid = 1/SCR)
    #[arg(long)]
    pub scr: f64,
    /// Phase jump (degrees)
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub dtheta: f64,
    /// Pre-event active power P0 (pu)
    #[arg(long = "p0", allow_hyphen_values = true)]
    pub p0_pu: f64,
    /// Lower ratio applied to (D, H) for the band
    #[arg(long, default_value_t = 0.9)]
    pub ratio_min: f64,
    /// Upper ratio applied to (D, H) for the band
    #[arg(long, default_value_t = 1.1)]
    pub ratio_max: f64,
    /// Upper margin
    #[arg(long, default_value_t = 0.5)]
    pub margin_high: f64,
    /// Lower margin
    #[arg(long, default_value_t = 0.5)]
    pub margin_low: f64,
    /// Final allowed tunnel (pu)
    #[arg(long = "tunnel-pn", default_value_t = 0.02)]
    pub tunnel_pn_pu: f64,
    /// Final allowed tunnel as a fraction of the peak
    #[arg(long, default_value_t = 0.05)]
    pub tunnel_variation: f64,
    /// Lower clip of P (pu)
    #[arg(long = "p-min", default_value_t = -1.0, allow_hyphen_values = true)]
    pub p_min_pu: f64,
    /// Upper clip of P (pu)
    #[arg(long = "p-max", default_value_t = 1.0, allow_hyphen_values = true)]
    pub p_max_pu: f64,
    /// Event (jump) time (s)
    #[arg(long = "event-time", default_value_t = 0.0)]
    pub event_time_s: f64,
    /// EMT measurement delay (s); 0 = RMS model
    #[arg(long = "emt-delay", default_value_t = gfmcheck::envelope::DYCOV_EMT_DELAY_S)]
    pub emt_delay_s: f64,
    /// Base angular frequency ωb (rad/s) [DyCoV uses 314]
    #[arg(long = "wb", default_value_t = gfmcheck::envelope::DYCOV_WB_RAD_S)]
    pub wb_rad_s: f64,
    /// End time (s)
    #[arg(long = "t-end", default_value_t = 1.0)]
    pub t_end_s: f64,
    /// Time step (s)
    #[arg(long = "dt", default_value_t = 0.005)]
    pub dt_s: f64,
    /// `physical` (time from the event, swing-equation response) or `dycov-0d1f7f26` (that DyCoV version, quirks included)
    #[arg(long, value_enum, default_value_t = gfmcheck::envelope::Compat::Physical)]
    pub compat: gfmcheck::envelope::Compat,
    /// Output format
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

impl EnvelopeArgs {
    /// The library parameters (degrees converted here).
    pub fn params(&self) -> gfmcheck::envelope::EnvelopeParams {
        gfmcheck::envelope::EnvelopeParams {
            d: self.d,
            h_s: self.h_s,
            xeff_pu: self.xeff_pu,
            scr: self.scr,
            dtheta_rad: self.dtheta.to_radians(),
            p0_pu: self.p0_pu,
            ratio_min: self.ratio_min,
            ratio_max: self.ratio_max,
            margin_high: self.margin_high,
            margin_low: self.margin_low,
            tunnel_pn_pu: self.tunnel_pn_pu,
            tunnel_variation: self.tunnel_variation,
            p_min_pu: self.p_min_pu,
            p_max_pu: self.p_max_pu,
            event_time_s: self.event_time_s,
            emt_delay_s: self.emt_delay_s,
            wb_rad_s: self.wb_rad_s,
            u0_pu: gfmcheck::envelope::DEFAULT_U0_PU,
            ugr_pu: gfmcheck::envelope::DEFAULT_UGR_PU,
        }
    }
}

/// The settings groups every command takes: the jump and I_th, the network, the operating
/// point and the bound conventions.
#[derive(Debug, Args)]
pub struct Settings {
    /// The jump and I_th.
    #[command(flatten)]
    pub test: TestSection,
    /// Test network.
    #[command(flatten)]
    pub network: NetworkSection,
    /// Operating point.
    #[command(flatten)]
    pub operating_point: OperatingPointSection,
    /// Bound conventions.
    #[command(flatten)]
    pub bound: BoundSection,
}

impl Settings {
    /// These flags as a declaration (the type a conditions file reads into).
    pub fn declaration(&self) -> Declaration {
        Declaration {
            test: self.test.clone(),
            network: self.network.clone(),
            operating_point: self.operating_point.clone(),
            bound: self.bound.clone(),
            ..Declaration::default()
        }
    }

    /// Defaults, then these flags.
    pub fn resolve(&self) -> Resolved {
        Declaration::resolve([&self.declaration()])
    }
}

/// Flags every bound command takes: the settings and the output format.
#[derive(Debug, Args)]
pub struct Common {
    /// Test conditions and conventions.
    #[command(flatten)]
    pub settings: Settings,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// `gfmcheck audit` flags.
#[derive(Debug, Args)]
pub struct AuditArgs {
    /// The campaign: a folder, a manifest (.toml) or a case sheet (.csv).
    #[arg(value_name = "CAMPAIGN", required_unless_present = "merge")]
    pub campaign: Option<PathBuf>,
    /// Output folder (created; a rerun into it skips the tests whose inputs are unchanged).
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: PathBuf,
    /// Per-test report formats, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "html,json")]
    pub format: Vec<gfmcheck::report::ReportFormat>,
    /// Rule pack of the tests that name none: a path or a built-in id [default: two-tier].
    #[arg(long, value_name = "PACK")]
    pub rules: Option<String>,
    /// Check only shard K of N (K from 1 to N), a deterministic subset: for a cluster's job
    /// array (`--shard $SLURM_ARRAY_TASK_ID/N` with `--array=1-N`).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Check every test again, even those whose inputs are unchanged.
    #[arg(long)]
    pub force: bool,
    /// Combine the -o folders of shard runs into -o DIR (no test is checked).
    #[arg(long, num_args = 1.., value_name = "DIR", conflicts_with_all = ["campaign", "shard", "force"])]
    pub merge: Vec<PathBuf>,
    /// Worker threads [default: every core].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// I_mono search flags.
    #[command(flatten)]
    pub search: SearchArgs,
}

/// I_mono search flags.
#[derive(Debug, Args)]
#[command(next_help_heading = "Advanced solver settings")]
pub struct SearchArgs {
    /// Spacing of the first-crossing grid over I_max (pu) [default: 0.1]
    #[arg(long = "mono-grid", value_name = "PU")]
    pub grid_step_pu: Option<f64>,
    /// Width of the final I_max bracket (pu) [default: 2e-4]
    #[arg(long = "mono-tol", value_name = "PU")]
    pub tol_pu: Option<f64>,
    /// Largest I_max searched (pu) [default: 10]
    #[arg(long = "i-max-hi", value_name = "PU")]
    pub i_max_hi_pu: Option<f64>,
}

impl SearchArgs {
    /// The search settings these flags declare, over the defaults.
    pub fn resolve(&self) -> MonoSettings {
        let d = MonoSettings::default();
        MonoSettings {
            grid_step_pu: self.grid_step_pu.unwrap_or(d.grid_step_pu),
            tol_pu: self.tol_pu.unwrap_or(d.tol_pu),
            i_max_hi_pu: self.i_max_hi_pu.unwrap_or(d.i_max_hi_pu),
            start_pu: None,
        }
    }
}
