//! g(r) or contacts of a frame alone (the Python package's `Rdf` and `Contacts`), and the
//! neighbour layer and region members that the pipeline builds the same way.

use super::checks::check_scales;
use super::contacts::{ContactSettings, ContactSummary, Contacts};
use super::rdf::{Rdf, RdfSettings, RegionCentres};
use super::region::{Region, Resolved};
use crate::frame::Frame;
use crate::neighbours::Neighbours;
use crate::setting::Setting;
use rayon::prelude::*;

/// The checks a lone g(r) or contact analysis starts with, and its neighbour layer.
fn prepare(frame: &Frame, reach: f64) -> Result<Neighbours, String> {
    check_scales(frame)?;
    if !reach.is_finite() {
        return Err(format!(
            "the analysis range {reach:e} is not finite: the particle sizes overflow"
        ));
    }
    crate::neighbours::plan::layer_at(frame, reach).map_err(|e| {
        format!(
            "{e}; lower r_max ({}), or check the particle sizes",
            Setting::Rmax
        )
    })
}

/// The region resolved on a frame's box, which particles (file order) lie in it and how many;
/// an error when none does.
pub(super) fn region_members(
    frame: &Frame,
    region: Option<&Region>,
    d: f64,
) -> Result<Option<(Resolved, Vec<bool>, usize)>, String> {
    let Some(r) = region else {
        return Ok(None);
    };
    let reg = r.concrete(frame, d)?.resolve(&frame.simbox, d)?;
    let inside: Vec<bool> = frame
        .positions
        .par_iter()
        .map(|p| reg.contains(p))
        .collect();
    let n = inside.iter().filter(|&&k| k).count();
    if n == 0 {
        return Err(format!("no particle centre lies in the region {r}"));
    }
    Ok(Some((reg, inside, n)))
}

/// g(r) of one frame alone (the same counts as [`FrameAnalysis::compute`]'s), with its centres
/// and density from `region` when given.
pub fn rdf_of(
    frame: &Frame,
    settings: &RdfSettings,
    region: Option<&Region>,
) -> Result<Rdf, String> {
    let reduced = frame.with_reduced_cell();
    let frame = reduced.as_ref().unwrap_or(frame);
    let d = if frame.is_empty() {
        0.0
    } else {
        frame.mean_diameter()
    };
    let (r_max, _, _) = Rdf::bins_for(settings, d)?;
    let members = region_members(frame, region, d)?;
    let nb = prepare(frame, r_max)?;
    let centres = members.as_ref().map(|(reg, _, particles)| RegionCentres {
        region: reg,
        name: region
            .expect("members come from a given region")
            .to_string(),
        particles: *particles,
    });
    Rdf::compute_with_pairs(frame, &nb, settings, None, None, centres.as_ref()).map(|(rdf, _)| rdf)
}

/// Contacts of one frame alone, with the per-particle counts in file order; the summary over
/// the particles in `region` when given (contacts with every particle counted).
pub fn contacts_of(
    frame: &Frame,
    settings: &ContactSettings,
    region: Option<&Region>,
) -> Result<(ContactSummary, Vec<u32>), String> {
    let reduced = frame.with_reduced_cell();
    let frame = reduced.as_ref().unwrap_or(frame);
    let max_r = frame.max_radius();
    let reach = 2.0 * max_r * (1.0 + settings.tolerance) * (1.0 + 1e-9);
    let members = region_members(frame, region, frame.mean_diameter())?;
    let nb = prepare(frame, reach)?;
    let c = Contacts::compute(&nb, max_r, settings).map_err(|e| e.to_string())?;
    let counts = (0..frame.len())
        .into_par_iter()
        .map(|i| c.count(nb.rank_of_particle(i)) as u32)
        .collect();
    let summary = match members {
        None => c.summary,
        Some((_, inside, _)) => {
            let by_rank: Vec<bool> = (0..nb.len())
                .into_par_iter()
                .map(|r| inside[nb.origin(nb.point_of_rank(r))])
                .collect();
            c.summary_over(&by_rank, settings.tolerance)
        }
    };
    Ok((summary, counts))
}
