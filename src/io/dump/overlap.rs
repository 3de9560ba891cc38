//! A text frame's atom lines read and parsed at once. The lines come in segments of about
//! [`SEGMENT_BYTES`] (`DumpReader::segment_bytes`), and each segment is parsed on the thread
//! pool while the next one is read, so that the bulk read (one thread: mostly the copy out of
//! the page cache) no longer comes before the whole parse. The rows are parsed straight into
//! the frame's columns, allocated zeroed for the count the header announces; each lands in its
//! place whichever thread parsed it, so the frame is the same at any thread count. A bad block
//! gives the errors of the whole-block read ([`super::DumpReader::read_block`]), with the same
//! precedence: a header line among the atoms, then a short block, then the first bad line.

use super::rows::{parse_lines, BlockColumns, Rows};
use super::{show, Columns, DumpError, DumpReader};
use std::sync::Mutex;

/// Bytes per segment: about 36 000 lines of a typical dump, enough work to hand to a thread
/// and few enough bytes that the first segment's parse starts early.
pub(super) const SEGMENT_BYTES: usize = 1 << 21;

/// What a frame's atom block held.
pub(super) struct AtomBlock {
    /// Lines read: fewer than announced when the file ended, or up to the first header line.
    pub lines: usize,
    /// The first line of the block (counted from 0) that starts with `ITEM:`, as text.
    pub header_line: Option<(usize, String)>,
    /// The rows, or the first bad line (counted from 0) and what is wrong with it; `None`
    /// when the block was not parsed.
    pub rows: Option<Result<Rows, (usize, String)>>,
    pub ends_with_newline: bool,
}

impl DumpReader {
    /// The next `rows.len()` lines as atoms of `columns` in `rows`, read and parsed segment
    /// by segment.
    pub(super) fn read_atoms_overlapped(
        &mut self,
        mut rows: Rows,
        columns: &Columns,
    ) -> Result<AtomBlock, DumpError> {
        let n = rows.len();
        let bad: Mutex<Option<(usize, String)>> = Mutex::new(None);
        let (mut lines, mut header_line, mut last_byte) = (0, None, None);
        let mut rest = rows.columns();
        rayon::scope(|scope| -> Result<(), DumpError> {
            while lines < n && header_line.is_none() {
                let (mut bytes, mut starts) = (Vec::new(), Vec::new());
                let want = Some(n - lines);
                let got =
                    self.read_lines_into(want, self.segment_bytes, &mut bytes, &mut starts)?;
                if got == 0 {
                    break;
                }
                header_line = first_header_line(&bytes, &starts).map(|(j, l)| (lines + j, l));
                last_byte = bytes.last().copied();
                let (cols, after) = split_columns(rest, got);
                rest = after;
                let (first, bad) = (lines, &bad);
                lines += got;
                scope.spawn(move |_| {
                    if let Err((j, m)) = parse_lines(&bytes, &starts, columns, cols) {
                        let mut bad = bad.lock().expect("a parse task panicked");
                        if bad.as_ref().is_none_or(|(k, _)| first + j < *k) {
                            *bad = Some((first + j, m));
                        }
                    }
                });
            }
            Ok(())
        })?;
        let rows = match bad.into_inner().expect("a parse task panicked") {
            Some(bad) => Err(bad),
            None => Ok(rows),
        };
        Ok(AtomBlock {
            lines,
            header_line,
            rows: Some(rows),
            ends_with_newline: last_byte == Some(b'\n'),
        })
    }
}

impl DumpReader {
    /// The next `n` lines read whole into the reader's block, not parsed: a frame the
    /// selection skips, or one whose count is too large to allocate before its lines are
    /// counted (then [`DumpReader::parse_block`] parses them).
    pub(super) fn read_atoms_whole(&mut self, n: usize) -> Result<AtomBlock, DumpError> {
        let lines = self.read_block(Some(n))?;
        Ok(AtomBlock {
            lines,
            header_line: first_header_line(&self.block, &self.starts),
            rows: None,
            ends_with_newline: self.block.last() == Some(&b'\n'),
        })
    }
}

/// The first of the lines `starts` marks in `bytes` that starts with `ITEM:` (counted from 0),
/// as text: a frame's next header, where its count promised another atom line.
fn first_header_line(bytes: &[u8], starts: &[usize]) -> Option<(usize, String)> {
    starts.windows(2).enumerate().find_map(|(k, w)| {
        let line = &bytes[w[0]..w[1]];
        line.starts_with(b"ITEM:").then(|| (k, show(line)))
    })
}

/// The first `len` rows of `cols`, and the rest.
fn split_columns(cols: BlockColumns, len: usize) -> (BlockColumns, BlockColumns) {
    let (ids, kinds, pos, radii) = cols;
    let (ids, ids_rest) = ids.split_at_mut(len);
    let (kinds, kinds_rest) = match kinds.map(|k| k.split_at_mut(len)) {
        Some((k, rest)) => (Some(k), Some(rest)),
        None => (None, None),
    };
    let (pos, pos_rest) = pos.split_at_mut(len);
    let (radii, radii_rest) = radii.split_at_mut(len);
    (
        (ids, kinds, pos, radii),
        (ids_rest, kinds_rest, pos_rest, radii_rest),
    )
}

#[cfg(test)]
mod tests {
    use super::super::ReadOptions;
    use super::*;

    /// Two frames of `n` atoms, with `edit` applied to the text.
    fn dump(n: usize, edit: impl Fn(String) -> String) -> String {
        let mut s = String::new();
        for (t, shift) in [(0, 0.0), (100, 0.25)] {
            s += &format!("ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n{n}\n");
            s += "ITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id type x y z radius\n";
            for k in 0..n {
                let x = (k as f64 * 0.7317 + shift) % 10.0;
                s += &format!(
                    "{} 1 {x} {} {} 0.05\n",
                    n - k,
                    (k % 10) as f64,
                    (k / 10 % 10) as f64
                );
            }
        }
        edit(s)
    }

    /// Every frame of `text`, then the error that ended the reading, with segments of
    /// `segment_bytes`.
    fn read(text: &str, segment_bytes: usize) -> (Vec<Vec<u64>>, Option<String>) {
        let input = Box::new(std::io::Cursor::new(text.as_bytes().to_vec()));
        let mut r = DumpReader::from_reader("t.dump", input, ReadOptions::default());
        r.segment_bytes = segment_bytes;
        let mut frames = Vec::new();
        loop {
            match r.next_frame() {
                Ok(Some(f)) => frames.push(
                    f.ids
                        .iter()
                        .copied()
                        .chain(f.positions.iter().flat_map(|p| p.map(f64::to_bits)))
                        .chain(f.radii.iter().map(|r| r.to_bits()))
                        .collect(),
                ),
                Ok(None) => return (frames, None),
                Err(e) => return (frames, Some(e.to_string())),
            }
        }
    }

    #[test]
    fn segments_give_the_whole_blocks_frames_and_errors() {
        let n = 400;
        // (what, the edit, what the error says)
        type Edit = Box<dyn Fn(String) -> String>;
        let cases: [(&str, Edit, &str); 5] = [
            ("clean", Box::new(|s| s), ""),
            (
                "a bad value late in the second frame",
                Box::new(|s: String| {
                    let at = s.rfind("\n37 1 ").unwrap();
                    format!("{}\n37 1 x{}", &s[..at], &s[at + 6..])
                }),
                "expected a finite number for 'x', found 'x",
            ),
            (
                "a first frame announced one atom longer",
                Box::new(|s: String| s.replacen("ATOMS\n400\n", "ATOMS\n401\n", 1)),
                "has only 400 atom lines before 'ITEM: TIMESTEP'",
            ),
            (
                "a last line cut short",
                Box::new(|s: String| s[..s.len() - 6].to_string()),
                "file ends in the middle of the last atom line",
            ),
            (
                "a file that ends early",
                Box::new(|s: String| s[..s.len() - 2000].to_string()),
                "(truncated frame)",
            ),
        ];
        for (what, edit, says) in &cases {
            let text = dump(n, edit);
            let whole = read(&text, usize::MAX);
            // About a dozen lines a segment, so that each edit lands in a later segment.
            let segmented = read(&text, 300);
            assert_eq!(whole, segmented, "{what}");
            match &whole.1 {
                None => assert!(says.is_empty() && whole.0.len() == 2, "{what}"),
                Some(e) => assert!(!says.is_empty() && e.contains(says), "{what}: {e}"),
            }
        }
    }
}
