//! The crate's module layering, read from the source: the top-level modules
//! of `lantern` import each other without a cycle (a submodule counts as
//! its top-level module), and `lib.rs` declares and re-exports only. A new
//! import that closes a circle fails here with the circle spelled out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../plugin/src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("read plugin/src") {
        let path = entry.expect("dir entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a file belongs to (`render/output.rs` → `render`).
fn module_of(path: &Path) -> String {
    let rel = path.strip_prefix(src()).expect("under src");
    let first = rel
        .components()
        .next()
        .expect("a component")
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// The code of a file without comments (line comments and doc comments).
fn code_lines(text: &str) -> impl Iterator<Item = &str> {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .filter(|l| !l.trim().is_empty())
}

/// Every `crate::name` a module's code refers to, by module.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let m = module_of(&f);
        if m == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&f).expect("read");
        let deps = g.entry(m.clone()).or_default();
        for line in code_lines(&text) {
            for (i, _) in line.match_indices("crate::") {
                let rest = &line[i + "crate::".len()..];
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if name.is_empty() || name == m {
                    continue;
                }
                deps.insert(name);
            }
        }
    }
    g
}

fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let start = stack.iter().position(|s| s == n).expect("on the stack");
                let mut cycle = stack[start..].to_vec();
                cycle.push(n.to_string());
                return Some(cycle);
            }
            _ => {}
        }
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for d in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(d, g, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if let Some(c) = visit(n, g, &mut state, &mut Vec::new()) {
            return Some(c);
        }
    }
    None
}

#[test]
fn modules_import_each_other_without_a_circle() {
    let g = graph();
    assert!(g.len() > 15, "found {} modules: {:?}", g.len(), g.keys());
    assert!(
        g["systems"].contains("cluster"),
        "the scan sees imports: {:?}",
        g["systems"]
    );
    if let Some(cycle) = find_cycle(&g) {
        panic!("module imports form a circle: {}", cycle.join(" -> "));
    }
    // The checker itself finds a circle when there is one.
    let mut bad = g.clone();
    bad.entry("color".into()).or_default().insert("render".into());
    assert!(find_cycle(&bad).is_some());
}

#[test]
fn lib_rs_only_declares_and_re_exports() {
    let text = std::fs::read_to_string(src().join("lib.rs")).expect("read lib.rs");
    // Inside a multi-line `pub use …{` list, or inside `pub mod prelude {`.
    let (mut in_use, mut in_prelude, mut items) = (false, false, 0);
    for line in code_lines(&text) {
        let t = line.trim();
        if in_use {
            in_use = !t.ends_with("};");
            continue;
        }
        if t.starts_with("pub use ") {
            in_use = t.ends_with('{');
            items += 1;
            continue;
        }
        if in_prelude && t == "}" {
            in_prelude = false;
            continue;
        }
        if t == "pub mod prelude {" {
            in_prelude = true;
            continue;
        }
        let declaration =
            t.starts_with("pub mod ") && t.ends_with(';') || t.starts_with("#[") || t == "pub struct ReadmeDoctests;";
        assert!(
            declaration,
            "lib.rs should only declare modules and re-export, found: {t}"
        );
        items += 1;
    }
    assert!(items > 20, "the scan saw {items} items");
}
