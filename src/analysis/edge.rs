//! Which window an edge-corrected g(r) is taken in: the region, or a box with walls, with
//! every particle of it a centre. The window's members get a frame of their own, in the
//! window's coordinates, so that the pair sweep sees pairs with both ends in the window and
//! no other ([`super::window`] says why both ends).

use super::region::Resolved;
use super::window::Window;
use crate::frame::Frame;
use crate::named::named_choices;
use serde::Serialize;

/// How g(r) handles the faces of its window (a box with walls, or a region). A wholly
/// periodic box has no faces, and both give the same g(r) there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum EdgeCorrection {
    /// Every particle of the window is a centre and each bin is normalised by the window's
    /// set covariance (Ohser–Stoyan, [`super::window`]): exact for an ideal gas in any window,
    /// so that a slab thinner than 2 r_max still has g(r) to r_max.
    #[default]
    Isotropic,
    /// Only centres at least r_max inside the faces (minus-sampling), their neighbours from
    /// everywhere: unbiased, but a window thinner than 2 r_max has no centre.
    Guard,
    /// Every particle of the window a centre, each bin normalised by the window's volume
    /// alone, as for a periodic box: the raw estimator, which falls below 1 toward r_max by
    /// the share of each shell outside the window (for comparison with tools that do so).
    None,
}

named_choices!(EdgeCorrection, "edge correction", [
    Isotropic => "isotropic",
    Guard => "guard",
    None => "none",
]);

impl EdgeCorrection {
    pub fn is_isotropic(&self) -> bool {
        *self == EdgeCorrection::Isotropic
    }
}

/// A window and its particles.
pub(super) struct EdgeWindow {
    pub window: Window,
    /// The members in the window's own frame; None when the window is the whole frame (a box
    /// with walls and no region), whose own neighbour layer then serves.
    pub members: Option<Frame>,
    pub particles: usize,
    /// Whether each bin is normalised by the window's set covariance (else by its volume).
    pub corrected: bool,
    /// The window's corners in the frame's coordinates, and how it was chosen.
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub description: String,
}

/// The window of `frame` (the `region`, resolved, and its name; or the box), or None when
/// g(r) needs no correction (a wholly periodic cell) or takes the guard estimator: asked for
/// (`edge`), with `sampled` centres (whose sample is drawn on the frame's layer), in a tilted
/// box, or in a cylinder folded across a periodic axis.
pub(super) fn edge_window(
    frame: &Frame,
    edge: EdgeCorrection,
    sampled: bool,
    region: Option<(&Resolved, &str)>,
) -> Option<EdgeWindow> {
    if edge == EdgeCorrection::Guard || sampled || frame.simbox.is_tilted() {
        return None;
    }
    let corrected = edge == EdgeCorrection::Isotropic;
    let whole = Resolved::whole_box(&frame.simbox);
    let resolved = region.map_or(&whole, |(r, _)| r);
    if resolved.is_whole_cell() {
        return None;
    }
    let (window, simbox, place) = resolved.as_window()?;
    let (lo, hi) = resolved.bounds();
    let how = if corrected {
        "each pair weighted by the window's set covariance (isotropic edge correction)"
    } else {
        "normalised by the window's volume alone (no edge correction)"
    };
    let Some((_, name)) = region else {
        return Some(EdgeWindow {
            window,
            corrected,
            members: None,
            particles: frame.len(),
            lo,
            hi,
            description: format!("every particle of the box with walls, {how}"),
        });
    };
    let (positions, radii): (Vec<[f64; 3]>, Vec<f64>) = frame
        .positions
        .iter()
        .zip(frame.radii.iter())
        .filter(|(p, _)| resolved.contains(p))
        .map(|(p, &r)| (place.of(p), r))
        .unzip();
    Some(EdgeWindow {
        window,
        corrected,
        particles: positions.len(),
        members: Some(Frame::new(simbox, positions, radii)),
        lo,
        hi,
        description: format!("every particle of the region {name}, {how}"),
    })
}
