//! Direct contacts: particles i, j touch when |r_ij| <= (r_i + r_j)(1 + tolerance).
//!
//! Overlap δ = r_i + r_j − |r_ij| (NOTES.md §2), reported as δ/(r_i + r_j), i.e. over the
//! pair's mean diameter (the frame's diameter d for monodisperse packings).

use crate::neighbours::{NeighbourList, Neighbours};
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
}

/// Per-particle contact counts (by rank) and the frame's summary.
pub struct Contacts {
    pub list: NeighbourList,
    pub summary: ContactSummary,
}

impl Contacts {
    /// Contacts found by a query of their own on the neighbour layer.
    pub fn compute(nb: &Neighbours, max_radius: f64, settings: &ContactSettings) -> Contacts {
        Self::summarise(
            nb,
            NeighbourList::contacts(nb, settings.tolerance, max_radius),
            settings,
        )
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
            candidates.filtered(nb, |p, q| NeighbourList::touching(nb, p, q, tol)),
            settings,
        )
    }

    fn summarise(nb: &Neighbours, list: NeighbourList, settings: &ContactSettings) -> Contacts {
        let n = nb.len();
        let mut sum = 0.0;
        let mut max = f64::NEG_INFINITY;
        let mut ordered = 0usize;
        let mut no_contact = 0;
        for r in 0..n {
            let p = nb.point_of_rank(r);
            let neighbours = list.of(r);
            if neighbours.is_empty() {
                no_contact += 1;
            }
            let (xp, rp) = (nb.points()[p], nb.radius(p));
            for &q in neighbours {
                let xq = nb.points()[q as usize];
                let dist =
                    ((xq[0] - xp[0]).powi(2) + (xq[1] - xp[1]).powi(2) + (xq[2] - xp[2]).powi(2))
                        .sqrt();
                let sigma = rp + nb.radius(q as usize);
                let o = (sigma - dist) / sigma;
                sum += o;
                max = max.max(o);
                ordered += 1;
            }
        }
        let summary = ContactSummary {
            tolerance: settings.tolerance,
            z_mean: ordered as f64 / n as f64,
            no_contact,
            pairs: ordered / 2,
            mean_overlap_over_d: (ordered > 0).then(|| sum / ordered as f64),
            max_overlap_over_d: (ordered > 0).then_some(max),
        };
        Contacts { list, summary }
    }

    pub fn count(&self, rank: usize) -> usize {
        self.list.of(rank).len()
    }
}
