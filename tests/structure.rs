//! The crates' module structure, checked from their source: no two sibling modules (the
//! top-level `texmap::*` modules, or the techniques under `texmap::passes`; likewise the
//! samples' library and the bench) depend on each other, directly or through others. A module and its own children may refer to each other (re-exports,
//! `super::`); siblings form a layered graph. CPU only.
#![forbid(unsafe_code)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every module of the crate rooted in `root` (`engine`, `samples/common`, `bench`) by path
/// (`["passes", "forward"]`) with its source text.
fn modules(root: &str) -> BTreeMap<Vec<String>, String> {
    fn walk(dir: &Path, prefix: &[String], out: &mut BTreeMap<Vec<String>, String>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        entries.sort();
        for p in entries {
            let stem = p.file_stem().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                let mut next = prefix.to_vec();
                next.push(stem);
                walk(&p, &next, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let mut path = prefix.to_vec();
                if stem != "mod" && !(prefix.is_empty() && (stem == "lib" || stem == "main")) {
                    path.push(stem);
                }
                let text = std::fs::read_to_string(&p).unwrap();
                out.entry(path).or_default().push_str(&text);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join(root), &[], &mut out);
    assert!(!out.is_empty(), "no modules under {root}");
    out
}

/// The module paths `text` (the source of `module`) refers to: `crate::a::b...` and
/// `super::x...`, resolved to the longest known module path. Comments are skipped.
fn references(
    module: &[String],
    text: &str,
    known: &BTreeSet<Vec<String>>,
    is_dir: bool,
) -> BTreeSet<Vec<String>> {
    let mut refs = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        for (prefix, base) in [
            ("crate::", Vec::new()),
            ("super::", {
                // `super` of a file module is its parent; of a directory's mod.rs, the grandparent.
                let mut b = module.to_vec();
                b.pop();
                if is_dir {
                    b.pop();
                }
                b
            }),
        ] {
            let mut rest = code;
            while let Some(i) = rest.find(prefix) {
                let before = rest[..i].chars().last();
                rest = &rest[i + prefix.len()..];
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                    continue;
                }
                let mut path = base.clone();
                let mut best = None;
                for seg in rest.split("::") {
                    let seg: String = seg
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if seg.is_empty() {
                        break;
                    }
                    path.push(seg);
                    if known.contains(&path) {
                        best = Some(path.clone());
                    }
                }
                if let Some(b) = best {
                    refs.insert(b);
                }
            }
        }
    }
    refs
}

/// For a reference from `a` to `b`: the two siblings under their deepest common ancestor, if
/// neither contains the other.
fn sibling_edge(a: &[String], b: &[String]) -> Option<(Vec<String>, Vec<String>)> {
    let common = a.iter().zip(b).take_while(|(x, y)| x == y).count();
    if common == a.len() || common == b.len() {
        return None;
    }
    Some((a[..=common].to_vec(), b[..=common].to_vec()))
}

/// One cycle of the directed graph `edges`, if it has any.
fn find_cycle(edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    fn visit(
        n: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        stack: &mut Vec<Vec<String>>,
        done: &mut BTreeSet<Vec<String>>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == n) {
            let mut c: Vec<String> = stack[i..].iter().map(|p| p.join("::")).collect();
            c.push(n.join("::"));
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        stack.push(n.clone());
        for m in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, edges, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(n.clone());
        None
    }
    let mut done = BTreeSet::new();
    for n in edges.keys() {
        if let Some(c) = visit(n, edges, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

fn sibling_graph(root: &str) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mods = modules(root);
    let known: BTreeSet<Vec<String>> = mods.keys().cloned().collect();
    let dirs: BTreeSet<Vec<String>> = known
        .iter()
        .filter(|m| known.iter().any(|k| k.len() == m.len() + 1 && k.starts_with(m)))
        .cloned()
        .collect();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (m, text) in &mods {
        for r in references(m, text, &known, dirs.contains(m)) {
            if let Some((a, b)) = sibling_edge(m, &r) {
                edges.entry(a).or_default().insert(b);
            }
        }
    }
    edges
}

#[test]
fn engine_modules_have_no_cycles() {
    let edges = sibling_graph("engine");
    // The check sees the edges it must: the lighting pass reads the shared vocabulary.
    assert!(
        edges
            .get(&vec!["passes".to_string()])
            .is_some_and(|e| e.contains(&vec!["view".to_string()])),
        "passes -> view not found: {edges:?}"
    );
    if let Some(cycle) = find_cycle(&edges) {
        panic!("module cycle: {}", cycle.join(" -> "));
    }
}

/// The samples' library (`samples/common`) and the bench: no cycle either, and an edge the
/// check must see is there (the headless loop calls the quality calibrator).
#[test]
fn samples_and_bench_modules_have_no_cycles() {
    for (root, edge) in [("samples/common", Some(("run", "quality"))), ("bench", None)] {
        let edges = sibling_graph(root);
        if let Some((from, to)) = edge {
            assert!(
                edges
                    .get(&vec![from.to_string()])
                    .is_some_and(|e| e.contains(&vec![to.to_string()])),
                "{root}: {from} -> {to} not found: {edges:?}"
            );
        }
        if let Some(cycle) = find_cycle(&edges) {
            panic!("{root}: module cycle: {}", cycle.join(" -> "));
        }
    }
}

/// The negative control: a graph with a mutual import is reported.
#[test]
fn a_mutual_import_is_a_cycle() {
    let mut edges = sibling_graph("engine");
    let a = vec!["passes".to_string(), "forward".to_string()];
    let b = vec!["passes".to_string(), "shadow".to_string()];
    edges.entry(a.clone()).or_default().insert(b.clone());
    edges.entry(b).or_default().insert(a);
    assert!(find_cycle(&edges).is_some());
}

/// The `path`s of a manifest's `[[test]]` targets (the packages set `autotests = false`, so a
/// test file is compiled only when it is listed).
fn listed_tests(manifest: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut out = BTreeSet::new();
    let mut in_test = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_test = line == "[[test]]";
        } else if in_test {
            if let Some(path) = line
                .strip_prefix("path")
                .map(str::trim)
                .and_then(|r| r.strip_prefix('='))
            {
                out.insert(path.trim().trim_matches('"').to_string());
            }
        }
    }
    out
}

/// Every `tests/*.rs` of the engine and the samples packages is a test target of its manifest:
/// a new test file that nobody listed would never be compiled or run. (The bench has no test
/// files.)
#[test]
fn every_test_file_is_a_test_target() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for package in [root.to_path_buf(), root.join("samples"), root.join("bench")] {
        let listed = listed_tests(&package.join("Cargo.toml"));
        let dir = package.join("tests");
        let Ok(entries) = std::fs::read_dir(&dir) else {
            assert!(
                listed.is_empty(),
                "{}: tests listed without a tests/ folder",
                package.display()
            );
            continue;
        };
        let mut files: Vec<String> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "rs"))
            .map(|p| format!("tests/{}", p.file_name().unwrap().to_string_lossy()))
            .collect();
        files.sort();
        assert!(!files.is_empty() || listed.is_empty());
        let missing: Vec<&String> = files.iter().filter(|f| !listed.contains(*f)).collect();
        assert!(
            missing.is_empty(),
            "{}: {missing:?} are not [[test]] targets in its Cargo.toml (autotests is off): add them",
            package.display()
        );
        for l in &listed {
            assert!(
                package.join(l).exists(),
                "{}: [[test]] path {l} does not exist",
                package.display()
            );
        }
    }
}

/// Splits `s` at the commas outside brackets.
fn split_top(s: &str) -> Vec<String> {
    let (mut out, mut cur, mut depth) = (Vec::new(), String::new(), 0i32);
    for c in s.chars() {
        match c {
            '(' | '[' | '{' | '<' => depth += 1,
            ')' | ']' | '}' | '>' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            out.push(std::mem::take(&mut cur));
        } else {
            cur.push(c);
        }
    }
    out.push(cur);
    out.into_iter()
        .map(|x| x.split_whitespace().collect::<Vec<_>>().join(" "))
        .filter(|x| !x.is_empty())
        .collect()
}

/// The text from `open` (an opening brace in `text`) to its matching closing brace, exclusive.
fn braced(text: &str, open: usize) -> &str {
    let mut depth = 0;
    for (i, c) in text[open..].char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return &text[open + 1..open + i];
                }
            }
            _ => {}
        }
    }
    panic!("unbalanced braces");
}

/// Code without `//` comments (string literals in the bodies checked here hold no `//`).
fn strip_comments(s: &str) -> String {
    s.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A public struct's fields: (name, type, the field's doc text).
fn struct_fields(text: &str, name: &str) -> Option<Vec<(String, String, String)>> {
    let start = [format!("pub struct {name} {{"), format!("pub struct {name}<")]
        .iter()
        .find_map(|p| text.find(p.as_str()))?;
    let open = start + text[start..].find('{')?;
    let body = braced(text, open);
    let mut fields = Vec::new();
    let mut doc = String::new();
    let mut pending: Option<(String, String)> = None;
    for line in body.lines().map(str::trim) {
        if let Some(d) = line.strip_prefix("///") {
            doc.push_str(d.trim());
            doc.push(' ');
        } else if let Some(rest) = line.strip_prefix("pub ") {
            let (n, ty) = rest.split_once(':').expect("a field");
            pending = Some((n.trim().to_string(), ty.trim().to_string()));
        } else if let Some((_, ty)) = pending.as_mut() {
            ty.push_str(line);
        }
        if pending.as_ref().is_some_and(|(_, ty)| ty.ends_with(',')) {
            let (n, ty) = pending.take().unwrap();
            fields.push((n, ty.trim_end_matches(',').to_string(), std::mem::take(&mut doc)));
        }
    }
    Some(fields)
}

/// The field expressions of `impl Default for NAME` when it returns a struct literal.
fn default_literal(text: &str, name: &str) -> Option<BTreeMap<String, String>> {
    let at = text.find(&format!("impl Default for {name} {{"))?;
    let body = braced(text, at + text[at..].find('{')?);
    // The literal, not the signature's `-> Self {`.
    let lit = [String::from("Self {"), format!("{name} {{")]
        .iter()
        .flat_map(|p| body.match_indices(p.as_str()).map(|(i, _)| i).collect::<Vec<_>>())
        .filter(|&i| !body[..i].trim_end().ends_with("->"))
        .min()?;
    let fields = strip_comments(braced(body, lit + body[lit..].find('{')?));
    Some(
        split_top(&fields)
            .into_iter()
            .filter(|f| !f.starts_with(".."))
            .map(|f| {
                let (n, e) = f.split_once(':').unwrap_or((&f, &f));
                (n.trim().to_string(), e.trim().to_string())
            })
            .collect(),
    )
}

/// Every public settings type (`*Settings`, `*Options`, `ContextDesc`, `SamplerDesc`,
/// `Antialiasing`, `Multisample`) documents each field's default where rustdoc shows the field:
/// "Default: `EXPR`" with EXPR the expression its `impl Default` gives (whitespace aside), or,
/// for a derived `Default`, `None` / `false` for options and flags. Doc and code cannot drift.
#[test]
fn settings_types_document_their_defaults() {
    let sources: String = modules("engine").into_values().collect::<Vec<_>>().join("\n");
    let mut names = BTreeSet::new();
    for line in sources.lines().map(str::trim) {
        if let Some(rest) = line.strip_prefix("pub struct ") {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if name.ends_with("Settings")
                || name.ends_with("Options")
                || ["ContextDesc", "SamplerDesc", "Antialiasing", "Multisample"].contains(&name.as_str())
            {
                names.insert(name);
            }
        }
    }
    assert!(names.len() >= 10, "found only {names:?}");
    let mut problems = Vec::new();
    for name in &names {
        let Some(fields) = struct_fields(&sources, name) else {
            problems.push(format!("{name}: no braced struct found"));
            continue;
        };
        let literal = default_literal(&sources, name);
        for (field, ty, doc) in &fields {
            let expected = match &literal {
                Some(l) => match l.get(field) {
                    Some(e) => Some(e.clone()),
                    None => {
                        problems.push(format!("{name}::{field}: not in the Default literal"));
                        continue;
                    }
                },
                None if ty.starts_with("Option<") => Some("None".into()),
                None if ty == "bool" => Some("false".into()),
                None => None,
            };
            let documented = doc
                .split("Default: `")
                .nth(1)
                .and_then(|r| r.split('`').next())
                .map(|d| d.split_whitespace().collect::<Vec<_>>().join(" "));
            match (documented, expected) {
                (None, _) => problems.push(format!("{name}::{field}: no \"Default: `...`\" in its doc")),
                (Some(d), Some(e)) if d != e => {
                    problems.push(format!("{name}::{field}: documented `{d}`, the default is `{e}`"))
                }
                _ => {}
            }
        }
    }
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
}
