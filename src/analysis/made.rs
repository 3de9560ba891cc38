//! What the pipeline's stages make, handed from one stage to the next and at the end to the
//! gather stage: the pipeline's workspace, kept apart so that the stages and the gather stage
//! both depend on it and not on each other.

use super::contacts::Contacts;
use super::frame::RattlerSummary;
use super::rdf::{Rdf, RdfMetrics, RegionCentres};
use super::region::Resolved;
use super::settings::AnalysisSettings;
use super::steinhardt::Steinhardt;
use super::voronoi::Tessellation;
use super::xi::{XiRdf, XiSettings};
use crate::neighbours::plan::NeighbourPlan;
use crate::neighbours::{NeighbourList, Neighbours};

/// What the settings ask of this frame, resolved on it before anything is built.
pub(super) struct Scope {
    /// The mean diameter, and the g(r) range in file units.
    pub d: f64,
    pub r_max: f64,
    pub max_r: f64,
    /// The region resolved on the box, which particles (file order) lie in it, and how many.
    pub region: Option<(Resolved, Vec<bool>, usize)>,
    /// The range within which two spheres can touch.
    pub contact_reach: f64,
    /// The bond rule on this frame, and how far the neighbour layer reaches.
    pub plan: NeighbourPlan,
    /// The g(ξ) this frame gets ([`super::checks::xi_for`]).
    pub xi: Option<XiSettings>,
    /// The reach of a surface cell (file length units).
    pub surface_reach: f64,
}

impl Scope {
    pub fn in_region(&self) -> Option<&[bool]> {
        self.region.as_ref().map(|(_, inside, _)| inside.as_slice())
    }

    /// The region's centres, as g(r) and g(ξ) normalise over them.
    pub fn centres(&self, settings: &AnalysisSettings) -> Option<RegionCentres<'_>> {
        let (region, _, particles) = self.region.as_ref()?;
        Some(RegionCentres {
            region,
            name: settings
                .region
                .as_ref()
                .expect("a resolved region was given")
                .to_string(),
            particles: *particles,
        })
    }
}

/// The neighbour layer and the lists built with it.
pub(super) struct Layer {
    pub nb: Neighbours,
    /// The k-nearest bond list of a `knn` rule (rebuilt whenever the layer is).
    pub knn: Option<NeighbourList>,
}

/// The tessellation, and the bonds and face areas of a `voronoi` rule.
pub(super) struct Cells {
    pub tess: Option<Tessellation>,
    pub list: Option<NeighbourList>,
    pub face_areas: Option<Vec<f64>>,
}

/// g(r), and which ranks the per-particle metrics are over.
pub(super) struct Pairs {
    pub rdf: Rdf,
    pub metrics: RdfMetrics,
    /// With `--centres`: the weight of each point, and the particles taken and eligible.
    pub sample: Option<(Vec<u8>, u64, u64)>,
    /// Per rank, whether it counts (the sample or the region); `None` for all.
    pub mask: Option<Vec<bool>>,
}

/// The bond list of a distance rule (also the contact candidates), and its range.
pub(super) struct Candidates {
    pub list: Option<NeighbourList>,
    pub range: Option<f64>,
}

/// The contacts, and with `--rattlers` the rattler flag of each rank and their numbers.
pub(super) struct Touching {
    pub contacts: Contacts,
    pub rattlers: Option<(Vec<bool>, RattlerSummary)>,
    pub fabric: Option<super::fabric::Fabric>,
}

/// The bond-order results, with the g(ξ) computed in the same stage.
pub(super) struct Order {
    pub stein: Steinhardt,
    pub cutoff: Option<f64>,
    pub xi: Option<XiRdf>,
}

/// What the stages made, for [`super::gather::gather`] to turn into the results.
pub(super) struct Made {
    pub tess: Option<Tessellation>,
    pub pairs: Pairs,
    pub touching: Touching,
    pub order: Order,
    pub warnings: Vec<String>,
}
