//! Delimited text tables with a header: the particle files of EDEM, Rocky, Yade, MercuryDPM
//! and users' own scripts (`id,x,y,z,radius,…`). One table is one frame; columns are found by
//! name as in a dump (`x y z` or `xs ys zs`…, `radius` or `diameter`, optional `id`, `type`),
//! and the box, which a table does not store, comes from `--box`.
//!
//! Header names are read case-insensitively, without surrounding quotes, with a unit in
//! brackets dropped (`X [m]` is `x`) and the common spellings of positions taken for
//! `x y z` (`pos_x`, `position x`, `px`). The delimiter is the first of `,` `;` tab found in
//! the header, else white space. Lines starting with `#` are comments.

use super::{show, trim_line, DumpError, DumpReader};

/// The delimiter of a table: one byte, or white space (`None`).
pub(super) type Delimiter = Option<u8>;

/// A header name as the column finder reads it.
fn column_name(raw: &str) -> String {
    let mut name = raw
        .trim()
        .trim_matches('"')
        .trim_matches('\'')
        .trim()
        .to_ascii_lowercase();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let (Some(a), true) = (name.find(open), name.ends_with(close)) {
            name.truncate(a);
        }
    }
    let name = name.trim().replace([' ', '-'], "_");
    match name.as_str() {
        "pos_x" | "position_x" | "px" | "x_position" => "x".into(),
        "pos_y" | "position_y" | "py" | "y_position" => "y".into(),
        "pos_z" | "position_z" | "pz" | "z_position" => "z".into(),
        "r" | "rad" => "radius".into(),
        "d" | "diam" => "diameter".into(),
        "particle_id" | "atom_id" | "index" => "id".into(),
        _ if name.is_empty() => "_".into(),
        _ => name,
    }
}

fn split(line: &[u8], delimiter: Delimiter) -> Vec<String> {
    let text = String::from_utf8_lossy(line);
    match delimiter {
        Some(d) => text.split(d as char).map(str::to_string).collect(),
        None => text.split_whitespace().map(str::to_string).collect(),
    }
}

/// Whether `head` (the first bytes of a text file) is a table this reader takes: a header
/// line naming three position columns, in the delimiter it returns.
pub(super) fn sniff(head: &[u8]) -> Option<Delimiter> {
    let header = head
        .split(|&c| c == b'\n')
        .map(trim_line)
        .find(|l| !l.is_empty() && !l.starts_with(b"#"))?;
    let delimiter = [b',', b';', b'\t'].into_iter().find(|d| header.contains(d));
    let names: Vec<String> = split(header, delimiter)
        .iter()
        .map(|n| column_name(n))
        .collect();
    let has = |n: &str| names.iter().any(|m| m == n);
    let positions = ["", "s", "u", "su"]
        .iter()
        .any(|s| has(&format!("x{s}")) && has(&format!("y{s}")) && has(&format!("z{s}")));
    positions.then_some(delimiter)
}

impl DumpReader {
    /// The table's one frame (the whole file), or `None` once it was read.
    pub(super) fn read_table_frame(
        &mut self,
        delimiter: Delimiter,
        parse: bool,
    ) -> Result<Option<crate::frame::Frame>, DumpError> {
        if self.frames_read > 0 {
            return Ok(None);
        }
        let header = loop {
            match self.next_nonblank()? {
                None => return Err(self.error(0, "empty table: expected a header line")),
                Some(l) if l.starts_with(b"#") => continue,
                Some(l) => break l,
            }
        };
        let header_line = self.line_no;
        let Some(simbox) = self.options.simbox.clone() else {
            return Err(self.error(header_line, format!(
                "a delimited table (header '{}') stores no box: give it with {} or XLO,XHI,YLO,YHI,ZLO,ZHI[,flags] (file units; e.g. 0,1,0,1,0,2,pp,pp,ff)",
                show(&header),
                crate::setting::Setting::Box.with("L")
            )));
        };
        let names: Vec<String> = split(&header, delimiter)
            .iter()
            .map(|n| column_name(n))
            .collect();
        let columns = self.columns_named(&names.join(" "), header_line, "the table's header")?;
        let first_row_line = self.line_no + 1;
        let lines = self.read_block(None)?;
        self.line_no += lines;
        // Rows in the dump's form: delimiters (and quotes) become spaces, blank lines and
        // comments are kept as they are and left out below, so line numbers stay true.
        let keep: Vec<usize> = (0..lines)
            .filter(|&k| {
                let row = trim_line(&self.block[self.starts[k]..self.starts[k + 1]]);
                !row.is_empty() && !row.starts_with(b"#")
            })
            .collect();
        if let Some(d) = delimiter {
            for c in self.block.iter_mut() {
                if *c == d || *c == b'"' {
                    *c = b' ';
                }
            }
        }
        if !self.counted(parse) {
            return Ok(None);
        }
        if keep.len() != lines {
            // Blank or comment rows among the data: parse the data rows only, located by their
            // own lines.
            let rows: Vec<(usize, Vec<u8>)> = keep
                .iter()
                .map(|&k| (k, self.block[self.starts[k]..self.starts[k + 1]].to_vec()))
                .collect();
            self.block.clear();
            self.starts.clear();
            self.starts.push(0);
            for (_, r) in &rows {
                self.block.extend_from_slice(r);
                self.starts.push(self.block.len());
            }
            let atoms = self
                .parse_block(rows.len(), &columns, first_row_line, "the table")
                .map_err(|mut e| {
                    // parse_block counted data rows: give the file's line.
                    if let Some((k, _)) =
                        e.line.checked_sub(first_row_line).and_then(|i| rows.get(i))
                    {
                        e.line = first_row_line + k;
                    }
                    e
                })?;
            return self.assemble(atoms, &columns, simbox, 0, 0, None).map(Some);
        }
        let atoms = self.parse_block(lines, &columns, first_row_line, "the table")?;
        self.assemble(atoms, &columns, simbox, 0, 0, Some(first_row_line))
            .map(Some)
    }
}
