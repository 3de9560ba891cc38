//! Whitespace-separated fields and numbers of text files: the one tokenizer and number
//! parser of every line-oriented reader (atom dumps, XYZ, tables, contact files).

/// Whether a byte separates fields: exactly `u8::is_ascii_whitespace` (space, tab, LF, FF,
/// CR).
static SEPARATOR: [bool; 256] = {
    let mut t = [false; 256];
    t[b' ' as usize] = true;
    t[b'\t' as usize] = true;
    t[b'\n' as usize] = true;
    t[0x0c] = true;
    t[b'\r' as usize] = true;
    t
};

/// The whitespace-separated fields of a line, empty ones left out.
///
/// A byte-by-byte scan pays a branch at every byte and a misprediction at most field ends.
/// Instead each 64 bytes of the line become one mask of separator bits, from which two masks
/// mark where fields start and end; fields are read off them with trailing-zero counts.
pub(crate) fn fields(line: &[u8]) -> Fields<'_> {
    fields_followed(line, line.len())
}

/// [`fields`] of `text[..len]`, where `text` may go on past the line (the rest of a block of
/// lines): the masks are then read in place, without copying the line's last bytes aside.
pub(crate) fn fields_followed(text: &[u8], len: usize) -> Fields<'_> {
    let mut f = Fields {
        line: text,
        len,
        base: 0,
        starts: 0,
        ends: 0,
    };
    f.load(true);
    f
}

/// Iterator of [`fields`].
pub(crate) struct Fields<'a> {
    /// The line, and possibly more bytes after it.
    line: &'a [u8],
    /// The line's length.
    len: usize,
    /// The start of the 64 bytes `starts` and `ends` describe.
    base: usize,
    /// Bit i: a field starts (ends, exclusive) at byte `base + i`; bits already read cleared.
    starts: u64,
    ends: u64,
}

impl Fields<'_> {
    /// The start and end masks of the 64 bytes from `base`, given whether the byte before
    /// them separates (a line's start counts as a separator).
    #[inline]
    fn load(&mut self, after_separator: bool) {
        let from = self.base.min(self.len);
        let mut seps = separators(&self.line[from..]);
        if self.len - from < 64 {
            seps |= u64::MAX << (self.len - from);
        }
        let before = (seps << 1) | after_separator as u64;
        self.starts = !seps & before;
        self.ends = seps & !before;
    }

    /// Moves to the next 64 bytes; false when they start past the line's end.
    fn advance(&mut self) -> bool {
        let last_separates =
            self.base + 63 >= self.len || SEPARATOR[self.line[self.base + 63] as usize];
        self.base += 64;
        self.load(last_separates);
        self.base < self.len
    }
}

impl<'a> Iterator for Fields<'a> {
    type Item = &'a [u8];
    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        let start = loop {
            if self.starts != 0 {
                let s = self.base + self.starts.trailing_zeros() as usize;
                self.starts &= self.starts - 1;
                break s;
            }
            if self.base + 64 >= self.len || !self.advance() {
                return None;
            }
        };
        // Bits past the line's end are separators, so every field ends; an end in later
        // bytes comes before any start there.
        while self.ends == 0 {
            self.advance();
        }
        let end = self.base + self.ends.trailing_zeros() as usize;
        self.ends &= self.ends - 1;
        Some(&self.line[start..end])
    }
}

/// Bit i set where byte i of the first 64 of `bytes` separates fields; bits past the end of
/// `bytes` set too.
#[inline]
fn separators(bytes: &[u8]) -> u64 {
    let mut padded = [b' '; 64];
    let chunk: &[u8; 64] = match bytes.get(..64) {
        Some(full) => full.try_into().expect("64 bytes"),
        None => {
            padded[..bytes.len()].copy_from_slice(bytes);
            &padded
        }
    };
    separator_mask(chunk)
}

/// [`SEPARATOR`] of 64 bytes as bits, 16 at a time with SSE2. SSE2 belongs to every x86-64
/// CPU, so this is decided at compile time, not by `crate::simd`'s run-time choice.
#[cfg(target_arch = "x86_64")]
#[inline]
fn separator_mask(chunk: &[u8; 64]) -> u64 {
    use std::arch::x86_64::*;
    let mut mask = 0u64;
    for k in 0..4 {
        // SAFETY: SSE2 is in the x86-64 baseline; the load reads bytes 16k..16k+16 of 64.
        let bits = unsafe {
            let v = _mm_loadu_si128(chunk.as_ptr().add(16 * k) as *const __m128i);
            let space = _mm_cmpeq_epi8(v, _mm_set1_epi8(b' ' as i8));
            // 9..=13 (tab, LF, VT, FF, CR) as v - 9 <= 4 unsigned, then VT (11) taken out.
            let t = _mm_sub_epi8(v, _mm_set1_epi8(9));
            let control = _mm_cmpeq_epi8(_mm_min_epu8(t, _mm_set1_epi8(4)), t);
            let vt = _mm_cmpeq_epi8(v, _mm_set1_epi8(11));
            let sep = _mm_or_si128(space, _mm_andnot_si128(vt, control));
            _mm_movemask_epi8(sep) as u16 as u64
        };
        mask |= bits << (16 * k);
    }
    mask
}

#[cfg(not(target_arch = "x86_64"))]
#[inline]
fn separator_mask(chunk: &[u8; 64]) -> u64 {
    separator_mask_portable(chunk)
}

#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn separator_mask_portable(chunk: &[u8; 64]) -> u64 {
    (0..64).fold(0, |m, i| m | (SEPARATOR[chunk[i] as usize] as u64) << i)
}

/// A finite number, or None for anything that is not one (`inf` and `nan` included).
///
/// `fast_float2` (D. Lemire, "Number parsing at a gigabyte per second", 2021) rounds
/// correctly. A Clinger fast path written here (exact for ≤ 2⁵³ with |exponent| ≤ 22), with a
/// loop over the digits or with masks of a 16-byte window, was slower than it on dump lines:
/// 165 ms against 185 ms for the 10⁶ lines of the large benchmark's file.
#[inline]
pub(crate) fn parse_f64(f: &[u8]) -> Option<f64> {
    fast_float2::parse::<f64, _>(f)
        .ok()
        .filter(|v: &f64| v.is_finite())
}

/// A non-negative decimal integer (digits only), or None.
pub(crate) fn parse_u64(f: &[u8]) -> Option<u64> {
    if f.is_empty() || f.len() > 19 {
        return std::str::from_utf8(f).ok()?.parse().ok();
    }
    let mut v: u64 = 0;
    for &c in f {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v * 10 + (c - b'0') as u64;
    }
    Some(v)
}

/// A decimal integer with an optional minus sign, or None.
pub(crate) fn parse_i64(f: &[u8]) -> Option<i64> {
    match f.first() {
        Some(b'-') => parse_u64(&f[1..])
            .and_then(|v| i64::try_from(v).ok())
            .map(|v| -v),
        _ => parse_u64(f).and_then(|v| i64::try_from(v).ok()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn numbers_are_finite_decimals() {
        assert_eq!(parse_f64(b"4e-05"), Some(4e-5));
        assert_eq!(parse_f64(b"-0.00296349"), Some(-0.00296349));
        for bad in [
            &b"nan"[..],
            b"inf",
            b"-inf",
            b"1e400",
            b"",
            b"1.2.3",
            b"0x10",
        ] {
            assert_eq!(parse_f64(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn fields_split_exactly_at_ascii_whitespace() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let alphabet = b" \t\n\r\x0b\x0c\x00a1.-";
        for _ in 0..20_000 {
            let len = rng.random_range(0..200);
            let line: Vec<u8> = (0..len)
                .map(|_| alphabet[rng.random_range(0..alphabet.len())])
                .collect();
            let ours: Vec<&[u8]> = fields(&line).collect();
            let std: Vec<&[u8]> = line
                .split(|c| c.is_ascii_whitespace())
                .filter(|f| !f.is_empty())
                .collect();
            assert_eq!(ours, std, "{line:?}");
        }
        let every: Vec<u8> = (0..=255u8).collect();
        for chunk in every.chunks(64) {
            let chunk: &[u8; 64] = chunk.try_into().unwrap();
            assert_eq!(separator_mask(chunk), separator_mask_portable(chunk));
        }
    }

    #[test]
    fn integers() {
        assert_eq!(parse_u64(b"18446744073709551615"), Some(u64::MAX));
        assert_eq!(parse_u64(b"18446744073709551616"), None);
        assert_eq!(parse_u64(b"+1"), None);
        assert_eq!(parse_i64(b"-9223372036854775807"), Some(-i64::MAX));
        assert_eq!(parse_i64(b"-"), None);
    }
}
