//! The house's rules, read off the sources (issue 20): no source file over 600 lines, no
//! function over 120, and no circle of imports between the files of a crate. A file's imports are its `crate::…`, `super::…` and `self::…` paths outside
//! comments and its `#[cfg(test)] mod tests`, each resolved to the longest module it names; a
//! path into the file's own ancestors (`super::*` in a child) is not an edge, and neither are
//! the crate root's re-exports (`crate::Summary`), which are the public face, not a layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::repo;

/// Every `.rs` file under `dir`, recursively.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file relative to its crate's `src/` (`run/mod.rs` → `run`).
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel.with_extension("").iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The source without its test module and without comment lines.
fn code_of(src: &str) -> String {
    let mut out = String::new();
    let mut in_tests = false;
    let mut lines = src.lines().peekable();
    while let Some(l) = lines.next() {
        if l.trim() == "#[cfg(test)]" && lines.peek().is_some_and(|n| n.starts_with("mod tests {")) {
            in_tests = true;
            continue;
        }
        if in_tests {
            in_tests = l != "}";
            continue;
        }
        if !l.trim_start().starts_with("//") {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

/// The paths `crate::a::b`, `super::a`, `self::a` in `code`, as (keyword, segments).
fn paths(code: &str) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    for kw in ["crate", "super", "self"] {
        let mut from = 0;
        while let Some(i) = code[from..].find(kw).map(|k| k + from) {
            from = i + kw.len();
            let before = i.checked_sub(1).map(|k| bytes[k]);
            if before.is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b':') || !code[from..].starts_with("::") {
                continue;
            }
            let rest = &code[from..];
            let mut segs = Vec::new();
            let mut r = rest;
            while let Some(after) = r.strip_prefix("::") {
                let n = after.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(after.len());
                if n == 0 {
                    break;
                }
                segs.push(after[..n].to_string());
                r = &after[n..];
            }
            out.push((kw.to_string(), segs));
        }
    }
    out
}

/// The import graph of one crate's `src/`: module → modules it uses.
fn graph(src_dir: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    sources(src_dir, &mut files);
    let modules: BTreeMap<Vec<String>, PathBuf> = files.iter().map(|f| (module_of(f.strip_prefix(src_dir).unwrap()), f.clone())).collect();
    let mut edges = BTreeMap::new();
    for (m, f) in &modules {
        let code = code_of(&std::fs::read_to_string(f).unwrap());
        let mut to = BTreeSet::new();
        for (kw, segs) in paths(&code) {
            let base: Vec<String> = match kw.as_str() {
                "crate" => Vec::new(),
                "self" => m.clone(),
                _ => m[..m.len().saturating_sub(1)].to_vec(),
            };
            let full: Vec<String> = base.into_iter().chain(segs).collect();
            let target = (1..=full.len()).rev().map(|n| full[..n].to_vec()).find(|c| modules.contains_key(c));
            if let Some(t) = target
                && !m.starts_with(&t)
            {
                to.insert(t.join("::"));
            }
        }
        edges.insert(m.join("::"), to);
    }
    edges
}

/// A circle in `edges`, if there is one (depth-first search with the path kept).
fn circle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        v: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        done: &mut BTreeSet<String>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(k) = path.iter().position(|p| p == v) {
            let mut c = path[k..].to_vec();
            c.push(v.to_string());
            return Some(c);
        }
        if done.contains(v) {
            return None;
        }
        path.push(v.to_string());
        for w in edges.get(v).into_iter().flatten() {
            if let Some(c) = visit(w, edges, done, path) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(v.to_string());
        None
    }
    let mut done = BTreeSet::new();
    edges.keys().find_map(|v| visit(v, edges, &mut done, &mut Vec::new()))
}

#[test]
fn no_crate_has_a_circle_of_imports_between_its_files() {
    let crates = repo().join("crates");
    let mut checked = 0;
    for dir in ["core", "sim", "cli", "python", "ros2", "firmware", "baseline", "firmware/board"] {
        let src = crates.join(dir).join("src");
        let edges = graph(&src);
        assert!(!edges.is_empty(), "{}", src.display());
        checked += edges.len();
        if let Some(c) = circle(&edges) {
            panic!("crates/{dir}: the files import each other in a circle: {}", c.join(" -> "));
        }
    }
    assert!(checked > 100, "{checked} files");
}

#[test]
fn the_circle_finder_finds_a_circle() {
    // the check above cannot pass by finding nothing: a made-up graph with one circle
    let mut edges = BTreeMap::new();
    edges.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    edges.insert("b".to_string(), BTreeSet::from(["c".to_string()]));
    edges.insert("c".to_string(), BTreeSet::from(["a".to_string()]));
    edges.insert("d".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(circle(&edges), Some(vec!["a".into(), "b".into(), "c".into(), "a".into()]));
    edges.get_mut("c").unwrap().clear();
    assert_eq!(circle(&edges), None);
    // and the resolver reads a real file's imports: run/runner.rs uses spec/scenario.rs
    let sim = graph(&repo().join("crates/sim/src"));
    assert!(sim["run::runner"].contains("spec::scenario"), "{:?}", sim["run::runner"]);
    assert!(sim["plant"].contains("ode"), "{:?}", sim["plant"]);
}

/// Every Rust source of the repository's crates (`src/`, `tests/`, `benches/`; no build output).
fn all_sources() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let crates = repo().join("crates");
    for dir in ["core", "sim", "cli", "python", "ros2", "firmware", "firmware/board", "baseline", "bench"] {
        for sub in ["src", "tests", "benches"] {
            let d = crates.join(dir).join(sub);
            if d.is_dir() {
                sources(&d, &mut out);
            }
        }
    }
    out
}

/// The functions of `src` over `most` lines, as (name, first line, lines): a `fn` at any
/// indentation whose body ends at the first `}` at that indentation.
fn long_functions(src: &str, most: usize) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = src.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let body = l.trim_start();
        let indent = &l[..l.len() - body.len()];
        let after_vis = body
            .strip_prefix("pub ")
            .or_else(|| body.strip_prefix("pub(crate) "))
            .or_else(|| body.strip_prefix("pub(super) "))
            .unwrap_or(body);
        let after_kw = after_vis.strip_prefix("const ").unwrap_or(after_vis);
        let Some(rest) = after_kw.strip_prefix("fn ") else { continue };
        let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        // the header, to its body's `{` (a `;` first: a declaration without a body)
        let Some(open) = (i..lines.len()).find(|&k| lines[k].contains('{') || lines[k].trim_end().ends_with(';')) else { continue };
        if !lines[open].contains('{') || lines[open].trim_end().ends_with('}') {
            continue;
        }
        let close = format!("{indent}}}");
        if let Some(end) = (open + 1..lines.len()).find(|&k| lines[k] == close) {
            let n = end - i + 1;
            if n > most {
                out.push((name, i + 1, n));
            }
        }
    }
    out
}

#[test]
fn no_source_file_is_over_600_lines_and_no_function_over_120() {
    let files = all_sources();
    assert!(files.len() > 120, "{} files", files.len());
    let mut over = Vec::new();
    for f in &files {
        let src = std::fs::read_to_string(f).unwrap();
        let rel = f.strip_prefix(repo()).unwrap_or(f).display().to_string();
        let n = src.lines().count();
        if n > 600 {
            over.push(format!("{rel}: {n} lines"));
        }
        for (name, line, len) in long_functions(&src, 120) {
            over.push(format!("{rel}:{line}: fn {name} is {len} lines"));
        }
    }
    assert!(over.is_empty(), "split these (issue 20):\n{}", over.join("\n"));
}

#[test]
fn the_length_rules_see_a_long_function() {
    // the check above cannot pass by measuring nothing
    let body: String = (0..130).map(|k| format!("    let x{k} = {k};\n")).collect();
    let src = format!("fn short() {{\n}}\n\npub fn long() {{\n{body}}}\n\ntrait T {{\n    fn declared(&self);\n}}\n");
    assert_eq!(long_functions(&src, 120), vec![("long".to_string(), 4, 132)]);
    assert_eq!(long_functions(&src, 200), vec![]);
}
