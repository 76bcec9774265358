//! Every link in the documentation resolves: README.md and every `.md` file under docs/
//! (recursively, the generated ones included). For each inline link or image
//! `[text](target)` outside fenced code blocks and inline code spans, and not an `http:`,
//! `https:` or `mailto:` link, the target, resolved against the directory of the file that
//! names it, must exist; a `#anchor` must be the anchor of a heading of the target markdown
//! file (of the same file for a bare `#anchor`), by GitHub's rules (see [`slug`]). A broken
//! link fails the test with one line `FILE:LINE: link TARGET: why`.
//!
//! Uses the standard library only. Run it with `cargo test --release --test links`, or
//! without cargo, from the crate root:
//! `rustc --edition 2021 --test tests/links.rs -o /tmp/links && /tmp/links`.

use std::collections::HashMap;
use std::fs;
use std::path::{Component, Path, PathBuf};

/// The crate root, which holds README.md and docs/.
fn root() -> PathBuf {
    PathBuf::from(option_env!("CARGO_MANIFEST_DIR").unwrap_or("."))
}

/// README.md and every `.md` file under docs/, in a stable order.
fn markdown_files(root: &Path) -> Vec<PathBuf> {
    let mut files = vec![root.join("README.md")];
    let mut dirs = vec![root.join("docs")];
    let mut found = Vec::new();
    while let Some(dir) = dirs.pop() {
        let Ok(entries) = fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                found.push(path);
            }
        }
    }
    found.sort();
    files.extend(found);
    files
}

/// An inline link or image: the 1-based line its target starts on, and the target as
/// written (without its title).
#[derive(Debug, PartialEq)]
struct Link {
    line: usize,
    target: String,
}

/// The opening of a code fence on `line`: its character and the length of its run.
fn fence_opening(line: &str) -> Option<(char, usize)> {
    let t = line.trim_start();
    let c = t.chars().next()?;
    if c != '`' && c != '~' {
        return None;
    }
    let n = t.chars().take_while(|&x| x == c).count();
    // A backtick fence's info string may not contain a backtick.
    if n < 3 || (c == '`' && t[n..].contains('`')) {
        return None;
    }
    Some((c, n))
}

/// Whether `line` closes a fence opened by a run of `n` characters `c`.
fn closes_fence(line: &str, c: char, n: usize) -> bool {
    let t = line.trim_start();
    let run = t.chars().take_while(|&x| x == c).count();
    run >= n && t[run * c.len_utf8()..].trim().is_empty()
}

/// The lines of `text`, with every line of a fenced code block (its fences included)
/// replaced by an empty line, so that line numbers are kept.
fn unfenced_lines(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut open: Option<(char, usize)> = None;
    for line in text.lines() {
        match open {
            Some((c, n)) => {
                if closes_fence(line, c, n) {
                    open = None;
                }
                out.push("");
            }
            None => match fence_opening(line) {
                Some(f) => {
                    open = Some(f);
                    out.push("");
                }
                None => out.push(line),
            },
        }
    }
    out
}

/// Whether a blank line starts right after position `i` (a newline) of `s`: the end of a
/// paragraph, which neither a code span nor a link crosses.
fn blank_line_after(s: &[char], i: usize) -> bool {
    let mut j = i + 1;
    while j < s.len() && (s[j] == ' ' || s[j] == '\t') {
        j += 1;
    }
    j >= s.len() || s[j] == '\n'
}

/// `s` with every inline code span (its backticks included) replaced by spaces, newlines
/// kept. A run of backticks opens a span that the next run of the same length in the same
/// paragraph closes; a run that nothing closes is literal text.
fn mask_code_spans(s: &[char]) -> Vec<char> {
    let mut out = s.to_vec();
    let mut i = 0;
    while i < s.len() {
        if s[i] == '\\' {
            i += 2;
            continue;
        }
        if s[i] != '`' {
            i += 1;
            continue;
        }
        let n = s[i..].iter().take_while(|&&c| c == '`').count();
        let mut j = i + n;
        let mut close = None;
        while j < s.len() {
            if s[j] == '\n' && blank_line_after(s, j) {
                break;
            }
            if s[j] == '`' {
                let m = s[j..].iter().take_while(|&&c| c == '`').count();
                if m == n {
                    close = Some(j + m);
                    break;
                }
                j += m;
            } else {
                j += 1;
            }
        }
        match close {
            Some(end) => {
                for c in &mut out[i..end] {
                    if *c != '\n' {
                        *c = ' ';
                    }
                }
                i = end;
            }
            None => i += n,
        }
    }
    out
}

/// The destination of an inline link whose `(` is just before position `j` of `s`: the
/// target, the position it starts at, and the position after the closing `)`. A title
/// (`"t"`, `'t'` or `(t)`) after the target is skipped.
fn destination(s: &[char], mut j: usize) -> Option<(String, usize, usize)> {
    let skip_space = |s: &[char], mut j: usize| {
        while j < s.len() && (s[j] == ' ' || s[j] == '\t' || s[j] == '\n') {
            j += 1;
        }
        j
    };
    j = skip_space(s, j);
    let start = j;
    let mut target = String::new();
    if s.get(j) == Some(&'<') {
        j += 1;
        while j < s.len() && s[j] != '>' {
            if s[j] == '\n' {
                return None;
            }
            target.push(s[j]);
            j += 1;
        }
        j += 1;
    } else {
        let mut depth = 0;
        while j < s.len() && !s[j].is_whitespace() {
            match s[j] {
                '\\' if j + 1 < s.len() => {
                    target.push(s[j + 1]);
                    j += 2;
                    continue;
                }
                '(' => depth += 1,
                ')' if depth == 0 => break,
                ')' => depth -= 1,
                _ => {}
            }
            target.push(s[j]);
            j += 1;
        }
    }
    j = skip_space(s, j);
    if let Some(&open) = s.get(j).filter(|c| matches!(c, '"' | '\'' | '(')) {
        let close = if open == '(' { ')' } else { open };
        j += 1;
        while j < s.len() && s[j] != close {
            j += if s[j] == '\\' { 2 } else { 1 };
        }
        j = skip_space(s, j + 1);
    }
    (s.get(j) == Some(&')')).then_some((target, start, j + 1))
}

/// Every inline link and image of the markdown `text`, outside fenced code blocks and code
/// spans, in order.
fn links(text: &str) -> Vec<Link> {
    let s: Vec<char> = unfenced_lines(text).join("\n").chars().collect();
    let m = mask_code_spans(&s);
    let line_of = |pos: usize| 1 + m[..pos].iter().filter(|&&c| c == '\n').count();
    let mut out = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    let mut i = 0;
    while i < m.len() {
        match m[i] {
            '\\' => {
                i += 2;
                continue;
            }
            '\n' if blank_line_after(&m, i) => open.clear(),
            '[' => open.push(i),
            ']' if open.pop().is_some() && m.get(i + 1) == Some(&'(') => {
                if let Some((target, start, _)) = destination(&m, i + 2) {
                    out.push(Link {
                        line: line_of(start),
                        target,
                    });
                }
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// A heading's text with link and image syntax reduced to what GitHub shows of it: a
/// link's text, nothing of an image.
fn heading_text(raw: &str) -> String {
    let s: Vec<char> = raw.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < s.len() {
        let image = s[i] == '!' && s.get(i + 1) == Some(&'[');
        if s[i] == '[' || image {
            let open = if image { i + 1 } else { i };
            let close = s[open..].iter().position(|&c| c == ']').map(|p| open + p);
            if let Some(close) = close.filter(|&c| s.get(c + 1) == Some(&'(')) {
                if let Some((_, _, end)) = destination(&s, close + 2) {
                    if !image {
                        out.extend(&s[open + 1..close]);
                    }
                    i = end;
                    continue;
                }
            }
        }
        out.push(s[i]);
        i += 1;
    }
    out
}

/// GitHub's anchor of a heading: its text lowercased, every character that is not a
/// letter, a digit, a space, a hyphen or an underscore dropped (non-ASCII letters kept),
/// each space a hyphen. (A repeated heading's suffix is [`anchors`]'s.)
fn slug(heading: &str) -> String {
    heading_text(heading)
        .trim()
        .to_lowercase()
        .chars()
        .filter(|&c| c.is_alphanumeric() || c == ' ' || c == '-' || c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The headings of the markdown `text` outside fenced code blocks, ATX (`# x`) and setext
/// (`x` underlined by `===` or `---`), in order.
fn headings(text: &str) -> Vec<String> {
    let lines = unfenced_lines(text);
    let mut out = Vec::new();
    for (k, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let indent = line.len() - t.len();
        let hashes = t.chars().take_while(|&c| c == '#').count();
        if indent <= 3 && (1..=6).contains(&hashes) {
            let rest = &t[hashes..];
            if rest.is_empty() || rest.starts_with([' ', '\t']) {
                let mut h = rest.trim();
                let closing = h.trim_end_matches('#');
                if closing.is_empty() || closing.ends_with([' ', '\t']) {
                    h = closing.trim_end();
                }
                out.push(h.to_string());
                continue;
            }
        }
        let underline = !t.is_empty()
            && indent <= 3
            && (t.trim_end().chars().all(|c| c == '=') || t.trim_end().chars().all(|c| c == '-'));
        if underline && k > 0 {
            let prev = lines[k - 1].trim();
            let paragraph = !prev.is_empty()
                && !prev.starts_with(['#', '|', '>', '-', '*', '+'])
                && !prev.chars().next().is_some_and(|c| c.is_ascii_digit());
            if paragraph {
                out.push(prev.to_string());
            }
        }
    }
    out
}

/// The anchors of every heading of `text`, in order: a heading's [`slug`], and for a slug
/// already taken the first free `slug-1`, `slug-2`, ... (GitHub's rule).
fn anchors(text: &str) -> Vec<String> {
    let mut taken: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::new();
    for h in headings(text) {
        let base = slug(&h);
        let mut anchor = base.clone();
        while taken.contains_key(&anchor) {
            let n = taken.entry(base.clone()).or_insert(0);
            *n += 1;
            anchor = format!("{base}-{n}");
        }
        taken.insert(anchor.clone(), 0);
        out.push(anchor);
    }
    out
}

/// `s` with its `%XX` escapes decoded.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok());
        match hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
            Some(v) if b[i] == b'%' => {
                out.push(v);
                i += 3;
            }
            _ => {
                out.push(b[i]);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// `p` with its `.` and `..` components resolved.
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out
}

/// Why the link `target` of the markdown file `file` (whose text is `text`) is broken, or
/// `None` if it resolves.
fn broken(root: &Path, file: &Path, text: &str, target: &str) -> Option<String> {
    let lower = target.to_ascii_lowercase();
    if ["http:", "https:", "mailto:"]
        .iter()
        .any(|s| lower.starts_with(s))
    {
        return None;
    }
    if target.is_empty() {
        return Some("empty target".to_string());
    }
    let (path, anchor) = match target.split_once('#') {
        Some((p, a)) => (percent_decode(p), Some(percent_decode(a))),
        None => (percent_decode(target), None),
    };
    let resolved = if path.is_empty() {
        file.to_path_buf()
    } else if let Some(from_root) = path.strip_prefix('/') {
        normalize(&root.join(from_root))
    } else {
        normalize(&file.parent().unwrap_or(root).join(&path))
    };
    let shown = resolved
        .strip_prefix(root)
        .unwrap_or(&resolved)
        .display()
        .to_string();
    if !resolved.exists() {
        return Some(format!("no such file {shown}"));
    }
    let anchor = anchor?;
    if resolved.extension().is_none_or(|e| e != "md") {
        let line = anchor.strip_prefix('L').map(|r| r.replace("-L", ""));
        if line.is_some_and(|r| !r.is_empty() && r.chars().all(|c| c.is_ascii_digit())) {
            return None;
        }
        return Some(format!("#{anchor} into {shown}, which is not markdown"));
    }
    let target_text = if path.is_empty() {
        text.to_string()
    } else {
        match fs::read_to_string(&resolved) {
            Ok(t) => t,
            Err(e) => return Some(format!("cannot read {shown}: {e}")),
        }
    };
    if anchors(&target_text).contains(&anchor) {
        None
    } else {
        Some(format!("no heading #{anchor} in {shown}"))
    }
}

#[test]
fn every_link_resolves() {
    let root = root();
    assert!(
        root.join("README.md").is_file(),
        "no README.md in {}: run from the crate root",
        root.display()
    );
    let mut problems = Vec::new();
    let mut checked = 0;
    for file in markdown_files(&root) {
        let text = fs::read_to_string(&file).expect("a markdown file that reads");
        let shown = file
            .strip_prefix(&root)
            .unwrap_or(&file)
            .display()
            .to_string();
        for link in links(&text) {
            checked += 1;
            if let Some(why) = broken(&root, &file, &text, &link.target) {
                problems.push(format!(
                    "{shown}:{}: link {}: {why}",
                    link.line, link.target
                ));
            }
        }
    }
    assert!(checked > 0, "no links found under {}", root.display());
    assert!(
        problems.is_empty(),
        "{} broken links of {checked}:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn slugs_follow_githubs_rules() {
    assert_eq!(
        slug("How often `certified` asks the reference"),
        "how-often-certified-asks-the-reference"
    );
    assert_eq!(
        slug("Ours against Embree (the binary BVH, 2026-12-12)"),
        "ours-against-embree-the-binary-bvh-2026-12-12"
    );
    assert_eq!(slug("Error — and time"), "error--and-time");
    assert_eq!(
        slug("Catmull–Clark against Embree's surface"),
        "catmullclark-against-embrees-surface"
    );
    assert_eq!(slug("far_origin: 10⁶ × f32"), "far_origin-10⁶--f32");
    assert_eq!(slug("Über größe"), "über-größe");
    assert_eq!(slug("See [the report](report/report.md)"), "see-the-report");
    let text = "# Run\n\n## Run\n\n```\n# Run\n```\n\nRun\n---\n\n## Run ##\n";
    assert_eq!(anchors(text), ["run", "run-1", "run-2", "run-3"]);
}

#[test]
fn links_in_code_are_ignored() {
    let text =
        "a [x](one.md) b\n\n```sh\n[y](two.md)\n```\n\n`[z](three.md)` and ``[w](`four`)``\n";
    assert_eq!(
        links(text),
        [Link {
            line: 1,
            target: "one.md".to_string()
        }]
    );
}

#[test]
fn images_titles_and_nesting_are_found() {
    let text = "![alt (1 + x)](images/a.png)\n\n[a](b \"t\") [c](<d e.md> 'u')\n\
                [![i](i.svg)](#top) [p](f(x).md)\n";
    let targets: Vec<(usize, String)> = links(text)
        .into_iter()
        .map(|l| (l.line, l.target))
        .collect();
    let want = [
        (1, "images/a.png"),
        (3, "b"),
        (3, "d e.md"),
        (4, "i.svg"),
        (4, "#top"),
        (4, "f(x).md"),
    ];
    let want: Vec<(usize, String)> = want.iter().map(|&(l, t)| (l, t.to_string())).collect();
    assert_eq!(targets, want);
}

#[test]
fn a_code_span_across_lines_is_masked_and_an_unclosed_backtick_is_text() {
    let text = "run `cargo test\n-- [x](no.md)` then [y](yes.md)\n\na ` lone [z](z.md)\n";
    let targets: Vec<String> = links(text).into_iter().map(|l| l.target).collect();
    assert_eq!(targets, ["yes.md", "z.md"]);
}

#[test]
fn broken_links_are_reported() {
    let dir = std::env::temp_dir().join(format!("ulpray-links-{}", std::process::id()));
    fs::create_dir_all(dir.join("docs")).unwrap();
    fs::write(dir.join("docs/a.md"), "# A title\n\n## Twice\n\n## Twice\n").unwrap();
    let readme = "[ok](docs/a.md#a-title) [ok2](docs/a.md#twice-1) [self](#top)\n\n# Top\n\n\
                  [gone](docs/b.md) [bad](docs/a.md#nothing) [dir](docs/) [web](https://x.y/#z)\n";
    fs::write(dir.join("README.md"), readme).unwrap();
    let file = dir.join("README.md");
    let why: Vec<Option<String>> = links(readme)
        .iter()
        .map(|l| broken(&dir, &file, readme, &l.target))
        .collect();
    fs::remove_dir_all(&dir).unwrap();
    assert_eq!(
        why,
        [
            None,
            None,
            None,
            Some("no such file docs/b.md".to_string()),
            Some("no heading #nothing in docs/a.md".to_string()),
            None,
            None,
        ]
    );
}
