//! A simulated run as a trace file and the conditions file `check` reads beside it. The
//! trace holds P_poi per eq. (vmeas), Q_poi, |v_poi|, |i2|, the POI phase voltages and
//! grid-side phase currents (instantaneous, pu peak), the controller's grid-side current
//! reference after its limiter and the limiter flag; with a filter,
//! P_poi, Q_poi and |i2| are passed through the first-order low-pass the paper's tests use (then
//! the conditions declare `vendor_filtered = true`). This module writes nothing itself.

use super::Record;
use crate::conditions::TestConditions;
use crate::series::low_pass;
use crate::trace::Trace;

/// Channel names of a simulated trace.
pub const P_POI: &str = "P_POI";
/// |i2| channel.
pub const I2: &str = "I2";
/// Q_poi channel (mapped, so `check` cross-checks the declared Q_pre).
pub const Q_POI: &str = "Q_POI";
/// |v_poi| channel (mapped, so `check` cross-checks the declared network: SCR, X/R, L2).
pub const V_POI: &str = "V_POI";
/// The POI phase voltages (mapped as `v_abc`, so `check` measures the jump angle).
pub const V_ABC: [&str; 3] = ["VA", "VB", "VC"];
/// The grid-side phase currents (mapped as `i_abc`, so `check` measures the grid impedance).
pub const I_ABC: [&str; 3] = ["IA", "IB", "IC"];

/// The run as a trace; `filter_ms` (> 0) low-passes P_POI, Q_POI and I2, as the conditions'
/// `vendor_filtered` then declares (`check` filters P_poi and |i2| alike when it filters; a raw
/// |i2| beside a filtered P_poi read the current's reversal after +25° as momentary
/// cessation).
pub fn to_trace(rec: &Record, filter_ms: Option<f64>) -> Trace {
    let mut p = rec.p_poi_pu.clone();
    let mut q = rec.q_poi_pu.clone();
    let mut i2 = rec.i2_pu.clone();
    if let Some(ms) = filter_ms.filter(|m| *m > 0.0) {
        for x in [&mut p, &mut q, &mut i2] {
            low_pass(&rec.t_s, x, ms * 1e-3);
        }
    }
    let pu = |name: &str, v: Vec<f64>| (name.to_string(), "pu".to_string(), v);
    let [va, vb, vc] = rec.v_abc_pu.clone();
    let [ia, ib, ic] = rec.i_abc_pu.clone();
    Trace::from_columns(
        rec.t_s.clone(),
        [
            pu(P_POI, p),
            pu(Q_POI, q),
            pu(V_POI, rec.v_poi_pu.clone()),
            pu(I2, i2),
            pu(V_ABC[0], va),
            pu(V_ABC[1], vb),
            pu(V_ABC[2], vc),
            pu(I_ABC[0], ia),
            pu(I_ABC[1], ib),
            pu(I_ABC[2], ic),
            pu("I_REF", rec.i_ref_pu.clone()),
            ("LIMITED".to_string(), String::new(), rec.limited.clone()),
        ],
    )
}

/// What the conditions file declares besides the network.
#[derive(Debug, Clone)]
pub struct Declared<'a> {
    /// The command that made the trace (written as a comment).
    pub command: &'a str,
    /// The model's name.
    pub model_name: &'a str,
    /// Current limit the model ran with (pu).
    pub i_max_pu: f64,
    /// Limiter engagement threshold the checker should assume (pu).
    pub i_th_pu: f64,
    /// Jump instant in the trace (s).
    pub t0_s: f64,
    /// The `[trace]` lines mapping the channels.
    pub trace_lines: String,
    /// The filter applied to P_POI, if any (ms).
    pub filter_ms: Option<f64>,
}

/// The conditions file for a run on `c` (the conditions the model ran on, filter included).
pub fn conditions_toml(c: &TestConditions, d: &Declared) -> String {
    let mut s = format!(
        "# Written by gfmcheck simulate: {} at I_max = {} pu.\n# Command: {}\nschema = \"gfmcheck.conditions/1\"\n\n",
        d.model_name, d.i_max_pu, d.command
    );
    s += &format!(
        "[test]\ndtheta_deg = {:?}\njump_time_s = {:?}\ni_max_pu = {:?}\ni_th_pu = {:?}\nmeasurement_point = \"poi\"\n\n",
        c.dtheta_rad.to_degrees(),
        d.t0_s,
        d.i_max_pu,
        d.i_th_pu
    );
    s += &format!(
        "[network]\nscr = {:?}\nxr = {:?}\nl2_pu = {:?}\nzg = \"{}\"\nf_nom_hz = {:?}\n",
        c.scr,
        c.xr,
        c.l2_pu,
        match c.zg {
            crate::conditions::GridImpedance::Reactance => "reactance",
            crate::conditions::GridImpedance::Magnitude => "magnitude",
        },
        c.f_nom_hz
    );
    s += &format!(
        "source_x_pu = {:?}\nsource_r_pu = {:?}\n",
        c.source_x_pu, c.source_r_pu
    );
    if let Some(r2) = c.r2_pu {
        s += &format!("r2_pu = {r2:?}\n");
    }
    if let Some(f) = &c.filter {
        s += &format!(
            "filter = {{ l1_pu = {:?}, r1_pu = {:?}, cf_pu = {:?}, rf_pu = {:?} }}\n",
            f.l1_pu, f.r1_pu, f.cf_pu, f.rf_pu
        );
    }
    s += &format!(
        "\n[operating_point]\np_pre_pu = {:?}\nq_pre_pu = {:?}\np_ref = \"{}\"\nq_ref = \"{}\"\n\n[trace]\n{}\n",
        c.p_pre_pu, c.q_pre_pu, c.p_ref, c.q_ref, d.trace_lines
    );
    if let Some(ms) = d.filter_ms.filter(|m| *m > 0.0) {
        s += &format!("filter_ms = {ms:?}\nvendor_filtered = true\n");
    }
    s
}
