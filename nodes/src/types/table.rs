//! Small tables of results (statistics, residuals, per-iteration counts).

use serde::{Deserialize, Serialize};

/// One table cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Cell {
    /// A number (unit in the column name, e.g. "rms_mm").
    Num(f64),
    /// Text.
    Text(String),
}

/// A table with named columns; every row has one cell per column.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Column names, with units as suffixes (`_mm`, `_pa`).
    pub columns: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// Empty table with these columns.
    pub fn new(columns: &[&str]) -> Self {
        Self { columns: columns.iter().map(|c| c.to_string()).collect(), rows: vec![] }
    }
    /// Appends a row; panics if the cell count differs from the column count (a programming error).
    #[track_caller]
    pub fn push(&mut self, row: Vec<Cell>) {
        assert_eq!(row.len(), self.columns.len(), "row width must match the column count");
        self.rows.push(row);
    }
    /// Renders as a GitHub-flavoured Markdown table.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("| {} |\n|{}\n", self.columns.join(" | "), "---|".repeat(self.columns.len()));
        for r in &self.rows {
            let cells: Vec<String> = r
                .iter()
                .map(|c| match c {
                    Cell::Num(v) => format!("{v:.6}"),
                    Cell::Text(t) => t.clone(),
                })
                .collect();
            s += &format!("| {} |\n", cells.join(" | "));
        }
        s
    }
}
