//! The module layers: every `crate::…` path in a file under `src/` names a module its own
//! module may use, by the table in the crate doc (`src/lib.rs`, "Layers"), and within any
//! folder the sibling modules' uses form no cycle. The table is read from the crate doc, so
//! the doc and this test cannot disagree.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The crate doc's table: module → the modules it may use (`None`: anything).
fn table() -> BTreeMap<String, Option<BTreeSet<String>>> {
    let lib = std::fs::read_to_string(format!("{ROOT}/src/lib.rs")).unwrap();
    let ticked = |cell: &str| -> BTreeSet<String> {
        cell.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect()
    };
    let mut t = BTreeMap::new();
    let start = lib
        .find("# Layers")
        .expect("the crate doc has a Layers section");
    for line in lib[start..]
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("//!"))
    {
        let cells: Vec<&str> = line.trim_start_matches("//!").split('|').collect();
        if cells.len() < 4 || !cells[1].contains('`') {
            continue;
        }
        let allowed = if cells[2].contains("anything") {
            None
        } else {
            Some(ticked(cells[2]))
        };
        for m in ticked(cells[1]) {
            t.insert(m, allowed.clone());
        }
    }
    t
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file under `src/`: `src/bake/gpu/plan.rs` → `["bake", "gpu", "plan"]`.
fn module_of(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(format!("{ROOT}/src")).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts
}

/// Code without comments (line comments and doc comments: they may name any module).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every module path a file's code names through `crate::`, with `crate::{a, b::c}` groups
/// expanded; each path as its segments.
fn crate_paths(code: &str) -> Vec<Vec<String>> {
    let mut out = vec![];
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let after = &rest[i + 7..];
        if let Some(group) = after.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let seg: Vec<String> = item
                    .trim()
                    .split("::")
                    .map(|s| s.trim().to_string())
                    .filter(|s| !s.is_empty())
                    .collect();
                if !seg.is_empty() {
                    out.push(seg);
                }
            }
        } else {
            let path: String = after
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            out.push(
                path.split("::")
                    .filter(|s| !s.is_empty())
                    .map(str::to_string)
                    .collect(),
            );
        }
        rest = after;
    }
    out
}

fn edges() -> Vec<(Vec<String>, Vec<String>, String)> {
    let mut files = vec![];
    rust_files(Path::new(&format!("{ROOT}/src")), &mut files);
    files.retain(|f| !f.starts_with(format!("{ROOT}/src/bin")));
    files.sort();
    let mut out = vec![];
    for f in files {
        let from = module_of(&f);
        let text = code(&std::fs::read_to_string(&f).unwrap());
        for to in crate_paths(&text) {
            out.push((from.clone(), to, f.display().to_string()));
        }
        // `super::x` from a file of module `a::b::c` names `a::b::x`.
        for part in text.split("super::").skip(1) {
            let name: String = part
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            // `super` of module `a::b` (file `a/b.rs` or `a/b/mod.rs`) is `a`.
            let depth = from.len().saturating_sub(1);
            if !name.is_empty() && name != "super" {
                let mut to: Vec<String> = from[..depth].to_vec();
                to.push(name);
                out.push((from.clone(), to, f.display().to_string()));
            }
        }
    }
    out
}

#[test]
fn every_crate_path_is_allowed_by_the_crate_doc_table() {
    let table = table();
    assert!(table.len() >= 10, "the table lists the modules: {table:?}");
    let mut bad = BTreeSet::new();
    let mut seen = BTreeSet::new();
    for (from, to, file) in edges() {
        let (Some(f), Some(t)) = (from.first(), to.first()) else {
            continue;
        };
        if f == t || t.chars().next().is_some_and(|c| c.is_uppercase()) {
            continue; // within the module, or a re-export at the crate root (`crate::Error`)
        }
        // The crate root's re-exports name their module's items.
        let t = match t.as_str() {
            "Error" | "Result" => "error",
            "Scene" => "scene",
            t => t,
        };
        let allowed = table
            .get(f)
            .unwrap_or_else(|| panic!("{f} ({file}) is missing from the crate doc's table"));
        assert!(
            table.contains_key(t),
            "{t} (used by {file}) is missing from the crate doc's table"
        );
        seen.insert((f.clone(), t.to_string()));
        if allowed.as_ref().is_some_and(|a| !a.contains(t)) {
            bad.insert(format!("{file}: {f} uses {t}"));
        }
    }
    assert!(bad.is_empty(), "edges outside the table:\n{}", {
        let v: Vec<_> = bad.into_iter().collect();
        v.join("\n")
    });
    // The check sees real edges (a parser that found none would pass everything).
    assert!(seen.contains(&("bake".to_string(), "gpu".to_string())));
    assert!(seen.contains(&("render".to_string(), "transfer".to_string())));
}

#[test]
fn the_table_itself_has_no_cycle_and_gpu_knows_no_domain_module() {
    let table = table();
    let gpu = table["gpu"].clone().unwrap();
    assert_eq!(gpu, BTreeSet::from(["error".to_string()]));
    let graph: BTreeMap<String, BTreeSet<String>> = table
        .iter()
        .map(|(m, uses)| (m.clone(), uses.clone().unwrap_or_default()))
        .collect();
    if let Some(cycle) = find_cycle(&graph) {
        panic!("cycle in the table: {cycle:?}");
    }
}

#[test]
fn sibling_modules_use_each_other_without_cycles() {
    // Edges between siblings: `a::x` → `a::y` (x ≠ y), from any file inside `a::x`.
    let mut graph: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (from, to, _) in edges() {
        // The longest common prefix, then one segment each.
        let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
        if common >= from.len() || common >= to.len() {
            continue; // a parent naming its child, or a child its ancestor
        }
        let a: Vec<String> = from[..=common].to_vec();
        let b: Vec<String> = to[..=common].to_vec();
        if a.len() > 1 {
            graph.entry(a).or_default().insert(b);
        }
    }
    if let Some(cycle) = find_cycle(&graph) {
        let names: Vec<String> = cycle.iter().map(|p| p.join("::")).collect();
        panic!("sibling modules use each other: {names:?}");
    }
    assert!(
        graph.contains_key(&vec!["bake".to_string(), "cpu".to_string()]),
        "the sibling graph sees bake::cpu: {graph:?}"
    );
}

/// A cycle of `graph` (its nodes in order, the first repeated at the end), if it has one:
/// depth-first, a node met again on the current path closes a cycle.
fn find_cycle<N: Ord + Clone>(graph: &BTreeMap<N, BTreeSet<N>>) -> Option<Vec<N>> {
    fn visit<N: Ord + Clone>(
        m: &N,
        g: &BTreeMap<N, BTreeSet<N>>,
        stack: &mut Vec<N>,
        done: &mut BTreeSet<N>,
    ) -> Option<Vec<N>> {
        if done.contains(m) {
            return None;
        }
        if let Some(i) = stack.iter().position(|s| s == m) {
            let mut cycle = stack[i..].to_vec();
            cycle.push(m.clone());
            return Some(cycle);
        }
        stack.push(m.clone());
        for n in g.get(m).into_iter().flatten() {
            if let Some(c) = visit(n, g, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(m.clone());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|m| visit(m, graph, &mut vec![], &mut done))
}
