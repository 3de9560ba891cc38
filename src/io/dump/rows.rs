//! One frame's particle rows, parsed in parallel straight into the frame's columns.
//!
//! Every reader (text dumps, XYZ, tables, binary dumps) turns row k into an [`Atom`] by its
//! own rule and hands that rule to [`fill_slices`]. The columns are written in place, block by
//! block, so a frame of 10⁶ rows costs no list of atoms and no second pass to split one into
//! columns, and each block's fresh pages are touched by the thread that fills them. Which
//! block a thread takes does not change what lands in row k, so the bytes are the same at any
//! thread count.

use super::Columns;
use crate::io::decimal::{fields_followed, parse_f64, parse_i64, parse_u64};
use rayon::prelude::*;

/// One row's values: id, type, centre in file coordinates and radius.
pub(super) struct Atom {
    pub id: u64,
    pub kind: i64,
    pub pos: [f64; 3],
    pub radius: f64,
}

/// A frame's rows as columns: ids, types (when the file has them), centres as the file gives
/// them (until [`super::DumpReader::assemble`] puts them in box coordinates) and radii.
pub(super) struct Rows {
    pub ids: Vec<u64>,
    pub kinds: Option<Vec<i64>>,
    pub positions: Vec<[f64; 3]>,
    pub radii: Vec<f64>,
}

/// Rows per parallel block: large enough that a block's work dwarfs taking it.
const BLOCK: usize = 4096;

/// A block's share of the columns.
pub(super) type BlockColumns<'a> = (
    &'a mut [u64],
    Option<&'a mut [i64]>,
    &'a mut [[f64; 3]],
    &'a mut [f64],
);

impl Rows {
    /// `n` zeroed rows. Zeroed allocations are fresh pages, faulted in by the thread that
    /// fills them.
    pub fn with_len(n: usize, with_kinds: bool) -> Rows {
        Rows {
            ids: vec![0; n],
            kinds: with_kinds.then(|| vec![0; n]),
            positions: vec![[0.0; 3]; n],
            radii: vec![0.0; n],
        }
    }

    /// `n` zeroed rows, or None when the memory cannot be had: a header's count is not yet
    /// checked against the lines, and a corrupt one must give an error, not an abort.
    pub fn zeroed(n: usize, with_kinds: bool) -> Option<Rows> {
        Some(Rows {
            ids: zeroed(n)?,
            kinds: if with_kinds { Some(zeroed(n)?) } else { None },
            positions: zeroed(n)?,
            radii: zeroed(n)?,
        })
    }

    /// Every column, whole.
    pub fn columns(&mut self) -> BlockColumns<'_> {
        (
            &mut self.ids,
            self.kinds.as_deref_mut(),
            &mut self.positions,
            &mut self.radii,
        )
    }

    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Keeps the rows whose `keep` is true, in order.
    pub fn retain(&mut self, keep: &[bool]) {
        fn by<T>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().expect("one flag per row"));
        }
        by(&mut self.ids, keep);
        if let Some(kinds) = &mut self.kinds {
            by(kinds, keep);
        }
        by(&mut self.positions, keep);
        by(&mut self.radii, keep);
    }
}

/// Rows `cols` (the first being row 0 of `row`), filled in parallel, a block of rows per
/// task; false when some row is None.
pub(super) fn fill_slices(
    (ids, kinds, pos, radii): BlockColumns,
    row: impl Fn(usize) -> Option<Atom> + Sync,
) -> bool {
    let mut kinds = kinds.map(|k| k.chunks_mut(BLOCK));
    let blocks: Vec<BlockColumns> = ids
        .chunks_mut(BLOCK)
        .zip(pos.chunks_mut(BLOCK))
        .zip(radii.chunks_mut(BLOCK))
        .map(|((ids, pos), radii)| (ids, kinds.as_mut().and_then(Iterator::next), pos, radii))
        .collect();
    blocks
        .into_par_iter()
        .enumerate()
        .all(|(b, (ids, mut kinds, pos, radii))| {
            for j in 0..ids.len() {
                let Some(a) = row(b * BLOCK + j) else {
                    return false;
                };
                ids[j] = a.id;
                pos[j] = a.pos;
                radii[j] = a.radius;
                if let Some(k) = kinds.as_deref_mut() {
                    k[j] = a.kind;
                }
            }
            true
        })
}

/// The text lines `starts` marks in `bytes` (`starts` ends with the last line's end) as atoms
/// of `c` in `cols`, or the first bad line (counted from 0) and what is wrong with it. Each
/// line is read with the later bytes behind it, so its masks need no copy.
pub(super) fn parse_lines(
    bytes: &[u8],
    starts: &[usize],
    c: &Columns,
    cols: BlockColumns,
) -> Result<(), (usize, String)> {
    let atom = |k: usize| parse_atom(&bytes[starts[k]..], starts[k + 1] - starts[k], c);
    fill_or_first_error(cols, atom)
}

/// Rows `cols` filled from `row` ([`fill_slices`]), or the first bad row (counted from 0) and
/// what is wrong with it, whichever thread found one: it is looked for again on one thread.
pub(super) fn fill_or_first_error(
    cols: BlockColumns,
    row: impl Fn(usize) -> Result<Atom, String> + Sync,
) -> Result<(), (usize, String)> {
    let n = cols.0.len();
    if fill_slices(cols, |k| row(k).ok()) {
        return Ok(());
    }
    Err((0..n)
        .find_map(|k| row(k).err().map(|m| (k, m)))
        .expect("a row's error must reappear"))
}

/// Types whose all-zero bytes are a value (0, 0.0).
///
/// # Safety
/// Only for types of which every all-zero bit pattern is a valid value.
unsafe trait ZeroIsValid: Copy {}
unsafe impl ZeroIsValid for u64 {}
unsafe impl ZeroIsValid for i64 {}
unsafe impl ZeroIsValid for f64 {}
unsafe impl ZeroIsValid for [f64; 3] {}

/// `n` zeros from the allocator's zeroed memory (fresh pages for large `n`, faulted in where
/// they are first written), or None when it has none to give.
fn zeroed<T: ZeroIsValid>(n: usize) -> Option<Vec<T>> {
    let layout = std::alloc::Layout::array::<T>(n).ok()?;
    if layout.size() == 0 {
        return Some(Vec::new());
    }
    // SAFETY: the layout has a non-zero size; a non-null pointer is `n` zeroed, aligned T
    // from the global allocator with exactly this layout, and zero bytes are a valid T.
    unsafe {
        let p = std::alloc::alloc_zeroed(layout) as *mut T;
        (!p.is_null()).then(|| Vec::from_raw_parts(p, n, n))
    }
}

/// An atom from its row of a binary dump's values (every column is a double, ids and types
/// included).
pub(super) fn atom_from_values(row: &[u8], c: &Columns) -> Result<Atom, String> {
    let v = |i: usize| crate::io::binary::row_value(row, i);
    let finite = |i: usize, what: &str| -> Result<f64, String> {
        let x = v(i);
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!("expected a finite number for '{what}', found {x}"))
        }
    };
    let integer = |i: usize, what: &str, min: f64| -> Result<f64, String> {
        let x = v(i);
        if x.is_finite() && x.fract() == 0.0 && x >= min && x.abs() < 9.007_199_254_740_992e15 {
            Ok(x)
        } else {
            Err(format!("expected an integer {what}, found {x}"))
        }
    };
    let (pos, radius) = c.centre_and_radius(finite)?;
    let id = match c.id {
        Some(i) => integer(i, "non-negative atom id", 0.0)? as u64,
        None => 0,
    };
    let kind = match c.kind {
        Some(i) => integer(i, "atom type", f64::MIN)? as i64,
        None => 0,
    };
    Ok(Atom {
        id,
        kind,
        pos,
        radius,
    })
}

/// An atom from the text line `text[..len]` of `c`'s columns; `text` may go on past the line
/// (the rest of a block), so that its fields are cut in place (see
/// [`crate::io::decimal::fields_followed`]).
pub(super) fn parse_atom(text: &[u8], len: usize, c: &Columns) -> Result<Atom, String> {
    let line = &text[..len];
    // Only the fields that matter are kept (most dumps carry velocities, forces, … as well),
    // each in the slot of its role.
    let mut vals: [&[u8]; 6] = [&[]; 6];
    let mut count = 0usize;
    for f in fields_followed(text, len) {
        if let Some(&slot) = c.roles.get(count) {
            if slot != u8::MAX {
                vals[slot as usize] = f;
            }
        }
        count += 1;
    }
    if count != c.count {
        if count == 0 {
            return Err(format!(
                "expected an atom line with {} values, found a blank line",
                c.count
            ));
        }
        return Err(format!(
            "expected {} values as named by {}, found {count}: '{}'",
            c.count,
            c.header,
            super::show(line)
        ));
    }
    // A column with a role holds that role's slot.
    let get = |column: usize| vals[c.roles[column] as usize];
    let num = |column: usize, what: &str| -> Result<f64, String> {
        let f = get(column);
        parse_f64(f).ok_or_else(|| {
            format!(
                "expected a finite number for '{what}', found '{}'",
                String::from_utf8_lossy(f)
            )
        })
    };
    let (pos, radius) = c.centre_and_radius(num)?;
    /// The integer of an optional column (0 without one), or what was expected.
    fn integer<T: Default>(
        field: Option<&[u8]>,
        parse: impl Fn(&[u8]) -> Option<T>,
        expected: &str,
    ) -> Result<T, String> {
        let Some(f) = field else {
            return Ok(T::default());
        };
        parse(f).ok_or_else(|| {
            format!(
                "expected {expected}, found '{}'",
                String::from_utf8_lossy(f)
            )
        })
    }
    let id = integer(c.id.map(get), parse_u64, "a non-negative integer atom id")?;
    let kind = integer(c.kind.map(get), parse_i64, "an integer atom type")?;
    Ok(Atom {
        id,
        kind,
        pos,
        radius,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_land_in_their_places_and_a_bad_row_fails_the_fill() {
        let n = 3 * BLOCK + 17;
        let atom = |k: usize| Atom {
            id: k as u64 + 1,
            kind: -(k as i64),
            pos: [k as f64, 0.5, -1.0],
            radius: 1.0 + k as f64,
        };
        let fill = |with_kinds: bool, row: &(dyn Fn(usize) -> Option<Atom> + Sync)| {
            let mut rows = Rows::with_len(n, with_kinds);
            fill_slices(rows.columns(), |k| row(k)).then_some(rows)
        };
        let rows = fill(true, &|k| Some(atom(k))).expect("every row is good");
        assert_eq!(rows.len(), n);
        for k in [0, BLOCK - 1, BLOCK, n - 1] {
            assert_eq!(rows.ids[k], k as u64 + 1);
            assert_eq!(rows.kinds.as_ref().unwrap()[k], -(k as i64));
            assert_eq!(rows.positions[k], [k as f64, 0.5, -1.0]);
            assert_eq!(rows.radii[k], 1.0 + k as f64);
        }
        assert!(fill(false, &|k| Some(atom(k))).unwrap().kinds.is_none());
        assert!(fill(false, &|k| (k != n - 2).then(|| atom(k))).is_none());
        let mut rows = rows;
        let keep: Vec<bool> = (0..n).map(|k| k % 3 == 0).collect();
        rows.retain(&keep);
        assert_eq!(rows.len(), n.div_ceil(3));
        assert_eq!(rows.ids[1], 4);
        assert_eq!(rows.kinds.unwrap()[1], -3);
        assert_eq!(rows.radii[1], 4.0);
    }
}
