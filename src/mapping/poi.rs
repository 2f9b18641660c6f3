//! The operating point at the POI beyond P_poi: reactive power (`q_poi`, or from the phase
//! quantities `v_abc` + `i_abc`) and the voltage magnitude (`v_poi`, or the space vector of
//! `v_abc` when it is in pu), and the αβ components of the phase voltages (`v_abc`, or the
//! voltages of `p_abc`), whose angle shows the jump itself. All are read unfiltered: they
//! serve the pre-jump operating point and the declaration cross-checks, not the dip.
//!
//! Instantaneous three-phase reactive power: `q = (1/√3)[(vb − vc) ia + (vc − va) ib +
//! (va − vb) ic]`, which for a balanced positive-sequence set equals `(3/2) V̂ Î sin φ`; in pu
//! with peak-valued bases it is scaled by 2/3, as `p = Σ v·i` is.

use super::*;

impl MappingSpec {
    /// Q_poi (pu, the power's sign convention) when mapped or computable; `None` otherwise.
    pub(super) fn reactive(
        &self,
        file: &str,
        chans: &Channels<'_>,
        time_s: &[f64],
        abc: Option<&str>,
        sign: f64,
        prov: &mut Vec<String>,
    ) -> InputResult<Option<Vec<f64>>> {
        let n = time_s.len();
        let (raw, unit, inst) = if let Some(e) = self.get("q_poi") {
            prov.push(format!("q_poi mapped to '{}' (declared)", sanitize(e)));
            let c = chans.column(file, e)?;
            (
                c.values.clone(),
                self.unit_of(&c, &self.p_unit, prov),
                false,
            )
        } else if let Some(e) = abc {
            let c = columns(file, chans, e, 6, "v_abc,i_abc")?;
            let unit = self.product_unit(&c[0].unit, &c[3].unit);
            let f = if unit == "pu" { 2.0 / 3.0 } else { 1.0 } / 3f64.sqrt();
            prov.push(format!(
                "Q = {}(1/√3)[(vb−vc)ia + (vc−va)ib + (va−vb)ic] ({})",
                if unit == "pu" { "(2/3)·" } else { "" },
                sanitize(e)
            ));
            let v = (0..n)
                .map(|k| {
                    let (va, vb, vc) = (c[0].values[k], c[1].values[k], c[2].values[k]);
                    let (ia, ib, ic) = (c[3].values[k], c[4].values[k], c[5].values[k]);
                    f * ((vb - vc) * ia + (vc - va) * ib + (va - vb) * ic)
                })
                .collect();
            (v, unit, true)
        } else {
            return Ok(None);
        };
        let unit = if unit.is_empty() {
            self.p_unit.clone().unwrap_or_default()
        } else {
            unit
        };
        let scale = power_scale(file, &unit, self.p_base_mw, inst, prov)?;
        Ok(Some(raw.iter().map(|v| v * scale * sign).collect()))
    }

    /// |v_poi| (pu) when mapped, or the space vector of `v_abc` in pu; `None` otherwise.
    pub(super) fn voltage(
        &self,
        file: &str,
        chans: &Channels<'_>,
        time_s: &[f64],
        prov: &mut Vec<String>,
    ) -> InputResult<Option<Vec<f64>>> {
        let (values, unit, what) = if let Some(e) = self.get("v_poi") {
            let c = chans.column(file, e)?;
            (
                c.values.clone(),
                c.unit.clone(),
                format!("'{}'", sanitize(e)),
            )
        } else if let Some(e) = self.get("v_abc") {
            let c = columns(file, chans, e, 3, "v_abc")?;
            if normalize_unit(&c[0].unit) != "pu" {
                prov.push(format!(
                    "|v_poi| not computed: v_abc is in '{}', not pu, and gfmcheck takes no \
                     voltage base",
                    sanitize(&c[0].unit)
                ));
                return Ok(None);
            }
            let v = (0..time_s.len())
                .map(|k| space_vector(c[0].values[k], c[1].values[k], c[2].values[k]))
                .collect();
            (
                v,
                c[0].unit.clone(),
                format!("the space vector of ({})", sanitize(e)),
            )
        } else {
            return Ok(None);
        };
        match normalize_unit(&unit).as_str() {
            "pu" => {
                prov.push(format!("|v_poi| from {what}, in pu"));
                Ok(Some(values))
            }
            "" => {
                prov.push(format!(
                    "|v_poi| from {what}, assumed in pu (the file states no unit)"
                ));
                Ok(Some(values))
            }
            other => Err(err(
                file,
                format!("voltage unit '{}' needs a voltage base", sanitize(other)),
                "map a voltage channel in pu",
            )),
        }
    }
    /// The α and β components of the POI phase voltages, `(2/3)(va + a·vb + a²·vc)`, in the
    /// file's unit, from `v_abc` or the voltages of `p_abc`; `None` when neither is mapped.
    pub(super) fn voltage_vector(
        &self,
        file: &str,
        chans: &Channels<'_>,
        n: usize,
        prov: &mut Vec<String>,
    ) -> InputResult<Option<[Vec<f64>; 2]>> {
        let v = self.phase_vector(file, chans, n, "v_abc", 0..3)?;
        if v.is_some() {
            prov.push("the POI voltage's angle from the space vector of its phase voltages".into());
        }
        Ok(v)
    }

    /// The same for the grid-side phase currents, from `i_abc` or the currents of `p_abc`.
    pub(super) fn current_vector(
        &self,
        file: &str,
        chans: &Channels<'_>,
        n: usize,
    ) -> InputResult<Option<[Vec<f64>; 2]>> {
        self.phase_vector(file, chans, n, "i_abc", 3..6)
    }

    /// `(2/3)(xa + a·xb + a²·xc)` of the three channels mapped as `key`, or of columns
    /// `of_p_abc` of `p_abc` (`va,vb,vc,ia,ib,ic`).
    fn phase_vector(
        &self,
        file: &str,
        chans: &Channels<'_>,
        n: usize,
        key: &str,
        of_p_abc: std::ops::Range<usize>,
    ) -> InputResult<Option<[Vec<f64>; 2]>> {
        let c = if let Some(e) = self.get(key) {
            columns(file, chans, e, 3, key)?
        } else if let Some(e) = self.get("p_abc") {
            let c = columns(file, chans, e, 6, "p_abc")?;
            c[of_p_abc].to_vec()
        } else {
            return Ok(None);
        };
        let (a, b, cc) = (&c[0].values, &c[1].values, &c[2].values);
        let alpha = (0..n)
            .map(|k| (2.0 / 3.0) * (a[k] - 0.5 * (b[k] + cc[k])))
            .collect();
        let beta = (0..n).map(|k| (b[k] - cc[k]) / 3f64.sqrt()).collect();
        Ok(Some([alpha, beta]))
    }
}
