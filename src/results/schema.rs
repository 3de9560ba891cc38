//! The one declaration of every result of a frame's analysis: its name, where it sits in a
//! frame's JSON record, its metrics.csv column, its unit, its definition, its chart label, and
//! how it is read off a [`FrameAnalysis`] (or a bare [`Rdf`], for g(r) summed over frames).
//!
//! `summary.json`, `metrics.csv`, the study table, the chart axis labels, the tradeoff table,
//! `granpack metrics` and the Python results are all built from the tables below: adding a
//! metric means adding one [`Field`] here.

use crate::analysis::fabric::Fabric;
use crate::analysis::frame::{FrameAnalysis, RattlerSummary, RegionSummary, VoronoiSummary};
use crate::analysis::load::LoadSummary;
use crate::analysis::rdf::{Rdf, RdfMetrics};
use crate::analysis::steinhardt::OrderSummary;
use crate::analysis::xi::{XiMetrics, XiRdf};
use crate::neighbours::Precision;
use serde_json::{json, Map, Value};

/// What a field is read from. The frame-level groups read `analysis` (always present when a
/// frame's record is built); the g(r) group reads `rdf`/`rdf_metrics` only, so that the same
/// fields describe g(r) summed over frames; the per-order group reads `order`.
pub struct Source<'a> {
    /// Frame index over all the files of the run (counted from 0).
    pub index: usize,
    pub analysis: Option<&'a FrameAnalysis>,
    pub rdf: &'a Rdf,
    pub rdf_metrics: &'a RdfMetrics,
    pub order: Option<&'a OrderSummary>,
}

impl<'a> Source<'a> {
    /// The source of frame `index`'s record.
    pub fn frame(index: usize, analysis: &'a FrameAnalysis) -> Source<'a> {
        Source {
            index,
            analysis: Some(analysis),
            rdf: &analysis.rdf,
            rdf_metrics: &analysis.rdf_metrics,
            order: None,
        }
    }

    fn a(&self) -> &'a FrameAnalysis {
        self.analysis
            .expect("frame-level fields are read from a frame's analysis")
    }

    fn o(&self) -> &'a OrderSummary {
        self.order
            .expect("per-order fields are read with their order")
    }
}

/// One result: a key of its group's JSON object and, when `column` is set, a metrics.csv column.
pub struct Field {
    /// Key in its group's JSON object (e.g. `peak_g` in `rdf`).
    pub key: &'static str,
    /// metrics.csv column, or `None` for fields only in the JSON record. Per-order columns are
    /// prefixed with `q{l}_`.
    pub column: Option<&'static str>,
    /// SI unit or scale: `file length` (the dump's length unit, metres for LIGGGHTS `units si`),
    /// `d` (multiples of the frame's mean diameter), `1` (dimensionless), `count`, `text`.
    pub unit: &'static str,
    pub definition: &'static str,
    /// Axis label of a chart; `{column}` is replaced by that column's value in the first row of
    /// the charted table (the setting the metric depends on), `{l}` by the order.
    pub label: Option<&'static str>,
    /// Chart title.
    pub title: Option<&'static str>,
    pub read: fn(&Source<'_>) -> Value,
    /// Which analyses produce it: a field of an optional analysis is in a frame's record only
    /// when that analysis ran, and a column only when the run asked for it.
    pub when: When,
}

/// The optional analyses a field can belong to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum When {
    Always,
    /// `--region`.
    Region,
    /// `--voronoi`.
    Voronoi,
    /// `--rattlers`.
    Rattlers,
    /// `--fabric`, or a contact file.
    Fabric,
    /// A contact file (`--contacts`).
    Load,
    /// `--wall`.
    Walls,
    /// `--profile`.
    Profile,
    /// `--rdf-variable xi` or `--size-classes`.
    Xi,
    /// `--size-classes`.
    SizeClasses,
    /// `--w`.
    Wigner,
    /// Only when the frame has warnings.
    Warnings,
    /// `--centres`: g(r) from a subset of its centres, with standard errors.
    Sampled,
    /// `--sweep-precision f32|f32-exact`: g(r)'s distances in f32, with the rounding counted.
    Single,
}

impl When {
    /// Whether frame `a`'s record holds fields of this kind.
    pub fn present(self, a: &FrameAnalysis) -> bool {
        match self {
            When::Always => true,
            When::Region => a.region.is_some(),
            When::Voronoi => a.voronoi.is_some(),
            When::Rattlers => a.rattlers.is_some(),
            When::Fabric => a.fabric.is_some(),
            When::Load => a.load.is_some(),
            When::Walls => a.contacts.wall_contacts.is_some(),
            When::Profile => a.profile.is_some(),
            When::Xi => a.xi.is_some(),
            When::SizeClasses => a.xi.as_ref().is_some_and(|x| !x.pairs.is_empty()),
            When::Wigner => !a.particles.averaged_w.is_empty(),
            When::Warnings => !a.warnings.is_empty(),
            When::Sampled => a.rdf.sample.is_some(),
            When::Single => a.rdf.rounding.is_some(),
        }
    }
}

/// What a run computes beyond the default analysis: which optional columns metrics.csv has.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Layout {
    /// Steinhardt orders l.
    pub ls: Vec<usize>,
    pub region: bool,
    pub voronoi: bool,
    pub rattlers: bool,
    pub fabric: bool,
    pub load: bool,
    pub walls: bool,
    pub xi: bool,
    /// ŵ_l asked for (`--w`).
    pub wigner: bool,
    /// `--centres`.
    pub sampled: bool,
}

impl Layout {
    /// The default analysis with orders `ls`.
    pub fn orders(ls: &[usize]) -> Layout {
        Layout {
            ls: ls.to_vec(),
            ..Layout::default()
        }
    }

    pub fn of(settings: &crate::analysis::settings::AnalysisSettings) -> Layout {
        Layout {
            ls: settings.steinhardt.ls.clone(),
            region: settings.region.is_some(),
            voronoi: settings.voronoi,
            rattlers: settings.rattlers.is_some(),
            fabric: settings.fabric || settings.contact_forces,
            load: settings.contact_forces,
            walls: !settings.walls.is_empty(),
            // g(ξ) of frames of several sizes only: the columns come with such a frame
            // ([`Layout::covering`]).
            xi: settings.xi.every().is_some(),
            wigner: settings.steinhardt.wigner,
            sampled: settings.rdf.centres.is_some(),
        }
    }

    /// This layout, with the g(ξ) columns when any of `records` has g(ξ) (computed by default
    /// for frames of several sizes only).
    pub fn covering(mut self, records: &[Value]) -> Layout {
        self.xi |= records
            .iter()
            .any(|r| r.get("xi").is_some_and(Value::is_object));
        self
    }

    /// The layout that covers every one of `records` (summary.json frames).
    pub fn of_records(ls: &[usize], records: &[Value]) -> Layout {
        records.iter().fold(Layout::orders(ls), |acc, r| {
            let one = Layout::of_record(ls, r);
            Layout {
                ls: acc.ls,
                region: acc.region | one.region,
                voronoi: acc.voronoi | one.voronoi,
                rattlers: acc.rattlers | one.rattlers,
                fabric: acc.fabric | one.fabric,
                load: acc.load | one.load,
                walls: acc.walls | one.walls,
                xi: acc.xi | one.xi,
                wigner: acc.wigner | one.wigner,
                sampled: acc.sampled | one.sampled,
            }
        })
    }

    /// The layout of a summary.json record (a frame of `granpack analyse`).
    pub fn of_record(ls: &[usize], record: &Value) -> Layout {
        Layout {
            ls: ls.to_vec(),
            region: record.get("region").is_some_and(Value::is_object),
            voronoi: record.get("voronoi").is_some_and(Value::is_object),
            rattlers: record["contacts"].get("z_non_rattler").is_some(),
            fabric: record.get("fabric").is_some_and(Value::is_object),
            load: record.get("load").is_some_and(Value::is_object),
            walls: record["contacts"].get("wall_contacts").is_some(),
            xi: record.get("xi").is_some_and(Value::is_object),
            wigner: record["steinhardt"]
                .as_object()
                .is_some_and(|o| o.values().any(|q| q.get("averaged_w_mean").is_some())),
            sampled: record["rdf"].get("peak_g_se").is_some(),
        }
    }

    /// Every optional column (to find any column by name).
    fn everything(ls: &[usize]) -> Layout {
        Layout {
            ls: ls.to_vec(),
            region: true,
            voronoi: true,
            rattlers: true,
            fabric: true,
            load: true,
            walls: true,
            xi: true,
            wigner: true,
            sampled: true,
        }
    }

    fn has(&self, w: When) -> bool {
        match w {
            When::Always => true,
            When::Region => self.region,
            When::Voronoi => self.voronoi,
            When::Rattlers => self.rattlers,
            When::Fabric => self.fabric,
            When::Load => self.load,
            When::Walls => self.walls,
            When::Profile => false,
            When::Xi | When::SizeClasses => self.xi,
            When::Wigner => self.wigner,
            When::Sampled => self.sampled,
            When::Warnings | When::Single => false,
        }
    }
}

/// A group of fields: the top level of a frame's record (`key` None) or one object in it.
pub struct Group {
    pub key: Option<&'static str>,
    pub fields: &'static [Field],
    /// Per-order groups: one object `q{l}` per order inside `key`.
    pub per_order: bool,
}

/// A JSON number, or null where the value is undefined (NaN, infinite).
pub fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

fn opt(v: Option<f64>) -> Value {
    v.map(num).unwrap_or(Value::Null)
}

pub const RDF_NORMALISATION: &str = "g = H/(N_c * rho_nb * V_shell), H = ordered (centre, neighbour) pairs in the bin, V_shell = 4/3 pi (r_hi^3 - r_lo^3), rho_nb = (N_c/V_c)(N-1)/N (periodic box: N_c rho_nb = N(N-1)/V, as MDAnalysis InterRDF exclusion_block=(1,1))";
pub const CN_DEFINITION: &str = "cn_first_min = 4 pi rho_nb * integral_0^r_c r^2 g(r) dr = (pairs closer than r_c)/N_c, r_c = upper edge of the first-minimum bin";
pub const PHI_DEFINITION: &str = "sum(4/3 pi r^3)/V, overlaps counted twice";
pub const CONTACT_DEFINITION: &str = "contact when |r_ij| <= (r_i + r_j)(1 + tolerance); overlap over d = (r_i + r_j - |r_ij|)/(r_i + r_j)";
pub const PEAK_DEFINITION: &str = "located on g smoothed by a centred running mean over smoothing_bins bins (the odd number of bins closest to 0.05 d): peak = highest raw bin in the first run of smoothed g > 1; first minimum = lowest smoothed bin between the peak and where smoothed g next rises above 1 after falling below 1 (middle of a flat run); first_min_g is the smoothed value";

/// A field in the JSON record only.
const fn json_only(
    key: &'static str,
    unit: &'static str,
    definition: &'static str,
    read: fn(&Source<'_>) -> Value,
) -> Field {
    Field {
        key,
        column: None,
        unit,
        definition,
        label: None,
        title: None,
        read,
        when: When::Always,
    }
}

/// A field that is also a metrics.csv column.
const fn column(
    key: &'static str,
    column: &'static str,
    unit: &'static str,
    definition: &'static str,
    read: fn(&Source<'_>) -> Value,
) -> Field {
    Field {
        key,
        column: Some(column),
        unit,
        definition,
        label: None,
        title: None,
        read,
        when: When::Always,
    }
}

/// A field of an optional analysis.
const fn only(when: When, f: Field) -> Field {
    Field { when, ..f }
}

/// A column with a chart label (and title).
const fn charted(f: Field, label: &'static str, title: Option<&'static str>) -> Field {
    Field {
        label: Some(label),
        title,
        ..f
    }
}

/// The top level of a frame's record: what the frame is.
pub const FRAME: &[Field] = &[
    column(
        "frame",
        "frame",
        "count",
        "frame index over all the files of the run, from 0",
        |s| json!(s.index),
    ),
    column(
        "file",
        "file",
        "text",
        "file the frame was read from",
        |s| json!(s.a().info.file),
    ),
    column(
        "frame_in_file",
        "frame_in_file",
        "count",
        "frame index within its file, from 0",
        |s| json!(s.a().info.frame_in_file),
    ),
    column(
        "timestep",
        "timestep",
        "count",
        "TIMESTEP of the dump frame",
        |s| json!(s.a().info.timestep),
    ),
    column("n", "n", "count", "number of particles N", |s| {
        json!(s.a().info.n)
    }),
    column(
        "boundary",
        "boundary",
        "text",
        "boundary flags of the box (pp = periodic, f/s/m = walls)",
        |s| json!(s.a().info.boundary),
    ),
    json_only("box_lo", "file length", "lower box corner (x, y, z)", |s| {
        json!(s.a().info.box_lo)
    }),
    json_only("box_hi", "file length", "upper box corner (x, y, z)", |s| {
        json!(s.a().info.box_hi)
    }),
    json_only(
        "box_tilt",
        "file length",
        "tilt factors (xy, xz, yz); zero for an orthogonal box",
        |s| json!(s.a().info.box_tilt),
    ),
    column("volume", "volume", "file length^3", "box volume V", |s| {
        num(s.a().info.volume)
    }),
    column(
        "number_density",
        "number_density",
        "file length^-3",
        "N / V",
        |s| num(s.a().info.number_density),
    ),
    column(
        "mean_diameter",
        "mean_diameter",
        "file length",
        "d = 2 <r>, twice the mean radius",
        |s| num(s.a().info.mean_diameter),
    ),
    charted(
        column("phi_nominal", "phi_nominal", "1", PHI_DEFINITION, |s| {
            num(s.a().info.phi_nominal)
        }),
        "volume fraction φ (nominal, overlaps counted twice)",
        None,
    ),
    json_only(
        "phi_definition",
        "text",
        "definition of phi_nominal",
        |_| json!(PHI_DEFINITION),
    ),
    json_only(
        "coincident_pairs",
        "count",
        "pairs at distance 0 (their bonds are left out of the bond order)",
        |s| json!(s.a().info.coincident_pairs),
    ),
    only(When::Profile, json_only("profile", "mixed", "slices across an axis (axis `z`) or shells about a line (axis `radial z`): axis, width (file length), and per bin lo, hi (file length, along the axis or from the line), phi (sphere volume inside the slice over its volume, exact: a sphere cut by a face counts with its part inside), particles and number_density (centres in the slice; file length^-3), z_mean, q6_mean and local_phi_mean (‹voronoi›) over those particles", |s| json!(s.a().profile))),
    only(
        When::Warnings,
        json_only(
            "warnings",
            "text",
            "what the numbers of this frame should be read with (e.g. a box or region not evenly filled)",
            |s| json!(s.a().warnings),
        ),
    ),
    only(When::Sampled, json_only("fast", "mixed", "with ‹fast›: threshold (relative standard error asked for), pilot_centres, fraction (share of centres chosen; 1 = all), limiting (the metric that needed it), predicted (relative error of each bounded metric the pilot predicted at that share); null with ‹centres›", |s| json!(s.a().fast))),
];

fn region<'a>(s: &Source<'a>) -> &'a RegionSummary {
    s.a()
        .region
        .as_ref()
        .expect("region fields are read when a region was given")
}

fn voronoi<'a>(s: &Source<'a>) -> &'a VoronoiSummary {
    s.a()
        .voronoi
        .as_ref()
        .expect("Voronoi fields are read when the cells were computed")
}

fn fabric<'a>(s: &Source<'a>) -> &'a Fabric {
    s.a()
        .fabric
        .as_ref()
        .expect("fabric fields are read when the fabric was computed")
}

fn rattlers<'a>(s: &Source<'a>) -> &'a RattlerSummary {
    s.a()
        .rattlers
        .as_ref()
        .expect("rattler fields are read when rattlers were removed")
}

/// The region of interest (`--region`).
pub const REGION: &[Field] = &[
    only(When::Region, column("region", "region", "text", "the region of interest as given: box:XLO,XHI,YLO,YHI,ZLO,ZHI, cylinder:AXIS,C1,C2,R,LO,HI, inset:LEN or bed:AXIS,MARGIN; every metric is over the particles whose centres lie in it, neighbours from all", |s| json!(region(s).region))),
    only(When::Region, column("resolved", "region_resolved", "text", "the region as resolved on this frame: a bed region (bed:AXIS,MARGIN) becomes the box from the floor to the free surface (the median over 2 d columns of the highest sphere top) less the margin; other regions as given", |s| json!(region(s).resolved))),
    only(When::Region, column("particles", "region_particles", "count", "particles whose centres lie in the region, N_R", |s| json!(region(s).particles))),
    only(When::Region, column("volume", "region_volume", "file length^3", "volume V_R of the region: the points of the box in it, clipped to walled axes and folded onto periodic ones (each point counted once)", |s| num(region(s).volume))),
    only(When::Region, column("number_density", "region_number_density", "file length^-3", "N_R / V_R", |s| num(region(s).number_density))),
    only(When::Region, charted(
        column("phi", "region_phi", "1", "sum over the region's particles of 4/3 pi r^3, over V_R (spheres cut by the region's surface count whole)", |s| num(region(s).phi)),
        "volume fraction φ of the region",
        None,
    )),
];

/// g(r) of a frame (or summed over frames): settings, normalisation and the numbers read off it.
pub const RDF: &[Field] = &[
    json_only("r_max", "file length", "upper end of the g(r) range [0, r_max)", |s| num(s.rdf.r_max)),
    column("r_max_over_d", "rdf_r_max_over_d", "d", "r_max / d", |s| num(s.rdf.r_max / s.rdf.mean_diameter)),
    json_only("dr", "file length", "bin width", |s| num(s.rdf.dr)),
    column("dr_over_d", "rdf_dr_over_d", "d", "bin width / d", |s| num(s.rdf.dr / s.rdf.mean_diameter)),
    json_only("bins", "count", "number of bins", |s| json!(s.rdf.bins())),
    json_only("frames", "count", "frames summed", |s| json!(s.rdf.frames)),
    json_only("centres", "count", "centres N_c (summed over frames): particles inside the centre region", |s| json!(s.rdf.centres)),
    column("region", "rdf_region", "text", "the centre region: particles whose r_max ball lies inside the box along wall axes", |s| json!(s.rdf.region.description)),
    json_only("region_volume", "file length^3", "volume V_c of the centre region", |s| num(s.rdf.region.volume)),
    json_only("normalisation", "text", "normalisation of g", |_| json!(RDF_NORMALISATION)),
    charted(
        column("peak_g", "peak_g", "1", PEAK_DEFINITION, |s| num(s.rdf_metrics.peak_g)),
        "peak g(r), dr = {rdf_dr_over_d} d",
        Some("Peak of g(r)"),
    ),
    json_only("peak_r", "file length", "r at the middle of the peak bin", |s| num(s.rdf_metrics.peak_r)),
    charted(
        column("peak_r_over_d", "peak_r_over_d", "d", "peak_r / d", |s| num(s.rdf_metrics.peak_r_over_d)),
        "r/d at the g(r) peak, dr = {rdf_dr_over_d} d",
        None,
    ),
    column("first_min_g", "first_min_g", "1", "smoothed g at the first minimum (see peak_definition)", |s| num(s.rdf_metrics.first_min_g)),
    json_only("first_min_r", "file length", "r at the middle of the first-minimum bin", |s| num(s.rdf_metrics.first_min_r)),
    charted(
        column("first_min_r_over_d", "first_min_r_over_d", "d", "first_min_r / d", |s| num(s.rdf_metrics.first_min_r_over_d)),
        "r/d at the first minimum of g(r)",
        None,
    ),
    charted(
        column("cn_first_min", "cn_first_min", "1", CN_DEFINITION, |s| num(s.rdf_metrics.cn_first_min)),
        "CN = 4πρ∫ r²g(r) dr to the first minimum",
        Some("Coordination number"),
    ),
    json_only("cn_cutoff_r", "file length", "r_c, upper edge of the first-minimum bin", |s| num(s.rdf_metrics.cn_cutoff_r)),
    column("cn_cutoff_r_over_d", "cn_cutoff_r_over_d", "d", "r_c / d", |s| num(s.rdf_metrics.cn_cutoff_r_over_d)),
    json_only("cn_definition", "text", "definition of cn_first_min", |_| json!(CN_DEFINITION)),
    json_only("smoothing_bins", "count", "width of the running mean that locates peak and minimum: the odd bin count closest to 0.05 d", |s| json!(s.rdf.smoothing_bins())),
    json_only("smoothing_width_over_d", "d", "smoothing_bins * dr / d", |s| num(s.rdf.smoothing_bins() as f64 * s.rdf.dr / s.rdf.mean_diameter)),
    json_only("peak_definition", "text", "how the peak and the first minimum are located", |_| json!(PEAK_DEFINITION)),
    only(When::Sampled, json_only("centres_eligible", "count", "centres g(r) would use without ‹centres› (summed over frames); `centres` is the subset used", |s| json!(s.rdf.sample.as_ref().map(|x| x.eligible)))),
    only(When::Sampled, column("centres_fraction", "rdf_centres_fraction", "1", "centres used over centres eligible (‹centres›)", |s| opt(s.rdf.errors().map(|e| e.fraction)))),
    only(When::Sampled, column("peak_g_se", "peak_g_se", "1", SE_DEFINITION, |s| opt(s.rdf.errors().map(|e| e.peak_g)))),
    only(When::Sampled, column("peak_r_over_d_se", "peak_r_over_d_se", "d", "standard error of peak_r_over_d (as peak_g_se; a bin position, so 0 when no replicate moves it)", |s| opt(s.rdf.errors().map(|e| e.peak_r_over_d)))),
    only(When::Sampled, column("first_min_g_se", "first_min_g_se", "1", "standard error of first_min_g (as peak_g_se)", |s| opt(s.rdf.errors().map(|e| e.first_min_g)))),
    only(When::Sampled, column("first_min_r_over_d_se", "first_min_r_over_d_se", "d", "standard error of first_min_r_over_d (as peak_g_se)", |s| opt(s.rdf.errors().map(|e| e.first_min_r_over_d)))),
    only(When::Sampled, column("cn_first_min_se", "cn_first_min_se", "1", "standard error of cn_first_min (as peak_g_se)", |s| opt(s.rdf.errors().map(|e| e.cn_first_min)))),
    only(When::Single, json_only("sweep_precision", "text", "arithmetic of the pair distances: f32 (offsets from each cell's centre, rounded once) or f32-exact (f32, with the edge pairs re-binned from f64: the f64 histogram); bonds are decided in f64 either way", |s| json!(rounding(s).precision.name()))),
    only(When::Single, json_only("f32_edge_pairs", "count", "counted (centre, neighbour) pairs whose f32 distance lies within the f32 error bound of a bin edge, so that exact arithmetic might bin them next door; every other pair is in its f64 bin", |s| json!(rounding(s).tally.edge))),
    only(When::Single, json_only("f32_edge_fraction", "1", "f32_edge_pairs over all pairs counted in the histogram", |s| num(rounding(s).tally.edge as f64 / s.rdf.counts.iter().sum::<u64>().max(1) as f64))),
    only(When::Single, json_only("f32_changed_pairs", "count", "with f32-exact: the edge pairs whose f32 bin differed from their f64 bin (re-binned, so the histogram is exact); what plain f32 would have put in another bin. null with f32", |s| {
        let r = rounding(s);
        match r.precision {
            Precision::F32Exact => json!(r.tally.changed),
            _ => Value::Null,
        }
    })),
];

fn rounding(s: &Source<'_>) -> crate::analysis::rdf::SweepRounding {
    s.rdf
        .rounding
        .expect("rounding fields are read with an f32 sweep")
}

/// How the standard errors of the particle means under `--centres` are defined.
pub const PARTICLE_SE_DEFINITION: &str = "standard error of z_mean as an estimate of the mean over all analysed particles, from a simple random sample of m of them (‹centres›): s/sqrt(m) * sqrt(1 - m/M), s the sample standard deviation of the per-particle values, M the analysed particles (Cochran 1977, eq. 2.12)";

fn sample<'a>(s: &Source<'a>) -> &'a crate::analysis::frame::ParticleSample {
    s.a()
        .sample
        .as_ref()
        .expect("sample fields are read with ‹centres›")
}

/// How the standard errors of a subsampled g(r) are defined.
pub const SE_DEFINITION: &str = "standard error of peak_g as an estimate of the g(r) of all eligible centres: the chosen centres dealt into 20 random groups, 400 bootstrap replicates of the groups (drawn with replacement, a fixed random stream), SE = sd over replicates * sqrt(1 - f), f = centres_fraction (finite-population correction)";

/// Direct contacts and overlaps.
pub const CONTACTS: &[Field] = &[
    column("tolerance", "contact_tolerance", "1", "relative contact tolerance", |s| json!(s.a().contacts.tolerance)),
    json_only("definition", "text", "definition of a contact and of the overlap", |_| json!(CONTACT_DEFINITION)),
    charted(
        column("z_mean", "z_mean", "1", "mean contact number Z = 2 (contacting pairs) / N", |s| num(s.a().contacts.z_mean)),
        "contacts per sphere Z, |r_ij| ≤ d(1 + {contact_tolerance})",
        Some("Contact number Z"),
    ),
    json_only("pairs", "count", "contacting pairs", |s| json!(s.a().contacts.pairs)),
    column("no_contact", "no_contact", "count", "particles touching nothing (rattlers, or a dilute frame)", |s| json!(s.a().contacts.no_contact)),
    charted(
        column("mean_overlap_over_d", "mean_overlap_over_d", "1", "mean (r_i + r_j - |r_ij|)/(r_i + r_j) over contacting pairs; negative values are gaps within the tolerance", |s| opt(s.a().contacts.mean_overlap_over_d)),
        "mean overlap δ/d of contacts",
        None,
    ),
    column("max_overlap_over_d", "max_overlap_over_d", "1", "largest (r_i + r_j - |r_ij|)/(r_i + r_j) over contacting pairs", |s| opt(s.a().contacts.max_overlap_over_d)),
    only(When::Sampled, json_only("sampled_particles", "count", "particles the contact and bond-order numbers are over with ‹centres›: a random sample of the analysed particles, the same share as g(r)'s centres", |s| json!(sample(s).particles))),
    only(When::Sampled, json_only("sampled_from", "count", "analysed particles the sample was drawn from", |s| json!(sample(s).eligible))),
    only(When::Sampled, column("z_mean_se", "z_mean_se", "1", PARTICLE_SE_DEFINITION, |s| num(sample(s).z_mean_se))),
    only(When::Walls, column("wall_contacts", "wall_contacts", "count", "contacts of the analysed particles with the walls given: a centre within r (1 + contact_tolerance) of a wall (not in z_mean)", |s| json!(s.a().contacts.wall_contacts))),
    only(When::Walls, column("z_wall_mean", "z_wall_mean", "1", "wall contacts per analysed particle", |s| opt(s.a().contacts.z_wall_mean))),
    only(When::Rattlers, column("rattler_z_min", "rattler_z_min", "count", "rattler threshold: particles with fewer contacts are removed, recursively, until every remaining one has at least this many among the remaining (default 4 = d + 1, frictionless spheres)", |s| json!(rattlers(s).z_min))),
    only(When::Rattlers, column("rattler_fraction", "rattler_fraction", "1", "fraction of the analysed particles removed as rattlers", |s| num(rattlers(s).rattler_fraction))),
    only(When::Rattlers, charted(
        column("z_non_rattler", "z_non_rattler", "1", "mean contact number over the non-rattlers, counting only contacts between non-rattlers (isostatic jammed frictionless spheres: 6)", |s| num(rattlers(s).z_non_rattler)),
        "non-rattler contacts per sphere Z (fewer than {rattler_z_min} removed recursively)",
        Some("Non-rattler contact number"),
    )),
    only(When::Rattlers, json_only("z_isostatic", "1", "the isostatic Z of the rattler threshold: 6 (frictionless, 2d) for rattler_z_min >= 4, 4 (frictional at large friction, d + 1) below", |s| num(rattlers(s).z_isostatic))),
    only(When::Rattlers, column("delta_z", "delta_z", "1", "z_non_rattler - z_isostatic, the excess over the isostatic Z of the threshold", |s| num(rattlers(s).delta_z))),
];

pub const FABRIC_DEFINITION: &str = "LAMMPS compute fabric's tensors (Ouadfel & Rothenburg 2001), in the order xx, yy, zz, xy, xz, yz, over the contacts between particles (walls not counted), n the unit branch vector and l its length: fabric phi = <n n>; contact_tensor a_c = 15/2 (phi - I/3), the anisotropy of the normal density E(n) = (1 + a_c:nn)/4 pi; branch_tensor = 15/(2 tr D) (D - tr D/3 I), D = <n n l/(1 + a_c:nn)>; a scalar anisotropy is sqrt(2/3 a:a) (a for the axisymmetric a diag(1, -1/2, -1/2)); averages over the contact ends of the analysed particles, so that in a region a contact with a particle outside counts 1/2";

/// The contact fabric (`--fabric`).
pub const FABRIC: &[Field] = &[
    only(When::Fabric, column("contacts", "fabric_contacts", "count", "contacts N_c the tensors are over: half the contact ends of the analysed particles (a contact with a particle outside the region counts 1/2)", |s| num(fabric(s).contacts))),
    only(When::Fabric, json_only("fabric", "1", "fabric tensor phi = <n n> (xx, yy, zz, xy, xz, yz; trace 1)", |s| json!(fabric(s).fabric.map(num)))),
    only(When::Fabric, json_only("contact_tensor", "1", "contact anisotropy tensor a_c = 15/2 (phi - I/3), as LAMMPS compute fabric `contact`", |s| json!(fabric(s).contact_tensor.map(num)))),
    only(When::Fabric, json_only("branch_tensor", "1", "branch anisotropy tensor, as LAMMPS compute fabric `branch` (see definition)", |s| json!(fabric(s).branch_tensor.map(num)))),
    only(When::Fabric, json_only("orientation", "1", "contact normals per solid angle over the isotropic density, in 18 bins of |n_z| = |cos theta| (theta from z) from 0 to 1: equal solid angles, 1 each when isotropic", |s| json!(fabric(s).orientation.map(num)))),
    only(When::Fabric, json_only("principal_values", "1", "eigenvalues of phi, largest first", |s| json!(fabric(s).principal.values.map(num)))),
    only(When::Fabric, json_only("principal_axes", "1", "unit eigenvectors of phi, one per principal value (largest component positive)", |s| json!(fabric(s).principal.axes.map(|a| a.map(num))))),
    only(When::Fabric, charted(
        column("anisotropy", "fabric_anisotropy", "1", "scalar contact anisotropy sqrt(2/3 a_c:a_c)", |s| num(fabric(s).anisotropy)),
        "contact-normal anisotropy a_c",
        Some("Fabric anisotropy"),
    )),
    only(When::Fabric, column("branch_anisotropy", "branch_anisotropy", "1", "scalar branch anisotropy sqrt(2/3 a_l:a_l) of branch_tensor", |s| num(fabric(s).branch_anisotropy))),
    only(When::Load, json_only("normal_force_tensor", "1", "normal-force anisotropy tensor, as LAMMPS compute fabric `force/normal`: 15/(2 tr X_n) (X_n - tr X_n/3 I), X_n = <n n f_n/(1 + a_c:nn)>, f_n the normal force (positive pushing apart)", |s| json!(fabric(s).normal_force_tensor.map(|t| t.map(num))))),
    only(When::Load, json_only("tangential_force_tensor", "1", "tangential-force anisotropy tensor, as LAMMPS compute fabric `force/tangential`: 5/tr X_n (X_t - tr X_t/3 I), X_t = <n n |f_t|/(1 + a_c:nn)>", |s| json!(fabric(s).tangential_force_tensor.map(|t| t.map(num))))),
    only(When::Fabric, json_only("definition", "text", "definition of the fabric tensors", |_| json!(FABRIC_DEFINITION))),
];

fn load<'a>(s: &Source<'a>) -> &'a LoadSummary {
    s.a()
        .load
        .as_ref()
        .expect("load fields are read with a contact file")
}

pub const LOAD_DEFINITION: &str = "from the contact file's entries with a force (zero-force entries are neighbour pairs, left out), each contact weighted by its ends among the analysed particles (1 both, 1/2 one): Love-Weber stress sigma_ab = (1/V) sum_c l_a f_b, l = x_i - x_j (minimum image), f the force on i by j, compression positive (LAMMPS' pair virial over V; xy = sum l_x f_y); p = tr sigma/3, q = sqrt(3/2 s:s), s the deviator; P(f/<f>) of the normal forces in bins of 0.1, its tail above the mean fitted as exp(-beta f/<f>) by maximum likelihood (1/beta = mean of f/<f> - 1 over f > <f>); the strong network is the contacts with f_n > <f_n>";

/// The load the contacts carry (`--contacts`).
pub const LOAD: &[Field] = &[
    only(When::Load, column("contacts", "load_contacts", "count", "contacts with a force (weighted by their analysed ends)", |s| num(load(s).contacts))),
    only(When::Load, json_only("neighbour_pairs", "count", "entries of the contact file with zero force: neighbour pairs that do not touch, left out", |s| json!(load(s).neighbour_pairs))),
    only(When::Load, json_only("volume", "file length^3", "the volume V of the stress", |s| num(load(s).volume))),
    only(When::Load, json_only("volume_of", "text", "what V is: the region, the periodic box, or the box (walls: give ‹region›)", |s| json!(load(s).volume_of))),
    only(When::Load, json_only("stress", "file force / file length^2", "Love-Weber stress tensor (xx, yy, zz, xy, xz, yz), compression positive", |s| json!(load(s).stress.map(num)))),
    only(When::Load, charted(
        column("pressure", "pressure", "file force / file length^2", "mean stress p = tr sigma / 3", |s| num(load(s).pressure)),
        "mean stress p (Love–Weber)",
        Some("Mean stress"),
    )),
    only(When::Load, column("deviatoric_stress", "deviatoric_stress", "file force / file length^2", "q = sqrt(3/2 s:s), s the stress deviator", |s| num(load(s).deviatoric_stress))),
    only(When::Load, charted(
        column("q_over_p", "q_over_p", "1", "deviatoric stress ratio q/p", |s| num(load(s).q_over_p)),
        "stress ratio q/p",
        None,
    )),
    only(When::Load, column("mean_normal_force", "mean_normal_force", "file force", "mean normal force <f_n> over the contacts", |s| num(load(s).mean_normal_force))),
    only(When::Load, json_only("force_distribution", "mixed", "P(f/<f>) of the normal forces: bin_width (0.1), density per bin from 0 (sum times width = 1), tail_beta, tail_contacts (the contacts above the mean it is fitted to) and tail_share (their share of the weight)", |s| json!(load(s).force_distribution))),
    only(When::Load, column("tail_beta", "force_tail_beta", "1", "beta of the exponential tail P ~ exp(-beta f/<f>) above the mean (Radjai et al. 1996)", |s| num(load(s).force_distribution.tail_beta))),
    only(When::Load, column("strong_contact_share", "strong_contact_share", "1", "share of the contacts in the strong network (f_n > <f_n>; Radjai et al. 1998)", |s| num(load(s).strong.contact_share))),
    only(When::Load, column("strong_force_share", "strong_force_share", "1", "share of the summed normal force the strong network carries", |s| num(load(s).strong.force_share))),
    only(When::Load, column("strong_anisotropy", "strong_anisotropy", "1", "scalar contact anisotropy sqrt(2/3 a_c:a_c) of the strong network alone", |s| num(load(s).strong.fabric.anisotropy))),
    only(When::Load, json_only("strong_fabric", "1", "the strong network's fabric tensor phi (xx, yy, zz, xy, xz, yz)", |s| json!(load(s).strong.fabric.fabric.map(num)))),
    only(When::Load, json_only("particle_volume", "text", "what each particle's stress (sigma1, the chains) is over: its radical Voronoi cell with ‹voronoi›, else its sphere", |s| json!(load(s).particle_volume))),
    only(When::Load, json_only("chains", "mixed", "force chains (Peters et al. 2005): particles whose most compressive principal stress sigma1 (particles.csv) exceeds the mean (threshold) are linked along contacts whose branch lies within angle_deg (45) of both particles' major axes, each keeping the best-aligned link on each side of its axis; strings of at least 3: chains, mean_length, longest, lengths ([length, count]), stressed_fraction and in_chains_fraction of the analysed particles", |s| json!(load(s).chains))),
    only(When::Load, column("chains_fraction", "chain_particle_fraction", "1", "share of the analysed particles in force chains", |s| num(load(s).chains.in_chains_fraction))),
    only(When::Load, column("chain_mean_length", "chain_mean_length", "count", "mean number of particles per force chain", |s| num(load(s).chains.mean_length))),
    only(When::Load, json_only("definition", "text", "definition of the load numbers", |_| json!(LOAD_DEFINITION))),
];

fn xi<'a>(s: &Source<'a>) -> &'a XiRdf {
    s.a()
        .xi
        .as_ref()
        .expect("ξ fields are read when g(ξ) was computed")
}

fn xi_metrics(s: &Source<'_>) -> XiMetrics {
    xi(s).all.metrics().into()
}

pub const XI_DEFINITION: &str = "xi = |r_ij|/(r_i + r_j) (contact at 1 for any sizes); g(xi) = H/E, E = rho_nb x_b 4/3 pi (xi_hi^3 - xi_lo^3) sum over centres i of <(r_i + r)^3> over neighbours of class b (exact from the radius moments); in a region or a box with walls, with the isotropic edge correction, every particle of the window a centre and E = sum over its radius pairs of n_g (n_h - [g = h]) / |W|^2 times the integral of 4 pi r^2 gamma_W(r) over the bin's distances (xi_lo, xi_hi) (r_g + r_h); with the guard estimator centres at least xi_max * 2 r_max inside the walls or region; peak, minimum and CN as for g(r), smoothing 0.05 in xi";

/// g(ξ) and the size classes.
pub const XI: &[Field] = &[
    only(When::Xi, json_only("xi_max", "1", "upper end of the xi range", |s| num(xi(s).all.r_max))),
    only(When::Xi, json_only("dxi", "1", "bin width in xi", |s| num(xi(s).all.dr))),
    only(When::Xi, json_only("centres", "count", "centres of g(xi)", |s| json!(xi(s).all.centres))),
    only(When::Xi, charted(
        column("peak_g", "xi_peak_g", "1", "peak of g(xi) (rules of peak_g)", |s| num(xi_metrics(s).peak_g)),
        "peak g(ξ) (bin width dxi)",
        Some("Peak of g(ξ)"),
    )),
    only(When::Xi, charted(
        column("peak_xi", "xi_peak", "1", "xi at the middle of the g(xi) peak bin (1 for touching spheres of any sizes)", |s| num(xi_metrics(s).peak_xi)),
        "ξ = r/(r_i + r_j) at the g(ξ) peak",
        None,
    )),
    only(When::Xi, json_only("first_min_g", "1", "smoothed g(xi) at its first minimum", |s| num(xi_metrics(s).first_min_g))),
    only(When::Xi, column("first_min_xi", "xi_first_min", "1", "xi at the first minimum of g(xi)", |s| num(xi_metrics(s).first_min_xi))),
    only(When::Xi, charted(
        column("cn_first_min", "xi_cn_first_min", "1", "neighbours per centre with xi below the upper edge of the first-minimum bin of g(xi)", |s| num(xi_metrics(s).cn_first_min)),
        "CN from g(ξ) to its first minimum",
        Some("Coordination number from g(ξ)"),
    )),
    only(When::Xi, json_only("definition", "text", "definition of g(xi)", |_| json!(XI_DEFINITION))),
    only(When::Xi, json_only("leads", "bool", "the frame's radii span more than 1.05:1, so its summary leads with the peak, minimum and CN of g(xi) (those of g(r), under rdf, can fall between the size pairs' contact peaks); g(xi) is computed for such frames by default", |s| json!(xi(s).leads))),
    only(When::SizeClasses, json_only("classes", "mixed", "size classes: r_lo, r_hi (file length; null = open), particles, mean_radius, z_mean (contacts with any class), local_phi_mean and k_gamma (with ‹voronoi›, over the class's cells not left out)", |s| json!(xi(s).classes))),
    only(When::SizeClasses, json_only("pairs", "mixed", "per ordered class pair (a = centre class, b = neighbour class): z (contacts per particle of a with particles of b), and peak_g, peak_xi, first_min_xi, cn_first_min of the partial g_ab(xi)", |s| {
        Value::Array(xi(s).pairs.iter().map(|(a, b, r, z)| {
            let m: XiMetrics = r.metrics().into();
            json!({"a": a, "b": b, "z": num(*z), "peak_g": num(m.peak_g), "peak_xi": num(m.peak_xi), "first_min_xi": num(m.first_min_xi), "cn_first_min": num(m.cn_first_min), "centres": r.centres})
        }).collect())
    })),
];

pub const VORONOI_DEFINITION: &str = "radical (Laguerre) Voronoi cell: points p with |p - x_i|^2 - r_i^2 <= |p - x_j|^2 - r_j^2 for all j, bounded by the box faces along non-periodic axes (cells they cut are flagged wall_cell); an unclipped cell reaching farther than surface_reach from its particle is open at a free surface (surface_cell); both are left out of phi_voronoi, the local phi statistics and k_gamma; local_phi = 4/3 pi r_i^3 / V_i";

/// The radical Voronoi tessellation (`--voronoi`).
pub const VORONOI: &[Field] = &[
    only(When::Voronoi, column("volume_sum", "voronoi_volume_sum", "file length^3", "sum of the cell volumes of the analysed particles (a periodic box: its volume)", |s| num(voronoi(s).volume_sum))),
    only(When::Voronoi, charted(
        column("phi_voronoi", "phi_voronoi", "1", "sum of sphere volumes over sum of cell volumes, over the analysed cells no wall clipped", |s| num(voronoi(s).phi_voronoi)),
        "volume fraction φ_Voronoi (Σ sphere / Σ radical cell volume)",
        Some("Voronoi packing fraction"),
    )),
    only(When::Voronoi, column("local_phi_mean", "local_phi_mean", "1", "mean of the local phi_i = 4/3 pi r_i^3 / V_i over the unclipped cells", |s| num(voronoi(s).local_phi_mean))),
    only(When::Voronoi, charted(
        column("local_phi_sd", "local_phi_sd", "1", "standard deviation (n - 1) of the local phi over the unclipped cells", |s| num(voronoi(s).local_phi_sd)),
        "spread (sd) of the local φ",
        None,
    )),
    only(When::Voronoi, column("k_gamma", "k_gamma", "1", "shape k of the k-Gamma distribution of cell volumes (Aste & Di Matteo 2008), by moments: k = (<v> - v_min)^2 / var(v) over the cells not left out, their reduced volumes v = V_i/(2 r_i)^3, v_min = 0.694 (the regular dodecahedron around a sphere of diameter 1); for a frame of one size only (radii within 1.05:1), as a mixture's reduced volumes mix distributions: with ‹size_classes› each class has its own", |s| opt(voronoi(s).k_gamma))),
    only(When::Voronoi, json_only("cells", "count", "unclipped cells the numbers above use", |s| json!(voronoi(s).cells))),
    only(When::Voronoi, json_only("wall_cells", "count", "analysed cells left out because a non-periodic box face clipped them", |s| json!(voronoi(s).wall_cells))),
    only(When::Voronoi, json_only("surface_cells", "count", "analysed cells left out as open at a free surface: unclipped, reaching farther than surface_reach from their particle", |s| json!(voronoi(s).surface_cells))),
    only(When::Voronoi, json_only("surface_reach", "file length", "the reach beyond which an unclipped cell is a surface cell (‹surface_reach›, default 1.2 d); null in a wholly periodic box without a region, which has no free surface", |s| num(voronoi(s).surface_reach))),
    only(When::Voronoi, json_only("definition", "text", "definition of the cells and of the local phi", |_| json!(VORONOI_DEFINITION))),
];

/// Bond-orientational order: the neighbour rule and the bonds it gave.
pub const STEINHARDT: &[Field] = &[
    column(
        "neighbours",
        "q_neighbours",
        "text",
        "neighbour rule of the bonds, as given (cutoff:<LEN>, knn:<K>, contacts, first-min, voronoi[:min_area=F][,weighted])",
        |s| json!(s.a().steinhardt.neighbours),
    ),
    json_only(
        "cutoff",
        "file length",
        "cutoff the rule resolved to (distance rules)",
        |s| opt(s.a().steinhardt.cutoff),
    ),
    column(
        "cutoff_over_d",
        "q_cutoff_over_d",
        "d",
        "cutoff / d (distance rules)",
        |s| opt(s.a().steinhardt.cutoff_over_d),
    ),
    column(
        "mean_neighbours",
        "mean_neighbours",
        "1",
        "mean bonds per particle",
        |s| num(s.a().steinhardt.mean_neighbours),
    ),
    json_only("bonds", "count", "bonds (unordered pairs)", |s| {
        json!(s.a().steinhardt.bonds)
    }),
    json_only(
        "zero_length_bonds",
        "count",
        "bonds of length 0, left out",
        |s| json!(s.a().steinhardt.zero_length_bonds),
    ),
    json_only("normalisation", "text", "normalisation of q_l", |s| {
        json!(s.a().steinhardt.normalisation)
    }),
];

/// Per order l (object `q{l}` in `steinhardt`, columns `q{l}_…`).
pub const ORDER: &[Field] = &[
    charted(
        column("mean", "mean", "1", "mean over particles with neighbours of q_l(i) = sqrt(4π/(2l+1) Σ_m |q_lm(i)|²), q_lm(i) = mean of Y_lm over i's bonds (Steinhardt et al. 1983)", |s| opt(s.o().mean)),
        "mean per-particle Q{l}, neighbours {q_neighbours}",
        Some("Mean Q{l}"),
    ),
    charted(
        column("averaged_mean", "averaged_mean", "1", "mean of the Lechner–Dellago q̄_l(i), from q_lm averaged over i and its neighbours (Lechner & Dellago 2008)", |s| opt(s.o().averaged_mean)),
        "mean Lechner–Dellago Q̄{l}, neighbours {q_neighbours}",
        Some("Mean Lechner–Dellago Q̄{l}"),
    ),
    charted(
        column("global", "global", "1", "Q_l from q_lm summed over every bond of the frame", |s| opt(s.o().global)),
        "global Q{l}, neighbours {q_neighbours}",
        Some("Global Q{l}"),
    ),
    charted(
        column("w_mean", "w_mean", "1", "mean of the normalised invariant ŵ_l(i) (Wigner 3j), when asked for", |s| opt(s.o().w_mean)),
        "mean ŵ{l}, neighbours {q_neighbours}",
        Some("Mean ŵ{l}"),
    ),
    column("undefined", "undefined", "count", "particles with no neighbour (no q_l)", |s| json!(s.o().undefined)),
    only(When::Sampled, column("mean_se", "mean_se", "1", "standard error of mean (as z_mean_se, over the sampled particles with neighbours); with ‹centres› averaged_mean and averaged_w_mean are not computed (they need every neighbour's complete bonds)", |s| {
        let l = s.o().l;
        opt(sample(s).q_mean_se.iter().find(|(k, _)| *k == l).and_then(|x| x.1))
    })),
    only(When::Wigner, charted(
        column("averaged_w_mean", "averaged_w_mean", "1", "mean of ŵ_l(i) computed from the Lechner–Dellago averaged q̄_lm(i) (with ‹w›)", |s| opt(s.o().averaged_w_mean)),
        "mean averaged ŵ̄{l}, neighbours {q_neighbours}",
        None,
    )),
];

/// The groups of a frame's record, in metrics.csv column order.
pub const GROUPS: &[Group] = &[
    Group {
        key: None,
        fields: FRAME,
        per_order: false,
    },
    Group {
        key: Some("region"),
        fields: REGION,
        per_order: false,
    },
    Group {
        key: Some("rdf"),
        fields: RDF,
        per_order: false,
    },
    Group {
        key: Some("contacts"),
        fields: CONTACTS,
        per_order: false,
    },
    Group {
        key: Some("steinhardt"),
        fields: STEINHARDT,
        per_order: false,
    },
    Group {
        key: Some("steinhardt"),
        fields: ORDER,
        per_order: true,
    },
    Group {
        key: Some("voronoi"),
        fields: VORONOI,
        per_order: false,
    },
    Group {
        key: Some("xi"),
        fields: XI,
        per_order: false,
    },
    Group {
        key: Some("fabric"),
        fields: FABRIC,
        per_order: false,
    },
    Group {
        key: Some("load"),
        fields: LOAD,
        per_order: false,
    },
];

/// The fields present for the source (a bare g(r) has only fields that are always there, and
/// a subsampled one its standard errors).
fn object(fields: &[Field], s: &Source<'_>) -> Map<String, Value> {
    fields
        .iter()
        .filter(|f| {
            f.when == When::Always
                || s.analysis.is_some_and(|a| f.when.present(a))
                || (f.when == When::Sampled && s.rdf.sample.is_some())
                || (f.when == When::Single && s.rdf.rounding.is_some())
        })
        .map(|f| (f.key.to_string(), (f.read)(s)))
        .collect()
}

/// g(r)'s JSON object (a frame's `rdf`, or `combined_rdf` for frames summed).
pub fn rdf_json(r: &Rdf) -> Value {
    let m = r.metrics();
    let s = Source {
        index: 0,
        analysis: None,
        rdf: r,
        rdf_metrics: &m,
        order: None,
    };
    Value::Object(object(RDF, &s))
}

/// The JSON record of frame `index`: every field of [`GROUPS`].
pub fn frame_json(index: usize, a: &FrameAnalysis) -> Value {
    let s = Source::frame(index, a);
    let mut top = Map::new();
    for g in GROUPS {
        let target = match g.key {
            None => &mut top,
            Some(k) => top
                .entry(k)
                .or_insert_with(|| Value::Object(Map::new()))
                .as_object_mut()
                .expect("group objects"),
        };
        if g.per_order {
            for o in &a.steinhardt.orders {
                let so = Source {
                    order: Some(o),
                    ..Source::frame(index, a)
                };
                target.insert(format!("q{}", o.l), Value::Object(object(g.fields, &so)));
            }
        } else {
            target.extend(object(g.fields, &s));
        }
    }
    // An optional group whose analysis did not run leaves no empty object behind.
    top.retain(|_, v| !v.as_object().is_some_and(|o| o.is_empty()));
    Value::Object(top)
}

/// One metrics.csv column: a field, and the order l of a per-order field.
#[derive(Clone, Copy)]
pub struct Column {
    pub group: &'static Group,
    pub field: &'static Field,
    pub l: Option<usize>,
}

impl Column {
    pub fn name(&self) -> String {
        let c = self.field.column.expect("columns have a column name");
        match self.l {
            Some(l) => format!("q{l}_{c}"),
            None => c.to_string(),
        }
    }

    /// The value in a frame's JSON record (from [`frame_json`], or a summary.json on disk).
    pub fn lookup<'v>(&self, record: &'v Value) -> &'v Value {
        let mut v = record;
        if let Some(k) = self.group.key {
            v = &v[k];
        }
        if let Some(l) = self.l {
            v = &v[format!("q{l}")];
        }
        &v[self.field.key]
    }

    /// The value read off a frame's analysis (null when the order or analysis was not computed).
    pub fn read(&self, a: &FrameAnalysis) -> Value {
        if !self.field.when.present(a) {
            return Value::Null;
        }
        let mut s = Source::frame(0, a);
        if let Some(l) = self.l {
            match a.steinhardt.orders.iter().find(|o| o.l == l) {
                Some(o) => s.order = Some(o),
                None => return Value::Null,
            }
        }
        (self.field.read)(&s)
    }

    /// The value as a number (NaN when undefined or not numeric).
    pub fn number(&self, a: &FrameAnalysis) -> f64 {
        self.read(a).as_f64().unwrap_or(f64::NAN)
    }

    /// The chart axis label, with `{column}` filled by `setting(column)`.
    pub fn label(&self, setting: &dyn Fn(&str) -> String) -> Option<String> {
        self.field.label.map(|t| self.fill(t, setting))
    }

    pub fn title(&self) -> Option<String> {
        self.field.title.map(|t| self.fill(t, &|c| c.to_string()))
    }

    fn fill(&self, template: &str, setting: &dyn Fn(&str) -> String) -> String {
        let mut out = String::new();
        let mut rest = template;
        while let Some(open) = rest.find('{') {
            out.push_str(&rest[..open]);
            let close = rest[open..].find('}').expect("closed placeholder") + open;
            let key = &rest[open + 1..close];
            match (key, self.l) {
                ("l", Some(l)) => out.push_str(&l.to_string()),
                _ => out.push_str(&setting(key)),
            }
            rest = &rest[close + 1..];
        }
        out.push_str(rest);
        out
    }
}

/// The metrics.csv columns of a run's layout, in order.
pub fn columns(layout: &Layout) -> Vec<Column> {
    let mut out = Vec::new();
    for g in GROUPS {
        let orders: Vec<Option<usize>> = if g.per_order {
            layout.ls.iter().map(|&l| Some(l)).collect()
        } else {
            vec![None]
        };
        for l in orders {
            for f in g
                .fields
                .iter()
                .filter(|f| f.column.is_some() && layout.has(f.when))
            {
                out.push(Column {
                    group: g,
                    field: f,
                    l,
                });
            }
        }
    }
    out
}

/// A metrics.csv column named in code. Code outside this file holds these handles and never
/// a column's name as text, so that a metric is renamed in one place; a test looks for the
/// names written out anywhere else, and another checks that every handle names a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Metric {
    column: &'static str,
    /// The order l of a per-order column (`q{l}_{column}`); `None` for the others.
    order: Option<usize>,
    per_order: bool,
}

impl Metric {
    const fn plain(column: &'static str) -> Metric {
        Metric {
            column,
            order: None,
            per_order: false,
        }
    }

    const fn per_order(column: &'static str) -> Metric {
        Metric {
            column,
            order: None,
            per_order: true,
        }
    }

    /// This per-order metric's column for order `l` (`Q_MEAN.of_order(6)` is `q6_mean`).
    pub const fn of_order(self, l: usize) -> Metric {
        assert!(self.per_order, "only per-order metrics have orders");
        Metric {
            order: Some(l),
            ..self
        }
    }

    /// The name of a column that has no order, where a `&'static str` is needed.
    pub const fn as_str(self) -> &'static str {
        assert!(
            !self.per_order,
            "a per-order column's name depends on its order: use name()"
        );
        self.column
    }

    /// The column's name in metrics.csv (and in charts' and tables' column lists).
    pub fn name(self) -> String {
        match (self.per_order, self.order) {
            (true, Some(l)) => format!("q{l}_{}", self.column),
            (true, None) => panic!("{}: a per-order metric needs its order", self.column),
            (false, _) => self.column.to_string(),
        }
    }

    /// Its column in the tables above.
    pub fn column(self) -> Column {
        column_named(&self.name()).expect("every handle names a column (tested)")
    }
}

/// The handles of the metrics code names: the tables, charts and checks that pick some.
pub mod metric {
    use super::Metric;
    pub const PHI_NOMINAL: Metric = Metric::plain("phi_nominal");
    pub const PEAK_G: Metric = Metric::plain("peak_g");
    pub const PEAK_R_OVER_D: Metric = Metric::plain("peak_r_over_d");
    pub const FIRST_MIN_R_OVER_D: Metric = Metric::plain("first_min_r_over_d");
    pub const CN_FIRST_MIN: Metric = Metric::plain("cn_first_min");
    pub const RDF_R_MAX_OVER_D: Metric = Metric::plain("rdf_r_max_over_d");
    pub const RDF_DR_OVER_D: Metric = Metric::plain("rdf_dr_over_d");
    pub const RDF_REGION: Metric = Metric::plain("rdf_region");
    pub const Z_MEAN: Metric = Metric::plain("z_mean");
    pub const MEAN_OVERLAP_OVER_D: Metric = Metric::plain("mean_overlap_over_d");
    pub const MAX_OVERLAP_OVER_D: Metric = Metric::plain("max_overlap_over_d");
    pub const CONTACT_TOLERANCE: Metric = Metric::plain("contact_tolerance");
    pub const Z_NON_RATTLER: Metric = Metric::plain("z_non_rattler");
    pub const RATTLER_FRACTION: Metric = Metric::plain("rattler_fraction");
    pub const FABRIC_ANISOTROPY: Metric = Metric::plain("fabric_anisotropy");
    pub const PRESSURE: Metric = Metric::plain("pressure");
    pub const Q_OVER_P: Metric = Metric::plain("q_over_p");
    pub const Q_NEIGHBOURS: Metric = Metric::plain("q_neighbours");
    pub const Q_CUTOFF_OVER_D: Metric = Metric::plain("q_cutoff_over_d");
    pub const REGION: Metric = Metric::plain("region");
    pub const REGION_PHI: Metric = Metric::plain("region_phi");
    pub const PHI_VORONOI: Metric = Metric::plain("phi_voronoi");
    pub const LOCAL_PHI_MEAN: Metric = Metric::plain("local_phi_mean");
    pub const LOCAL_PHI_SD: Metric = Metric::plain("local_phi_sd");
    pub const K_GAMMA: Metric = Metric::plain("k_gamma");
    pub const XI_PEAK_G: Metric = Metric::plain("xi_peak_g");
    pub const XI_CN_FIRST_MIN: Metric = Metric::plain("xi_cn_first_min");
    /// Per order: `q{l}_mean`, `q{l}_global`.
    pub const Q_MEAN: Metric = Metric::per_order("mean");
    pub const Q_GLOBAL: Metric = Metric::per_order("global");
    /// Every handle, for the test that each names a column.
    pub const ALL: &[Metric] = &[
        PHI_NOMINAL,
        PEAK_G,
        PEAK_R_OVER_D,
        FIRST_MIN_R_OVER_D,
        CN_FIRST_MIN,
        RDF_R_MAX_OVER_D,
        RDF_DR_OVER_D,
        RDF_REGION,
        Z_MEAN,
        MEAN_OVERLAP_OVER_D,
        MAX_OVERLAP_OVER_D,
        CONTACT_TOLERANCE,
        Z_NON_RATTLER,
        RATTLER_FRACTION,
        FABRIC_ANISOTROPY,
        PRESSURE,
        Q_OVER_P,
        Q_NEIGHBOURS,
        Q_CUTOFF_OVER_D,
        REGION,
        REGION_PHI,
        PHI_VORONOI,
        LOCAL_PHI_MEAN,
        LOCAL_PHI_SD,
        K_GAMMA,
        XI_PEAK_G,
        XI_CN_FIRST_MIN,
        Q_MEAN.of_order(6),
        Q_GLOBAL.of_order(6),
    ];
}

/// The column called `name` (per-order names `q{l}_…` for any l).
pub fn column_named(name: &str) -> Option<Column> {
    let l = name
        .strip_prefix('q')
        .and_then(|r| r.split_once('_'))
        .and_then(|(l, _)| l.parse::<usize>().ok());
    let ls: Vec<usize> = l.into_iter().collect();
    columns(&Layout::everything(&ls))
        .into_iter()
        .find(|c| c.name() == name)
}

/// The metric columns of metrics.csv (after any leading columns a caller adds).
pub fn metrics_header(layout: &Layout) -> Vec<String> {
    columns(layout).iter().map(Column::name).collect()
}

/// A CSV cell of a JSON value: empty for null, text unquoted, numbers as JSON writes them.
pub fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// One frame's metric cells, matching [`metrics_header`]; `record` is a [`frame_json`] record.
pub fn metrics_row(record: &Value, layout: &Layout) -> Vec<String> {
    columns(layout)
        .iter()
        .map(|c| cell(c.lookup(record)))
        .collect()
}

/// A per-particle column (particles.csv, the Python `Analysis.particles`), in file order.
pub struct ParticleColumn {
    /// Column name; per-order columns put the order after it (`q6`, `avg_q6`, `w6`).
    pub name: &'static str,
    pub per_order: bool,
    pub unit: &'static str,
    pub definition: &'static str,
    /// Only with `--positions` (x, y, z) or `--w` (ŵ_l).
    pub when: ParticleOption,
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub enum ParticleOption {
    Always,
    Positions,
    Wigner,
    Region,
    Rattlers,
    Voronoi,
    Load,
}

/// The per-particle columns, in particles.csv order (after its leading `frame`).
pub const PARTICLES: &[ParticleColumn] = &[
    ParticleColumn {
        name: "id",
        per_order: false,
        unit: "count",
        definition: "particle id (1, 2, … in file order when the file has none)",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "type",
        per_order: false,
        unit: "count",
        definition: "particle type (empty when the file has none)",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "x",
        per_order: false,
        unit: "file length",
        definition: "centre as analysed (wrapped into the box along periodic axes)",
        when: ParticleOption::Positions,
    },
    ParticleColumn {
        name: "y",
        per_order: false,
        unit: "file length",
        definition: "centre as analysed",
        when: ParticleOption::Positions,
    },
    ParticleColumn {
        name: "z",
        per_order: false,
        unit: "file length",
        definition: "centre as analysed",
        when: ParticleOption::Positions,
    },
    ParticleColumn {
        name: "radius",
        per_order: false,
        unit: "file length",
        definition: "radius r_i",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "contacts",
        per_order: false,
        unit: "count",
        definition: "particles j with |r_ij| <= (r_i + r_j)(1 + tolerance)",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "neighbours",
        per_order: false,
        unit: "count",
        definition: "bonds of the Steinhardt neighbour rule",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "q",
        per_order: true,
        unit: "1",
        definition: "q_l(i) (empty: no neighbours)",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "avg_q",
        per_order: true,
        unit: "1",
        definition: "Lechner–Dellago q̄_l(i)",
        when: ParticleOption::Always,
    },
    ParticleColumn {
        name: "w",
        per_order: true,
        unit: "1",
        definition: "normalised invariant ŵ_l(i)",
        when: ParticleOption::Wigner,
    },
    ParticleColumn {
        name: "avg_w",
        per_order: true,
        unit: "1",
        definition: "ŵ_l(i) of the Lechner–Dellago averaged q̄_lm(i)",
        when: ParticleOption::Wigner,
    },
    ParticleColumn {
        name: "in_region",
        per_order: false,
        unit: "0/1",
        definition: "1 when the centre lies in the region of interest (the frame's metrics are over these)",
        when: ParticleOption::Region,
    },
    ParticleColumn {
        name: "rattler",
        per_order: false,
        unit: "0/1",
        definition: "1 for a rattler: removed by the recursive removal of particles with fewer than z_min contacts",
        when: ParticleOption::Rattlers,
    },
    ParticleColumn {
        name: "voronoi_volume",
        per_order: false,
        unit: "file length^3",
        definition: "volume V_i of the radical Voronoi cell",
        when: ParticleOption::Voronoi,
    },
    ParticleColumn {
        name: "local_phi",
        per_order: false,
        unit: "1",
        definition: "local packing fraction 4/3 pi r_i^3 / V_i",
        when: ParticleOption::Voronoi,
    },
    ParticleColumn {
        name: "voronoi_faces",
        per_order: false,
        unit: "count",
        definition: "faces of the cell (box faces included)",
        when: ParticleOption::Voronoi,
    },
    ParticleColumn {
        name: "voronoi_area",
        per_order: false,
        unit: "file length^2",
        definition: "surface area of the cell",
        when: ParticleOption::Voronoi,
    },
    ParticleColumn {
        name: "wall_cell",
        per_order: false,
        unit: "0/1",
        definition: "1 when a non-periodic box face clipped the cell (left out of phi_voronoi)",
        when: ParticleOption::Voronoi,
    },
    ParticleColumn {
        name: "surface_cell",
        per_order: false,
        unit: "0/1",
        definition: "1 when the cell, unclipped, reaches farther than surface_reach from its particle: open at a free surface (left out of phi_voronoi)",
        when: ParticleOption::Voronoi,
    },
    ParticleColumn {
        name: "sigma1",
        per_order: false,
        unit: "file force / file length^2",
        definition: "most compressive principal stress of the particle, (1/V_p) sum over its contacts of r_p n (x) f (symmetrised), V_p its radical Voronoi cell's volume with ‹voronoi› (every particle's cell), else its sphere's (the summary's load.particle_volume says which), n from the partner's centre to its own, f the force on it (a contact file's forces)",
        when: ParticleOption::Load,
    },
    ParticleColumn {
        name: "chain",
        per_order: false,
        unit: "count",
        definition: "the particle's force chain (Peters et al. 2005), numbered from 1 in particle order; 0 for none",
        when: ParticleOption::Load,
    },
];

/// The per-particle column names of a run's layout, with the optional ones asked for.
pub fn particle_columns(layout: &Layout, wigner: bool, positions: bool) -> Vec<String> {
    let ls = &layout.ls;
    let mut out = Vec::new();
    for c in PARTICLES {
        let wanted = match c.when {
            ParticleOption::Always => true,
            ParticleOption::Positions => positions,
            ParticleOption::Wigner => wigner,
            ParticleOption::Region => layout.region,
            ParticleOption::Rattlers => layout.rattlers,
            ParticleOption::Voronoi => layout.voronoi,
            ParticleOption::Load => layout.load,
        };
        if !wanted {
            continue;
        }
        if c.per_order {
            out.extend(ls.iter().map(|l| format!("{}{l}", c.name)));
        } else {
            out.push(c.name.to_string());
        }
    }
    out
}

/// `granpack metrics`: every field with its unit and definition, as a Markdown table.
/// A definition as the text of a Markdown table cell: `|` would end the cell and `<` open an
/// HTML tag (`2 <r>`), so both are escaped with a backslash.
fn markdown_cell(text: &str) -> String {
    text.replace('|', "\\|").replace('<', "\\<")
}

pub fn markdown() -> String {
    let mut s =
        String::from("| JSON key | metrics.csv column | unit | definition |\n|---|---|---|---|\n");
    for g in GROUPS {
        for f in g.fields {
            let key = match (g.key, g.per_order) {
                (None, _) => f.key.to_string(),
                (Some(k), false) => format!("{k}.{}", f.key),
                (Some(k), true) => format!("{k}.q{{l}}.{}", f.key),
            };
            let col = match (f.column, g.per_order) {
                (Some(c), true) => format!("`q{{l}}_{c}`"),
                (Some(c), false) => format!("`{c}`"),
                (None, _) => "–".into(),
            };
            let with = match f.when {
                When::Always => "",
                When::Region => " (with `‹region›`)",
                When::Voronoi => " (with `‹voronoi›`)",
                When::Rattlers => " (with `‹rattlers›`)",
                When::Fabric => " (with `‹fabric›`)",
                When::Load => " (with `‹contacts›`)",
                When::Walls => " (with `‹walls›`)",
                When::Profile => " (with `‹profile›`)",
                When::Xi => " (with `‹rdf_variable=xi›`)",
                When::SizeClasses => " (with `‹size_classes›`)",
                When::Wigner => " (with `‹w›`)",
                When::Warnings => " (when there are any)",
                When::Sampled => " (with `‹centres›`)",
                When::Single => " (with `‹sweep_precision=f32›` or `f32-exact`)",
            };
            s += &format!(
                "| `{key}` | {col} | {} | {}{with} |\n",
                f.unit,
                markdown_cell(f.definition)
            );
        }
    }
    s += "\nPer particle (particles.csv, after `frame`; Python `Analysis.particles`):\n\n";
    s += "| column | unit | definition |\n|---|---|---|\n";
    for c in PARTICLES {
        let name = if c.per_order {
            format!("{}{{l}}", c.name)
        } else {
            c.name.to_string()
        };
        let when = match c.when {
            ParticleOption::Always => "",
            ParticleOption::Positions => " (with `‹positions›`)",
            ParticleOption::Wigner => " (with `‹w›`)",
            ParticleOption::Region => " (with `‹region›`)",
            ParticleOption::Rattlers => " (with `‹rattlers›`)",
            ParticleOption::Load => " (with `‹contacts›`)",
            ParticleOption::Voronoi => " (with `‹voronoi›`)",
        };
        s += &format!(
            "| `{name}` | {} | {}{when} |\n",
            c.unit,
            markdown_cell(c.definition)
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_metric_handle_names_a_column() {
        for m in metric::ALL {
            assert!(column_named(&m.name()).is_some(), "{m:?}");
        }
        assert_eq!(metric::Q_MEAN.of_order(4).name(), "q4_mean");
    }

    #[test]
    fn column_names_are_unique_and_found_by_name() {
        let names = metrics_header(&Layout::everything(&[4, 6]));
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "{names:?}");
        for n in &names {
            assert_eq!(&column_named(n).expect(n).name(), n);
        }
        assert!(column_named("q12_mean").is_some());
        assert!(column_named("nonsense").is_none());
    }

    #[test]
    fn labels_fill_settings_and_orders() {
        let c = column_named("q8_averaged_mean").unwrap();
        let label = c.label(&|k| format!("<{k}>")).unwrap();
        assert_eq!(label, "mean Lechner–Dellago Q̄8, neighbours <q_neighbours>");
        assert_eq!(column_named("q6_mean").unwrap().title().unwrap(), "Mean Q6");
    }
}
