//! Referring to a channel: by its full name as the file spells it, or by its description
//! alone when that is unambiguous. The description is the part after the group prefix
//! (PSCAD `P3:PIBR1_2` → `PIBR1_2`) or the field of an MCAP `/topic.field` or `topic.field`
//! (a field that is all digits, as in `V1.2`, is no description). Lookups try, in
//! order: the exact name, the description, then both ignoring ASCII case; the first step
//! with any match decides, and more than one match there is ambiguous (the caller lists the
//! candidates and asks for the full name). Built once per file, a lookup costs O(1).

use std::collections::HashMap;

/// The description of a channel name: after its first `:` (`Group:Desc`), or the field of
/// `topic.field` (not all digits); `None` when the name has neither.
pub fn description(name: &str) -> Option<&str> {
    if let Some((_, d)) = name.split_once(':') {
        return Some(d).filter(|d| !d.is_empty());
    }
    name.rsplit_once('.')
        .map(|(_, f)| f)
        .filter(|f| !f.is_empty() && !f.bytes().all(|b| b.is_ascii_digit()))
}

/// Why a lookup failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Lookup {
    /// Nothing matches.
    Missing,
    /// Several channels match at the deciding step (their full names).
    Ambiguous(Vec<String>),
}

/// The four lookup steps over a list of names.
pub struct NameIndex<'a> {
    names: Vec<&'a str>,
    steps: [HashMap<String, Vec<usize>>; 4],
}

impl<'a> NameIndex<'a> {
    /// Indexes `names` (in order; a lookup returns positions in it).
    pub fn new(names: impl IntoIterator<Item = &'a str>) -> Self {
        let names: Vec<&str> = names.into_iter().collect();
        let mut steps: [HashMap<String, Vec<usize>>; 4] = Default::default();
        for (k, n) in names.iter().enumerate() {
            let d = description(n);
            let keys = [
                Some(n.to_string()),
                d.map(str::to_string),
                Some(n.to_ascii_lowercase()),
                d.map(str::to_ascii_lowercase),
            ];
            for (step, key) in steps.iter_mut().zip(keys) {
                if let Some(key) = key {
                    step.entry(key).or_default().push(k);
                }
            }
        }
        Self { names, steps }
    }

    /// The index of the one channel `wanted` refers to.
    pub fn find(&self, wanted: &str) -> Result<usize, Lookup> {
        let keys = [wanted.to_string(), wanted.to_ascii_lowercase()];
        for (s, step) in self.steps.iter().enumerate() {
            match step.get(&keys[s / 2]).map(Vec::as_slice) {
                Some([one]) => return Ok(*one),
                Some(many) if !many.is_empty() => {
                    return Err(Lookup::Ambiguous(
                        many.iter().map(|&k| self.names[k].to_string()).collect(),
                    ))
                }
                _ => {}
            }
        }
        Err(Lookup::Missing)
    }

    /// The full name `wanted` refers to.
    pub fn full_name(&self, wanted: &str) -> Result<&'a str, Lookup> {
        self.find(wanted).map(|k| self.names[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_then_description_then_case() {
        let ix = NameIndex::new([
            "P3:PIBR1_2",
            "P3:Q",
            "P4:Q",
            "/inv.p",
            "Time",
            "q",
            "V1.2",
            "poi.I2",
        ]);
        assert_eq!(ix.full_name("P3:PIBR1_2"), Ok("P3:PIBR1_2"));
        assert_eq!(ix.full_name("PIBR1_2"), Ok("P3:PIBR1_2"));
        assert_eq!(ix.full_name("pibr1_2"), Ok("P3:PIBR1_2"));
        assert_eq!(ix.full_name("p"), Ok("/inv.p"));
        // The exact name decides before the descriptions that also match it.
        assert_eq!(ix.full_name("q"), Ok("q"));
        assert_eq!(
            ix.full_name("Q"),
            Err(Lookup::Ambiguous(vec!["P3:Q".into(), "P4:Q".into()]))
        );
        assert_eq!(ix.full_name("time"), Ok("Time"));
        assert_eq!(ix.full_name("I2"), Ok("poi.I2"));
        assert_eq!(ix.full_name("2"), Err(Lookup::Missing));
        assert_eq!(ix.full_name("nope"), Err(Lookup::Missing));
    }
}
