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

/// The layers of docs/architecture.md: module path (`exact`, `shapes`) to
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

/// The library's modules: path in the crate (`shapes::refined::subdiv::level`) to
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

/// The text with comments (line, doc and block) and the insides of string,
/// raw string and char literals blanked (newlines kept), so that neither a
/// doc link nor a message counts as an import.
fn code_only(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let blank = |out: &mut String, ch: char| out.push(if ch == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (next == Some('"') || next == Some('#'))
            && !(i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
        {
            // r"..." or r#"..."#: ends at a quote followed by as many hashes
            let mut k = i + 1;
            while c.get(k) == Some(&'#') {
                k += 1;
            }
            if c.get(k) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let hashes = k - i - 1;
            out.push('"');
            i = k + 1;
            while i < c.len() {
                if c[i] == '"' && (0..hashes).all(|h| c.get(i + 1 + h) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, c[i]);
                i += 1;
            }
            out.push('"');
        } else if c[i] == '"' {
            out.push('"');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    blank(&mut out, c[i]);
                    i += 1;
                }
                if i < c.len() {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
            out.push('"');
            i += 1;
        } else if c[i] == '\'' {
            // a char literal ('x', '\n', '\u{..}'), or else a lifetime
            let end = if next == Some('\\') {
                (i + 2..c.len()).find(|&k| c[k] == '\'')
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    out.push_str("' '");
                    i = e + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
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

/// `segs`, a path as written in `module`, as a path from the crate's root:
/// one that starts with `crate`, `super` (the parent: `module` is the
/// module the path is written in, an inline `mod tests` included), `self`
/// or a child module of `module`; `None` for any other start (a type, an
/// external crate).
fn from_root(segs: &[&str], module: &str, mods: &BTreeMap<String, PathBuf>) -> Option<Vec<String>> {
    let own = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let first = *segs.first()?;
    let base: Vec<String> = module.split("::").map(str::to_string).collect();
    let joined = |mut b: Vec<String>, rest: &[&str]| {
        b.extend(own(rest));
        b
    };
    match first {
        "crate" => Some(own(&segs[1..])),
        "super" => {
            let ups = segs.iter().take_while(|x| **x == "super").count();
            let mut b = base;
            b.truncate(b.len().saturating_sub(ups));
            Some(joined(b, &segs[ups..]))
        }
        "self" => Some(joined(base, &segs[1..])),
        child if mods.contains_key(&format!("{module}::{child}")) => Some(joined(base, segs)),
        _ => None,
    }
}

/// Every crate path a module's code names: its `use crate::` and
/// `use super::` trees and its inline `crate::a::b` and `super::a::b`
/// paths, each from the crate's root.
fn named_paths(code: &str, module: &str, mods: &BTreeMap<String, PathBuf>) -> Vec<Vec<String>> {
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
        // `a::b as c` names `a::b`
        let tree: String = tail[..end]
            .split(" as ")
            .enumerate()
            .map(|(k, part)| {
                if k == 0 {
                    part
                } else {
                    part.trim_start()
                        .trim_start_matches(|c: char| c.is_alphanumeric() || c == '_')
                }
            })
            .collect::<String>()
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        for p in expand(&tree) {
            let segs: Vec<&str> = p.split("::").collect();
            paths.extend(from_root(&segs, module, mods));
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
            paths.extend(from_root(&segs, module, mods));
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
    let exports = root_exports();
    let mut up = BTreeSet::new();
    let mut unplaced = BTreeSet::new();
    let mut unresolved = BTreeSet::new();
    for (m, file) in &mods {
        let Some(from) = layer_of(m, table) else {
            unplaced.insert(m.clone());
            continue;
        };
        let code = code_only(&std::fs::read_to_string(file).unwrap());
        // an inline `mod tests` (at the end of a file, by this crate's
        // habit) is a module of its own: its `super` is the file's module
        let (body, tests) = code.split_at(code.find("mod tests {").unwrap_or(code.len()));
        let mut paths = named_paths(body, m, &mods);
        paths.extend(named_paths(tests, &format!("{m}::tests"), &mods));
        for p in paths {
            // a name the crate root re-exports (`crate::Shape`) is its
            // module's
            let p = match exports.get(&p[0]) {
                Some(full) if target(&p, &mods).is_none() => {
                    full.iter().chain(&p[1..]).cloned().collect()
                }
                _ => p,
            };
            let Some(t) = target(&p, &mods) else {
                // glam's types re-exported at the root are not this crate's
                if !p[0].starts_with("glam") && exports.get(&p[0]).is_none_or(|f| f[0] != "glam") {
                    unresolved.insert(format!("{m}: {}", p.join("::")));
                }
                continue;
            };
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
    assert!(
        unresolved.is_empty(),
        "crate paths the check cannot place: {unresolved:?}"
    );
    up
}

/// The names src/lib.rs re-exports at the crate's root (`pub use
/// shape::{Shape, ..}`), each with the path it stands for.
fn root_exports() -> BTreeMap<String, Vec<String>> {
    let code = code_only(&std::fs::read_to_string(root().join("src/lib.rs")).unwrap());
    code.split("pub use ")
        .skip(1)
        .filter_map(|t| t.split(';').next())
        .flat_map(|t| expand(&t.chars().filter(|c| !c.is_whitespace()).collect::<String>()))
        .filter_map(|p| {
            let segs: Vec<String> = p.split("::").map(str::to_string).collect();
            Some((segs.last()?.clone(), segs))
        })
        .collect()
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
/// inline, an inline `crate` path, `pub use` of a child module, `self`, a
/// rename with `as`; and no import read from a comment, a string (one that
/// spans lines, one after an apostrophe, a raw one) or a char literal.
#[test]
fn the_reader_finds_what_a_file_imports() {
    let mods: BTreeMap<String, PathBuf> = ["p::q", "p::q::kid"]
        .iter()
        .map(|m| (m.to_string(), PathBuf::new()))
        .collect();
    let src = concat!(
        "use crate::a::{b::C, d::{E, f::G}};\n",
        "use super::h::I;\n",
        "let x = crate::j::k(); // crate::l::m\n",
        "let s = \"crate::n::o\";\n",
        "pub use kid::{K1, K2};\n",
        "pub(crate) use self::kid::K3 as Renamed;\n",
        "use crate::v as w;\n",
        "let q = '\"'; let y = crate::after::char_literal();\n",
        "let m = format!(\"it's '{x}'\"); let z = crate::after::apostrophe();\n",
        "let long = \"a string\n crate::inside::string\n that spans lines\";\n",
        "let raw = r#\"crate::inside::raw \"quoted\" \"#; /* crate::in::block */\n",
        "fn f<'a>(x: &'a str) { crate::after::lifetime(x) }\n",
    );
    let code = code_only(src);
    let mut got = named_paths(&code, "p::q", &mods);
    got.sort();
    got.dedup();
    let mut want: Vec<Vec<String>> = [
        "a::b::C",
        "a::d::E",
        "a::d::f::G",
        "after::apostrophe",
        "after::char_literal",
        "after::lifetime",
        "j::k",
        "p::h::I",
        "p::q::kid::K1",
        "p::q::kid::K2",
        "p::q::kid::K3",
        "v",
    ]
    .iter()
    .map(|p| p.split("::").map(str::to_string).collect())
    .collect();
    want.sort();
    assert_eq!(got, want);
    // `super` inline, and twice: the parent, then the grandparent
    let got = named_paths(
        "let y = super::r::s(1);\nuse super::super::t::U;",
        "p::q::w",
        &mods,
    );
    assert_eq!(got, vec![vec!["p", "t", "U"], vec!["p", "q", "r", "s"]]);
}
