//! `report.md` is valid GitHub Markdown: every table row belongs to a table with its header, and no
//! table is cut in two by a figure, with one plant or several.

use omnibot::render::{AdapterChoice, Renderer};
use omnibot::report::{PlantKind, write_report};
use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};

/// (tables, rows in tables) of `md` as a CommonMark parser with GitHub tables reads it.
fn tables(md: &str) -> (usize, usize) {
    let (mut tables, mut rows, mut in_table) = (0, 0, false);
    for e in Parser::new_ext(md, Options::ENABLE_TABLES) {
        match e {
            Event::Start(Tag::Table(_)) => {
                tables += 1;
                in_table = true;
            }
            Event::End(TagEnd::Table) => in_table = false,
            Event::Start(Tag::TableHead | Tag::TableRow) if in_table => rows += 1,
            _ => {}
        }
    }
    (tables, rows)
}

#[test]
fn every_table_row_of_a_two_plant_report_is_in_a_table() {
    let dir = std::env::temp_dir().join(format!("omnibot-report-md-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut renderer = Renderer::new(&AdapterChoice::Software).unwrap();
    // Two plants' sections (the analytic one twice keeps it quick): the layout is the same.
    let path = write_report(
        &dir,
        &[PlantKind::Analytic, PlantKind::Analytic],
        &mut renderer,
        &|_| {},
    )
    .unwrap();
    let md = std::fs::read_to_string(path).unwrap();
    // Rows the text holds: lines that start with `|`, separator lines apart.
    let written = md
        .lines()
        .filter(|l| l.starts_with('|') && !l.starts_with("|---"))
        .count();
    let (n, parsed) = tables(&md);
    assert!(n >= 3, "{n} tables");
    assert_eq!(parsed, written, "some `|` lines are not table rows:\n{md}");
}
