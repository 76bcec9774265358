//! The layer check: every `crate::` (and `super::`) import of src/ points
//! down the layer table of docs/architecture.md, or is one of the upward
//! edges that document lists as still to be removed. A new upward edge
//! fails, and so does a listed one that is gone (the list only shrinks, and
//! says what is true); a module the table does not place fails too.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The layers of docs/architecture.md: module path (`verify::adapter`) to
/// layer number, from the rows of the table under `## Layers`
/// (`| 3 | bvh | `accel` ... |`: the number, a name, the modules in
/// backticks).
fn layer_table(doc: &str) -> BTreeMap<String, u32> {
    let section = doc
        .split("\n## ")
        .find(|s| s.starts_with("Layers"))
        .expect("docs/architecture.md has a `## Layers` section");
    let mut table = BTreeMap::new();
    for line in section.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | n | name | modules | what |
        let Some(n) = cells.get(1).and_then(|c| c.parse::<u32>().ok()) else {
            continue;
        };
        for m in backticked(cells.get(3).copied().unwrap_or("")) {
            let old = table.insert(m.to_string(), n);
            assert!(old.is_none(), "module `{m}` is in two layers");
        }
    }
    assert!(table.len() > 5, "no layer table read: {table:?}");
    table
}

/// The upward edges docs/architecture.md lists as still to be removed: the
/// lines `- `a` -> `b`` under `## Upward edges still to remove`.
fn listed_debt(doc: &str) -> BTreeSet<(String, String)> {
    let Some(section) = doc
        .split("\n## ")
        .find(|s| s.starts_with("Upward edges still to remove"))
    else {
        return BTreeSet::new();
    };
    section
        .lines()
        .filter(|l| l.starts_with("- ") && l.contains("->"))
        .map(|l| {
            let m = backticked(l);
            assert!(m.len() >= 2, "a debt line names two modules: {l}");
            (m[0].to_string(), m[1].to_string())
        })
        .collect()
}

fn backticked(s: &str) -> Vec<&str> {
    s.split('`').skip(1).step_by(2).collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The library's modules: path in the crate (`shapes::subdiv::level`) to
/// file. The binary and the crate root (re-exports only) are left out.
fn modules() -> BTreeMap<String, PathBuf> {
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut mods = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap().with_extension("");
        let mut parts: Vec<String> = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        if parts[0] == "bin" || parts == ["lib"] {
            continue;
        }
        if parts.last().is_some_and(|p| p == "mod") {
            parts.pop();
        }
        mods.insert(parts.join("::"), f);
    }
    mods
}

/// The text with `//` comments (doc comments too) and string literals
/// blanked, so that neither a doc link nor a message counts as an import.
fn code_only(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    for line in src.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut cut = line.len();
        for (i, c) in line.char_indices() {
            if c == '"' && prev != '\\' && prev != '\'' {
                in_str = !in_str;
            } else if !in_str && c == '/' && prev == '/' {
                cut = i - 1;
                break;
            }
            prev = if prev == '\\' && c == '\\' { ' ' } else { c };
        }
        let mut s = String::new();
        let mut in_str = false;
        let mut prev = ' ';
        for c in line[..cut].chars() {
            if c == '"' && prev != '\\' && prev != '\'' {
                in_str = !in_str;
                s.push(c);
            } else {
                s.push(if in_str { ' ' } else { c });
            }
            prev = if prev == '\\' && c == '\\' { ' ' } else { c };
        }
        out.push_str(&s);
        out.push('\n');
    }
    out
}

/// The paths of a `use` tree (`a::{b, c::{d, e}}` gives `a::b`, `a::c::d`,
/// `a::c::e`), without whitespace.
fn expand(tree: &str) -> Vec<String> {
    let Some(open) = tree.find('{') else {
        return vec![tree.to_string()];
    };
    let (pre, inner) = (&tree[..open], &tree[open + 1..tree.len() - 1]);
    let (mut parts, mut depth, mut cur) = (Vec::new(), 0, String::new());
    for c in inner.chars() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            parts.push(std::mem::take(&mut cur));
        } else {
            cur.push(c);
        }
    }
    parts.push(cur);
    parts
        .iter()
        .filter(|p| !p.is_empty())
        .flat_map(|p| expand(p))
        .map(|p| format!("{pre}{p}"))
        .collect()
}

/// `segs` (a path that starts with `crate` or `super`) as a path from the
/// crate's root, seen from `module`; `None` for another start.
fn from_root(segs: &[&str], module: &str) -> Option<Vec<String>> {
    let own = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    match segs.first() {
        Some(&"crate") => Some(own(&segs[1..])),
        Some(&"super") => {
            // `super` is the parent of the module, whatever its file is
            let mut base: Vec<&str> = module.split("::").collect();
            let ups = segs.iter().take_while(|x| **x == "super").count();
            base.truncate(base.len().saturating_sub(ups));
            base.extend(&segs[ups..]);
            Some(own(&base))
        }
        _ => None,
    }
}

/// Every crate path a module's code names: its `use crate::` and
/// `use super::` trees and its inline `crate::a::b` and `super::a::b`
/// paths, each from the crate's root.
fn named_paths(code: &str, module: &str) -> Vec<Vec<String>> {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut paths = Vec::new();
    // the code outside `use` statements, for the inline paths
    let mut outside = String::with_capacity(code.len());
    let mut rest = code;
    while let Some(at) = rest.find("use ") {
        let before = rest[..at].chars().last();
        outside.push_str(&rest[..at]);
        let tail = &rest[at + 4..];
        if before.is_some_and(ident) {
            outside.push_str("use ");
            rest = tail;
            continue;
        }
        let Some(end) = tail.find(';') else {
            rest = tail;
            break;
        };
        let tree: String = tail[..end].chars().filter(|c| !c.is_whitespace()).collect();
        for p in expand(&tree) {
            let segs: Vec<&str> = p.split("::").collect();
            paths.extend(from_root(&segs, module));
        }
        rest = &tail[end..];
    }
    outside.push_str(rest);
    for start in ["crate::", "super::"] {
        let mut rest = outside.as_str();
        while let Some(at) = rest.find(start) {
            let before = rest[..at].chars().last();
            let tail = &rest[at..];
            rest = &rest[at + start.len()..];
            if before.is_some_and(|c| ident(c) || c == ':' || c == '{' || c == ',') {
                continue;
            }
            let path: String = tail
                .chars()
                .take_while(|c| ident(*c) || *c == ':')
                .collect();
            let segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
            paths.extend(from_root(&segs, module));
        }
    }
    paths
}

/// The module a path points into: its longest prefix that is a module.
fn target<'a>(path: &[String], mods: &'a BTreeMap<String, PathBuf>) -> Option<&'a str> {
    (1..=path.len())
        .rev()
        .find_map(|k| mods.get_key_value(&path[..k].join("::")))
        .map(|(k, _)| k.as_str())
}

/// A module's layer: the table's entry for its longest listed prefix.
fn layer_of(module: &str, table: &BTreeMap<String, u32>) -> Option<u32> {
    let segs: Vec<&str> = module.split("::").collect();
    (1..=segs.len())
        .rev()
        .find_map(|k| table.get(&segs[..k].join("::")).copied())
}

/// Every import edge of src/ between two modules, with the layer of each end.
fn upward_edges(table: &BTreeMap<String, u32>) -> BTreeSet<(String, String)> {
    let mods = modules();
    let mut up = BTreeSet::new();
    let mut unplaced = BTreeSet::new();
    for (m, file) in &mods {
        let Some(from) = layer_of(m, table) else {
            unplaced.insert(m.clone());
            continue;
        };
        let code = code_only(&std::fs::read_to_string(file).unwrap());
        for p in named_paths(&code, m) {
            let Some(t) = target(&p, &mods) else { continue };
            match layer_of(t, table) {
                Some(to) if to > from => {
                    up.insert((m.clone(), t.to_string()));
                }
                Some(_) => {}
                None => {
                    unplaced.insert(t.to_string());
                }
            }
        }
    }
    assert!(
        unplaced.is_empty(),
        "modules in no layer of docs/architecture.md: {unplaced:?}"
    );
    up
}

#[test]
fn every_import_points_down_the_layer_table() {
    let doc = std::fs::read_to_string(root().join("docs/architecture.md")).unwrap();
    let table = layer_table(&doc);
    let debt = listed_debt(&doc);
    let up = upward_edges(&table);
    let new: Vec<_> = up.difference(&debt).collect();
    let gone: Vec<_> = debt.difference(&up).collect();
    println!(
        "{} upward edges still listed in docs/architecture.md",
        debt.len()
    );
    assert!(
        new.is_empty(),
        "imports that point up the layer table of docs/architecture.md: {new:?}"
    );
    assert!(
        gone.is_empty(),
        "upward edges listed in docs/architecture.md that are gone (strike them): {gone:?}"
    );
}

/// The reader itself: a use tree with nested braces, `super` in a use and
/// inline, an inline `crate` path, and a path in a comment or a string (not
/// an import).
#[test]
fn the_reader_finds_what_a_file_imports() {
    let code = code_only(
        "use crate::a::{b::C, d::{E, f::G}};\nuse super::h::I;\nlet x = crate::j::k(); // crate::l::m\nlet s = \"crate::n::o\";\n",
    );
    let mut got = named_paths(&code, "p::q");
    got.sort();
    let want: Vec<Vec<String>> = ["a::b::C", "a::d::E", "a::d::f::G", "j::k", "p::h::I"]
        .iter()
        .map(|p| p.split("::").map(str::to_string).collect())
        .collect();
    assert_eq!(got, want);
    // `super` inline, and twice: the parent, then the grandparent
    let got = named_paths(
        "let y = super::r::s(1);\nuse super::super::t::U;",
        "p::q::w",
    );
    assert_eq!(got, vec![vec!["p", "t", "U"], vec!["p", "q", "r", "s"]]);
}
