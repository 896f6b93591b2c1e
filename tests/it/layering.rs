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
    &["metrics", "response", "tuning", "sim", "ident", "autopilot", "review"],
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

/// The module paths a source text names, resolved against the file's own module path `here`:
/// `crate::a::b`, `super::x` (one level up per `super`), `self::x`, and groups of them.
fn resolved_paths(text: &str, here: &[String]) -> Vec<Vec<String>> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let code: String = code.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        // A path starts at `crate::`, `super::` or `self::` not preceded by an identifier char.
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        let start = ["crate::", "super::", "self::"].iter().find(|p| rest.starts_with(**p));
        if start.is_none() || (i > 0 && (is_ident(bytes[i - 1]) || bytes[i - 1] == ':')) {
            i += 1;
            continue;
        }
        // Read the path up to the first char that is not part of it (groups: one level).
        let mut j = i;
        while j < bytes.len() && (is_ident(bytes[j]) || bytes[j] == ':') {
            j += 1;
        }
        let head: String = bytes[i..j].iter().collect();
        let mut base: Vec<String> = Vec::new();
        let mut segs: Vec<&str> = head.split("::").filter(|s| !s.is_empty()).collect();
        match segs.first().copied() {
            Some("crate") => {
                segs.remove(0);
            }
            _ => {
                base = here.to_vec();
                while let Some(s) = segs.first().copied() {
                    match s {
                        "super" => {
                            base.pop();
                            segs.remove(0);
                        }
                        "self" => {
                            segs.remove(0);
                        }
                        _ => break,
                    }
                }
            }
        }
        let mut prefix = base;
        prefix.extend(segs.iter().map(|s| s.to_string()));
        if j < bytes.len() && bytes[j] == '{' {
            // The group's top-level items.
            let (mut depth, mut k, mut item) = (0, j + 1, String::new());
            while k < bytes.len() {
                let c = bytes[k];
                if c == '{' {
                    depth += 1;
                } else if c == '}' && depth == 0 {
                    break;
                } else if c == '}' {
                    depth -= 1;
                } else if c == ',' && depth == 0 {
                    let first: String = item.trim().chars().take_while(|c| is_ident(*c)).collect();
                    if !first.is_empty() && first != "self" {
                        let mut p = prefix.clone();
                        p.push(first);
                        out.push(p);
                    }
                    item.clear();
                    k += 1;
                    continue;
                }
                if depth == 0 {
                    item.push(c);
                }
                k += 1;
            }
            let first: String = item.trim().chars().take_while(|c| is_ident(*c)).collect();
            if !first.is_empty() && first != "self" {
                let mut p = prefix.clone();
                p.push(first);
                out.push(p);
            }
            i = k;
        } else {
            out.push(prefix);
            i = j;
        }
    }
    out
}

/// Every `.rs` file under `root` (skipping `skip`) with its module path.
fn module_files(root: &Path, skip: &[&str]) -> Vec<(Vec<String>, String)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            if skip.contains(&rel.as_str()) {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let Some(stem) = rel.strip_suffix(".rs") else { continue };
            let mut m: Vec<String> = stem.split('/').map(str::to_string).collect();
            if matches!(m.last().map(String::as_str), Some("mod" | "lib" | "main")) {
                m.pop();
            }
            out.push((m, std::fs::read_to_string(&p).unwrap()));
        }
    }
    out.sort();
    out
}

/// For every folder (module with children), the graph between its children: an edge a -> b when
/// a file in child a names a path into child b.
fn folder_graphs(files: &[(Vec<String>, String)]) -> BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> {
    let mut graphs: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    let folders: BTreeSet<Vec<String>> =
        files.iter().filter(|(m, _)| !m.is_empty()).map(|(m, _)| m[..m.len() - 1].to_vec()).collect();
    // A folder's children are the modules below it (items of its own mod.rs are not).
    let children = |f: &Vec<String>| -> BTreeSet<String> {
        files
            .iter()
            .filter(|(m, _)| m.len() > f.len() && m[..f.len()] == f[..])
            .map(|(m, _)| m[f.len()].clone())
            .collect()
    };
    let kids: BTreeMap<Vec<String>, BTreeSet<String>> = folders.iter().map(|f| (f.clone(), children(f))).collect();
    for (m, text) in files {
        let paths = resolved_paths(text, m);
        for f in &folders {
            if m.len() <= f.len() || m[..f.len()] != f[..] {
                continue;
            }
            let from = &m[f.len()];
            for p in &paths {
                if p.len() > f.len() && p[..f.len()] == f[..] && &p[f.len()] != from && kids[f].contains(&p[f.len()]) {
                    graphs.entry(f.clone()).or_default().entry(from.clone()).or_default().insert(p[f.len()].clone());
                }
            }
        }
    }
    graphs
}

fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<String> {
    fn visit(
        m: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<String> {
        state.insert(m.to_string(), 1);
        path.push(m.to_string());
        for u in g.get(m).into_iter().flatten() {
            match state.get(u.as_str()) {
                Some(1) => return Some(format!("{} -> {u}", path.join(" -> "))),
                Some(_) => {}
                None => {
                    if let Some(c) = visit(u, g, state, path) {
                        return Some(c);
                    }
                }
            }
        }
        path.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in g.keys() {
        if !state.contains_key(m.as_str()) {
            if let Some(c) = visit(m, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

/// No cycle inside any folder of the library (`tuning/`, `loops/`, `ident/`, …) or of the
/// binary (`cli/`, `cmd/`, `report/`, and between the binary's own modules). Prints every
/// folder's graph (`--nocapture`) as the evidence.
#[test]
fn no_folder_of_the_library_or_the_binary_has_an_import_cycle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, dir, skip) in
        [("library", root.join("src"), &["bin"][..]), ("binary", root.join("src/bin/tune"), &[][..])]
    {
        let files = module_files(&dir, skip);
        let graphs = folder_graphs(&files);
        assert!(!graphs.is_empty(), "{name}: no folders read");
        for (folder, g) in &graphs {
            let at = if folder.is_empty() { "the root".to_string() } else { format!("{}/", folder.join("/")) };
            println!("{name} {at}: {g:?}");
            if let Some(c) = find_cycle(g) {
                panic!("{name}: import cycle inside {at}: {c}");
            }
        }
    }
}

/// The binary's modules, lowest first: each may use its own layer's and those below.
#[rustfmt::skip]
const BINARY_LAYERS: &[&[&str]] = &[
    &["exit", "fmt", "io"],
    &["logs", "report", "plots", "output"],
    &["cli"],
    &["emit"],
    &["cmd"],
];

#[test]
fn the_binary_parses_in_cli_and_runs_in_cmd() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/bin/tune");
    let files = module_files(&root, &[]);
    let layer = |m: &str| BINARY_LAYERS.iter().position(|l| l.contains(&m));
    let graphs = folder_graphs(&files);
    let top = graphs.get(&Vec::new()).expect("the binary's root graph");
    for (m, used) in top {
        let lm = layer(m).unwrap_or_else(|| panic!("binary module `{m}` is in no layer: add it to BINARY_LAYERS"));
        for u in used {
            let lu = layer(u).unwrap_or_else(|| panic!("binary module `{u}` is in no layer"));
            assert!(lu <= lm, "binary: `{m}` (layer {lm}) uses `{u}` (layer {lu}), a layer above it");
        }
    }
}

#[test]
fn paths_resolve_against_the_file_s_module() {
    let here = vec!["tuning".to_string(), "robust".to_string()];
    let text = "use super::{worst_case::search, verdict};\nuse crate::loops::AxisPlant;\nlet x = self::inner::f();";
    let got = resolved_paths(text, &here);
    assert!(got.contains(&vec!["tuning".into(), "worst_case".into()]), "{got:?}");
    assert!(got.contains(&vec!["tuning".into(), "verdict".into()]), "{got:?}");
    assert!(got.contains(&vec!["loops".into(), "AxisPlant".into()]), "{got:?}");
    assert!(got.iter().any(|p| p.starts_with(&["tuning".into(), "robust".into(), "inner".into()])), "{got:?}");
}
