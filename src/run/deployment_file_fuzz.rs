//! Hostile deployment files: arbitrary TOML made from the shipped configs by replacing,
//! adding and removing keys with values of any type (NaN, infinities, huge integers,
//! odd strings, arrays, tables). Every one either loads or is refused with an error
//! that names a key; none panics.

use super::deployment_file::DeploymentFile;
use proptest::prelude::*;
use toml::{Table, Value};

const SHIPPED: [&str; 3] = [
    include_str!("../../configs/sim.toml"),
    include_str!("../../configs/hil-serial.toml"),
    include_str!("../../configs/robot.toml"),
];

/// Names a mutation may add: the file's own keys (misplaced) and strangers.
const KEY_NAMES: [&str; 16] = [
    "scene",
    "camera",
    "rate_hz",
    "backend",
    "prefix",
    "law",
    "step3",
    "g_t",
    "serial",
    "initial_pose",
    "target",
    "desired_image",
    "unknown_key",
    "",
    "ключ",
    "a.b",
];

fn any_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(Value::Integer),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(-0.0),
            Just(1e308),
            Just(-1.0),
            Just(0.0),
            any::<f64>(),
            -10.0f64..1000.0,
        ]
        .prop_map(Value::Float),
        any::<bool>().prop_map(Value::Boolean),
        prop_oneof![
            Just(String::new()),
            Just("sim".to_string()),
            Just("serial".to_string()),
            Just("/dev/null".to_string()),
            "\\PC{0,12}",
        ]
        .prop_map(Value::String),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::vec((prop::sample::select(&KEY_NAMES[..]), inner), 0..3).prop_map(
                |kv| Value::Table(kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
            ),
        ]
    })
}

/// One change to a document.
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the value at the `index`-th path (in a walk of the document).
    Replace(usize, Value),
    /// Add `key` with a value to the `index`-th table.
    Add(usize, &'static str, Value),
    /// Remove the `index`-th path.
    Remove(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any_value()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        (
            any::<usize>(),
            prop::sample::select(&KEY_NAMES[..]),
            any_value()
        )
            .prop_map(|(i, k, v)| Mutation::Add(i, k, v)),
        any::<usize>().prop_map(Mutation::Remove),
    ]
}

/// Every key path of a table, depth first (arrays are leaves).
fn paths(table: &Table, prefix: &[String], out: &mut Vec<Vec<String>>) {
    for (k, v) in table {
        let mut p = prefix.to_vec();
        p.push(k.clone());
        out.push(p.clone());
        if let Value::Table(t) = v {
            paths(t, &p, out);
        }
    }
}

fn table_at<'a>(root: &'a mut Table, path: &[String]) -> Option<&'a mut Table> {
    let mut t = root;
    for k in path {
        t = t.get_mut(k)?.as_table_mut()?;
    }
    Some(t)
}

/// Applies the mutation; returns the key names it touched.
fn apply(doc: &mut Table, m: &Mutation) -> Vec<String> {
    let mut all = vec![];
    paths(doc, &[], &mut all);
    if all.is_empty() {
        return vec![];
    }
    match m {
        Mutation::Replace(i, v) => {
            let path = &all[i % all.len()];
            let (parent, leaf) = path.split_at(path.len() - 1);
            if let Some(t) = table_at(doc, parent) {
                t.insert(leaf[0].clone(), v.clone());
            }
            path.clone()
        }
        Mutation::Add(i, key, v) => {
            let mut tables: Vec<Vec<String>> = vec![vec![]];
            tables.extend(
                all.iter()
                    .filter(|p| {
                        let (parent, leaf) = p.split_at(p.len() - 1);
                        let mut t = doc.clone();
                        table_at(&mut t, parent)
                            .and_then(|t| t.get(&leaf[0]).cloned())
                            .is_some_and(|v| v.is_table())
                    })
                    .cloned(),
            );
            let at = tables[i % tables.len()].clone();
            if let Some(t) = table_at(doc, &at) {
                t.insert(key.to_string(), v.clone());
            }
            let mut touched = at;
            touched.push(key.to_string());
            touched
        }
        Mutation::Remove(i) => {
            let path = &all[i % all.len()];
            let (parent, leaf) = path.split_at(path.len() - 1);
            if let Some(t) = table_at(doc, parent) {
                t.remove(&leaf[0]);
            }
            path.clone()
        }
    }
}

proptest! {
    // A fixed seed: CI runs the same 10,000 files every time (`VS_FUZZ_SEED=N` picks
    // another set, for exploring).
    #![proptest_config(ProptestConfig {
        cases: 10_000,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("VS_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1),
        ),
        ..ProptestConfig::default()
    })]

    #[test]
    fn every_mutated_deployment_file_loads_or_names_a_key(
        base in 0..SHIPPED.len(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let mut doc: Table = toml::from_str(SHIPPED[base]).unwrap();
        let mut touched = vec![];
        for m in &mutations {
            touched.extend(apply(&mut doc, m));
        }
        let Ok(text) = toml::to_string(&doc) else {
            return Ok(()); // not representable as TOML (a table inside an array of values)
        };
        let result = std::panic::catch_unwind(|| {
            vs_deployment::parse::<DeploymentFile>(&text, "fuzz.toml")
        });
        let Ok(result) = result else {
            return Err(TestCaseError::fail(format!("panicked on\n{text}")));
        };
        if let Err(e) = result {
            let message = e.to_string();
            let named = match &e {
                vs_deployment::ConfigError::Invalid { key, reason, .. } => !key.is_empty() && !reason.is_empty(),
                // The message quotes the key: its dotted path, or toml's unknown or
                // missing field.
                _ => {
                    let mut keys = vec![];
                    paths(&doc, &[], &mut keys);
                    let known: std::collections::HashSet<&str> = keys
                        .iter()
                        .flatten()
                        .chain(&touched)
                        .map(String::as_str)
                        .filter(|k| !k.is_empty())
                        .collect();
                    // toml quotes the unknown or missing name itself, even an empty
                    // one ("unknown field ``").
                    message.contains("missing field `")
                        || message.contains("unknown field `")
                        || message
                            .split('`')
                            .skip(1)
                            .step_by(2)
                            .any(|quoted| {
                                quoted
                                    .split('.')
                                    .any(|k| known.contains(k.split('[').next().unwrap_or(k)))
                            })
                }
            };
            prop_assert!(named, "the error names no key: {message}\nmutations touched {touched:?}\n{text}");
        }
    }
}
