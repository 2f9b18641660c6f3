//! Golden numbers stated in the paper (sec. III, Proposition 1 and its discussion; sec. VII-B).
//! Each is checked under the convention where the paper's statement holds (Q_pre = 0 at the
//! infinite bus, `--pq-ref grid`, so that i2q(0−) = 0) to the 1e-3 the paper's rounding allows.

mod common;
use common::{base, close};
use gfmcheck::conditions::PqReference;
use gfmcheck::dip::proposition1;

#[test]
fn gamma_is_0_3103_for_the_ercot_case() {
    // Paper sec. III remark: γ ≈ 0.31 for L2 = 0.15, SCR 3 (Lg = 1/3): 0.15/0.48333 = 0.31034.
    let d = proposition1(&base(-25.0, PqReference::Grid));
    close("gamma", d.gamma, 0.3103, 1e-3);
}

#[test]
fn minus_25_deg_drops_9_4_and_2_9_percent() {
    // Paper sec. III: "a −25° jump produces a 9.4% drop at the infinite bus and a 2.9% drop at
    // the measurement point", both relative to P_g(0−).
    let d = proposition1(&base(-25.0, PqReference::Grid));
    close("grid drop", d.drop_grid_frac.unwrap(), 0.094, 1e-3);
    close("POI drop", d.drop_poi_frac_of_p_g.unwrap(), 0.029, 1e-3);
}

#[test]
fn minus_60_deg_poi_drop_is_15_5_percent() {
    // Paper sec. VII-B: "a −60° jump ... produces an immediate ∼15.5% drop at the POI".
    let d = proposition1(&base(-60.0, PqReference::Grid));
    close("POI drop", d.drop_poi_frac_of_p_g.unwrap(), 0.155, 1e-3);
}

#[test]
fn drops_are_closed_form_in_gamma_and_angle() {
    // Independent hand formula: drop_poi = γ (1 − cos Δθ), drop_grid = 1 − cos Δθ (i2q = 0).
    for deg in [-10.0f64, -25.0, -30.0, -60.0] {
        let d = proposition1(&base(deg, PqReference::Grid));
        let c = deg.to_radians().cos();
        close("grid drop", d.drop_grid_frac.unwrap(), 1.0 - c, 1e-12);
        close(
            "POI drop",
            d.drop_poi_frac_of_p_g.unwrap(),
            (0.15 / (0.15 + 1.0 / 3.0)) * (1.0 - c),
            1e-12,
        );
    }
}
