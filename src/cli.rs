//! Command-line arguments (clap). Every flag maps onto a library field; defaults live in the
//! library (`TestConditions::new`, `BoundSettings::default`, `MonoSettings::default`) and are
//! only quoted in the help text, so there is one source of truth.

use clap::{Args, Parser, Subcommand, ValueEnum};
use gfmcheck::bound::{BoundSettings, RefOrigin, WindowStart};
use gfmcheck::conditions::{GridImpedance, LcFilter, PqReference, TestConditions};
use gfmcheck::mono::MonoSettings;
use gfmcheck::table::Format;
use std::path::PathBuf;

const EXIT_CODES: &str = "Exit codes: 0 success (check: compliant, or physical_limitation with no \
failed criterion); 1 check found something (insufficient_margin, control_deficiency, \
data_inconsistent, or a failed criterion); 2 bad input or usage (the message names the file or \
flag, the place and the fix); 3 the optimisation was not solved, or a check is inconclusive (no \
number is reported).";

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
        #[arg(long, value_name = "PU")]
        i_max: f64,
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
    },
    /// What a trace file holds: format, channels with units, sample rates, duration, and the
    /// proposed channel mapping. Exit 0 when every file reads, 2 when one does not.
    Inspect {
        /// Trace files (PSCAD: the .inf; COMTRADE: the .cfg or .cff).
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
        /// Reader flags.
        #[command(flatten)]
        read: ReadArgs,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Check one vendor trace: measurements, the bound at the declared I_max, I_mono, the rule
    /// pack's criteria and the verdict class, rendered as Markdown, HTML or JSON.
    ///
    /// Exit codes: 0 compliant, or physical_limitation with no failed criterion; 1 a finding
    /// (insufficient_margin, control_deficiency, data_inconsistent, or any criterion failed);
    /// 2 bad input or usage; 3 inconclusive.
    Check(Box<CheckArgs>),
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
    },
    /// RTE DyCoV-style GFM phase-jump envelope (band of acceptable P_PCC) as CSV.
    Envelope(EnvelopeArgs),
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

/// `gfmcheck rules …`.
#[derive(Debug, Subcommand)]
pub enum RulesCommand {
    /// The built-in packs.
    List,
    /// A pack's text (built-in id or file).
    Show {
        /// Built-in id (e.g. `two-tier`) or path.
        pack: String,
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
    #[arg(long = "conditions", value_name = "FILE")]
    pub conditions_file: Option<PathBuf>,
    /// Rule pack: a built-in id (two-tier, ercot-ags-esr, aemo-gfm, miso-bpm015,
    /// rte-dycov-envelope) or a path [default: two-tier]
    #[arg(long, value_name = "PACK")]
    pub rules: Option<String>,
    /// Report format.
    #[arg(long, value_enum, default_value_t = gfmcheck::report::ReportFormat::Md)]
    pub format: gfmcheck::report::ReportFormat,
    /// Write the report here instead of standard output.
    #[arg(short = 'o', long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Declared terminal current capability I_max (pu).
    #[arg(long, value_name = "PU")]
    pub i_max: Option<f64>,
    /// Jump instant in trace time (s).
    #[arg(long, value_name = "S")]
    pub jump_time: Option<f64>,
    /// Channel mapping KEY=EXPR (repeatable): p_poi, p_abc, p_dq, i2, i2_dq, i2_abc, time, angle.
    #[arg(long = "map", value_name = "KEY=EXPR")]
    pub map: Vec<String>,
    /// First-order low-pass applied to P_poi and |i2| (ms).
    #[arg(long, value_name = "MS")]
    pub filter_ms: Option<f64>,
    /// The vendor already filtered the data.
    #[arg(long)]
    pub vendor_filtered: bool,
    /// Power unit when the file states none (MW, kW, W, pu).
    #[arg(long)]
    pub p_unit: Option<String>,
    /// Current unit when the file states none (kA, A, pu).
    #[arg(long)]
    pub i_unit: Option<String>,
    /// Power base (MW).
    #[arg(long, value_name = "MW")]
    pub p_base_mw: Option<f64>,
    /// Current base, rated RMS unless --peak-base (kA).
    #[arg(long, value_name = "KA")]
    pub i_base_ka: Option<f64>,
    /// The current base is a peak value.
    #[arg(long)]
    pub peak_base: bool,
    /// A current-magnitude channel holds peak values.
    #[arg(long)]
    pub i_values_peak: bool,
    /// Sign convention of the file's power.
    #[arg(long, value_enum)]
    pub sign: Option<gfmcheck::mapping::SignConvention>,
    /// Test conditions.
    #[command(flatten)]
    pub conditions: ConditionArgs,
    /// Bound conventions.
    #[command(flatten)]
    pub conventions: ConventionArgs,
    /// Reader flags.
    #[command(flatten)]
    pub read: ReadArgs,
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
    #[arg(long)]
    pub h: f64,
    /// Effective reactance Xeff of the unit (pu)
    #[arg(long)]
    pub xeff: f64,
    /// Short-circuit ratio (Xgrid = 1/SCR)
    #[arg(long)]
    pub scr: f64,
    /// Phase jump (degrees)
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub dtheta: f64,
    /// Pre-event active power P0 (pu)
    #[arg(long, allow_hyphen_values = true)]
    pub p0: f64,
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
    #[arg(long, default_value_t = 0.02)]
    pub tunnel_pn: f64,
    /// Final allowed tunnel as a fraction of the peak
    #[arg(long, default_value_t = 0.05)]
    pub tunnel_variation: f64,
    /// Lower clip of P (pu)
    #[arg(long, default_value_t = -1.0, allow_hyphen_values = true)]
    pub p_min: f64,
    /// Upper clip of P (pu)
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub p_max: f64,
    /// Event (jump) time (s)
    #[arg(long, default_value_t = 0.0)]
    pub event_time: f64,
    /// EMT measurement delay (s); 0 = RMS model
    #[arg(long, default_value_t = gfmcheck::envelope::DYCOV_EMT_DELAY_S)]
    pub emt_delay: f64,
    /// Base angular frequency ωb (rad/s) [DyCoV uses 314]
    #[arg(long, default_value_t = gfmcheck::envelope::DYCOV_WB_RAD_S)]
    pub wb: f64,
    /// End time (s)
    #[arg(long, default_value_t = 1.0)]
    pub t_end: f64,
    /// Time step (s)
    #[arg(long, default_value_t = 0.005)]
    pub dt: f64,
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
            h_s: self.h,
            xeff_pu: self.xeff,
            scr: self.scr,
            dtheta_rad: self.dtheta.to_radians(),
            p0_pu: self.p0,
            ratio_min: self.ratio_min,
            ratio_max: self.ratio_max,
            margin_high: self.margin_high,
            margin_low: self.margin_low,
            tunnel_pn_pu: self.tunnel_pn,
            tunnel_variation: self.tunnel_variation,
            p_min_pu: self.p_min,
            p_max_pu: self.p_max,
            event_time_s: self.event_time,
            emt_delay_s: self.emt_delay,
            wb_rad_s: self.wb,
            u0_pu: gfmcheck::envelope::DEFAULT_U0_PU,
            ugr_pu: gfmcheck::envelope::DEFAULT_UGR_PU,
        }
    }
}

/// How to read trace files.
#[derive(Debug, Args)]
pub struct ReadArgs {
    /// Input format, overriding detection from extension and magic bytes
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub input_format: Option<gfmcheck::trace::Format>,
    /// MCAP: message field holding simulation time in seconds (default: log_time)
    #[arg(long, value_name = "FIELD")]
    pub mcap_time_field: Option<String>,
    /// On repeated time stamps keep the last sample instead of failing
    #[arg(long)]
    pub dedupe_time: bool,
    /// Keep only this channel (repeatable; e.g. an MCAP `/topic.field`); the others are not
    /// retained in memory
    #[arg(long, value_name = "CHANNEL")]
    pub keep: Vec<String>,
}

impl ReadArgs {
    /// Reader options from these flags.
    pub fn resolve(&self) -> gfmcheck::trace::ReadOptions {
        let mut o = gfmcheck::trace::ReadOptions::default();
        self.apply(&mut o);
        o
    }

    /// Applies the flags that were given onto `o`.
    pub fn apply(&self, o: &mut gfmcheck::trace::ReadOptions) {
        o.format = self.input_format.or(o.format);
        o.mcap_time_field = self.mcap_time_field.clone().or(o.mcap_time_field.take());
        o.dedupe_time |= self.dedupe_time;
        if !self.keep.is_empty() {
            o.keep = Some(self.keep.clone());
        }
    }
}

/// On/off switch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

/// Flags every command takes: test conditions, bound conventions, output format.
#[derive(Debug, Args)]
pub struct Common {
    /// Test conditions.
    #[command(flatten)]
    pub conditions: ConditionArgs,
    /// Bound conventions.
    #[command(flatten)]
    pub conventions: ConventionArgs,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// Test conditions (defaults: the paper's base case).
#[derive(Debug, Args)]
pub struct ConditionArgs {
    /// Phase jump of the infinite bus (degrees; negative = grid angle steps back) [default: -25]
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub dtheta: Option<f64>,
    /// Short-circuit ratio at the POI [default: 3]
    #[arg(long)]
    pub scr: Option<f64>,
    /// X/R ratio of the grid impedance [default: 6]
    #[arg(long)]
    pub xr: Option<f64>,
    /// Transformer (MVT+GSU) reactance L2 (pu) [default: 0.15]
    #[arg(long, value_name = "PU")]
    pub l2: Option<f64>,
    /// Transformer resistance R2 (pu) [default: L2/(X/R)]
    #[arg(long, value_name = "PU")]
    pub r2: Option<f64>,
    /// Pre-disturbance active power (pu, generator convention) [default: 1]
    #[arg(long, value_name = "PU", allow_hyphen_values = true)]
    pub p_pre: Option<f64>,
    /// Pre-disturbance reactive power (pu, generator convention) [default: 0]
    #[arg(long, value_name = "PU", allow_hyphen_values = true)]
    pub q_pre: Option<f64>,
    /// Where P_pre and Q_pre are referenced [default: poi]
    #[arg(long, value_enum)]
    pub pq_ref: Option<PqReference>,
    /// SCR to grid impedance: `reactance` Lg = 1/SCR (paper), `magnitude` |Zg| = 1/SCR [default: reactance]
    #[arg(long, value_enum)]
    pub zg: Option<GridImpedance>,
    /// Nominal frequency (Hz) [default: 60]
    #[arg(long, value_name = "HZ")]
    pub f_nom: Option<f64>,
    /// LC filter: inverter-side choke reactance L1 (pu); needs --cf
    #[arg(long, value_name = "PU", requires = "cf")]
    pub l1: Option<f64>,
    /// LC filter: choke resistance R1 (pu) [default: 0]
    #[arg(long, value_name = "PU", requires = "l1")]
    pub r1: Option<f64>,
    /// LC filter: capacitor susceptance Cf (pu); needs --l1
    #[arg(long, value_name = "PU", requires = "l1")]
    pub cf: Option<f64>,
    /// LC filter: capacitor ESR Rf (pu) [default: 0]
    #[arg(long, value_name = "PU", requires = "l1")]
    pub rf: Option<f64>,
}

/// Conventions and weights of the bound (defaults and reasons: `BoundSettings` docs and
/// docs/paper-reproduction.md).
#[derive(Debug, Args)]
pub struct ConventionArgs {
    /// Limiter engagement threshold I_th (pu) [default: 1.2]
    #[arg(long, value_name = "PU")]
    pub i_th: Option<f64>,
    /// Price the step from vc(0+) to the first Phase-2 voltage in the rate term [default: on]
    #[arg(long, value_enum)]
    pub rate_anchor: Option<OnOff>,
    /// Seconds excluded at the end of the horizon from the P_min window [default: 0.01]
    #[arg(long, value_name = "S")]
    pub window_tail: Option<f64>,
    /// Start of the P_min window [default: ideal-recovery]
    #[arg(long, value_enum)]
    pub window_start: Option<WindowStart>,
    /// Time origin of the voltage reference vc_ref [default: tlim]
    #[arg(long, value_enum)]
    pub ref_origin: Option<RefOrigin>,
    /// Finest discretisation step, at t_lim (s) [default: 5e-5]
    #[arg(long, value_name = "S")]
    pub step: Option<f64>,
    /// Grading length: the step has doubled this long after t_lim (s) [default: 0.005]
    #[arg(long, value_name = "S")]
    pub grading: Option<f64>,
    /// OCP horizon T (s) [default: 3·tau-sync]
    #[arg(long, value_name = "S")]
    pub horizon: Option<f64>,
    /// Terminal-voltage limit V_max (pu) [default: 1.3]
    #[arg(long, value_name = "PU")]
    pub v_max: Option<f64>,
    /// Terminal-penalty weight w_T [default: 10]
    #[arg(long)]
    pub w_t: Option<f64>,
    /// Rate-regulariser weight w_r (s²) [default: 1e-4]
    #[arg(long)]
    pub w_r: Option<f64>,
    /// Re-synchronisation time constant τ_sync (s) [default: 0.02]
    #[arg(long, value_name = "S")]
    pub tau_sync: Option<f64>,
    /// Radial (magnitude) weight of Q_T [default: 1]
    #[arg(long)]
    pub q_radial: Option<f64>,
    /// Tangential (angle, per rad²) weight of Q_T [default: 0.5]
    #[arg(long)]
    pub q_tangential: Option<f64>,
    /// A Phase-2 excursion below P_pre by more than this is a dip (pu) [default: 1e-4]
    #[arg(long, value_name = "PU")]
    pub dip_tol: Option<f64>,
}

/// I_mono search flags.
#[derive(Debug, Args)]
pub struct SearchArgs {
    /// Spacing of the first-crossing grid over I_max (pu) [default: 0.1]
    #[arg(long, value_name = "PU")]
    pub mono_grid: Option<f64>,
    /// Width of the final I_max bracket (pu) [default: 2e-4]
    #[arg(long, value_name = "PU")]
    pub mono_tol: Option<f64>,
    /// Largest I_max searched (pu) [default: 10]
    #[arg(long, value_name = "PU")]
    pub i_max_hi: Option<f64>,
}

fn set<T>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}

impl ConditionArgs {
    /// The conditions these flags declare, over the paper's base case.
    pub fn resolve(&self) -> TestConditions {
        let mut c = TestConditions::new();
        self.apply(&mut c);
        c
    }

    /// Applies the flags that were given onto `c`.
    pub fn apply(&self, c: &mut TestConditions) {
        if let Some(d) = self.dtheta {
            c.dtheta_rad = d.to_radians();
        }
        set(&mut c.scr, self.scr);
        set(&mut c.xr, self.xr);
        set(&mut c.l2_pu, self.l2);
        c.r2_pu = self.r2.or(c.r2_pu);
        set(&mut c.p_pre_pu, self.p_pre);
        set(&mut c.q_pre_pu, self.q_pre);
        set(&mut c.pq_ref, self.pq_ref);
        set(&mut c.zg, self.zg);
        set(&mut c.f_nom_hz, self.f_nom);
        if let (Some(l1), Some(cf)) = (self.l1, self.cf) {
            c.filter = Some(LcFilter {
                l1_pu: l1,
                r1_pu: self.r1.unwrap_or(0.0),
                cf_pu: cf,
                rf_pu: self.rf.unwrap_or(0.0),
            });
        }
    }
}

impl ConventionArgs {
    /// The bound settings these flags declare, over the defaults.
    pub fn resolve(&self) -> BoundSettings {
        let mut s = BoundSettings::default();
        self.apply(&mut s);
        s
    }

    /// Applies the flags that were given onto `s`.
    pub fn apply(&self, s: &mut BoundSettings) {
        set(&mut s.i_th_pu, self.i_th);
        if let Some(a) = self.rate_anchor {
            s.rate_anchor = a == OnOff::On;
        }
        set(&mut s.window_tail_s, self.window_tail);
        set(&mut s.window_start, self.window_start);
        set(&mut s.ref_origin, self.ref_origin);
        set(&mut s.step_s, self.step);
        set(&mut s.grading_s, self.grading);
        s.horizon_s = self.horizon.or(s.horizon_s);
        set(&mut s.v_max_pu, self.v_max);
        set(&mut s.w_t, self.w_t);
        set(&mut s.w_r, self.w_r);
        set(&mut s.tau_sync_s, self.tau_sync);
        set(&mut s.q_radial, self.q_radial);
        set(&mut s.q_tangential, self.q_tangential);
        set(&mut s.dip_tol_pu, self.dip_tol);
    }
}

impl SearchArgs {
    /// The search settings these flags declare, over the defaults.
    pub fn resolve(&self) -> MonoSettings {
        let mut m = MonoSettings::default();
        set(&mut m.grid_step_pu, self.mono_grid);
        set(&mut m.tol_pu, self.mono_tol);
        set(&mut m.i_max_hi_pu, self.i_max_hi);
        m
    }
}
