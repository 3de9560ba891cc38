//! Neighbour lists in compressed-row form, built from the neighbour layer by a rule.

use super::{NeighbourError, Neighbours};
use rayon::prelude::*;

/// For each particle rank, the points (real or image) that are its neighbours.
///
/// Ranks follow the spatial sort of [`Neighbours`]; map a rank to the frame's particle with
/// `Neighbours::origin(Neighbours::point_of_rank(rank))`.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    pub offsets: Vec<usize>,
    pub points: Vec<u32>,
    /// Pairs of distinct particles (or a particle and its own image) at distance 0.
    pub coincident: usize,
}

impl NeighbourList {
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    pub fn of(&self, rank: usize) -> &[u32] {
        &self.points[self.offsets[rank]..self.offsets[rank + 1]]
    }

    pub fn bond_count(&self) -> usize {
        self.points.len()
    }

    /// Builds the list in parallel: `pick(rank, point, out)` pushes the neighbours of one particle.
    fn collect(nb: &Neighbours, pick: impl Fn(usize, usize, &mut Vec<u32>) + Sync) -> Self {
        let chunks: Vec<(Vec<usize>, Vec<u32>, usize)> = (0..nb.len())
            .into_par_iter()
            .chunks(4096)
            .map(|ranks| {
                let mut counts = Vec::with_capacity(ranks.len());
                let mut pts = Vec::new();
                let mut coincident = 0;
                for r in ranks {
                    let before = pts.len();
                    let p = nb.point_of_rank(r);
                    pick(r, p, &mut pts);
                    let x = nb.points()[p];
                    coincident += pts[before..]
                        .iter()
                        .filter(|&&q| nb.points()[q as usize] == x)
                        .count();
                    counts.push(pts.len() - before);
                }
                (counts, pts, coincident)
            })
            .collect();
        let mut offsets = Vec::with_capacity(nb.len() + 1);
        offsets.push(0);
        let mut points = Vec::with_capacity(chunks.iter().map(|c| c.1.len()).sum());
        let mut coincident = 0;
        for (counts, pts, c) in chunks {
            for n in counts {
                offsets.push(offsets.last().unwrap() + n);
            }
            points.extend(pts);
            coincident += c;
        }
        // Each coincident pair was seen from both ends.
        NeighbourList {
            offsets,
            points,
            coincident: coincident / 2,
        }
    }

    /// The list of the pairs found by a sweep ([`Neighbours::pair_sweep`]): each pair gives a
    /// bond at each end that is a real particle, and the bonds of a particle keep the pairs'
    /// order (so the list, and every sum over it, is the same at any thread count).
    pub fn from_pairs(nb: &Neighbours, pairs: &[[u32; 2]]) -> Self {
        let n = nb.len();
        let mut offsets = vec![0usize; n + 1];
        for &[p, q] in pairs {
            for e in [p, q] {
                if nb.is_real(e as usize) {
                    offsets[nb.rank_of_point(e as usize) + 1] += 1;
                }
            }
        }
        for r in 0..n {
            offsets[r + 1] += offsets[r];
        }
        let mut fill = offsets.clone();
        let mut points = vec![0u32; offsets[n]];
        let mut coincident = 0;
        for &[p, q] in pairs {
            let same = nb.points()[p as usize] == nb.points()[q as usize];
            for (e, other) in [(p, q), (q, p)] {
                if nb.is_real(e as usize) {
                    let r = nb.rank_of_point(e as usize);
                    points[fill[r]] = other;
                    fill[r] += 1;
                    coincident += same as usize;
                }
            }
        }
        NeighbourList {
            offsets,
            points,
            coincident: coincident / 2,
        }
    }

    /// Every point within `cutoff` (inclusive) of each particle, one kiddo tree query each.
    pub fn within(nb: &Neighbours, cutoff: f64) -> Result<Self, NeighbourError> {
        nb.tree()?;
        Ok(Self::collect(nb, |_, p, out| {
            nb.for_each_within(p, cutoff, |q, _| out.push(q as u32))
                .expect("tree built above")
        }))
    }

    /// The bonds of this list (built on `nb`) with |r_ij| ≤ `factor` (r_i + r_j), in order.
    pub fn within_pair_scale(self, nb: &Neighbours, factor: f64) -> Self {
        let mut offsets = Vec::with_capacity(self.offsets.len());
        let mut points = Vec::with_capacity(self.points.len());
        offsets.push(0);
        for rank in 0..self.len() {
            let p = nb.point_of_rank(rank);
            let (x, ri) = (nb.points()[p], nb.radius(p));
            points.extend(self.of(rank).iter().copied().filter(|&q| {
                let y = nb.points()[q as usize];
                let d2 = (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2);
                let reach = factor * (ri + nb.radius(q as usize));
                d2 <= reach * reach
            }));
            offsets.push(points.len());
        }
        NeighbourList {
            offsets,
            points,
            coincident: self.coincident,
        }
    }

    /// Whether points p and q touch: `|x_p - x_q| <= (r_p + r_q)(1 + tolerance)`.
    #[inline]
    pub fn touching(nb: &Neighbours, p: usize, q: usize, tolerance: f64) -> bool {
        let (a, b) = (nb.points()[p], nb.points()[q]);
        let d2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2);
        let reach = (nb.radius(p) + nb.radius(q)) * (1.0 + tolerance);
        d2 <= reach * reach
    }

    /// Every point in contact: `|r_ij| <= (r_i + r_j)(1 + tolerance)`.
    pub fn contacts(
        nb: &Neighbours,
        tolerance: f64,
        max_radius: f64,
    ) -> Result<Self, NeighbourError> {
        let f = 1.0 + tolerance;
        nb.tree()?;
        Ok(Self::collect(nb, |_, p, out| {
            let ri = nb.radius(p);
            nb.for_each_within(p, (ri + max_radius) * f, |q, d2| {
                let reach = (ri + nb.radius(q)) * f;
                if d2 <= reach * reach {
                    out.push(q as u32);
                }
            })
            .expect("tree built above")
        }))
    }

    /// The `k` nearest points of each particle; an error if some k-th neighbour lies beyond the
    /// layer's margin (rebuild it with a larger one).
    pub fn nearest(nb: &Neighbours, k: usize) -> Result<Self, NeighbourError> {
        nb.tree()?;
        let missing = std::sync::atomic::AtomicBool::new(false);
        let list = Self::collect(nb, |_, p, out| {
            match nb.nearest(p, k).expect("tree built above") {
                Some(v) => out.extend(v.iter().map(|&(q, _)| q as u32)),
                None => missing.store(true, std::sync::atomic::Ordering::Relaxed),
            }
        });
        if missing.into_inner() {
            return Err(NeighbourError(format!(
                "k-nearest neighbours (k = {k}) reach beyond the neighbour margin {:.6e}",
                nb.margin()
            )));
        }
        Ok(list)
    }
}
