//! The workspace's layers stay as `ARCHITECTURE.md` draws them: read from
//! `cargo metadata`, every crate's normal dependencies on other workspace crates are
//! within its allowed set, no library depends on a process (not even as a
//! dev-dependency), and no crate but tests and examples uses the test support. Read
//! from the sources, no crate's files import each other in a circle.
//!
//! `cargo test --release -p vservo --test integration layering -- --nocapture` prints
//! the crate graph as a table.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use vs_test_support::{assert_success, repo};

/// Each workspace crate's layer and the workspace crates it may depend on (normal
/// dependencies). Bottom first.
const ALLOWED: &[(&str, &str, &[&str])] = &[
    ("vs-geometry", "base", &[]),
    ("vs-ipc-types", "base", &[]),
    ("vs-deployment", "library", &["vs-geometry", "vs-ipc-types"]),
    ("vs-estimators", "library", &["vs-geometry"]),
    ("vs-imaging", "library", &["vs-geometry"]),
    ("vs-laws", "library", &["vs-geometry"]),
    (
        "vs-features",
        "library",
        &["vs-geometry", "vs-estimators", "vs-imaging"],
    ),
    ("vs-sim", "library", &["vs-geometry", "vs-laws"]),
    // ROS 2 messages, participant, QoS and stamps: none of the project's types.
    ("vs-ros2", "library", &[]),
    ("vs-test-support", "test support", &["vs-ipc-types"]),
    (
        "vs-camera",
        "process",
        &[
            "vs-geometry",
            "vs-ipc-types",
            "vs-deployment",
            "vs-imaging",
            "vs-ros2",
        ],
    ),
    (
        "vs-drive",
        "process",
        &["vs-geometry", "vs-ipc-types", "vs-deployment", "vs-ros2"],
    ),
    (
        "vs-ros2-robot",
        "process",
        &[
            "vs-geometry",
            "vs-ipc-types",
            "vs-deployment",
            "vs-imaging",
            "vs-ros2",
        ],
    ),
    (
        "vs-control",
        "process",
        &["vs-geometry", "vs-ipc-types", "vs-deployment", "vs-laws"],
    ),
    (
        "vs-vision",
        "process",
        &[
            "vs-geometry",
            "vs-ipc-types",
            "vs-deployment",
            "vs-imaging",
            "vs-estimators",
            "vs-features",
        ],
    ),
    ("vs-link", "process", &["vs-ipc-types", "vs-deployment"]),
    (
        "vservo",
        "command line",
        &[
            "vs-geometry",
            "vs-ipc-types",
            "vs-deployment",
            "vs-estimators",
            "vs-imaging",
            "vs-laws",
            "vs-features",
            "vs-sim",
            "vs-camera",
            "vs-drive",
            "vs-ros2-robot",
            "vs-control",
            "vs-vision",
            "vs-ros2",
        ],
    ),
];

/// A workspace crate as `cargo metadata` gives it.
struct Crate {
    dir: PathBuf,
    normal: BTreeSet<String>,
    dev: BTreeSet<String>,
}

fn workspace() -> BTreeMap<String, Crate> {
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(repo())
        .output()
        .expect("cargo metadata");
    assert_success(&out, "cargo metadata");
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let packages = meta["packages"].as_array().unwrap();
    let names: BTreeSet<String> = packages
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_owned())
        .collect();
    packages
        .iter()
        .map(|p| {
            let deps = |kind: Option<&str>| -> BTreeSet<String> {
                p["dependencies"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|d| d["kind"].as_str() == kind)
                    .map(|d| d["name"].as_str().unwrap().to_owned())
                    .filter(|n| names.contains(n))
                    .collect()
            };
            let dir = Path::new(p["manifest_path"].as_str().unwrap())
                .parent()
                .unwrap()
                .to_path_buf();
            (
                p["name"].as_str().unwrap().to_owned(),
                Crate {
                    dir,
                    normal: deps(None),
                    dev: deps(Some("dev")),
                },
            )
        })
        .collect()
}

#[test]
fn every_crate_depends_only_on_the_layers_below_it() {
    let crates = workspace();
    let allowed: BTreeMap<&str, (&str, &[&str])> = ALLOWED
        .iter()
        .map(|(n, layer, a)| (*n, (*layer, *a)))
        .collect();
    let unknown: Vec<&String> = crates
        .keys()
        .filter(|n| !allowed.contains_key(n.as_str()))
        .collect();
    assert!(
        unknown.is_empty(),
        "crates with no place in the layers (add them to ALLOWED and ARCHITECTURE.md): {unknown:?}"
    );
    println!(
        "| crate | path | layer | depends on (workspace, normal) | dev-dependencies (workspace) |"
    );
    println!("|---|---|---|---|---|");
    let mut wrong = vec![];
    for (name, (layer, ok)) in &allowed {
        let c = crates
            .get(*name)
            .unwrap_or_else(|| panic!("{name} is not in the workspace"));
        let rel = c
            .dir
            .strip_prefix(repo())
            .unwrap_or(&c.dir)
            .display()
            .to_string();
        let list = |s: &BTreeSet<String>| s.iter().cloned().collect::<Vec<_>>().join(", ");
        println!(
            "| `{name}` | `{}` | {layer} | {} | {} |",
            if rel.is_empty() { "." } else { &rel },
            list(&c.normal),
            list(&c.dev)
        );
        for d in c
            .normal
            .difference(&ok.iter().map(|s| s.to_string()).collect())
        {
            wrong.push(format!(
                "{name} -> {d} (a normal dependency outside {name}'s allowed set)"
            ));
        }
        if *layer != "command line" && *layer != "process" {
            for d in &c.dev {
                if allowed
                    .get(d.as_str())
                    .is_some_and(|(l, _)| *l == "process" || *l == "command line")
                {
                    wrong.push(format!(
                        "{name} -> {d} (a library's dev-dependency on a process)"
                    ));
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "edges that break the layers:\n{}",
        wrong.join("\n")
    );
}

/// The `crate::a::b` modules that `text` names outside comments, as module paths.
fn crate_paths(text: &str) -> BTreeSet<Vec<String>> {
    let mut out = BTreeSet::new();
    let mut in_use_group: Option<String> = None;
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let before = rest[..i].chars().last();
            let tail = &rest[i + "crate::".len()..];
            let end = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(tail.len());
            if before.is_none_or(|c| !(c.is_ascii_alphanumeric() || c == '_' || c == ':')) {
                let segs: Vec<String> = tail[..end]
                    .split("::")
                    .filter(|s| !s.is_empty())
                    .map(str::to_owned)
                    .collect();
                if tail[end..].starts_with('{') {
                    in_use_group = Some(segs.join("::"));
                }
                out.insert(segs);
            }
            rest = &tail[end..];
        }
        // `use crate::a::{b, c::d}` spread over lines: each member under the group.
        if let Some(group) = &in_use_group {
            let members = if code.contains("crate::") {
                code.rsplit('{').next().unwrap_or("")
            } else {
                code
            };
            for member in members
                .split(|c: char| "{},; ".contains(c))
                .filter(|m| !m.is_empty())
            {
                let mut segs: Vec<String> = group
                    .split("::")
                    .filter(|s| !s.is_empty())
                    .map(str::to_owned)
                    .collect();
                segs.extend(member.split("::").map(str::to_owned));
                out.insert(segs);
            }
            if code.contains("};") {
                in_use_group = None;
            }
        }
    }
    out
}

/// The source files of a crate's library or binary, by module path.
fn modules(src: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(src).unwrap().with_extension("");
                let mut segs: Vec<String> = rel
                    .iter()
                    .map(|s| s.to_string_lossy().into_owned())
                    .collect();
                if segs
                    .last()
                    .is_some_and(|s| s == "mod" || s == "lib" || s == "main")
                {
                    segs.pop();
                }
                out.insert(segs, p);
            }
        }
    }
    out
}

/// Files of one crate in an import circle, if any.
fn circles(src: &Path) -> Vec<Vec<PathBuf>> {
    let mods = modules(src);
    let file_of = |path: &[String]| -> Option<&PathBuf> {
        (1..=path.len()).rev().find_map(|n| mods.get(&path[..n]))
    };
    let mut edges: BTreeMap<&PathBuf, BTreeSet<&PathBuf>> = BTreeMap::new();
    for (segs, file) in &mods {
        let text = std::fs::read_to_string(file).unwrap();
        // A file's own test module may reach anywhere: only the code above it counts.
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for target in crate_paths(code) {
            if let Some(to) = file_of(&target) {
                // A module's parent (`mod.rs`, `lib.rs`) declares it: not an import.
                let declares = mods.iter().any(|(s, f)| f == to && segs.starts_with(s));
                if to != file && !declares {
                    edges.entry(file).or_default().insert(to);
                }
            }
        }
    }
    // Tarjan's strongly connected components.
    struct Tarjan<'a> {
        edges: &'a BTreeMap<&'a PathBuf, BTreeSet<&'a PathBuf>>,
        index: BTreeMap<&'a PathBuf, (usize, usize)>,
        stack: Vec<&'a PathBuf>,
        next: usize,
        out: Vec<Vec<PathBuf>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a PathBuf) {
            self.index.insert(v, (self.next, self.next));
            self.next += 1;
            self.stack.push(v);
            for w in self.edges.get(v).into_iter().flatten() {
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let low = self.index[v].1.min(self.index[w].1);
                    self.index.get_mut(v).unwrap().1 = low;
                } else if self.stack.contains(w) {
                    let low = self.index[v].1.min(self.index[w].0);
                    self.index.get_mut(v).unwrap().1 = low;
                }
            }
            if self.index[v].0 == self.index[v].1 {
                let mut scc = vec![];
                while let Some(w) = self.stack.pop() {
                    scc.push(w.clone());
                    if w == v {
                        break;
                    }
                }
                if scc.len() > 1 {
                    self.out.push(scc);
                }
            }
        }
    }
    let mut t = Tarjan {
        edges: &edges,
        index: BTreeMap::new(),
        stack: vec![],
        next: 0,
        out: vec![],
    };
    for v in mods.values() {
        if !t.index.contains_key(v) {
            t.visit(v);
        }
    }
    t.out
}

#[test]
fn no_files_of_a_crate_import_each_other_in_a_circle() {
    let mut found = vec![];
    for c in workspace().values() {
        let src = c.dir.join("src");
        for circle in circles(&src) {
            found.push(
                circle
                    .iter()
                    .map(|p| p.strip_prefix(repo()).unwrap_or(p).display().to_string())
                    .collect::<Vec<_>>()
                    .join(" <-> "),
            );
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

#[test]
fn the_circle_finder_finds_a_circle() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(src.join("lib.rs"), "mod a;\nmod b;\nmod c;\n").unwrap();
    std::fs::write(src.join("a.rs"), "use crate::b::{X, Y};\n").unwrap();
    std::fs::write(src.join("b.rs"), "use crate::{\n    a::Z,\n};\n").unwrap();
    std::fs::write(
        src.join("c.rs"),
        "// crate::a::Z in a comment\n#[cfg(test)]\nuse crate::a::Z;\n",
    )
    .unwrap();
    let found = circles(src);
    assert_eq!(found.len(), 1, "{found:?}");
    let mut files: Vec<String> = found[0]
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["a.rs", "b.rs"]);
}

/// The lines of each top-level or method `fn` in `text`, by name (braces counted
/// outside comments and string literals).
fn function_lengths(text: &str) -> Vec<(String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = vec![];
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let t = t.strip_prefix("pub ").unwrap_or(t);
        let Some(rest) = t.strip_prefix("fn ") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let (mut depth, mut opened) = (0i64, false);
        for (j, l) in lines.iter().enumerate().skip(i) {
            let mut in_str = false;
            let mut prev = ' ';
            for c in l.split("//").next().unwrap_or("").chars() {
                match c {
                    '"' if prev != '\\' => in_str = !in_str,
                    '{' if !in_str => (depth, opened) = (depth + 1, true),
                    '}' if !in_str => depth -= 1,
                    _ => {}
                }
                prev = c;
            }
            if opened && depth <= 0 {
                out.push((name.clone(), j - i + 1));
                break;
            }
        }
    }
    out
}

/// A process's `main.rs` wires ports to its library's handlers: its `main` stays
/// short enough to read at once (the handlers live in `DriveNode`, `ControlNode`,
/// `VisionNode` and the camera's backends).
#[test]
fn every_process_main_wires_and_does_not_work() {
    const MAX_MAIN_LINES: usize = 90;
    let mut long = vec![];
    for process in ["camera", "vision", "control", "drive", "link"] {
        let path = repo().join("processes").join(process).join("src/main.rs");
        let text = std::fs::read_to_string(&path).unwrap();
        for (name, n) in function_lengths(&text) {
            println!("processes/{process}/src/main.rs {name}: {n} lines");
            if name == "main" && n > MAX_MAIN_LINES {
                long.push(format!("processes/{process}/src/main.rs main: {n} lines"));
            }
        }
    }
    assert!(
        long.is_empty(),
        "mains over {MAX_MAIN_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn function_lengths_count_a_function_from_its_line_to_its_closing_brace() {
    let text = "fn a() {\n    let s = \"}\";\n}\n\nfn b() -> u8 { 1 }\n";
    assert_eq!(
        function_lengths(text),
        [("a".to_string(), 3), ("b".to_string(), 1)]
    );
}
