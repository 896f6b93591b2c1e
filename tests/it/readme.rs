//! The README and every page of the manual under `docs/` render as CommonMark the way they read
//! (issues 12 and 21): each file has one H1 (its title), every code block closed, the console
//! examples inside code, and no reference to `../shared`, which a user who clones the project
//! does not have.

use pulldown_cmark::{CodeBlockKind, Event, HeadingLevel, Parser, Tag, TagEnd};
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `README.md`, then every `.md` file under `docs/`, at any depth, sorted.
fn markdown_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut dirs = vec![root().join("docs")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().and_then(|e| e.to_str()) == Some("md") {
                files.push(path);
            }
        }
    }
    files.sort();
    files.insert(0, root().join("README.md"));
    files
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// One H1, every code block closed, no console line outside code, in the file at `path`.
fn check_renders(path: &Path, text: &str) {
    let name = path.strip_prefix(root()).unwrap_or(path).display();
    let (mut h1, mut titles, mut open, mut in_code) = (Vec::new(), Vec::new(), 0i32, false);
    let mut heading = String::new();
    let mut in_heading = false;
    let line_of = |at: usize| text[..at].lines().count() + 1;
    for (ev, range) in Parser::new(text).into_offset_iter() {
        match ev {
            Event::Start(Tag::Heading { level: HeadingLevel::H1, .. }) => {
                in_heading = true;
                heading.clear();
                h1.push(line_of(range.start));
            }
            Event::End(TagEnd::Heading(HeadingLevel::H1)) => {
                in_heading = false;
                titles.push(heading.clone());
            }
            Event::Text(t) if in_heading => heading.push_str(&t),
            Event::Start(Tag::CodeBlock(kind)) => {
                open += 1;
                in_code = true;
                // The parser closes a fence that is never closed at the end of the file (or of its
                // list item), so look for the closing fence in the block's own source.
                if matches!(kind, CodeBlockKind::Fenced(_)) {
                    let source = text[range.clone()].trim_end();
                    let last = source.lines().next_back().unwrap_or("").trim();
                    let closed =
                        source.lines().count() > 1 && !last.is_empty() && last.chars().all(|c| c == '`' || c == '~');
                    assert!(closed, "{name}: the code block at line {} is not closed", line_of(range.start));
                }
            }
            Event::End(TagEnd::CodeBlock) => {
                open -= 1;
                in_code = false;
            }
            Event::Text(t) if !in_code && t.starts_with("$ tune") => {
                panic!("{name}: a console line outside a code block at byte {}: {t}", range.start)
            }
            _ => {}
        }
    }
    assert_eq!(h1.len(), 1, "{name}: H1 headings {titles:?} at lines {h1:?} (a `# ` line outside a fence?)");
    assert_eq!(open, 0, "{name}: an unclosed code block");
    // The last code block must not swallow the end of the file.
    assert!(!in_code, "{name}: the last code block runs to the end of the file");
}

#[test]
fn one_h1_and_every_code_block_closed() {
    let files = markdown_files();
    for page in ["README.md", "docs/README.md", "docs/ARCHITECTURE.md", "docs/guide/flight-log.md"] {
        assert!(files.contains(&root().join(page)), "{page} is not among {files:?}");
    }
    for path in files {
        check_renders(&path, &read(&path));
    }
}

#[test]
fn no_reference_to_the_developers_shared_folder() {
    for path in markdown_files() {
        for (i, line) in read(&path).lines().enumerate() {
            assert!(!line.contains("shared/"), "{} line {}: {line}", path.display(), i + 1);
        }
    }
}
