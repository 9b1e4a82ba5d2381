//! Citations of the technical reference (docs/design.md §10): every citation in the
//! repository's sources and docs names a section that exists as a heading of
//! docs/design.md, and no file refers to the team's old reference by its file name or by the
//! old abbreviated wording, neither of which names a file that a clone has.
//!
//! A citation is the path `docs/design.md`, then (after an optional closing `)`, `` ` ``, `]`
//! or `*` of a link or code span) a space, the section sign and a number, `5` or `5.7`; more
//! sections may follow as `, ` or ` and ` with the sign and a number. The section sign is
//! used for nothing else: one that is not part of a citation is an error, except inside
//! docs/design.md, where it refers to the file's own sections. A heading is a Markdown
//! heading of docs/design.md, outside code blocks, whose first word is the number (`## 5.`,
//! `### 5.7`).

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// The cited file, relative to the repository root.
const DESIGN: &str = "docs/design.md";

/// The section sign, written as an escape so that this file holds no stray one.
const SIGN: char = '\u{a7}';

/// The folders walked, relative to the repository root, and the files read besides them.
const FOLDERS: [&str; 9] = ["crates", "src", "tests", "benches", "python", "docs", "embedded", "scripts", "examples"];
const FILES: [&str; 1] = ["README.md"];

/// Folders never walked: build output, virtual environments, caches.
const SKIPPED: [&str; 6] = ["target", ".venv", ".git", "node_modules", "__pycache__", ".mypy_cache"];

/// Characters that may close a link or a code span around the path before the citation.
const CLOSERS: [char; 4] = [')', '`', ']', '*'];

/// Fewer citations than this means the parser stopped seeing them (the repository has some
/// 60), not that they are gone.
const MIN_CITATIONS: usize = 40;

/// Old ways of naming the reference that a clone cannot follow: its file name (spelled in
/// capitals) and the abbreviated wording, matched case-insensitively.
fn forbidden() -> [(&'static str, bool); 2] {
    [(concat!("DESIGN", ".md"), false), (concat!("design", " ref"), true)]
}

/// The repository root: the root package's manifest directory.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every file under `dir`, skipping [`SKIPPED`] folders, in a fixed order.
fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if !SKIPPED.contains(&name) {
                walk(&path, out);
            }
        } else {
            out.push(path);
        }
    }
}

/// The files checked: the folders' and the top-level files', text only (a file that is not
/// UTF-8 is data), with their path relative to the root.
fn texts() -> Vec<(String, String)> {
    let root = root();
    let mut paths = Vec::new();
    for folder in FOLDERS {
        walk(&root.join(folder), &mut paths);
    }
    paths.extend(FILES.iter().map(|f| root.join(f)));
    paths
        .into_iter()
        .filter_map(|path| {
            let text = String::from_utf8(fs::read(&path).ok()?).ok()?;
            let rel = path.strip_prefix(&root).ok()?.to_string_lossy().replace('\\', "/");
            Some((rel, text))
        })
        .collect()
}

/// The section number at the start of `s` (digits and dots, without a trailing dot), and the
/// rest of `s` after it.
fn number(s: &str) -> (&str, &str) {
    let end = s.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(s.len());
    let num = s[..end].trim_end_matches('.');
    (num, &s[num.len()..])
}

/// True for `5`, `5.7`, `10.2`: digits separated by single dots.
fn well_formed(num: &str) -> bool {
    !num.is_empty() && num.split('.').all(|part| !part.is_empty() && part.bytes().all(|b| b.is_ascii_digit()))
}

/// The section numbers of the headings of docs/design.md, outside code blocks. Panics on a
/// number used twice or a subsection without its section.
fn headings(design: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut in_code = false;
    for (i, line) in design.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code || !line.starts_with('#') {
            continue;
        }
        let title = line.trim_start_matches('#').trim_start();
        let first = title.split_whitespace().next().unwrap_or("");
        let (num, rest) = number(first);
        if !(rest.is_empty() || rest == ".") || !well_formed(num) {
            continue;
        }
        if let Some((parent, _)) = num.rsplit_once('.') {
            assert!(found.contains(parent), "{DESIGN}:{}: section {num} comes before its section {parent}", i + 1);
        }
        assert!(found.insert(num.to_owned()), "{DESIGN}:{}: section {num} is a heading twice", i + 1);
    }
    found
}

/// One citation: where it stands and the section it names.
#[derive(Debug)]
struct Citation {
    place: String,
    section: String,
}

/// The citations of one line, and what is wrong with its section signs.
fn citations_of_line(line: &str, place: &str, own: bool, cited: &mut Vec<Citation>, problems: &mut Vec<String>) {
    let mut consumed = BTreeSet::new();
    for (at, _) in line.match_indices(DESIGN) {
        let mut rest = line[at + DESIGN.len()..].trim_start_matches(CLOSERS);
        let mut first = true;
        loop {
            let after_separator = if first {
                rest.strip_prefix(' ')
            } else {
                rest.strip_prefix(", ").or_else(|| rest.strip_prefix(" and "))
            };
            let Some(after_sign) = after_separator.and_then(|r| r.strip_prefix(SIGN)) else { break };
            consumed.insert(line.len() - after_sign.len() - SIGN.len_utf8());
            let (num, tail) = number(after_sign);
            if well_formed(num) {
                cited.push(Citation { place: place.to_owned(), section: num.to_owned() });
            } else {
                problems.push(format!("{place}: a citation without a section number: {}", line.trim()));
            }
            rest = tail;
            first = false;
        }
    }
    for (at, _) in line.match_indices(SIGN) {
        if consumed.contains(&at) {
            continue;
        }
        if own {
            // Inside docs/design.md a bare sign refers to the file's own sections.
            let (num, _) = number(&line[at + SIGN.len_utf8()..]);
            if well_formed(num) {
                cited.push(Citation { place: place.to_owned(), section: num.to_owned() });
            } else {
                problems.push(format!("{place}: a section sign without a number: {}", line.trim()));
            }
        } else {
            let rule = "the path, a space, the sign and the number, on one line";
            problems.push(format!("{place}: a section sign outside a citation ({rule}): {}", line.trim()));
        }
    }
}

/// Every citation in `files` and every problem found.
fn scan(files: &[(String, String)]) -> (Vec<Citation>, Vec<String>) {
    let (mut cited, mut problems) = (Vec::new(), Vec::new());
    for (path, text) in files {
        let own = path == DESIGN;
        for (i, line) in text.lines().enumerate() {
            let place = format!("{path}:{}", i + 1);
            citations_of_line(line, &place, own, &mut cited, &mut problems);
            for (word, any_case) in forbidden() {
                let hit = if any_case { line.to_lowercase().contains(word) } else { line.contains(word) };
                if hit {
                    problems.push(format!("{place}: names the reference as {word:?}; cite {DESIGN} instead"));
                }
            }
        }
    }
    (cited, problems)
}

/// The problems of `files` against the headings of `design`: the scan's and every citation of
/// a section that does not exist. Also returns the number of citations checked.
fn check(files: &[(String, String)], design: &str) -> (usize, Vec<String>) {
    let sections = headings(design);
    let (cited, mut problems) = scan(files);
    for c in &cited {
        if !sections.contains(&c.section) {
            problems.push(format!("{}: cites {DESIGN} section {}, which is not a heading there", c.place, c.section));
        }
    }
    (cited.len(), problems)
}

#[test]
fn every_citation_names_a_section_of_the_design_reference() {
    let files = texts();
    let design = files.iter().find(|(p, _)| p == DESIGN).map(|(_, t)| t.clone()).expect("docs/design.md is missing");
    let (count, problems) = check(&files, &design);
    let cited_files: BTreeSet<&str> =
        files.iter().filter(|(_, t)| t.contains(DESIGN)).map(|(p, _)| p.as_str()).collect();
    println!(
        "{count} citations in {} files checked against {} sections of {DESIGN}",
        cited_files.len(),
        headings(&design).len()
    );
    assert!(problems.is_empty(), "{} problems:\n{}", problems.len(), problems.join("\n"));
    assert!(count >= MIN_CITATIONS, "only {count} citations found: the parser no longer sees them");
}

#[test]
fn the_check_fails_on_what_it_must_catch() {
    // A design file with sections 1, 2 and 2.1, and files citing it right and wrong.
    let design = "# Title\n\n## 1. One\n\n```\n## 7. in a code block: not a heading\n```\n\n## 2. Two\n\n### 2.1 Sub\n";
    let sign = SIGN;
    let file = |text: String| vec![("src/x.rs".to_owned(), text)];
    let good = file(format!("// {DESIGN} {sign}1, {sign}2 and {sign}2.1; [{DESIGN}]({DESIGN}) {sign}2.\n"));
    assert_eq!(check(&good, design), (4, vec![]));
    for bad in [
        format!("// {DESIGN} {sign}3\n"),
        format!("// {DESIGN} {sign}2.2\n"),
        format!("// {DESIGN} {sign}7\n"),
        format!("// {DESIGN} {sign}x\n"),
        format!("// see {sign}2\n"),
        format!("// {DESIGN}\n// {sign}2\n"),
        format!("// {}\n", forbidden()[0].0),
        format!("// the {} 5\n", forbidden()[1].0.to_uppercase()),
    ] {
        let (_, problems) = check(&file(bad.clone()), design);
        assert_eq!(problems.len(), 1, "{bad:?}: {problems:?}");
    }
    // Inside the design file a bare sign refers to its own sections.
    let own = vec![(DESIGN.to_owned(), format!("{design}see {sign}2.1 and {sign}9\n"))];
    let (count, problems) = check(&own, design);
    assert_eq!((count, problems.len()), (2, 1), "{problems:?}");
}
