//! The library's modules are layered as docs/ARCHITECTURE.md's layer table says: no module
//! imports one from a layer above it, and the import graph has no cycles (issue 12 broke three).
//! Read from the `crate::` paths of every library file (the binary and `#[cfg(test)]` modules
//! excluded, comments skipped), so that a new import that breaks the shape fails here.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Lowest first. A module may use its own layer's modules and those below.
const LAYERS: &[&[&str]] = &[
    &["linalg", "error", "lti"],
    &["norm"],
    &["arch", "weights", "loops", "axis"],
    &["metrics", "response", "tuning", "sim", "ident", "autopilot"],
    &["spec"],
    &["sweep", "plot", "export"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The top-level modules a source text names through `crate::` (`crate::a::b`,
/// `crate::{a, b::c}`).
fn imports(text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let code: String = code.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
    let ident = |s: &str| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>();
    let mut out = BTreeSet::new();
    let mut rest = code.as_str();
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level items of the group, up to its closing brace.
            let (mut depth, mut start) = (0, 0);
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        out.insert(ident(group[start..k].trim()));
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.insert(ident(group[start..k].trim()));
                        start = k + 1;
                    }
                    _ => {}
                }
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out.retain(|m| !m.is_empty());
    out
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut stack = vec![src.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(&src).unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                if rel != "bin" {
                    stack.push(p);
                }
                continue;
            }
            if !rel.ends_with(".rs") || rel == "lib.rs" {
                continue;
            }
            let top = rel.split('/').next().unwrap().trim_end_matches(".rs").to_string();
            let used = imports(&std::fs::read_to_string(&p).unwrap());
            let entry = g.entry(top.clone()).or_default();
            // Only modules: the crate root's own items (fmt_num, Error, ...) are not layered.
            entry.extend(used.into_iter().filter(|m| *m != top && layer(m).is_some()));
        }
    }
    g
}

#[test]
fn every_module_is_in_a_layer() {
    for m in graph().keys() {
        assert!(
            layer(m).is_some(),
            "module `{m}` is in no layer: add it to LAYERS and docs/ARCHITECTURE.md's layer table"
        );
    }
}

#[test]
fn no_module_imports_one_from_a_layer_above() {
    for (m, used) in graph() {
        let lm = layer(&m).unwrap();
        for u in used {
            let lu = layer(&u).unwrap();
            assert!(lu <= lm, "`{m}` (layer {lm}) imports `{u}` (layer {lu}), a layer above it");
        }
    }
}

#[test]
fn the_import_graph_has_no_cycles() {
    let g = graph();
    // Depth-first search; a back edge is a cycle.
    fn visit(
        m: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) {
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for u in g.get(m).into_iter().flatten() {
            match state.get(u.as_str()) {
                Some(1) => panic!("import cycle: {} -> {u}", path.join(" -> ")),
                Some(_) => {}
                None => visit(u, g, state, path),
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
    }
    let mut state = BTreeMap::new();
    for m in g.keys() {
        if !state.contains_key(m.as_str()) {
            visit(m, &g, &mut state, &mut Vec::new());
        }
    }
}

#[test]
fn the_parser_sees_grouped_and_plain_imports_and_skips_comments_and_tests() {
    let text = "use crate::{arch::Gains, lti::{tf, ss}};\n// crate::spec in a comment\nlet x = crate::norm::f();\n\
                #[cfg(test)]\nmod tests { use crate::plot; }";
    let got: Vec<String> = imports(text).into_iter().collect();
    assert_eq!(got, ["arch", "lti", "norm"]);
}
