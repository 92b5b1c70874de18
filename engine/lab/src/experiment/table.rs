//! A report as prose and tables, rendered twice: as fixed-width text for the terminal and as
//! Markdown for `report.md` (where a table is a table, not a text block).

/// One table: a title line, a header and rows of cells (already formatted, units in the header).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Table {
    /// The line above the table (bold in Markdown); none is drawn when empty.
    pub title: String,
    /// The column headers, units included.
    pub header: Vec<String>,
    /// The rows, each a cell per header column, already formatted.
    pub rows: Vec<Vec<String>>,
    /// Column indices before which the text view draws ` | ` (groups of columns); Markdown
    /// draws every column boundary anyway.
    pub breaks: Vec<usize>,
}

/// A piece of a report.
#[derive(Clone, Debug, PartialEq)]
pub enum Block {
    /// A paragraph (one or more lines).
    Text(String),
    /// Items, one line each (a bulleted list in Markdown, indented in the text view).
    List(Vec<String>),
    /// A table.
    Table(Table),
}

/// Whether a cell reads as a number (right-aligned in the text view).
fn numeric(cell: &str) -> bool {
    let c = cell.trim();
    c == "-" || c.parse::<f64>().is_ok()
}

impl Table {
    /// An empty table titled `title` with the columns `header`, no rows and no breaks.
    pub fn new(title: impl Into<String>, header: &[&str]) -> Table {
        Table {
            title: title.into(),
            header: header.iter().map(|h| h.to_string()).collect(),
            ..Table::default()
        }
    }

    /// Adds a row (as many cells as the header has).
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// Which columns hold only numbers (or `-`): right-aligned in both views.
    fn numeric_columns(&self) -> Vec<bool> {
        (0..self.header.len())
            .map(|i| {
                self.rows
                    .iter()
                    .all(|r| r.get(i).is_none_or(|c| numeric(c)))
            })
            .collect()
    }

    /// Fixed-width text: numbers right-aligned, words left-aligned, each column as wide as its
    /// widest cell.
    pub fn text(&self) -> String {
        let n = self.header.len();
        let width = |i: usize| {
            std::iter::once(&self.header)
                .chain(&self.rows)
                .filter_map(|r| r.get(i))
                .map(|c| c.chars().count())
                .max()
                .unwrap_or(0)
        };
        let widths: Vec<usize> = (0..n).map(width).collect();
        let right = self.numeric_columns();
        let line = |cells: &Vec<String>| {
            let mut out = String::new();
            for i in 0..n {
                let c = cells.get(i).map_or("", String::as_str);
                if i > 0 {
                    out.push_str(if self.breaks.contains(&i) {
                        " | "
                    } else {
                        "  "
                    });
                }
                let last = i + 1 == n;
                if right[i] {
                    out.push_str(&format!("{c:>w$}", w = widths[i]));
                } else if last {
                    out.push_str(c);
                } else {
                    out.push_str(&format!("{c:<w$}", w = widths[i]));
                }
            }
            out.trim_end().to_string()
        };
        let mut out = String::new();
        if !self.title.is_empty() {
            out.push_str(&self.title);
            out.push('\n');
        }
        out.push_str(&line(&self.header));
        out.push('\n');
        for r in &self.rows {
            out.push_str(&line(r));
            out.push('\n');
        }
        out
    }

    /// A Markdown table under its title in bold; `|` in a cell escaped.
    pub fn markdown(&self) -> String {
        let cell = |c: &str| c.replace('|', "\\|");
        let mut out = String::new();
        if !self.title.is_empty() {
            out.push_str(&format!("**{}**\n\n", cell(&self.title)));
        }
        let n = self.header.len();
        let right = self.numeric_columns();
        out.push_str(&format!(
            "| {} |\n",
            self.header
                .iter()
                .map(|h| cell(h))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
        out.push_str(&format!(
            "|{}|\n",
            right
                .iter()
                .map(|r| if *r { "---:" } else { ":---" })
                .collect::<Vec<_>>()
                .join("|")
        ));
        for r in &self.rows {
            let cells: Vec<String> = (0..n)
                .map(|i| cell(r.get(i).map_or("", String::as_str)))
                .collect();
            out.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        out
    }
}

/// The blocks as terminal text, a blank line between blocks.
pub fn text(blocks: &[Block]) -> String {
    blocks
        .iter()
        .map(|b| match b {
            Block::Text(t) => t.trim_end().to_string(),
            Block::List(items) => items
                .iter()
                .map(|i| format!("  {i}"))
                .collect::<Vec<_>>()
                .join("\n"),
            Block::Table(t) => t.text().trim_end().to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n\n")
}

/// The blocks as Markdown: prose as paragraphs (a fixed-width text kept as a text block), tables
/// as tables.
pub fn markdown(blocks: &[Block]) -> String {
    blocks
        .iter()
        .map(|b| match b {
            Block::Text(t) if t.lines().count() > 1 => format!("```text\n{}\n```", t.trim_end()),
            Block::Text(t) => t.trim_end().to_string(),
            Block::List(items) => items
                .iter()
                .map(|i| format!("- {}", i.replace('\n', " ")))
                .collect::<Vec<_>>()
                .join("\n"),
            Block::Table(t) => t.markdown().trim_end().to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_reads_the_same_as_text_and_as_markdown() {
        let mut t = Table::new("Peak error", &["A (mm)", "controller", "ours (um)"]);
        t.breaks = vec![2];
        t.row(vec!["10".into(), "PID | FF".into(), "1069.0".into()]);
        t.row(vec!["60".into(), "PMAC".into(), "-".into()]);
        assert_eq!(
            t.text(),
            "Peak error\nA (mm)  controller | ours (um)\n    10  PID | FF   |    1069.0\n    60  PMAC       |         -\n"
        );
        assert_eq!(
            t.markdown(),
            "**Peak error**\n\n| A (mm) | controller | ours (um) |\n|---:|:---|---:|\n| 10 | PID \\| FF | 1069.0 |\n| 60 | PMAC | - |\n"
        );
        let blocks = [Block::Text("one line".into()), Block::Table(t)];
        assert!(markdown(&blocks).starts_with("one line\n\n**Peak error**"));
        assert!(text(&blocks).starts_with("one line\n\nPeak error\n"));
        let list = [Block::List(vec!["x: 1".into(), "y: 2".into()])];
        assert_eq!(markdown(&list), "- x: 1\n- y: 2");
        assert_eq!(text(&list), "  x: 1\n  y: 2");
    }
}
