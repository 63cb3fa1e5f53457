//! The source folders are layers (`src/lib.rs`), and no module reaches back to
//! a module that reaches it: checked on the real module graph of the library.
//!
//! Each file under `src/` (but `main.rs`, the binary) is a module (`a/b.rs` and
//! `a/b/mod.rs` are `a::b`). Its code (not its comments or string literals)
//! names other modules by paths: `crate::…`, `super::…`, `self::…`, or a child
//! module it declares (`mod x;` … `x::…`), in `use` items with their grouped
//! forms (`use crate::{a, b::{c, self}}`) and anywhere in code
//! (`crate::x::y::f()`). Each path leads to the module of its longest prefix
//! that is a file; the graph has an edge from the file to it. Then:
//!
//! - every edge between folders goes to the folder's own layer or an earlier
//!   one in `LAYERS` (no exception);
//! - the graph has no cycle (a strongly connected component of more than one
//!   module), between folders or inside one, a folder's `mod.rs` and its
//!   children included.
//!
//! The checks are tested on planted graphs and texts (a circle inside a
//! folder, grouped `use` forms, a path in code) as well as run on `src/`.

mod common;

use std::collections::{BTreeMap, BTreeSet};

const LAYERS: [&str; 11] = [
    "numerics",
    "error",
    "physics",
    "discretization",
    "scene",
    "model",
    "jobs",
    "files",
    "control",
    "sweep",
    "cli",
];

/// A module: its path below the crate root (`["numerics", "neb"]`).
type Module = Vec<String>;

/// The module graph: each module and the modules it names.
type Graph = BTreeMap<Module, BTreeSet<Module>>;

/// A token of code: an identifier (or keyword), `::`, or one other character.
fn tokens(code: &str) -> Vec<String> {
    let chars: Vec<char> = code.chars().collect();
    let mut out = vec![];
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push(chars[start..i].iter().collect());
        } else if c == ':' && chars.get(i + 1) == Some(&':') {
            out.push("::".into());
            i += 2;
        } else if c.is_whitespace() {
            i += 1;
        } else {
            out.push(c.to_string());
            i += 1;
        }
    }
    out
}

/// The paths of the tree that starts at token `at` (`a::b::{c, d::e}`), each
/// a list of segments, and the index after it.
fn path_tree(tokens: &[String], mut at: usize) -> (Vec<Vec<String>>, usize) {
    let mut prefix: Vec<String> = vec![];
    loop {
        match tokens.get(at).map(String::as_str) {
            Some("{") => {
                // a group: comma-separated trees, each after the prefix
                let mut out = vec![];
                at += 1;
                loop {
                    match tokens.get(at).map(String::as_str) {
                        Some("}") => return (out, at + 1),
                        Some(",") => at += 1,
                        // an alias: `a as b`
                        Some("as") => at += 2,
                        None => return (out, at),
                        _ => {
                            let (paths, next) = path_tree(tokens, at);
                            for p in paths {
                                let mut full = prefix.clone();
                                if p != ["self"] {
                                    full.extend(p);
                                }
                                out.push(full);
                            }
                            at = if next > at { next } else { at + 1 };
                        }
                    }
                }
            }
            Some(t)
                if t.chars()
                    .next()
                    .is_some_and(|c| c.is_alphabetic() || c == '_') =>
            {
                prefix.push(t.to_string());
                at += 1;
                if tokens.get(at).map(String::as_str) == Some("::") {
                    at += 1;
                } else {
                    return (vec![prefix], at);
                }
            }
            // a glob (`a::*`) or the path's end
            Some("*") => return (vec![prefix], at + 1),
            _ => return (vec![prefix], at),
        }
    }
}

/// The module a file at `rel` (below `src/`, `/`-separated) is.
fn module_of(rel: &str) -> Module {
    let stem = rel.trim_end_matches(".rs");
    let mut parts: Vec<String> = stem.split('/').map(String::from).collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts
}

/// The absolute paths (from the crate root) that the code `text` of the module
/// `module` names: `crate::`, `super::`, `self::` and declared child modules'
/// paths, in `use` items and in code; `super` inside an inline module (`mod
/// tests { use super::*; }`) is the file's module.
fn references(module: &Module, text: &str) -> Vec<Vec<String>> {
    let toks = tokens(&common::source::code(text));
    // the child modules the file declares (`mod x;`, `pub mod x;`)
    let children: BTreeSet<&str> = toks
        .windows(3)
        .filter(|w| w[0] == "mod" && w[2] == ";")
        .map(|w| w[1].as_str())
        .collect();
    // the inline modules open at each token: their names and brace depths
    let mut inline: Vec<(String, i64)> = vec![];
    let mut depth = 0i64;
    let mut out = vec![];
    let mut i = 0;
    while i < toks.len() {
        let t = toks[i].as_str();
        match t {
            "{" => depth += 1,
            "}" => {
                depth -= 1;
                if inline.last().is_some_and(|(_, d)| *d == depth) {
                    inline.pop();
                }
            }
            "mod" if toks.get(i + 2).map(String::as_str) == Some("{") => {
                inline.push((toks[i + 1].clone(), depth));
            }
            _ => {}
        }
        let follows_path = i > 0 && toks[i - 1] == "::";
        let starts = toks.get(i + 1).map(String::as_str) == Some("::")
            && !follows_path
            && (matches!(t, "crate" | "super" | "self")
                || (inline.is_empty() && children.contains(t)));
        if !starts {
            i += 1;
            continue;
        }
        let (paths, next) = path_tree(&toks, i);
        let here: Vec<String> = module
            .iter()
            .cloned()
            .chain(inline.iter().map(|(n, _)| n.clone()))
            .collect();
        for p in paths {
            let mut base = here.clone();
            let mut rest = p.as_slice();
            match rest.first().map(String::as_str) {
                Some("crate") => {
                    base.clear();
                    rest = &rest[1..];
                }
                Some("self") => rest = &rest[1..],
                _ => {}
            }
            while rest.first().is_some_and(|s| s == "super") {
                base.pop();
                rest = &rest[1..];
            }
            base.extend(rest.iter().cloned());
            out.push(base);
        }
        i = next.max(i + 1);
    }
    out
}

/// The module graph of `files` (`(path below src/, text)`): an edge from each
/// file's module to the module of each path it names (the longest prefix that
/// is a module), self edges left out.
fn graph(files: &[(String, String)]) -> Graph {
    let modules: BTreeSet<Module> = files.iter().map(|(rel, _)| module_of(rel)).collect();
    let mut g = Graph::new();
    for (rel, text) in files {
        let from = module_of(rel);
        let edges = g.entry(from.clone()).or_default();
        for path in references(&from, text) {
            let to = (1..=path.len())
                .rev()
                .map(|k| path[..k].to_vec())
                .find(|p| modules.contains(p));
            if let Some(to) = to.filter(|t| *t != from) {
                edges.insert(to);
            }
        }
    }
    g
}

/// The cycles of `g`: its strongly connected components of more than one
/// module (Tarjan's algorithm), each sorted.
fn cycles(g: &Graph) -> Vec<Vec<Module>> {
    struct Tarjan<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a Module, usize>,
        low: BTreeMap<&'a Module, usize>,
        stack: Vec<&'a Module>,
        on_stack: BTreeSet<&'a Module>,
        out: Vec<Vec<Module>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a Module) {
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            self.on_stack.insert(v);
            for w in self.g.get(v).into_iter().flatten() {
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let lw = self.low[w];
                    let lv = self.low.get_mut(v).unwrap();
                    *lv = (*lv).min(lw);
                } else if self.on_stack.contains(w) {
                    let iw = self.index[w];
                    let lv = self.low.get_mut(v).unwrap();
                    *lv = (*lv).min(iw);
                }
            }
            if self.low[v] == self.index[v] {
                let mut component = vec![];
                loop {
                    let w = self.stack.pop().unwrap();
                    self.on_stack.remove(w);
                    component.push(w.clone());
                    if w == v {
                        break;
                    }
                }
                if component.len() > 1 {
                    component.sort();
                    self.out.push(component);
                }
            }
        }
    }
    let mut t = Tarjan {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: vec![],
        on_stack: BTreeSet::new(),
        out: vec![],
    };
    for v in g.keys() {
        if !t.index.contains_key(v) {
            t.visit(v);
        }
    }
    t.out
}

/// The edges of `g` from a folder to a later layer, as `a::b -> c::d`.
fn layer_violations(g: &Graph) -> Vec<String> {
    let rank = |m: &Module| m.first().and_then(|f| LAYERS.iter().position(|l| l == f));
    let mut out = vec![];
    for (from, tos) in g {
        for to in tos {
            if let (Some(a), Some(b)) = (rank(from), rank(to)) {
                if b > a {
                    out.push(format!("{} -> {}", from.join("::"), to.join("::")));
                }
            }
        }
    }
    out
}

/// The library's files: `(path below src/, text)`, `main.rs` left out.
fn library() -> Vec<(String, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![];
    for path in common::rust_files(&root) {
        let rel = path
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if rel != "main.rs" {
            files.push((rel, std::fs::read_to_string(&path).unwrap()));
        }
    }
    files
}

/// A cycle as one line: its modules joined.
fn show(cycle: &[Module]) -> String {
    cycle
        .iter()
        .map(|m| m.join("::"))
        .collect::<Vec<_>>()
        .join(" <-> ")
}

#[test]
fn every_folder_imports_only_the_layers_before_it() {
    let files = library();
    assert!(files.len() > 40, "only {} files found", files.len());
    for (rel, _) in &files {
        let first = module_of(rel).first().cloned().unwrap_or_default();
        assert!(
            first.is_empty() || LAYERS.contains(&first.as_str()),
            "{rel} is in no layer: add its folder to LAYERS"
        );
    }
    let g = graph(&files);
    let edges: usize = g.values().map(BTreeSet::len).sum();
    assert!(edges > 200, "only {edges} edges found");
    let violations = layer_violations(&g);
    assert!(violations.is_empty(), "{violations:#?}");
}

#[test]
fn the_module_graph_has_no_cycle() {
    let g = graph(&library());
    // each cycle, and the edges inside it (where to cut)
    let found: Vec<String> = cycles(&g)
        .iter()
        .map(|c| {
            let inside: Vec<String> = c
                .iter()
                .flat_map(|a| {
                    g[a].iter()
                        .filter(|b| c.contains(b))
                        .map(move |b| format!("  {} -> {}", a.join("::"), b.join("::")))
                })
                .collect();
            format!("{}\n{}", show(c), inside.join("\n"))
        })
        .collect();
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// Paths in `use` items (grouped, nested, with `self`, globs, aliases) and in
/// code, from `crate`, `super`, `self` and declared children; none from
/// comments, strings or other crates.
#[test]
fn references_are_read_from_every_form_of_path() {
    let m = |s: &str| -> Module { s.split("::").map(String::from).collect() };
    let text = r#"
        //! a doc naming crate::files::shapefile
        mod child;
        use crate::{jobs, files::{shapefile::{self, Saved}, h5 as store}};
        use super::sibling::*;
        use self::child::Thing;
        use std::collections::BTreeMap;
        fn f() {
            let _ = crate::sweep::plan::load(); // crate::cli::report
            let _ = "crate::cli::progress";
            let _ = child::g();
            let _ = '{';
        }
        #[cfg(test)]
        mod tests {
            use super::*;
            use super::super::other;
        }
    "#;
    let here = m("numerics::neb::newton");
    let found: BTreeSet<Module> = references(&here, text).into_iter().collect();
    let want: BTreeSet<Module> = [
        "jobs",
        "files::shapefile",
        "files::shapefile::Saved",
        "files::h5",
        "numerics::neb::sibling",
        "numerics::neb::newton::child::Thing",
        "sweep::plan::load",
        "numerics::neb::newton::child::g",
        "numerics::neb::newton",
        "numerics::neb::other",
    ]
    .into_iter()
    .map(m)
    .collect();
    assert_eq!(found, want);
    // a `mod.rs` is its folder's module, `lib.rs` the root
    assert_eq!(module_of("numerics/neb/mod.rs"), m("numerics::neb"));
    assert_eq!(module_of("jobs/guess.rs"), m("jobs::guess"));
    assert!(module_of("lib.rs").is_empty());
}

/// A circle planted inside a folder (through a grouped `use`) and one between
/// two folders are found, on files of text as the real check reads them; the
/// same files without the closing edge have none.
#[test]
fn a_planted_circle_is_found() {
    let file = |rel: &str, text: &str| (rel.to_string(), text.to_string());
    let base = vec![
        file("lib.rs", "pub mod jobs;\npub mod files;"),
        file(
            "jobs/mod.rs",
            "pub mod transition;\npub mod stiffen;\npub mod nested;",
        ),
        file(
            "jobs/transition.rs",
            "use crate::{jobs::nested, numerics::metric::Metric};",
        ),
        file("jobs/nested.rs", "use super::stiffen::solver_norms;"),
        file("jobs/stiffen.rs", "fn f() {}"),
        file("files/mod.rs", "pub mod shapefile;"),
        file("files/shapefile.rs", "use crate::jobs::transition;"),
    ];
    let g = graph(&base);
    assert!(cycles(&g).is_empty(), "{:?}", cycles(&g));
    assert!(layer_violations(&g).is_empty());
    // inside the folder: stiffen names transition back in a grouped use
    let mut inside = base.clone();
    inside[4] = file(
        "jobs/stiffen.rs",
        "use crate::{error::Result, jobs::{transition::{self, run}}};",
    );
    let found = cycles(&graph(&inside));
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(
        show(&found[0]),
        "jobs::nested <-> jobs::stiffen <-> jobs::transition"
    );
    // between folders, by a path in code: a job reads a shape file
    let mut across = base.clone();
    across[3] = file(
        "jobs/nested.rs",
        "fn g() { let _ = crate::files::shapefile::read(); }",
    );
    let g = graph(&across);
    assert_eq!(layer_violations(&g), ["jobs::nested -> files::shapefile"]);
    assert_eq!(cycles(&g).len(), 1);
}
