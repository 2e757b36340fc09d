//! The input fingerprint of a sweep: one hash of everything that determines a row — the sweep
//! file's text, the resolved base design, every cycle's samples, the control and performance
//! settings, and the hevx build — kept input by input, so that a mismatch can say which input
//! changed.

use std::collections::BTreeMap;

use crate::eval::perf::PerfParams;

use super::Sweep;

/// blake3 of `bytes`, hex, the first 128 bits (32 hex digits).
pub fn hash_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex()[..32].to_string()
}

/// What a sweep's rows depend on, input by input.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Fingerprint {
    /// Input name → its hash (or, for `hevx`, the build's label itself).
    pub inputs: BTreeMap<String, String>,
}

impl Fingerprint {
    /// The fingerprint of `sweep` run with performance settings `perf`.
    pub fn of(sweep: &Sweep, perf: &PerfParams) -> Fingerprint {
        let mut inputs = BTreeMap::new();
        inputs.insert("sweep_text".into(), hash_hex(sweep.text.as_bytes()));
        let base = toml::to_string(&sweep.base).unwrap_or_else(|e| format!("{e}"));
        inputs.insert("base_design".into(), hash_hex(base.as_bytes()));
        for c in &sweep.cycles {
            let mut bytes = Vec::with_capacity(c.time_s.len() * 24 + 16);
            for v in [&c.time_s, &c.speed_mps, &c.grade] {
                bytes.extend((v.len() as u64).to_le_bytes());
                for x in v.iter() {
                    bytes.extend(x.to_bits().to_le_bytes());
                }
            }
            for iv in &c.key_off_s {
                bytes.extend(iv[0].to_bits().to_le_bytes());
                bytes.extend(iv[1].to_bits().to_le_bytes());
            }
            inputs.insert(format!("cycle:{}", c.name), hash_hex(&bytes));
        }
        let control = serde_json::to_string(&sweep.control).unwrap_or_default();
        inputs.insert("control".into(), hash_hex(control.as_bytes()));
        if let Some(d) = &sweep.driveability {
            // The base design's `[dynamic]` section with the step and limits in force.
            let dynamic = serde_json::to_string(&d.params).unwrap_or_default();
            inputs.insert("dynamic".into(), hash_hex(dynamic.as_bytes()));
        }
        let perf = serde_json::to_string(perf).unwrap_or_default();
        inputs.insert("performance".into(), hash_hex(perf.as_bytes()));
        inputs.insert("hevx".into(), crate::io::provenance::label());
        Fingerprint { inputs }
    }

    /// The one hash of all inputs.
    pub fn hash(&self) -> String {
        let text = serde_json::to_string(&self.inputs).expect("a map of strings serialises");
        hash_hex(text.as_bytes())
    }

    /// The inputs as JSON (a results file's `fingerprint_inputs`).
    pub fn to_json(&self) -> String {
        serde_json::to_string(&self.inputs).expect("a map of strings serialises")
    }

    /// What changed from `old` to `self`, in words: "the base design", "cycle udds's samples",
    /// "the hevx build (0.1.0 (commit a) → 0.1.0 (commit b))". Empty when nothing did.
    pub fn changes_from(&self, old: &Fingerprint) -> Vec<String> {
        let keys: std::collections::BTreeSet<&String> =
            self.inputs.keys().chain(old.inputs.keys()).collect();
        keys.into_iter()
            .filter(|k| self.inputs.get(*k) != old.inputs.get(*k))
            .map(|k| {
                let (new, was) = (self.inputs.get(k), old.inputs.get(k));
                let name = describe(k);
                match (was, new) {
                    (None, Some(_)) => format!("{name} was added"),
                    (Some(_), None) => format!("{name} was removed"),
                    (Some(a), Some(b)) if k == "hevx" => format!("{name} ({a} → {b})"),
                    _ => name,
                }
            })
            .collect()
    }
}

fn describe(key: &str) -> String {
    match key {
        "sweep_text" => "the sweep file's text".into(),
        "base_design" => "the base design's contents".into(),
        "control" => "the control settings".into(),
        "performance" => "the performance-test settings".into(),
        "hevx" => "the hevx build".into(),
        k => match k.strip_prefix("cycle:") {
            Some(c) => format!("cycle {c}'s samples"),
            None => k.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_is_blake3() {
        // blake3("abc"), the reference implementation's test vector.
        assert_eq!(hash_hex(b"abc"), "6437b3ac38465133ffb63b75273a8db5");
    }

    #[test]
    fn changes_are_named_input_by_input() {
        let mut a = Fingerprint {
            inputs: BTreeMap::new(),
        };
        a.inputs.insert("sweep_text".into(), "1".into());
        a.inputs.insert("base_design".into(), "2".into());
        a.inputs.insert("cycle:udds".into(), "3".into());
        a.inputs.insert("hevx".into(), "0.1.0 (commit a)".into());
        let mut b = a.clone();
        assert!(b.changes_from(&a).is_empty());
        assert_eq!(a.hash(), b.hash());
        b.inputs.insert("base_design".into(), "9".into());
        b.inputs.insert("cycle:udds".into(), "8".into());
        b.inputs.insert("hevx".into(), "0.1.0 (commit b)".into());
        assert_eq!(
            b.changes_from(&a),
            vec![
                "the base design's contents",
                "cycle udds's samples",
                "the hevx build (0.1.0 (commit a) → 0.1.0 (commit b))"
            ]
        );
        assert_ne!(a.hash(), b.hash());
    }
}
