//! What a frame is refused for before any stage runs, and what a user is told about the
//! numbers it gives: the scales that overflow, the g(r) tail whose density is not the
//! packing's, and the one particle that sets the mean diameter.

use super::rdf::{Rdf, RdfMetrics};
use super::region::Region;
use super::settings::XiFrames;
use crate::frame::Frame;
use crate::setting::Setting;

/// How far the pair count in the outer half of the g(r) range may sit from its ideal-gas
/// expectation before the density g(r) was normalised with is called wrong.
pub const RDF_TAIL_TOLERANCE: f64 = 0.2;

/// Where g(r) was normalised, for the wording of [`rdf_tail_warning`]: the cause it names
/// depends on it.
#[derive(Clone, Copy)]
pub(super) enum Window<'a> {
    /// The whole periodic cell: its density is the sample's by construction.
    PeriodicCell,
    /// A box with walls, no region.
    WalledBox,
    Region(&'a Region),
}

/// The warning for a g(r) whose pairs at r_max/2 ≤ r < r_max, over their ideal-gas
/// expectation, are farther than [`RDF_TAIL_TOLERANCE`] from 1: the density it is normalised
/// with is not that of the packing (a disordered packing holds about ρ·V_shell neighbours in
/// so wide a shell once it lies beyond the first peaks). Only asked when r_max/2 lies beyond
/// the first minimum of g: a window inside the first shells measures structure, not density.
pub(super) fn rdf_tail_warning(rdf: &Rdf, metrics: &RdfMetrics, window: Window) -> Option<String> {
    let from = rdf.bins() / 2;
    let counts: u64 = rdf.counts[from..].iter().sum();
    let ideal: f64 = rdf.ideal[from..].iter().sum();
    let start = rdf.r_lo(from);
    if rdf.centres < 100 || !(ideal > 0.0) || !(start >= metrics.first_min_r) {
        return None;
    }
    let ratio = counts as f64 / ideal;
    if (ratio - 1.0).abs() <= RDF_TAIL_TOLERANCE {
        return None;
    }
    let (what, why) = match window {
        Window::PeriodicCell => (
            "over the periodic box".to_string(),
            format!("the particles do not fill the box evenly (give the filled part with {} box:…, cylinder:…), or the packing is ordered over that range (a lattice's shells need not average to 1 there)", Setting::Region),
        ),
        Window::WalledBox => (
            "over the box".to_string(),
            format!("the box is not the volume the particles fill, so the density g(r) is normalised with is not the packing's; {}", super::region::filled_part_hint()),
        ),
        Window::Region(r) => (
            format!("in the region {r}"),
            "the region holds empty space or is filled unevenly, so its density is not the packing's; give a region that lies inside the filled part".to_string(),
        ),
    };
    Some(format!(
        "g(r) {what} averages {ratio:.3} from r_max/2 = {} to r_max = {} (file units) instead of 1: {why}",
        crate::numbers::human(start),
        crate::numbers::human(rdf.r_max)
    ))
}

/// Radius beyond which one particle contributes more to the mean diameter than all the others
/// together: its size then sets every length given in mean diameters.
pub(super) fn size_outlier_note(frame: &Frame) -> Option<String> {
    let n = frame.len();
    let (k, r) =
        frame
            .radii
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, r)| {
                if r > best.1 {
                    (i, r)
                } else {
                    best
                }
            });
    if n < 2 {
        return None;
    }
    // Summed without the outlier: subtracting it from the total would cancel the rest away.
    let rest: f64 = frame
        .radii
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != k)
        .map(|(_, r)| r)
        .sum();
    let rest_mean = rest / (n - 1) as f64;
    if !(r > rest) || !rest_mean.is_finite() {
        return None;
    }
    let place = match frame.first_row_line {
        Some(line) => format!("line {} of {}", line + k, frame.source),
        None => format!("particle {k} in the order of {}", frame.source),
    };
    Some(format!(
        "the mean diameter d = {} is set by one particle: id {} ({place}) has radius {}, the other {} particles {} on average, so every length given in d follows it; check that particle",
        crate::numbers::human(frame.mean_diameter()),
        frame.ids[k],
        crate::numbers::human(r),
        n - 1,
        crate::numbers::human(rest_mean)
    ))
}

/// Refuses a frame whose derived scales are not finite numbers: the mean diameter, the total
/// sphere volume and the extent of the particle centres. Every finite input can still overflow
/// here (a radius of 1e308 doubles to infinity; r³ overflows from r ≈ 5.6e102), and a NaN or
/// infinity at this point would reach every metric.
pub(super) fn check_scales(frame: &Frame) -> Result<(), String> {
    if frame.is_empty() {
        return Err("the frame has no particles".into());
    }
    let d = frame.mean_diameter();
    if !(d.is_finite() && d > 0.0) {
        return Err(format!(
            "the mean diameter 2<r> = {d:e} is not a finite positive length (largest radius {:e}): the particle sizes overflow",
            frame.max_radius()
        ));
    }
    let phi = frame.phi_nominal();
    if !phi.is_finite() {
        return Err(format!(
            "the total sphere volume Σ 4/3 π r³ is not finite (largest radius {:e}): the particle sizes overflow",
            frame.max_radius()
        ));
    }
    for a in 0..3 {
        let (lo, hi) = frame
            .positions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[a]), hi.max(p[a]))
            });
        if !(hi - lo).is_finite() {
            return Err(format!(
                "the particle centres span {lo:e} to {hi:e} along {}: the extent is not a finite length",
                ["x", "y", "z"][a]
            ));
        }
    }
    Ok(())
}

/// When more than a quarter of the analysed cells count as open at a surface, the frame is
/// looser than the surface reach assumes (a dilute gas in a walled box), not mostly surface.
pub(super) fn surface_warning(v: &super::frame::VoronoiSummary) -> Option<String> {
    let analysed = v.cells + v.wall_cells + v.surface_cells;
    (v.surface_cells * 4 > analysed).then(|| {
        format!(
            "{} of {analysed} Voronoi cells reach farther than {:.4e} from their particles and are left out as open at a free surface: a frame this loose needs a larger {}",
            v.surface_cells,
            v.surface_reach,
            Setting::SurfaceReach
        )
    })
}

/// When the rattler removal takes more than half of the particles, the k-core says less about
/// the packing than about the rule: a bed is held by walls that were not given, or a
/// frictional packing is stable with fewer than d + 1 contacts.
pub(super) fn rattler_warning(
    removed: Option<&super::frame::RattlerSummary>,
    settings: &super::settings::AnalysisSettings,
) -> Option<String> {
    let s = removed.filter(|s| s.rattler_fraction > 0.5)?;
    let why = if settings.walls.is_empty() {
        format!(
            "no walls were given, so a bed's floor holds nothing up (give them with {}, e.g. z=lo)",
            Setting::Walls
        )
    } else {
        format!(
            "with friction a sphere is stable on fewer than 4 contacts (try {})",
            Setting::Rattlers.with(2)
        )
    };
    let empty = if s.rattler_fraction >= 1.0 {
        format!(
            "; the {}-core is empty: no group of particles has {} contacts each among its own members (and the walls), so Z non-rattler is undefined",
            s.z_min, s.z_min
        )
    } else {
        String::new()
    };
    Some(format!(
        "the rattler removal (fewer than {} contacts) took {:.1} % of the particles: {why}{empty}",
        s.z_min,
        100.0 * s.rattler_fraction
    ))
}

/// The g(ξ) a frame gets, and the warning for a frame of several sizes without one.
///
/// In a polydisperse frame the first minimum of g(r) and the CN read at it are not the
/// shell's (a three-size bed's "first minimum" is the gap between the two smallest pairs'
/// contact peaks), while g(ξ) puts every pair's contact at ξ = 1. So g(ξ) is computed when
/// asked always, or, when asked for frames of several sizes only, for a frame whose radii
/// span more than [`crate::frame::SEVERAL_SIZES`]: its range then capped at the g(r) range r_max (whose
/// neighbour layer it shares), and left out, with the warning, when that cap falls below
/// ξ = 1.5.
pub(super) fn xi_for(
    frame: &Frame,
    settings: &super::settings::AnalysisSettings,
    r_max: f64,
) -> (Option<super::xi::XiSettings>, Option<String>) {
    let spread = frame.radius_spread();
    let several_sizes = frame.has_several_sizes();
    let warning = || {
        format!(
            "the radii span {spread:.2}:1, so the contact peaks of the size pairs lie at different r and g(r)'s first minimum (and the CN read there) can fall between two of them: read the peak, minimum and CN of g(ξ), ξ = |r_ij|/(r_i + r_j) ({})",
            Setting::RdfVariable.with("xi")
        )
    };
    match &settings.xi {
        XiFrames::Every(x) => (Some(x.clone()), None),
        XiFrames::OfSeveralSizes(x) if several_sizes => {
            let reach = r_max / (2.0 * frame.max_radius());
            if reach < 1.5 {
                return (None, Some(warning()));
            }
            let capped = super::xi::XiSettings {
                xi_max: x.xi_max.min(reach),
                ..x.clone()
            };
            (Some(capped), None)
        }
        _ => (None, several_sizes.then(warning)),
    }
}
