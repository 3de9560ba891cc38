//! Direct contacts: particles i, j touch when |r_ij| <= (r_i + r_j)(1 + tolerance).
//!
//! Overlap δ = r_i + r_j − |r_ij| (docs/reference.md §2), reported as δ/(r_i + r_j), i.e. over the
//! pair's mean diameter (the frame's diameter d for monodisperse packings).

use crate::neighbours::{NeighbourError, NeighbourList, Neighbours};
use rayon::prelude::*;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ContactSettings {
    /// Relative tolerance on the contact distance r_i + r_j (dimensionless).
    pub tolerance: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        ContactSettings { tolerance: 1e-6 }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ContactSummary {
    pub tolerance: f64,
    /// Mean contact number Z = 2 · (contacts) / N.
    pub z_mean: f64,
    /// Particles touching nothing (rattlers, or a dilute frame).
    pub no_contact: usize,
    /// Number of contacting pairs.
    pub pairs: usize,
    /// Mean and maximum δ/(r_i + r_j) over contacting pairs; negative values are gaps within the tolerance.
    pub mean_overlap_over_d: Option<f64>,
    pub max_overlap_over_d: Option<f64>,
    /// With walls: the particle–wall contacts, and their mean per particle (not in `z_mean`).
    pub wall_contacts: Option<usize>,
    pub z_wall_mean: Option<f64>,
}

/// Sums in rank order, so the same bytes at any thread count; `mask` picks the particles.
fn summary_of(
    counts: &[u32],
    overlaps: &[(f64, f64)],
    mask: Option<&[bool]>,
    tolerance: f64,
) -> ContactSummary {
    let (mut sum, mut max, mut ordered, mut no_contact, mut n) =
        (0.0, f64::NEG_INFINITY, 0usize, 0usize, 0usize);
    for (r, (&c, &(s, m))) in counts.iter().zip(overlaps).enumerate() {
        if mask.is_some_and(|k| !k[r]) {
            continue;
        }
        n += 1;
        sum += s;
        max = max.max(m);
        ordered += c as usize;
        no_contact += (c == 0) as usize;
    }
    ContactSummary {
        tolerance,
        z_mean: ordered as f64 / n as f64,
        no_contact,
        pairs: ordered / 2,
        mean_overlap_over_d: (ordered > 0).then(|| sum / ordered as f64),
        max_overlap_over_d: (ordered > 0).then_some(max),
        wall_contacts: None,
        z_wall_mean: None,
    }
}

/// Per-particle contact counts (by rank) and the frame's summary.
pub struct Contacts {
    pub counts: Vec<u32>,
    /// Per rank: sum and maximum of δ/(r_i + r_j) over its contacts.
    overlaps: Vec<(f64, f64)>,
    /// The contact list itself, when it was built by a query of its own (the `contacts`
    /// neighbour rule needs it); `None` when the counts were read off a wider list.
    pub list: Option<NeighbourList>,
    /// Pairs at distance 0.
    pub coincident: usize,
    pub summary: ContactSummary,
}

impl Contacts {
    /// Contacts found by a query of their own on the neighbour layer.
    pub fn compute(
        nb: &Neighbours,
        max_radius: f64,
        settings: &ContactSettings,
    ) -> Result<Contacts, NeighbourError> {
        let list = NeighbourList::contacts(nb, settings.tolerance, max_radius)?;
        let mut c = Self::summarise(nb, &list, |_, _| true, settings);
        c.list = Some(list);
        Ok(c)
    }

    /// Contacts picked out of a list that holds every contact and maybe more (e.g. the bond
    /// order's cutoff list, when its cutoff exceeds the contact distance): saves a tree query.
    pub fn from_candidates(
        nb: &Neighbours,
        candidates: &NeighbourList,
        settings: &ContactSettings,
    ) -> Contacts {
        let tol = settings.tolerance;
        Self::summarise(
            nb,
            candidates,
            |p, q| NeighbourList::touching(nb, p, q, tol),
            settings,
        )
    }

    fn summarise(
        nb: &Neighbours,
        list: &NeighbourList,
        keep: impl Fn(usize, usize) -> bool + Sync,
        settings: &ContactSettings,
    ) -> Contacts {
        let n = nb.len();
        // Per particle in parallel, then summed in rank order: the same bytes at any thread count.
        let per: Vec<(u32, f64, f64)> = (0..n)
            .into_par_iter()
            .map(|r| {
                let p = nb.point_of_rank(r);
                let (xp, rp) = (nb.points()[p], nb.radius(p));
                let (mut count, mut sum, mut max) = (0u32, 0.0, f64::NEG_INFINITY);
                for &q in list.of(r) {
                    let q = q as usize;
                    if !keep(p, q) {
                        continue;
                    }
                    let xq = nb.points()[q];
                    let dist = ((xq[0] - xp[0]).powi(2)
                        + (xq[1] - xp[1]).powi(2)
                        + (xq[2] - xp[2]).powi(2))
                    .sqrt();
                    let sigma = rp + nb.radius(q);
                    let o = (sigma - dist) / sigma;
                    sum += o;
                    max = max.max(o);
                    count += 1;
                }
                (count, sum, max)
            })
            .collect();
        debug_assert_eq!(per.len(), n);
        let counts: Vec<u32> = per.iter().map(|p| p.0).collect();
        let overlaps: Vec<(f64, f64)> = per.iter().map(|p| (p.1, p.2)).collect();
        let summary = summary_of(&counts, &overlaps, None, settings.tolerance);
        Contacts {
            counts,
            overlaps,
            list: None,
            coincident: list.coincident,
            summary,
        }
    }

    /// The summary over the particles whose rank is marked in `mask` (a region of interest):
    /// Z over them, overlaps of their contacts (with any particle).
    pub fn summary_over(&self, mask: &[bool], tolerance: f64) -> ContactSummary {
        summary_of(&self.counts, &self.overlaps, Some(mask), tolerance)
    }

    pub fn count(&self, rank: usize) -> usize {
        self.counts[rank] as usize
    }
}
