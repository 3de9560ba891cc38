//! A text frame's atom lines read and parsed at once. The lines come in segments of about
//! [`SEGMENT_BYTES`] (`DumpReader::segment_bytes`), and each segment is parsed on the thread
//! pool while the next one is read, so that the bulk read (one thread: mostly the copy out of
//! the page cache) no longer comes before the whole parse. The rows are parsed straight into
//! the frame's columns, allocated zeroed for the count the header announces; each lands in its
//! place whichever thread parsed it, so the frame is the same at any thread count. A bad block
//! gives the errors of the whole-block read ([`super::DumpReader::read_block`]), with the same
//! precedence: a header line among the atoms, then a short block, then the first bad line.
//!
//! A binary frame's values are read the same way ([`DumpReader::read_binary_atoms`]): pieces
//! of about [`SEGMENT_BYTES`], each converted on the pool while the next is read. A layout
//! error (a short or miscounted chunk) comes before any bad value, as when the values were
//! read whole first.

use super::rows::{atom_from_values, fill_or_first_error, parse_lines, BlockColumns, Rows};
use super::{show, Columns, DumpError, DumpReader};
use crate::io::binary::{read_values, Counted, RawHeader};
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
        let bad = FirstBad::default();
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
                        bad.record(first + j, m);
                    }
                });
            }
            Ok(())
        })?;
        let rows = match bad.into_inner() {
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

impl DumpReader {
    /// The atoms of the binary frame `header` heads, read and converted piece by piece, or
    /// read past (None) when the frame is not parsed.
    pub(super) fn read_binary_atoms(
        &mut self,
        header: &RawHeader,
        columns: &Columns,
        parse: bool,
    ) -> Result<Option<Rows>, DumpError> {
        let at = self.binary_error(self.frames_read);
        let row_bytes = 8 * header.size_one;
        let piece_atoms = (self.segment_bytes / row_bytes).max(1);
        let n = header.natoms as usize;
        let mut rows = parse
            .then(|| Rows::zeroed(n, columns.kind.is_some()))
            .flatten();
        let bad = FirstBad::default();
        let mut counted = Counted {
            input: &mut *self.input,
            offset: self.binary_offset,
        };
        let layout = rayon::scope(|scope| {
            let Some(rows) = rows.as_mut() else {
                // Not parsed, or too many atoms to hold: read past them, which finds a corrupt
                // count's short data.
                return read_values(&mut counted, header, piece_atoms, false, |_, _| {});
            };
            let mut rest = rows.columns();
            read_values(&mut counted, header, piece_atoms, true, |first, bytes| {
                let (cols, after) = split_columns(
                    std::mem::replace(&mut rest, empty()),
                    bytes.len() / row_bytes,
                );
                rest = after;
                let bad = &bad;
                scope.spawn(move |_| {
                    let atom = |k: usize| {
                        atom_from_values(&bytes[k * row_bytes..(k + 1) * row_bytes], columns)
                    };
                    if let Err((k, m)) = fill_or_first_error(cols, atom) {
                        bad.record(first + k, m);
                    }
                });
            })
        });
        self.binary_offset = counted.offset;
        layout.map_err(|e| at(e.offset, e.message, e.truncated))?;
        if let Some((k, m)) = bad.into_inner() {
            let offset = header.values_offset + (k * row_bytes) as u64;
            return Err(at(offset, format!("atom {k}: {m}"), false));
        }
        match (parse, rows) {
            (false, _) => Ok(None),
            (true, Some(rows)) => Ok(Some(rows)),
            (true, None) => Err(at(
                header.values_offset,
                format!("{n} atoms: more than this machine's memory holds"),
                false,
            )),
        }
    }
}

/// The first bad row of a block (the lowest, whichever of the tasks that parse its pieces
/// reports it, and in whatever order) and what is wrong with it.
#[derive(Default)]
struct FirstBad(Mutex<Option<(usize, String)>>);

impl FirstBad {
    fn record(&self, row: usize, message: String) {
        let mut bad = self.0.lock().expect("a parse task panicked");
        if bad.as_ref().is_none_or(|(k, _)| row < *k) {
            *bad = Some((row, message));
        }
    }

    fn into_inner(self) -> Option<(usize, String)> {
        self.0.into_inner().expect("a parse task panicked")
    }
}

/// Columns of no rows.
fn empty<'a>() -> BlockColumns<'a> {
    (&mut [], None, &mut [], &mut [])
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
        read_bytes(text.as_bytes(), segment_bytes)
    }

    fn read_bytes(bytes: &[u8], segment_bytes: usize) -> (Vec<Vec<u64>>, Option<String>) {
        let input = Box::new(std::io::Cursor::new(bytes.to_vec()));
        let mut r = DumpReader::detect("t.dump", input, ReadOptions::default())
            .expect("a dump's first bytes");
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

    /// Two frames of `n` atoms as a LAMMPS binary dump (id type x y z radius, two chunks a
    /// frame), with value `k` of frame 1 replaced by `bad` for each `(k, bad)`.
    fn binary(n: usize, bad: &[(usize, f64)]) -> Vec<u8> {
        let mut out = Vec::new();
        for (f, shift) in [(0usize, 0.0), (1, 0.25)] {
            out.extend((-10i64).to_le_bytes());
            out.extend(b"DUMPCUSTOM");
            out.extend(1i32.to_le_bytes());
            out.extend(2i32.to_le_bytes());
            out.extend((f as i64 * 100).to_le_bytes());
            out.extend((n as i64).to_le_bytes());
            out.extend(0i32.to_le_bytes());
            out.extend([0u8; 24]);
            for v in [0.0f64, 10.0, 0.0, 10.0, 0.0, 10.0] {
                out.extend(v.to_le_bytes());
            }
            out.extend(6i32.to_le_bytes());
            out.extend(0i32.to_le_bytes());
            out.push(0);
            let cols = b"id type x y z radius";
            out.extend((cols.len() as i32).to_le_bytes());
            out.extend(cols);
            out.extend(2i32.to_le_bytes());
            let mut values: Vec<f64> = (0..n)
                .flat_map(|k| {
                    let x = (k as f64 * 0.7317 + shift) % 10.0;
                    [
                        (n - k) as f64,
                        1.0,
                        x,
                        (k % 10) as f64,
                        (k / 10 % 10) as f64,
                        0.05,
                    ]
                })
                .collect();
            if f == 1 {
                for &(k, v) in bad {
                    values[k] = v;
                }
            }
            for chunk in [&values[..6 * (n / 3)], &values[6 * (n / 3)..]] {
                out.extend((chunk.len() as i32).to_le_bytes());
                out.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
            }
        }
        out
    }

    #[test]
    fn binary_pieces_give_the_whole_chunks_frames_and_errors() {
        let n = 400;
        let (x, radius) = (2, 5);
        let clean = binary(n, &[]);
        let two_bad = binary(
            n,
            &[(6 * 300 + radius, f64::INFINITY), (6 * 37 + x, f64::NAN)],
        );
        let mut cut_after_bad = binary(n, &[(6 * 5 + x, f64::NAN)]);
        cut_after_bad.truncate(cut_after_bad.len() - 100);
        let mut overcounted = binary(n, &[]);
        let last_chunk = overcounted.len() - 8 * 6 * (n - n / 3) - 4;
        overcounted[last_chunk..last_chunk + 4].copy_from_slice(&(6 * n as i32).to_le_bytes());
        let cases: [(&str, &[u8], &str); 4] = [
            ("clean", &clean, ""),
            (
                "two bad values in the second frame",
                &two_bad,
                "atom 37: expected a finite number for 'x'",
            ),
            (
                "a cut file after a bad value",
                &cut_after_bad,
                "(truncated frame)",
            ),
            (
                "a chunk that claims every atom",
                &overcounted,
                "values the header announces",
            ),
        ];
        for (what, bytes, says) in cases {
            let whole = read_bytes(bytes, usize::MAX);
            // An atom a piece, and three atoms a piece.
            assert_eq!(whole, read_bytes(bytes, 48), "{what}");
            assert_eq!(whole, read_bytes(bytes, 3 * 48), "{what}");
            match &whole.1 {
                None => assert!(says.is_empty() && whole.0.len() == 2, "{what}"),
                Some(e) => assert!(
                    !says.is_empty() && e.contains(says) && whole.0.len() == 1,
                    "{what}: {e}"
                ),
            }
        }
    }
}
