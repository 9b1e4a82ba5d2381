//! [`ConfigFile`]: the JSON format of `--config` (README.md), one configuration for every
//! observer the command line names or a list of named observers, each over its `base`.

use clutch_observer::Config;

use super::{ObserverSpec, Oracle};
use crate::strict_json;
use crate::ukf::UkfConfig;

/// The observers of a JSON configuration file, the format of `clutch replay --config`
/// (README.md): one [`Config`] for every observer the command line names, or
/// `{"observers": [{"name": .., "base": "paper", "config": {..}}, ..]}`. Missing fields take
/// those of the entry's `base`: `"default"` ([`Config::default`], also without `base`) or
/// `"paper"` ([`Config::paper`]); an unknown field at any level is an error that names it.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigFile {
    /// One configuration for every observer.
    One {
        /// The configuration (boxed: it is large beside the other variant).
        config: Box<Config<f64>>,
        /// Whether the file sets `order` (then `config` is that order, and the default
        /// selection is `config` alone).
        sets_order: bool,
    },
    /// Named observers, each with its own configuration.
    Named(Vec<ObserverSpec>),
}

/// The configuration an entry of a [`ConfigFile`] starts from.
#[derive(Debug, Clone, Copy, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum Base {
    /// [`Config::default`].
    #[default]
    Default,
    /// [`Config::paper`].
    Paper,
    /// The unscented Kalman filter peer ([`Ukf`]) with [`UkfConfig::default`] noise, on the
    /// model and initial values of [`Config::default`].
    Ukf,
}

/// One entry of the `observers` list of a [`ConfigFile`].
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NamedEntry {
    name: String,
    #[serde(default)]
    base: Option<Base>,
    #[serde(default)]
    config: Option<serde_json::Value>,
    /// An oracle for error budgets: the parts of each simulated run's truth it is given
    /// (`"load"`, `"calibration"`, or of the calibration `"conductances"` or `"friction"`).
    #[serde(default)]
    truth: Vec<String>,
    /// The noise model of a `"ukf"` entry, its fields over [`UkfConfig::default`].
    #[serde(default)]
    ukf: Option<serde_json::Value>,
    /// A study calibrates this observer's nominal model on a second run of each truck
    /// ([`Calibrated`](super::Calibrated)).
    #[serde(default)]
    calibrated: Option<CalibratedEntry>,
}

/// The `calibrated` part of an entry: `{"pressure": "required", "params": ["c_supp", ..]}`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibratedEntry {
    /// `"required"` (default), `"where_recorded"` or `"ignored"` (position only).
    #[serde(default)]
    pressure: Option<String>,
    /// The parameters (names as `clutch calibrate --params`); default its default.
    #[serde(default)]
    params: Option<Vec<String>>,
    /// Where the load weights and damping start: `"calibrated"` (default) or
    /// `"configured"` (the entry's `theta0`, `d0`).
    #[serde(default)]
    initial: Option<String>,
}

impl CalibratedEntry {
    fn plan(self) -> Result<super::Calibrated, String> {
        use crate::calibration::{Parameter, PressureUse, DEFAULT_PARAMETERS};
        let pressure = match self.pressure.as_deref() {
            None => PressureUse::Required,
            Some(name) => PressureUse::from_name(name).map_err(|e| format!("calibrated.{e}"))?,
        };
        let parameters = match self.params {
            None => DEFAULT_PARAMETERS.to_vec(),
            Some(names) => Parameter::parse_list(&names).map_err(|e| format!("calibrated.params: {e}"))?,
        };
        let initial = match self.initial.as_deref() {
            None => super::CalibratedStart::default(),
            Some(name) => super::CalibratedStart::from_name(name).map_err(|e| format!("calibrated.{e}"))?,
        };
        Ok(super::Calibrated { pressure, parameters, initial })
    }
}

/// True if `b` and `p` are the JSON of two different choices of one enum with data,
/// `{"travel": {..}}` and `{"always": ..}`: objects of one key each, the keys different.
fn other_variant(
    b: &serde_json::Map<String, serde_json::Value>,
    p: &serde_json::Map<String, serde_json::Value>,
) -> bool {
    b.len() == 1 && p.len() == 1 && b.keys().ne(p.keys())
}

/// `patch` laid over `base`: structs merged field by field; an enum variant (`"measured"`,
/// `{"travel": {..}}`) replaced by another variant and merged with the same one; anything
/// else replaced.
fn merge(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p)) if !other_variant(b, &p) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// `CamelCase` as `snake_case`: the spelling of an enum choice before and now.
fn snake_case(old: &str) -> String {
    let mut out = String::with_capacity(old.len() + 4);
    for (i, c) in old.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// True for the old spelling of an enum choice: ASCII letters and digits, capitalised.
fn is_old_spelling(s: &str) -> bool {
    s.starts_with(|c: char| c.is_ascii_uppercase()) && s.chars().all(|c| c.is_ascii_alphanumeric())
}

/// Rewrite the enum choices of a configuration's JSON spelt as before (`"Reduced"`,
/// `{"LeastSquares": {..}}`, `{"Interval": {..}}`) in today's snake_case (`"reduced"`,
/// `{"least_squares": ..}`); returns each old spelling found with its new one. Every
/// string and key of a configuration that is capitalised is such a choice.
pub fn modernise(value: &mut serde_json::Value) -> Vec<(String, String)> {
    let mut found = Vec::new();
    modernise_into(value, &mut found);
    found
}

fn modernise_into(value: &mut serde_json::Value, found: &mut Vec<(String, String)>) {
    match value {
        serde_json::Value::String(s) if is_old_spelling(s) => *s = noted(s, found),
        serde_json::Value::Object(m) => {
            let old = std::mem::take(m);
            for (k, mut v) in old {
                let k = if is_old_spelling(&k) { noted(&k, found) } else { k };
                modernise_into(&mut v, found);
                m.insert(k, v);
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|v| modernise_into(v, found)),
        _ => {}
    }
}

/// The new spelling of `old`, noted in `found` once.
fn noted(old: &str, found: &mut Vec<(String, String)>) -> String {
    let new = snake_case(old);
    if !found.iter().any(|(o, _)| o == old) {
        found.push((old.to_owned(), new.clone()));
    }
    new
}

/// The configuration of `text` (JSON of a configuration, some fields or all) laid over
/// `base`: the fields given replace `base`'s, field by field as the entries of a
/// [`ConfigFile`] lie over theirs (old spellings read as today's). What `clutch calibrate
/// --out` writes, over `Config::default()`, is the program's `--config`.
///
/// # Errors
/// Text that is not JSON, a key given twice, an unknown field or a value of the wrong type,
/// named.
pub fn config_over(base: &Config<f64>, text: &str) -> Result<Config<f64>, String> {
    let mut patch = strict_json::parse(text)?;
    modernise(&mut patch);
    let mut merged = serde_json::to_value(base).map_err(|e| e.to_string())?;
    merge(&mut merged, patch);
    strict_json::from_value(&merged).map_err(|e| e.to_string())
}

/// The enum choices of a [`ConfigFile`]'s text spelt as before snake_case, each with its
/// new spelling (read either way; the old spelling deserves a deprecation note). Empty for
/// text that is not JSON (its error comes from [`ConfigFile::from_json`]).
pub fn old_spellings(text: &str) -> Vec<(String, String)> {
    let Ok(mut value) = serde_json::from_str::<serde_json::Value>(text) else {
        return Vec::new();
    };
    match value.get_mut("observers").and_then(|o| o.as_array_mut()) {
        Some(entries) => {
            let mut found = Vec::new();
            for e in entries {
                for part in ["config", "ukf"] {
                    if let Some(v) = e.get_mut(part) {
                        for pair in modernise(v) {
                            if !found.contains(&pair) {
                                found.push(pair);
                            }
                        }
                    }
                }
            }
            found
        }
        None => modernise(&mut value),
    }
}

impl NamedEntry {
    /// The entry's configuration: its `config` over its `base`.
    fn config(self) -> Result<ObserverSpec, String> {
        let name = self.name;
        let context = |e: serde_json::Error| format!("observer {name:?}: {e}");
        let config = match (self.base, self.config) {
            (None | Some(Base::Default | Base::Ukf), None) => Config::default(),
            (Some(Base::Paper), None) => Config::paper(),
            (None | Some(Base::Default | Base::Ukf), Some(v)) => strict_json::from_value(&v).map_err(context)?,
            (Some(Base::Paper), Some(mut v)) => {
                // The old spellings as today's, so that a choice merges with the base's.
                modernise(&mut v);
                // An array is not merged but replaces the base, and is then refused.
                let mut merged = serde_json::to_value(Config::<f64>::paper()).map_err(context)?;
                merge(&mut merged, v);
                strict_json::from_value(&merged).map_err(context)?
            }
        };
        let ukf = match (self.base, self.ukf) {
            (Some(Base::Ukf), None) => Some(UkfConfig::default()),
            (Some(Base::Ukf), Some(v)) => Some(strict_json::from_value(&v).map_err(context)?),
            (_, None) => None,
            (_, Some(_)) => {
                return Err(format!("observer {name:?}: \"ukf\" noise settings need \"base\": \"ukf\""));
            }
        };
        let oracle = Oracle::from_names(&self.truth).map_err(|e| format!("observer {name:?}: {e}"))?;
        let calibrated = match self.calibrated {
            None => None,
            Some(c) => Some(c.plan().map_err(|e| format!("observer {name:?}: {e}"))?),
        };
        if calibrated.is_some() && oracle.calibration() {
            return Err(format!(
                "observer {name:?}: is given the true calibration and is calibrated: one or the other"
            ));
        }
        Ok(ObserverSpec { name, config, oracle, ukf, calibrated })
    }
}

/// The `{"observers": [..]}` form of a [`ConfigFile`].
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NamedList {
    observers: Vec<NamedEntry>,
}

impl ConfigFile {
    /// Parse the JSON `text` strictly ([`strict_json`](crate::strict_json)). Names and
    /// configurations are not validated here (see [`validate`]).
    ///
    /// # Errors
    /// Text that is not JSON, a value of the wrong type, an unknown field at any level or a
    /// key given twice in one object (named, with its line and column where the file is
    /// read as a whole; with the observer's name inside an entry), an array where an object
    /// is expected, or an empty observer list.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let value = strict_json::parse(text)?;
        if value.get("observers").is_some() {
            let list: NamedList = strict_json::from_str(text)?;
            if list.observers.is_empty() {
                return Err("the observer list is empty".to_owned());
            }
            Ok(Self::Named(list.observers.into_iter().map(NamedEntry::config).collect::<Result<_, _>>()?))
        } else {
            let config = Box::new(strict_json::from_str(text)?);
            Ok(Self::One { config, sets_order: value.get("order").is_some() })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_model::Params;
    use clutch_observer::{Discretisation, FrictionSpeed, Gating, Order};

    fn named(text: &str) -> Vec<ObserverSpec> {
        match ConfigFile::from_json(text) {
            Ok(ConfigFile::Named(v)) => v,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn entries_start_from_their_base() {
        let v = named(
            r#"{"observers": [
                {"name": "d"},
                {"name": "p", "base": "paper"},
                {"name": "p2", "base": "paper", "config": {"theta0": [1, 1], "d0": 5000, "order": "Reduced"}},
                {"name": "p3", "base": "paper", "config": {"gains": {"l_v": 3000}, "schedule": null,
                    "friction": {"speed": {"Filtered": {"tau": 0.005, "dead_band": 0.01}}},
                    "discretisation": {"PaperImpulse": {"substeps": 10}}, "gating": {"Travel": {"window": 30}}}},
                {"name": "d2", "base": "default", "config": {"d0": 60}}
            ]}"#,
        );
        assert_eq!(v[0].config, Config::default());
        assert_eq!(v[1].config, Config::paper());
        let p = Config::<f64>::paper();
        assert_eq!(v[2].config, Config { theta0: [1.0, 1.0], d0: 5000.0, order: Order::Reduced, ..p });
        let c = v[3].config;
        assert_eq!(c.gains.l_v, 3000.0);
        assert_eq!(c.gains.l_m, p.gains.l_m);
        assert!(c.schedule.is_none());
        assert_eq!(c.friction.speed, FrictionSpeed::Filtered { tau: 0.005, dead_band: 0.01 });
        assert_eq!(c.friction.drive, p.friction.drive);
        assert_eq!(c.discretisation, Discretisation::PaperImpulse { substeps: 10 });
        match (c.gating, p.gating) {
            (Gating::Travel { window, min_travel }, Gating::Travel { min_travel: m, .. }) => {
                assert_eq!((window, min_travel), (30, m));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(v[4].config, Config { d0: 60.0, ..Config::default() });
    }

    #[test]
    fn the_old_spellings_read_as_the_new_ones_and_are_named() {
        let old = r#"{"observers": [{"name": "p", "base": "paper", "config": {"order": "Reduced",
            "discretisation": {"Interval": {"substeps": 40}}, "friction": {"drive": "FilteredAtRest"}}}]}"#;
        let new = r#"{"observers": [{"name": "p", "base": "paper", "config": {"order": "reduced",
            "discretisation": {"interval": {"substeps": 40}}, "friction": {"drive": "filtered_at_rest"}}}]}"#;
        assert_eq!(named(old), named(new));
        assert_eq!(named(new)[0].config.order, Order::Reduced);
        assert_eq!(named(new)[0].config.discretisation, Discretisation::Interval { substeps: 40 });
        let mut found: Vec<_> = old_spellings(old).into_iter().map(|(o, n)| format!("{o}->{n}")).collect();
        found.sort();
        assert_eq!(found, ["FilteredAtRest->filtered_at_rest", "Interval->interval", "Reduced->reduced"]);
        assert!(old_spellings(new).is_empty());
        // Names and bases are not configuration choices.
        assert!(old_spellings(r#"{"observers": [{"name": "Fast", "config": {"d0": 60}}]}"#).is_empty());
        // What the program writes today is snake_case.
        let text = serde_json::to_string(&Config::<f64>::default()).unwrap();
        assert!(old_spellings(&text).is_empty(), "{text}");
        assert!(text.contains(r#""adaptation":{"least_squares""#), "{text}");
    }

    #[test]
    fn a_bad_base_or_field_is_an_error_that_names_it() {
        let e = ConfigFile::from_json(r#"{"observers": [{"name": "x", "base": "kalman"}]}"#).unwrap_err();
        assert!(e.contains("kalman"), "{e}");
        let e = ConfigFile::from_json(r#"{"observers": [{"name": "x", "base": "paper", "config": {"gainz": {}}}]}"#)
            .unwrap_err();
        assert!(e.contains("gainz") && e.contains("observer \"x\""), "{e}");
    }

    /// Each part of the truth an oracle names sets exactly its parameters, the rest stay
    /// the observer's own; an unknown part is refused with the four it could be.
    #[test]
    fn an_oracle_is_given_exactly_the_parts_it_names() {
        let v = named(
            r#"{"observers": [
                {"name": "c", "truth": ["conductances"]},
                {"name": "f", "truth": ["friction"]},
                {"name": "k", "truth": ["calibration"]},
                {"name": "l", "truth": ["load", "friction"]},
                {"name": "s", "truth": ["supply"]},
                {"name": "e", "truth": ["exhaust"]}
            ]}"#,
        );
        let base = Config::<f64>::default();
        let truth = Params {
            c_supp: base.params.c_supp * 1.04,
            c_ex: base.params.c_ex * 0.97,
            f: base.params.f * 1.1,
            k_z: base.params.k_z * 0.9,
            theta: [3.0, 6.0],
            d: 1500.0,
            ..base.params
        };
        let given: Vec<Params<f64>> = v.iter().map(|s| s.for_truth(&truth).config.params).collect();
        let [c, f, k, l, s, e] = [given[0], given[1], given[2], given[3], given[4], given[5]];
        let n = base.params;
        assert_eq!((c.c_supp, c.c_ex, c.f, c.k_z, c.theta), (truth.c_supp, truth.c_ex, n.f, n.k_z, n.theta));
        assert_eq!((f.c_supp, f.c_ex, f.f, f.k_z, f.d), (n.c_supp, n.c_ex, truth.f, truth.k_z, n.d));
        assert_eq!((k.c_supp, k.c_ex, k.f, k.k_z, k.theta), (truth.c_supp, truth.c_ex, truth.f, truth.k_z, n.theta));
        assert_eq!((l.c_supp, l.f, l.theta, l.d), (n.c_supp, truth.f, truth.theta, truth.d));
        assert_eq!((s.c_supp, s.c_ex, s.f, s.k_z, s.theta), (truth.c_supp, n.c_ex, n.f, n.k_z, n.theta));
        assert_eq!((e.c_supp, e.c_ex, e.f, e.k_z, e.theta), (n.c_supp, truth.c_ex, n.f, n.k_z, n.theta));
        assert_eq!(v[3].for_truth(&truth).config.theta0, truth.theta);
        assert!(v.iter().all(|s| s.oracle.any() && s.oracle.calibration()));
        assert!(!v[3].oracle.supply && !v[3].oracle.exhaust);
        let e = ConfigFile::from_json(r#"{"observers": [{"name": "x", "truth": ["valves"]}]}"#).unwrap_err();
        assert!(e.contains("valves") && e.contains("supply, exhaust, friction"), "{e}");
    }

    /// A configuration with every optional part given, so that every struct of `Config`
    /// (and every struct variant of its enums) appears in its JSON.
    fn filled() -> serde_json::Value {
        let mut v = serde_json::to_value(Config::<f64>::default()).unwrap();
        let law = serde_json::json!({"gain": 1.0, "min": 0.0, "max": 2.0});
        v["extra_adaptation"] = serde_json::json!({"coulomb": law, "conductances": law});
        v["schedule"] = serde_json::json!({"lo": 1e-3, "hi": 2e-3, "factor": 0.5});
        v["friction"]["speed"] = serde_json::json!({"filtered": {"tau": 0.005, "dead_band": 0.01}});
        v
    }

    /// The paths of every object in `v`, `v` itself first.
    fn objects(v: &serde_json::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
        match v {
            serde_json::Value::Object(m) => {
                out.push(at.clone());
                for (k, x) in m {
                    at.push(k.clone());
                    objects(x, at, out);
                    at.pop();
                }
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    at.push(i.to_string());
                    objects(x, at, out);
                    at.pop();
                }
            }
            _ => {}
        }
    }

    fn node<'a>(v: &'a mut serde_json::Value, path: &[String]) -> &'a mut serde_json::Value {
        path.iter().fold(v, |v, k| match v {
            serde_json::Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
            v => &mut v[k.as_str()],
        })
    }

    /// `v` as JSON text, the first key of the object at `twice` written a second time.
    fn text_with_key_twice(v: &serde_json::Value, twice: &[String], at: &mut Vec<String>) -> String {
        match v {
            serde_json::Value::Object(m) => {
                let mut parts: Vec<String> = Vec::new();
                for (k, x) in m {
                    at.push(k.clone());
                    parts.push(format!("{}: {}", serde_json::to_string(k).unwrap(), text_with_key_twice(x, twice, at)));
                    at.pop();
                }
                if at == twice {
                    parts.push(parts[0].clone());
                }
                format!("{{{}}}", parts.join(", "))
            }
            serde_json::Value::Array(a) => {
                let parts: Vec<String> = a
                    .iter()
                    .enumerate()
                    .map(|(i, x)| {
                        at.push(i.to_string());
                        let t = text_with_key_twice(x, twice, at);
                        at.pop();
                        t
                    })
                    .collect();
                format!("[{}]", parts.join(", "))
            }
            x => serde_json::to_string(x).unwrap(),
        }
    }

    /// Every struct at every level of both forms of a configuration file refuses an unknown
    /// key, a key given twice and an array in its place.
    #[test]
    fn every_level_of_every_config_form_is_strict() {
        let read = |config: &str| -> [Result<(), String>; 3] {
            [
                crate::metadata::config_from_json(config).map(|_| ()),
                ConfigFile::from_json(config).map(|_| ()),
                ConfigFile::from_json(&format!(r#"{{"observers": [{{"name": "x", "config": {config}}}]}}"#))
                    .map(|_| ()),
            ]
        };
        let seeds = [
            serde_json::to_value(Config::<f64>::default()).unwrap(),
            serde_json::to_value(Config::<f64>::paper()).unwrap(),
            filled(),
        ];
        let mut checked = 0;
        for seed in &seeds {
            for r in read(&seed.to_string()) {
                r.unwrap();
            }
            let mut paths = Vec::new();
            objects(seed, &mut Vec::new(), &mut paths);
            for path in paths {
                let mut unknown = seed.clone();
                node(&mut unknown, &path).as_object_mut().unwrap().insert("no_such_key".into(), 0.into());
                let twice = text_with_key_twice(seed, &path, &mut Vec::new());
                let mut array = seed.clone();
                let values: Vec<serde_json::Value> =
                    node(&mut array, &path).as_object().unwrap().values().cloned().collect();
                *node(&mut array, &path) = serde_json::Value::Array(values);
                // An enum's variant `{"variant": ..}` with a second key is refused as not one
                // variant, a struct's unknown key by name.
                const VARIANTS_WITH_DATA: [&str; 7] =
                    ["interval", "paper_impulse", "least_squares", "travel", "box", "filtered", "pulsed"];
                let variant = node(&mut seed.clone(), &path)
                    .as_object()
                    .is_some_and(|m| m.len() == 1 && m.keys().all(|k| VARIANTS_WITH_DATA.contains(&k.as_str())));
                let unknown_needle = if variant { "" } else { "unknown field `no_such_key`" };
                for (what, text, needle) in [
                    ("an unknown key", unknown.to_string(), unknown_needle),
                    ("a key given twice", twice, "is given twice"),
                    // Refused, in the words of whichever reading notices first.
                    ("an array", array.to_string(), ""),
                ] {
                    for r in read(&text) {
                        let e = r.expect_err(&format!("{what} at {path:?} was accepted"));
                        assert!(e.contains(needle), "{what} at {path:?}: {e}");
                    }
                    checked += 1;
                }
            }
        }
        // Objects of the three seeds, three changes each: every struct is reached.
        assert!(checked > 3 * 3 * 12, "{checked}");
    }
}
