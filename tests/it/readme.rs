//! The README renders as CommonMark the way it reads (issue 12): one H1 (the title), every
//! code block closed, the console examples inside code, and no reference to `../shared`, which
//! a user who clones the project does not have.

use pulldown_cmark::{Event, HeadingLevel, Parser, Tag, TagEnd};

fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap()
}

#[test]
fn one_h1_and_every_code_block_closed() {
    let text = readme();
    let (mut h1, mut open, mut in_code) = (Vec::new(), 0i32, false);
    let mut heading = String::new();
    let mut in_heading = false;
    for (ev, range) in Parser::new(&text).into_offset_iter() {
        match ev {
            Event::Start(Tag::Heading { level: HeadingLevel::H1, .. }) => {
                in_heading = true;
                heading.clear();
                h1.push(text[..range.start].lines().count() + 1);
            }
            Event::End(TagEnd::Heading(HeadingLevel::H1)) => in_heading = false,
            Event::Text(t) if in_heading => heading.push_str(&t),
            Event::Start(Tag::CodeBlock(_)) => {
                open += 1;
                in_code = true;
            }
            Event::End(TagEnd::CodeBlock) => {
                open -= 1;
                in_code = false;
            }
            Event::Text(t) if !in_code && t.starts_with("$ tune") => {
                panic!("a console line outside a code block at byte {}: {t}", range.start)
            }
            _ => {}
        }
    }
    assert_eq!(h1.len(), 1, "H1 headings at lines {h1:?} (a `# ` line outside a fence?)");
    assert_eq!(open, 0, "an unclosed code block");
    // The last code block must not swallow the end of the file: the final section is prose.
    assert!(!in_code);
}

#[test]
fn no_reference_to_the_developers_shared_folder() {
    let text = readme();
    for (i, line) in text.lines().enumerate() {
        assert!(!line.contains("shared/"), "README line {}: {line}", i + 1);
    }
}
