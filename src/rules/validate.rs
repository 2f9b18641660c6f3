//! Load-time checks of a deserialised pack beyond its types (ranges, units per metric, ids,
//! sources, envelope parameters, conflicting measurement settings); produces the typed
//! metric parameters. Errors name the key path; the line comes from the document's spans.

use super::*;

/// Load-time checks of a deserialised pack; produces the typed parameters.
pub(super) struct Validator<'a> {
    pub(super) file: &'a str,
    pub(super) spans: &'a Spans<'a>,
}

impl Validator<'_> {
    pub(super) fn err(
        &self,
        key: impl Into<String>,
        line: Option<usize>,
        message: impl Into<String>,
        hint: impl Into<String>,
    ) -> InputError {
        let key = key.into();
        let line = self.spans.line(&key).or(line);
        InputError::new(self.file, line.map(Location::Line), message, hint).at_key(key)
    }

    pub(super) fn pack(&self, doc: &PackFile) -> Result<Vec<Compiled>, InputError> {
        self.info(&doc.pack)?;
        self.network(&doc.test_network)?;
        self.operating_point(&doc.operating_point)?;
        self.cases(&doc.cases)?;
        self.measurement(&doc.measurement)?;
        self.current_limit(&doc.current_limit)?;
        self.consistency(&doc.consistency)?;
        let compiled = doc
            .criteria
            .iter()
            .enumerate()
            .map(|(i, c)| self.criterion(doc, i, c))
            .collect::<Result<Vec<_>, _>>()?;
        self.unique_ids(doc)?;
        self.classification(doc)?;
        self.overrides(doc)?;
        Ok(compiled)
    }

    pub(super) fn info(&self, p: &PackInfo) -> Result<(), InputError> {
        let line = self.spans.line("pack");
        let id_ok = !p.id.is_empty()
            && p.id
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "._-".contains(c));
        if !id_ok {
            return Err(self.err(
                "pack.id",
                line,
                format!("`{}` is not a pack id", p.id),
                "use lower-case letters, digits, '.', '_', '-'",
            ));
        }
        for (key, v) in [
            ("pack.name", &p.name),
            ("pack.version", &p.version),
            ("pack.code_document", &p.code_document),
            ("pack.code_revision", &p.code_revision),
            ("pack.code_date", &p.code_date),
        ] {
            if v.trim().is_empty() {
                return Err(self.err(key, line, "must not be empty", ""));
            }
        }
        if !(p.nominal_frequency_hz.is_finite() && p.nominal_frequency_hz > 0.0) {
            return Err(self.err(
                "pack.nominal_frequency_hz",
                line,
                format!("{} is not a frequency", p.nominal_frequency_hz),
                "e.g. 50.0 or 60.0 (Hz)",
            ));
        }
        let mut seen = std::collections::HashSet::new();
        for (i, s) in p.sources.iter().enumerate() {
            let line = self.spans.line(&format!("pack.sources[{i}]"));
            if s.id.trim().is_empty() {
                return Err(self.err(
                    format!("pack.sources[{i}].id"),
                    line,
                    "must not be empty",
                    "",
                ));
            }
            if !seen.insert(s.id.as_str()) {
                return Err(self.err(
                    format!("pack.sources[{i}].id"),
                    line,
                    format!("duplicate source id `{}`", s.id),
                    "source ids must be unique",
                ));
            }
        }
        Ok(())
    }

    pub(super) fn positive(
        &self,
        key: &str,
        line: Option<usize>,
        v: Option<f64>,
    ) -> Result<(), InputError> {
        match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                Err(self.err(key, line, format!("{x} must be a finite number > 0"), ""))
            }
            _ => Ok(()),
        }
    }

    pub(super) fn non_negative(
        &self,
        key: &str,
        line: Option<usize>,
        v: Option<f64>,
    ) -> Result<(), InputError> {
        match v {
            Some(x) if !(x.is_finite() && x >= 0.0) => {
                Err(self.err(key, line, format!("{x} must be a finite number ≥ 0"), ""))
            }
            _ => Ok(()),
        }
    }

    pub(super) fn range(
        &self,
        key: &str,
        line: Option<usize>,
        r: Option<Range>,
    ) -> Result<(), InputError> {
        let Some(r) = r else { return Ok(()) };
        if r.min.iter().chain(r.max.iter()).any(|x| !x.is_finite()) {
            return Err(self.err(
                key,
                line,
                "range bounds must be finite numbers",
                "omit a bound for an open range",
            ));
        }
        if let (Some(a), Some(b)) = (r.min, r.max) {
            if a > b {
                return Err(self.err(key, line, format!("min {a} > max {b}"), ""));
            }
        }
        Ok(())
    }

    pub(super) fn network(&self, n: &TestNetwork) -> Result<(), InputError> {
        let line = self.spans.line("test_network");
        self.positive("test_network.scr", line, n.scr)?;
        self.positive("test_network.x_over_r", line, n.x_over_r)?;
        if let Some(t) = n.tolerance {
            self.non_negative("test_network.tolerance.scr_rel", line, t.scr_rel)?;
            self.non_negative("test_network.tolerance.x_over_r_rel", line, t.x_over_r_rel)?;
        }
        Ok(())
    }

    pub(super) fn operating_point(&self, o: &OperatingPoint) -> Result<(), InputError> {
        let line = self.spans.line("operating_point");
        self.range("operating_point.p_pre_pu", line, o.p_pre_pu)?;
        self.range("operating_point.q_pre_pu", line, o.q_pre_pu)?;
        self.range("operating_point.v_pre_pu", line, o.v_pre_pu)
    }

    pub(super) fn cases(&self, cases: &[Case]) -> Result<(), InputError> {
        let mut seen = std::collections::HashSet::new();
        for (i, c) in cases.iter().enumerate() {
            let (key, line) = (
                format!("cases[{i}]"),
                self.spans.line(&format!("cases[{i}]")),
            );
            if c.id.trim().is_empty() || !seen.insert(c.id.as_str()) {
                return Err(self.err(
                    format!("{key}.id"),
                    line,
                    format!("case id `{}` is empty or duplicate", c.id),
                    "",
                ));
            }
            let bad_jump = c
                .delta_theta_deg
                .iter()
                .find(|d| !(d.is_finite() && **d != 0.0 && d.abs() <= 180.0));
            let bad_k = c
                .delta_theta_xtot
                .iter()
                .find(|k| !(k.is_finite() && **k != 0.0 && k.abs() <= 10.0));
            let one = c.delta_theta_deg.is_empty() != c.delta_theta_xtot.is_empty();
            if !one || bad_jump.is_some() || bad_k.is_some() {
                return Err(self.err(
                    format!("{key}.delta_theta_deg"),
                    line,
                    "needs non-zero jumps within ±180 deg in delta_theta_deg, or non-zero \
                     multiples of X_tot within ±10 in delta_theta_xtot (exactly one of the two)",
                    "e.g. delta_theta_deg = [-10.0, 10.0] or delta_theta_xtot = [0.3, -0.3]",
                ));
            }
            match c.p_pre_pu {
                Some(CaseP::Value(p)) if !p.is_finite() => {
                    return Err(self.err(
                        format!("{key}.p_pre_pu"),
                        line,
                        "must be a finite number",
                        "",
                    ));
                }
                Some(CaseP::Range(r)) => self.range(&format!("{key}.p_pre_pu"), line, Some(r))?,
                _ => {}
            }
            self.positive(&format!("{key}.spacing_s"), line, c.spacing_s)?;
            self.positive(&format!("{key}.scr"), line, c.scr)?;
            self.positive(&format!("{key}.x_over_r"), line, c.x_over_r)?;
            self.positive(&format!("{key}.xeff_pu"), line, c.xeff_pu)?;
        }
        Ok(())
    }

    /// Every `[consistency]` tolerance is a finite number ≥ 0, the jump angle's > 0.
    pub(super) fn consistency(&self, c: &ConsistencyTolerances) -> Result<(), InputError> {
        let line = |key: &str| {
            self.spans
                .line(&format!("consistency.{key}"))
                .or(self.spans.line("consistency"))
        };
        for (key, v) in [
            ("p_pre_pu", c.p_pre_pu),
            ("q_pre_pu", c.q_pre_pu),
            ("v_poi_pu", c.v_poi_pu),
            ("jump_time_s", c.jump_time_s),
            ("initial_excursion_rel", c.initial_excursion_rel),
            ("i_max_pu", c.i_max_pu),
            ("i_eq_pu", c.i_eq_pu),
            ("source_x_max_pu", c.source_x_max_pu),
        ] {
            self.non_negative(&format!("consistency.{key}"), line(key), Some(v))?;
        }
        for (key, v) in [
            ("jump_angle_deg", c.jump_angle_deg),
            ("max_step_ms", c.max_step_ms),
            ("max_tail_step_ms", c.max_tail_step_ms),
            ("grid_impedance_rel", c.grid_impedance_rel),
        ] {
            self.positive(&format!("consistency.{key}"), line(key), Some(v))?;
        }
        Ok(())
    }

    pub(super) fn measurement(&self, m: &Measurement) -> Result<(), InputError> {
        let line = self.spans.line("measurement");
        if let Some([a, b]) = m.pre_window_s {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(self.err(
                    "measurement.pre_window_s",
                    line,
                    format!("[{a}, {b}] is not a window"),
                    "e.g. [-0.100, 0.0]",
                ));
            }
            if b != 0.0 {
                return Err(self.err(
                    "measurement.pre_window_s",
                    line,
                    format!("the window must end at the jump (0), not {b}"),
                    "src/measure.rs averages P_pre over [t0 − length, t0)",
                ));
            }
        }
        if let Some(f) = m.filter {
            match (f.kind, f.tau_s) {
                (FilterKind::Lowpass1, Some(t)) if t.is_finite() && t > 0.0 => {}
                (FilterKind::Lowpass1, _) => {
                    return Err(self.err(
                        "measurement.filter.tau_s",
                        line,
                        "lowpass1 needs a time constant > 0 s",
                        "e.g. filter = { kind = \"lowpass1\", tau_s = 0.001 }",
                    ));
                }
                (FilterKind::None, Some(_)) => {
                    return Err(self.err(
                        "measurement.filter.tau_s",
                        line,
                        "a time constant with kind = \"none\" has no effect",
                        "remove tau_s or use kind = \"lowpass1\"",
                    ));
                }
                (FilterKind::None, None) => {}
            }
        }
        self.non_negative("measurement.emt_delay_s", line, m.emt_delay_s)
    }

    pub(super) fn current_limit(&self, c: &CurrentLimit) -> Result<(), InputError> {
        let line = self.spans.line("current_limit");
        if c.detection != Detection::IFraction {
            return Err(self.err(
                "current_limit.detection",
                line,
                "`declared` and `either` key the relaxation on the limiter threshold I_th; the \
                 codes relax when the inverter reaches its current limit I_max",
                "use detection = \"i_fraction\" (|i2| ≥ fraction·I_max for min_duration_s)",
            ));
        }
        if !(c.fraction.is_finite() && c.fraction > 0.0 && c.fraction <= 2.0) {
            return Err(self.err(
                "current_limit.fraction",
                line,
                format!("{} is outside (0, 2]", c.fraction),
                "e.g. 0.98 (of the declared I_max)",
            ));
        }
        self.non_negative("current_limit.min_duration_s", line, Some(c.min_duration_s))
    }

    pub(super) fn criterion(
        &self,
        doc: &PackFile,
        i: usize,
        c: &Criterion,
    ) -> Result<Compiled, InputError> {
        let key = format!("criteria[{i}]");
        let line = self.spans.line(&format!("criteria[{i}]"));
        if c.id.trim().is_empty() {
            return Err(self.err(format!("{key}.id"), line, "must not be empty", ""));
        }
        let Some(source) = doc.pack.sources.iter().find(|s| s.id == c.source) else {
            let ids: Vec<&str> = doc.pack.sources.iter().map(|s| s.id.as_str()).collect();
            return Err(self.err(
                format!("{key}.source"),
                line,
                format!("criterion `{}`: unknown source `{}`", c.id, c.source),
                format!(
                    "declare it in [[pack.sources]] (declared: {})",
                    ids.join(", ")
                ),
            ));
        };
        let read_needed = matches!(c.status, SourceStatus::Verbatim | SourceStatus::Paraphrase);
        if read_needed && !source.read {
            return Err(self.err(
                format!("{key}.status"),
                line,
                format!("criterion `{}` is `{}` but its source `{}` was not read", c.id, c.status, source.id),
                "verbatim and paraphrase need a source with read = true; otherwise use secondary or unverified",
            ));
        }
        if c.status == SourceStatus::Verbatim && c.quote.trim().is_empty() {
            return Err(self.err(
                format!("{key}.quote"),
                line,
                format!("criterion `{}` is `verbatim` but has no quote", c.id),
                "give the source's words in quote, or use paraphrase",
            ));
        }
        self.range(&format!("{key}.when.p_pre_pu"), line, c.when.p_pre_pu)?;
        self.range(
            &format!("{key}.when.abs_delta_theta_deg"),
            line,
            c.when.abs_delta_theta_deg,
        )?;
        self.threshold(&key, line, c)?;
        self.params(doc, &key, line, c)
    }

    pub(super) fn threshold(
        &self,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<(), InputError> {
        let metric = c.metric.as_str();
        let (dim, t) = match (c.metric.threshold_dim(), c.threshold) {
            (None, None) => return Ok(()),
            (None, Some(_)) => {
                return Err(self.err(
                    format!("{key}.threshold"),
                    line,
                    format!("metric `{metric}` takes no threshold"),
                    format!("its parameters are: {}", c.metric.param_keys()),
                ))
            }
            (Some(_), None) => {
                return Err(self.err(
                    format!("{key}.threshold"),
                    line,
                    format!("metric `{metric}` needs a threshold"),
                    "e.g. threshold = { min = { value = 0.2, unit = \"pu\" } }",
                ))
            }
            (Some(d), Some(t)) => (d, t),
        };
        if t.min.is_none() && t.max.is_none() {
            return Err(self.err(
                format!("{key}.threshold"),
                line,
                "needs `min` or `max` (or both)",
                "",
            ));
        }
        for (side, q) in [("min", t.min), ("max", t.max)] {
            let Some(q) = q else { continue };
            if !dim.units().contains(&q.unit) {
                let allowed: Vec<&str> = dim.units().iter().map(|u| u.as_str()).collect();
                return Err(self.err(
                    format!("{key}.threshold.{side}.unit"),
                    line,
                    format!("unit `{}` does not fit metric `{metric}`", q.unit.as_str()),
                    format!("use one of: {}", allowed.join(", ")),
                ));
            }
            if !q.value.is_finite() {
                return Err(self.err(
                    format!("{key}.threshold.{side}.value"),
                    line,
                    "must be a finite number",
                    "",
                ));
            }
        }
        if let (Some(a), Some(b)) = (t.min, t.max) {
            if a.unit == b.unit && a.value > b.value {
                return Err(self.err(
                    format!("{key}.threshold"),
                    line,
                    format!("min {} > max {}", a.value, b.value),
                    "",
                ));
            }
        }
        Ok(())
    }

    pub(super) fn typed<T: serde::de::DeserializeOwned>(
        &self,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<T, InputError> {
        toml::Value::Table(c.params.clone())
            .try_into::<T>()
            .map_err(|e| {
                let message = e.message().trim().to_string();
                self.err(
                    join_key(&format!("{key}.params"), field_in_message(&message)),
                    line,
                    format!("metric `{}`: {message}", c.metric.as_str()),
                    format!(
                        "parameters of `{}`: {}",
                        c.metric.as_str(),
                        c.metric.param_keys()
                    ),
                )
            })
    }

    pub(super) fn time_param(
        &self,
        key: &str,
        line: Option<usize>,
        q: Option<Quantity>,
    ) -> Result<(), InputError> {
        match q {
            Some(q) if !q.unit.is_time() => Err(self.err(
                format!("{key}.unit"),
                line,
                format!("unit `{}` is not a time", q.unit.as_str()),
                "use s, ms or cycle",
            )),
            Some(q) if !(q.value.is_finite() && q.value >= 0.0) => Err(self.err(
                format!("{key}.value"),
                line,
                "must be a finite time ≥ 0",
                "",
            )),
            _ => Ok(()),
        }
    }

    pub(super) fn params(
        &self,
        doc: &PackFile,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<Compiled, InputError> {
        let pk = format!("{key}.params");
        let nn = |name: &str, v: Option<f64>| self.non_negative(&format!("{pk}.{name}"), line, v);
        let time =
            |name: &str, q: Option<Quantity>| self.time_param(&format!("{pk}.{name}"), line, q);
        Ok(match c.metric {
            Metric::OpposingDirection => {
                let p: DirectionParams = self.typed(key, line, c)?;
                time("exempt_initial", p.exempt_initial)?;
                if let Some(r) = p
                    .excursion_tolerance_rel
                    .filter(|r| !(r.is_finite() && *r >= -1.0))
                {
                    let k = format!("{pk}.excursion_tolerance_rel");
                    return Err(self.err(
                        &k,
                        line,
                        format!("{r} must be a finite number ≥ −1 (−1: no excursion at all)"),
                        "",
                    ));
                }
                Compiled::Direction(p)
            }
            Metric::PeakOpposingChange => {
                let p: PeakParams = self.typed(key, line, c)?;
                time("window", p.window)?;
                Compiled::Peak(p)
            }
            Metric::RiseTime => {
                let p: RiseParams = self.typed(key, line, c)?;
                if p.fraction.is_some_and(|f| !(f > 0.0 && f <= 1.0)) {
                    return Err(self.err(
                        format!("{pk}.fraction"),
                        line,
                        "must lie in (0, 1]",
                        "e.g. 0.9 for '90 % of the initial change'",
                    ));
                }
                time("exempt_initial", p.exempt_initial)?;
                Compiled::Rise(p)
            }
            Metric::SustainedDisplacement => {
                let p: SustainParams = self.typed(key, line, c)?;
                nn("band_pu", p.band_pu)?;
                Compiled::Sustain(p)
            }
            Metric::SettlesToPre => {
                let p: SettleParams = self.typed(key, line, c)?;
                nn("band_pu", p.band_pu)?;
                Compiled::Settle
            }
            Metric::DampingRatio => {
                self.typed::<NoParams>(key, line, c)?;
                Compiled::Damping
            }
            Metric::NoTrip => {
                let p: TripParams = self.typed(key, line, c)?;
                nn("i_min_pu", p.i_min_pu)?;
                time("tail", p.tail)?;
                time("return_within", p.return_within)?;
                Compiled::Trip(p)
            }
            Metric::NoMomentaryCessation => {
                let p: CessationParams = self.typed(key, line, c)?;
                nn("i_min_pu", p.i_min_pu)?;
                time("exempt_initial", p.exempt_initial)?;
                Compiled::Cessation(p)
            }
            Metric::CurrentWithinDeclaredLimit => {
                let p: LimitParams = self.typed(key, line, c)?;
                nn("tolerance_pu", p.tolerance_pu)?;
                Compiled::Limit(p)
            }
            Metric::OcpBoundConsistency => {
                let p: ConsistencyParams = self.typed(key, line, c)?;
                nn("tolerance_pu", p.tolerance_pu)?;
                nn("i_tolerance_pu", p.i_tolerance_pu)?;
                Compiled::Consistency(p)
            }
            Metric::DipVsOcpBound => {
                let p: DipRatioParams = self.typed(key, line, c)?;
                self.positive(&format!("{pk}.floor_pu"), line, p.floor_pu)?;
                Compiled::DipRatio(p)
            }
            Metric::Envelope => Compiled::Envelope(Box::new(self.envelope(doc, key, line, c)?)),
            Metric::OscillationSettled => {
                let p: RippleParams = self.typed(key, line, c)?;
                time("at", p.at)?;
                self.positive_time(&format!("{pk}.window"), line, p.window, doc)?;
                Compiled::Settled(p)
            }
            Metric::DistortionDissipates => {
                let p: DistortionParams = self.typed(key, line, c)?;
                self.positive_time(&format!("{pk}.window"), line, p.window, doc)?;
                time("exempt_initial", p.exempt_initial)?;
                self.positive(&format!("{pk}.floor_pu"), line, p.floor_pu)?;
                Compiled::Distortion(p)
            }
            Metric::PhaseJumpPower => {
                let p: PhaseJumpPowerParams = self.typed(key, line, c)?;
                self.positive_time(&format!("{pk}.window"), line, p.window, doc)?;
                Compiled::PhaseJumpPower(p)
            }
            Metric::SampleInterval => {
                self.typed::<NoParams>(key, line, c)?;
                Compiled::SampleInterval
            }
            Metric::CurrentResponse => {
                let p: PhaseJumpPowerParams = self.typed(key, line, c)?;
                self.positive_time(&format!("{pk}.window"), line, p.window, doc)?;
                Compiled::CurrentResponse(p)
            }
            Metric::LimitDuration => {
                let p: LimitDurationParams = self.typed(key, line, c)?;
                if p.fraction.is_some_and(|f| !(f > 0.0 && f <= 2.0)) {
                    return Err(self.err(
                        format!("{pk}.fraction"),
                        line,
                        "must lie in (0, 2]",
                        "e.g. 0.98 (of the declared I_max)",
                    ));
                }
                Compiled::LimitDuration(p)
            }
        })
    }

    /// A time parameter that must be > 0 when given.
    pub(super) fn positive_time(
        &self,
        key: &str,
        line: Option<usize>,
        q: Option<Quantity>,
        doc: &PackFile,
    ) -> Result<(), InputError> {
        self.time_param(key, line, q)?;
        match q.and_then(|q| q.seconds(doc.pack.nominal_frequency_hz)) {
            Some(s) if s <= 0.0 => Err(self.err(
                key,
                line,
                "must be a time > 0",
                "e.g. { value = 0.5, unit = \"s\" }",
            )),
            _ => Ok(()),
        }
    }

    pub(super) fn envelope(
        &self,
        doc: &PackFile,
        key: &str,
        line: Option<usize>,
        c: &Criterion,
    ) -> Result<EnvelopeCfg, InputError> {
        let pk = format!("{key}.params");
        let raw: EnvelopeRaw = self.typed(key, line, c)?;
        for (name, q) in [
            ("emt_delay", raw.emt_delay),
            ("horizon", raw.horizon),
            ("min_span", raw.min_span),
            ("start_offset", raw.start_offset),
            ("dt", raw.dt),
        ] {
            self.time_param(&format!("{pk}.{name}"), line, q)?;
        }
        let f = doc.pack.nominal_frequency_hz;
        if raw
            .dt
            .and_then(|q| q.seconds(f))
            .is_some_and(|dt| dt <= 0.0)
        {
            return Err(self.err(
                format!("{pk}.dt"),
                line,
                "the envelope time step must be > 0",
                "e.g. dt = { value = 1.0, unit = \"ms\" }",
            ));
        }
        self.non_negative(&format!("{pk}.tol_pu"), line, raw.tol_pu)?;
        let span = |q: Option<Quantity>| q.and_then(|q| q.seconds(f));
        if let (Some(m), Some(h)) = (span(raw.min_span), span(raw.horizon)) {
            if m > h {
                return Err(self.err(
                    format!("{pk}.min_span"),
                    line,
                    format!("{m} s is beyond the horizon {h} s"),
                    "min_span is how much of the horizon a trace must cover: at most the horizon",
                ));
            }
        }
        let Some(scr) = doc.test_network.scr else {
            return Err(self.err(
                "test_network.scr",
                self.spans.line("test_network"),
                format!("criterion `{}` (envelope) needs the grid SCR", c.id),
                "set [test_network].scr; the test's declared SCR (Context::scr) overrides it",
            ));
        };
        let cfg = EnvelopeCfg {
            raw,
            emt_default_s: doc
                .measurement
                .emt_delay_s
                .unwrap_or(envelope::DYCOV_EMT_DELAY_S),
            scr_default: scr,
        };
        self.envelope_sample(&pk, line, &cfg, f)?;
        Ok(cfg)
    }

    /// Runs src/envelope.rs's own validation on the pack's parameters (with a sample jump and
    /// P0 inside the power limits), so a bad D/H/limit is a load error.
    pub(super) fn envelope_sample(
        &self,
        pk: &str,
        line: Option<usize>,
        cfg: &EnvelopeCfg,
        f_nom: f64,
    ) -> Result<(), InputError> {
        let m = sample_measurements();
        let mut ctx = sample_context(&m, f_nom);
        // The unit's D, H, Xeff are declared per test; absent here, a valid placeholder lets
        // the other parameters be checked (the pack's own values, when given, are checked).
        ctx.unit = crate::declaration::UnitSection {
            d: Some(cfg.raw.d.unwrap_or(100.0)),
            h_s: Some(cfg.raw.h_s.unwrap_or(2.0)),
            xeff_pu: Some(cfg.raw.xeff_pu.unwrap_or(0.2)),
            phase_jump_power_pu: None,
        };
        let mut p = envelope_params(cfg, &ctx, 0.0).expect("D, H, Xeff are set");
        p.p0_pu = 0.5 * (p.p_min_pu + p.p_max_pu);
        p.validate().map_err(|e| {
            let field = match &e {
                // Pack keys are the library's names, but for the delay (a quantity in a pack).
                crate::Error::Envelope { param, .. } => match *param {
                    "emt_delay_s" => "emt_delay",
                    p => p,
                },
                _ => "",
            };
            self.err(
                join_key(pk, (!field.is_empty()).then(|| field.to_string())),
                line,
                e.to_string(),
                "see the envelope parameters in rules/README.md",
            )
        })
    }

    pub(super) fn unique_ids(&self, doc: &PackFile) -> Result<(), InputError> {
        let mut seen = std::collections::HashSet::with_capacity(doc.criteria.len());
        for (i, c) in doc.criteria.iter().enumerate() {
            if !seen.insert(c.id.as_str()) {
                return Err(self.err(
                    format!("criteria[{i}].id"),
                    self.spans.line(&format!("criteria[{i}]")),
                    format!("duplicate criterion id `{}`", c.id),
                    "criterion ids must be unique",
                ));
            }
        }
        Ok(())
    }

    pub(super) fn classification(&self, doc: &PackFile) -> Result<(), InputError> {
        let c = &doc.classification;
        let line = self.spans.line("classification");
        if let Some(t) = c
            .tolerance_rel
            .filter(|t| !(t.is_finite() && (0.0..=1.0).contains(t)))
        {
            return Err(self.err(
                "classification.tolerance_rel",
                line,
                format!("{t} is outside [0, 1]"),
                "e.g. 0.15 for 'within 15 %'",
            ));
        }
        let by_id: std::collections::HashMap<&str, &Criterion> =
            doc.criteria.iter().map(|cr| (cr.id.as_str(), cr)).collect();
        let mut listed: std::collections::HashSet<&str> = std::collections::HashSet::new();
        let lists = [
            ("data_inconsistent", &c.data_inconsistent),
            ("control_deficiency", &c.control_deficiency),
            ("insufficient_margin", &c.insufficient_margin),
        ];
        for (name, ids) in lists {
            let twice = ids.iter().find(|id| !listed.insert(id.as_str()));
            if let Some(id) = twice {
                return Err(self.err(
                    format!("classification.{name}"),
                    line,
                    format!("criterion `{id}` is listed twice"),
                    "list each criterion under one class",
                ));
            }
            let info = ids.iter().find(|id| {
                by_id
                    .get(id.as_str())
                    .is_some_and(|cr| cr.on_fail() == OnFail::Info)
            });
            if let Some(id) = info {
                return Err(self.err(
                    format!("classification.{name}"),
                    line,
                    format!(
                        "criterion `{id}` is `on_fail = \"info\"`, which never decides a class"
                    ),
                    "remove it from the list, or make it warn",
                ));
            }
            let bound = ids.iter().find(|id| {
                by_id.get(id.as_str()).is_some_and(|cr| {
                    matches!(
                        cr.metric,
                        Metric::OcpBoundConsistency | Metric::DipVsOcpBound
                    )
                })
            });
            if let Some(id) = bound {
                return Err(self.err(
                    format!("classification.{name}"),
                    line,
                    format!("criterion `{id}` compares dip depths with the bound, which move with discretisation near I_mono: it cannot decide a class"),
                    "remove it from the list: gfmcheck classifies the dip in current (equivalent current, docs/verdicts.md) and reports the criterion beside it",
                ));
            }
            if let Some(bad) = ids.iter().find(|id| !by_id.contains_key(id.as_str())) {
                return Err(self.err(
                    format!("classification.{name}"),
                    line,
                    format!("unknown criterion id `{bad}`"),
                    "list ids of [[criteria]] entries",
                ));
            }
        }
        Ok(())
    }

    pub(super) fn overrides(&self, doc: &PackFile) -> Result<(), InputError> {
        match collect_overrides(doc, doc.pack.nominal_frequency_hz).1 {
            None => Ok(()),
            Some((i, message)) => Err(self.err(
                format!("criteria[{i}].params"),
                self.spans.line(&format!("criteria[{i}]")),
                message,
                "src/measure.rs measures each quantity once per trace: give every criterion the same value",
            )),
        }
    }
}

/// Measurements used only to validate envelope parameters at load (and, in tests, to list
/// the struct's fields).
pub(crate) fn sample_measurements() -> Measurements {
    Measurements {
        t0_s: 0.0,
        p_pre_pu: 0.0,
        initial_excursion_pu: 0.0,
        t_lim_s: None,
        p_min_window_pu: 0.0,
        phase2_from_s: 0.0,
        dip_window_pu: 0.0,
        i2_max_pu: None,
        peak_opposing_change_pu: 0.0,
        t_peak_s: 0.0,
        initial_change_pu: 0.0,
        rise_time_s: None,
        displaced_s: None,
        settling_time_s: None,
        damping_ratio: None,
        damping_half_waves: 0,
        min_i2_pu: None,
        momentary_cessation: None,
        returns: true,
    }
}

pub(super) fn sample_context(m: &Measurements, f_nom_hz: f64) -> Context<'_> {
    Context {
        m,
        dtheta_deg: -10.0,
        p_pre_pu: 0.0,
        current_limited: Some(false),
        f_nom_hz,
        i_max_declared_pu: 1.0,
        dip_bound_pu: None,
        geometric_dip_predicted_pu: 0.0,
        scr: None,
        time_s: &[],
        p_poi_pu: &[],
        i2_pu: &[],
        ideal_i2_pu: &[],
        unit: Default::default(),
    }
}
