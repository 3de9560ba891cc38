//! Frame selection in Python slice syntax: `start:stop:step` or a list `0,3,7`.

use crate::setting::Setting;
use std::fmt;

/// Which frames of the concatenated input to analyse. Indices count from 0 over all files in
/// the order given; negative indices count from the end, exactly as Python's `list[start:stop:step]`
/// (so `0:-1` leaves out the last frame, `-1` alone is the last frame).
#[derive(Clone, Debug, PartialEq)]
pub enum FrameSelection {
    Slice {
        start: Option<i64>,
        stop: Option<i64>,
        step: i64,
    },
    List(Vec<i64>),
}

impl Default for FrameSelection {
    fn default() -> Self {
        FrameSelection::Slice {
            start: None,
            stop: None,
            step: 1,
        }
    }
}

impl fmt::Display for FrameSelection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameSelection::Slice { start, stop, step } => {
                let s = |v: &Option<i64>| v.map(|x| x.to_string()).unwrap_or_default();
                write!(f, "{}:{}:{}", s(start), s(stop), step)
            }
            FrameSelection::List(v) => {
                write!(
                    f,
                    "{}",
                    v.iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(",")
                )
            }
        }
    }
}

impl std::str::FromStr for FrameSelection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        let bad = |what: &str| {
            format!("{}: {what}; expected 'start:stop:step' (Python slice, e.g. 0:-1:10) or a list such as 0,5,9", Setting::Frames.with(format_args!("'{s}'")))
        };
        if s.contains(':') {
            let parts: Vec<&str> = s.split(':').collect();
            if parts.len() > 3 {
                return Err(bad("too many ':'"));
            }
            let num = |p: &str| -> Result<Option<i64>, String> {
                let p = p.trim();
                if p.is_empty() {
                    Ok(None)
                } else {
                    p.parse::<i64>()
                        .map(Some)
                        .map_err(|_| bad(&format!("'{p}' is not an integer")))
                }
            };
            let start = num(parts[0])?;
            let stop = num(parts.get(1).copied().unwrap_or(""))?;
            let step = num(parts.get(2).copied().unwrap_or(""))?.unwrap_or(1);
            if step <= 0 {
                return Err(bad("step must be a positive integer"));
            }
            Ok(FrameSelection::Slice { start, stop, step })
        } else {
            let v = s
                .split(',')
                .map(|p| {
                    p.trim()
                        .parse::<i64>()
                        .map_err(|_| bad(&format!("'{}' is not an integer", p.trim())))
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(FrameSelection::List(v))
        }
    }
}

/// One of N parts of a frame list, for spreading an analysis over machines: part K (from 0)
/// holds the selected frames `⌊K·M/N⌋ .. ⌊(K+1)·M/N⌋` of the M selected, a contiguous block so
/// that each machine reads its own stretch of the files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// This part's block of `selected` (the selected frame indices, in order).
    pub fn block<'a>(&self, selected: &'a [usize]) -> &'a [usize] {
        let m = selected.len();
        let edge = |k: usize| k * m / self.count;
        &selected[edge(self.index)..edge(self.index + 1)]
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "{}: expected K/N with 0 <= K < N, e.g. 0/4",
                Setting::Shard.with(format_args!("'{s}'"))
            )
        };
        let (k, n) = s.trim().split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl FrameSelection {
    /// Whether resolving the selection needs the total number of frames (negative indices).
    pub fn needs_total(&self) -> bool {
        match self {
            FrameSelection::Slice { start, stop, .. } => {
                start.is_some_and(|v| v < 0) || stop.is_some_and(|v| v < 0)
            }
            FrameSelection::List(v) => v.iter().any(|&x| x < 0),
        }
    }

    /// The indices selected out of `total` frames, in order.
    pub fn indices(&self, total: usize) -> Vec<usize> {
        (0..total)
            .filter(|&i| self.contains(i, Some(total)))
            .collect()
    }

    /// Whether frame `index` is selected; `total` must be known when [`Self::needs_total`].
    pub fn contains(&self, index: usize, total: Option<usize>) -> bool {
        let i = index as i64;
        let resolve = |v: i64| -> i64 {
            if v < 0 {
                v + total.expect("total frame count needed for negative index") as i64
            } else {
                v
            }
        };
        match self {
            FrameSelection::Slice { start, stop, step } => {
                let lo = start.map(resolve).unwrap_or(0).max(0);
                if i < lo {
                    return false;
                }
                if let Some(s) = stop {
                    if i >= resolve(*s) {
                        return false;
                    }
                }
                (i - lo) % step == 0
            }
            FrameSelection::List(v) => v.iter().any(|&x| resolve(x) == i),
        }
    }

    /// The largest index that can still be selected, so reading can stop early.
    pub fn last_possible(&self, total: Option<usize>) -> Option<usize> {
        let resolve = |v: i64| {
            if v < 0 {
                v + total.unwrap_or(0) as i64
            } else {
                v
            }
        };
        match self {
            FrameSelection::Slice { stop: Some(s), .. } => Some((resolve(*s) - 1).max(0) as usize),
            FrameSelection::Slice { stop: None, .. } => None,
            FrameSelection::List(v) => v
                .iter()
                .map(|&x| resolve(x))
                .max()
                .filter(|&m| m >= 0)
                .map(|m| m as usize),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picked(sel: &str, total: usize) -> Vec<usize> {
        let s: FrameSelection = sel.parse().unwrap();
        (0..total).filter(|&i| s.contains(i, Some(total))).collect()
    }

    #[test]
    fn python_slice_semantics() {
        // Python: list(range(25))[0:-1:10] == [0, 10, 20]; [::7] == [0,7,14,21]; [-3:] == [22,23,24]
        assert_eq!(picked("0:-1:10", 25), vec![0, 10, 20]);
        assert_eq!(picked("0:-1:10", 21), vec![0, 10]);
        assert_eq!(picked("::7", 25), vec![0, 7, 14, 21]);
        assert_eq!(picked("-3:", 25), vec![22, 23, 24]);
        assert_eq!(picked("2,-1", 5), vec![2, 4]);
        assert_eq!(picked("-30:2", 5), vec![0, 1]);
    }

    #[test]
    fn rejects_bad_selections() {
        assert!("1:2:0".parse::<FrameSelection>().is_err());
        assert!("a:b".parse::<FrameSelection>().is_err());
        assert!("1:2:3:4".parse::<FrameSelection>().is_err());
    }

    #[test]
    fn last_possible_stops_reading_early() {
        let s: FrameSelection = "0:3".parse().unwrap();
        assert_eq!(s.last_possible(None), Some(2));
        let s: FrameSelection = "4,1".parse().unwrap();
        assert_eq!(s.last_possible(None), Some(4));
        assert_eq!(FrameSelection::default().last_possible(None), None);
    }

    #[test]
    fn shards_split_the_selection_into_contiguous_blocks() {
        let sel: Vec<usize> = (0..10).collect();
        for n in 1..=12 {
            let mut all = Vec::new();
            for k in 0..n {
                let b = Shard { index: k, count: n }.block(&sel);
                assert!(b.len() >= 10 / n && b.len() <= 10 / n + 1, "{k}/{n}");
                all.extend_from_slice(b);
            }
            assert_eq!(all, sel, "N = {n}");
        }
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
        for bad in ["3/3", "1/0", "a/2", "1", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
