//! Radial distribution function g(r) and what is read off it.
//!
//! g(r_k) = H_k / (N_c · ρ_nb · V_k), where H_k counts ordered (centre, neighbour) pairs with
//! distance in bin k, V_k = (4π/3)(r_hi³ − r_lo³) is the exact shell volume, N_c the number of
//! centres and ρ_nb = (N_c / V_c)·(N − 1)/N the density of *other* particles seen from a centre
//! (V_c the region holding the centres). In a periodic box N_c = N and V_c = V, so
//! N_c·ρ_nb = N(N−1)/V: the normalisation of MDAnalysis' `InterRDF` with `exclusion_block=(1,1)`,
//! under which an ideal gas gives g = 1 for any N (no N/(N−1) bias, docs/reference.md §6).
//!
//! Along non-periodic axes only particles at least r_max inside both faces are centres (their
//! neighbours come from all particles), and V_c is that inner box, so walls do not bias g(r).
//!
//! With a region of interest (`--region`), the centres are the particles at least r_max inside
//! the region and ρ_nb = (N_R − 1)/V_R, N_R the particles in the region and V_R its volume: the
//! density of the packing the region holds, not of the box around it.
//!
//! Coordination number: CN = 4πρ_nb ∫₀^{r_c} r² g(r) dr = (Σ_{k ≤ k_min} H_k)/N_c
//! (docs/reference.md §1.2: ρ belongs in it), with r_c the upper edge of the first-minimum bin. It is
//! computed from the raw counts, so it equals the mean number of neighbours closer than r_c.

use super::Length;
use crate::frame::Frame;
use crate::neighbours::{Neighbours, Precision, RoundingTally, ShortPairs};
use crate::setting::Setting;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the bins are set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Bins {
    Width(Length),
    Count(usize),
}

/// g(r) settings; lengths may be in mean diameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RdfSettings {
    pub r_max: Length,
    pub bins: Bins,
    /// A random subset of the centres (`--centres`), or all of them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centres: Option<CentreSample>,
    /// Arithmetic of the pair sweep's distances (`--sweep-precision`).
    pub precision: Precision,
    /// How the faces of a box with walls or of a region are handled.
    #[serde(skip_serializing_if = "EdgeCorrection::is_isotropic")]
    pub edge: EdgeCorrection,
}

pub use super::edge::EdgeCorrection;

/// How many of the eligible centres a subsampled g(r) uses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum SampleSize {
    /// A fraction in (0, 1].
    Fraction(f64),
    /// A number of centres (all of them when there are fewer).
    Count(u64),
    /// The smallest share whose stated relative errors are at most this (`--fast`; chosen by
    /// [`crate::analysis::fast`] before any sweep).
    ErrorBelow(f64),
}

/// `--centres F`: g(r) from a seeded random subset of its centres, neighbours from all
/// particles, with bootstrap standard errors of what is read off it ([`Rdf::errors`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CentreSample {
    pub size: SampleSize,
    pub seed: u64,
}

/// The histogram of the centres dealt into error groups (`group`: each point's group, or
/// none), summed over the groups, with the short pairs of `short`, the per-group counts that
/// the standard errors need, and the f32 rounding tally. `sweep` is (r_max, bins, precision).
fn sampled_counts(
    nb: &Neighbours,
    group: &[Option<u16>],
    eligible: u64,
    short: Option<ShortPairs<'_>>,
    (r_max, nbins, precision): (f64, usize, Precision),
) -> (Vec<u64>, Vec<[u32; 2]>, RdfSample, RoundingTally) {
    let (group_counts, pairs, rounding) = crate::neighbours::centre_sweep(
        nb.points(),
        group,
        SAMPLE_GROUPS,
        short,
        0.0,
        r_max,
        nbins,
        precision,
    );
    let mut counts = vec![0u64; nbins];
    for h in &group_counts {
        for (c, x) in counts.iter_mut().zip(h) {
            *c += x;
        }
    }
    let mut group_centres = vec![0u64; SAMPLE_GROUPS];
    for g in group.iter().flatten() {
        group_centres[*g as usize] += 1;
    }
    let sample = RdfSample {
        eligible,
        group_centres,
        group_counts,
    };
    (counts, pairs, sample, rounding)
}

/// The subsample of centres: m of the eligible particles (weight 1) in file order, drawn by a
/// partial Fisher–Yates shuffle on a ChaCha8 stream of `seed` (so the choice depends on the seed and the file, not on the thread
/// count or the layer's point order), the first m taken and dealt round-robin into the
/// [`SAMPLE_GROUPS`] groups of the error estimate. Returns each point's group (None: not a centre) and m.
fn sample_centres(
    nb: &Neighbours,
    weight: &[u8],
    cs: CentreSample,
    particles: usize,
) -> (Vec<Option<u16>>, u64) {
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    let mut point_of = vec![usize::MAX; particles];
    for (p, &w) in weight.iter().enumerate() {
        if w > 0 {
            point_of[nb.origin(p)] = p;
        }
    }
    let mut eligible: Vec<usize> = (0..particles)
        .filter(|&i| point_of[i] != usize::MAX)
        .collect();
    let m = cs.size.of(eligible.len() as u64) as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cs.seed);
    // m draws, not a shuffle of all: O(m).
    let (chosen, _) = eligible.partial_shuffle(&mut rng, m);
    let mut group = vec![None; weight.len()];
    for (k, &i) in chosen.iter().enumerate() {
        group[point_of[i]] = Some((k % SAMPLE_GROUPS) as u16);
    }
    (group, m as u64)
}

/// The particle metrics' sample under `--centres` (contacts, Z, q_l): of the particles for
/// which `member(i)` holds (all, or a region's), the same share as g(r) takes of its centres,
/// by the same seeded shuffle (so in a periodic box without a region, the same particles as
/// the g(r) centres). Returns a flag per point of the layer (1: a sampled real particle) and the
/// number sampled and eligible.
pub fn sample_members(
    nb: &Neighbours,
    cs: CentreSample,
    particles: usize,
    member: impl Fn(usize) -> bool + Sync,
) -> (Vec<u8>, u64, u64) {
    let weight: Vec<u8> = (0..nb.point_count())
        .into_par_iter()
        .map(|p| (nb.is_real(p) && member(nb.origin(p))) as u8)
        .collect();
    let eligible = weight.iter().map(|&w| w as u64).sum::<u64>();
    if eligible == 0 {
        return (weight, 0, 0);
    }
    let (group, m) = sample_centres(nb, &weight, cs, particles);
    (
        group.iter().map(|g| g.is_some() as u8).collect(),
        m,
        eligible,
    )
}

/// Replicates of the bootstrap of [`Rdf::errors`].
pub const BOOTSTRAP_REPLICATES: usize = 400;
/// Seed of the bootstrap's own random stream (fixed: an error is a function of the sample).
const BOOTSTRAP_SEED: u64 = 0x6772_616e_7061_636b;

/// Groups the centres of a subsampled g(r) are dealt into for its error ([`Rdf::errors`]).
pub const SAMPLE_GROUPS: usize = 20;

impl std::str::FromStr for SampleSize {
    type Err = String;
    /// `0.1` (a fraction, ≤ 1) or `20000` (a count, a whole number > 1).
    fn from_str(s: &str) -> Result<Self, String> {
        let v: f64 = s.trim().parse().map_err(|_| {
            format!(
                "{}: expected a fraction in (0, 1] or a count",
                Setting::Centres.with(format_args!("'{s}'"))
            )
        })?;
        if v > 0.0 && v <= 1.0 {
            Ok(SampleSize::Fraction(v))
        } else if v > 1.0 && v.fract() == 0.0 && v < 1e15 {
            Ok(SampleSize::Count(v as u64))
        } else {
            Err(format!(
                "{}: expected a fraction in (0, 1] or a whole number of centres",
                Setting::Centres.with(format_args!("'{s}'"))
            ))
        }
    }
}

impl SampleSize {
    /// Centres taken out of `eligible`.
    pub fn of(self, eligible: u64) -> u64 {
        match self {
            SampleSize::Fraction(f) => ((f * eligible as f64).round() as u64).clamp(1, eligible),
            SampleSize::Count(c) => c.min(eligible),
            // Resolved to a fraction before the sweep; all centres is the safe reading.
            SampleSize::ErrorBelow(_) => eligible,
        }
    }
}

/// What a subsampled g(r) keeps for its error: each group's counts and centres, and
/// the number of centres it was drawn from (summed over frames).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RdfSample {
    pub eligible: u64,
    pub group_centres: Vec<u64>,
    pub group_counts: Vec<Vec<u64>>,
}

/// Standard errors of the numbers read off a subsampled g(r), as an estimate of the g(r) of all
/// its eligible centres.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RdfErrors {
    pub peak_g: f64,
    pub peak_r_over_d: f64,
    pub first_min_g: f64,
    pub first_min_r_over_d: f64,
    pub cn_first_min: f64,
    /// Centres used over centres eligible.
    pub fraction: f64,
}

impl Default for RdfSettings {
    fn default() -> Self {
        RdfSettings {
            r_max: Length::Diameters(3.0),
            bins: Bins::Width(Length::Diameters(0.01)),
            centres: None,
            precision: Precision::F64,
            edge: EdgeCorrection::Isotropic,
        }
    }
}

/// The region whose particles served as centres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CentreRegion {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    pub volume: f64,
    pub description: String,
}

/// A region of interest as g(r) uses it: centres at least r_max inside, and the density of the
/// region's own particles.
pub struct RegionCentres<'a> {
    pub region: &'a super::region::Resolved,
    /// As given, for the description.
    pub name: String,
    /// Particles whose centres lie in the region.
    pub particles: usize,
}

/// Binned pair counts and their ideal-gas normalisation; sums over frames by [`Rdf::add`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Rdf {
    /// Upper end of the range (file units); the range is [0, r_max).
    pub r_max: f64,
    pub dr: f64,
    /// Mean diameter used for r/d (averaged over frames when frames are added).
    pub mean_diameter: f64,
    /// Ordered (centre, neighbour) pair counts per bin.
    pub counts: Vec<u64>,
    /// Ideal-gas expectation of `counts` per bin: N_c · ρ_nb · V_k (summed over frames); in a
    /// window with the edge correction, N(N − 1)/|W|² · ∫_bin 4πr² γ̄_W(r) dr.
    pub ideal: Vec<f64>,
    /// With the edge correction: the bulk expectation N(N − 1)/|W| · V_k, which turns g back
    /// into neighbours per centre ([`Rdf::running_coordination`]); None where it is `ideal`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shells: Option<Vec<f64>>,
    /// Number of centres (summed over frames).
    pub centres: u64,
    pub frames: usize,
    pub region: CentreRegion,
    /// With `--centres`: the groups of its error estimate (see [`Rdf::errors`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<RdfSample>,
    /// With an f32 sweep: its precision and what rounding did (summed over frames).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounding: Option<SweepRounding>,
}

/// An f32 pair sweep's precision and its [`RoundingTally`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SweepRounding {
    pub precision: Precision,
    pub tally: RoundingTally,
}

/// Numbers read off g(r), located on g smoothed over 0.05 d ([`Rdf::smoothed_g`]) so that
/// bin noise cannot fake a minimum. The peak is the highest *raw* bin within the first run of
/// smoothed g above 1 (the contact peak; the global maximum if g never exceeds 1). The first
/// minimum is the lowest smoothed bin between the peak and the first later bin where smoothed g
/// climbs back above 1 after having dropped below 1 (or r_max); a run of equal lowest values
/// reports its middle bin; `first_min_g` is the smoothed value there.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RdfMetrics {
    pub peak_g: f64,
    pub peak_r: f64,
    pub peak_r_over_d: f64,
    pub first_min_g: f64,
    pub first_min_r: f64,
    pub first_min_r_over_d: f64,
    /// CN by ∫g to the upper edge of the first-minimum bin.
    pub cn_first_min: f64,
    /// That upper edge, r_c (file units) and r_c/d.
    pub cn_cutoff_r: f64,
    pub cn_cutoff_r_over_d: f64,
}

/// Width of the running mean that locates the peak and the first minimum, in mean diameters.
pub const SMOOTHING_WIDTH_D: f64 = 0.05;

/// The odd whole number closest to `width_bins` (at least 1; ties go to the smaller).
fn smoothing_bins(width_bins: f64) -> usize {
    if !(width_bins > 1.0) {
        return 1;
    }
    // Odd numbers 2k+1: the closest has k = round((w - 1)/2), ties (w even) rounded down.
    let k = ((width_bins - 1.0) / 2.0 - 1e-9).round().max(0.0);
    if k > 1e7 {
        return 2 * 10_000_000 + 1;
    }
    2 * k as usize + 1
}

/// The particles that serve as centres of a pair histogram reaching `reach`, and the density
/// it is normalised with.
pub struct CentreSelection {
    pub inside: Box<dyn Fn(&[f64; 3]) -> bool + Sync>,
    /// V_c (file length units³).
    pub volume: f64,
    pub description: String,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// ρ_nb when a region fixes it; otherwise (N_c / V_c)(N − 1)/N from the centres counted.
    pub density: Option<f64>,
}

impl CentreSelection {
    /// Without a region: every particle along periodic axes, and those at least `reach` inside
    /// both faces along the others; with one: those at least `reach` inside it.
    pub fn new(
        frame: &Frame,
        reach: f64,
        region: Option<&RegionCentres>,
    ) -> Result<CentreSelection, String> {
        let b = &frame.simbox;
        if let Some(reg) = region {
            let inner = reg.region.shrunk(reach);
            if inner.is_empty() {
                return Err(format!(
                    "no point of the region {} lies {reach:.6e} (the histogram's reach) inside it; lower {} or {}",
                    reg.name,
                    Setting::Rmax,
                    Setting::XiMax
                ));
            }
            let (lo, hi) = inner.bounds();
            let volume = inner.volume();
            // The density of other particles seen from a centre: the region's particles over
            // its volume, less the centre itself.
            let rho = (reg.particles as f64 - 1.0).max(0.0) / reg.region.volume();
            return Ok(CentreSelection {
                inside: Box::new(move |p: &[f64; 3]| inner.contains(p)),
                volume,
                description: format!("centres at least r_max inside the region {}", reg.name),
                lo,
                hi,
                density: Some(rho),
            });
        }
        let mut lo = b.lo;
        let mut hi = b.hi;
        let mut walls = Vec::new();
        for a in 0..3 {
            if !b.periodic[a] {
                lo[a] += reach;
                hi[a] -= reach;
                walls.push(["x", "y", "z"][a]);
                if hi[a] <= lo[a] {
                    return Err(format!(
                        "box is {:.6e} long along non-periodic {}: no particle lies r_max = {reach:.6e} inside both faces; lower {}",
                        b.hi[a] - b.lo[a],
                        ["x", "y", "z"][a],
                        Setting::Rmax
                    ));
                }
            }
        }
        let volume = (0..3).map(|a| hi[a] - lo[a]).product::<f64>();
        let description = if walls.is_empty() {
            "whole periodic box".to_string()
        } else {
            format!(
                "centres at least r_max inside the non-periodic faces ({})",
                walls.join(", ")
            )
        };
        let periodic = b.periodic;
        Ok(CentreSelection {
            inside: Box::new(move |p: &[f64; 3]| {
                (0..3).all(|a| periodic[a] || (p[a] >= lo[a] && p[a] <= hi[a]))
            }),
            volume,
            description,
            lo,
            hi,
            density: None,
        })
    }

    /// ρ_nb for `centres` centres among `n` particles.
    pub fn rho_nb(&self, centres: u64, n: usize) -> f64 {
        let n = n as f64;
        self.density
            .unwrap_or(centres as f64 / self.volume * (n - 1.0) / n)
    }
}

impl Rdf {
    /// Resolves bins for a frame of mean diameter `d`; errors if the range is unusable.
    pub fn bins_for(settings: &RdfSettings, d: f64) -> Result<(f64, f64, usize), String> {
        let r_max = settings.r_max.resolve(d);
        let (dr, nbins) = match settings.bins {
            Bins::Count(n) if n > 0 => (r_max / n as f64, n),
            Bins::Count(_) => return Err(format!("{} must be at least 1", Setting::Bins)),
            Bins::Width(w) => {
                let width = w.resolve(d);
                if width > r_max {
                    return Err(format!(
                        "the g(r) bin width {w} is wider than the range r_max = {}: expected a width of at most r_max (a fraction of a diameter, e.g. 0.01d)",
                        settings.r_max
                    ));
                }
                let w = width;
                let n = (r_max / w).round().max(1.0) as usize;
                (r_max / n as f64, n)
            }
        };
        if nbins > 10_000_000 {
            return Err(format!("{nbins} bins is too many"));
        }
        Ok((r_max, dr, nbins))
    }

    /// Counts pairs of one frame on its neighbour layer (built with margin >= r_max).
    pub fn compute(frame: &Frame, nb: &Neighbours, settings: &RdfSettings) -> Result<Rdf, String> {
        Self::compute_with_pairs(frame, nb, settings, None, None, None).map(|(rdf, _)| rdf)
    }

    /// As [`Rdf::compute`], and in the same sweep over the pairs collects every pair of points
    /// closer than `short_cutoff` (inclusive; at most r_max) with a real particle at one end,
    /// as point indices for [`crate::neighbours::NeighbourList::from_pairs`]. With
    /// `--centres`, only the pairs with a point flagged in `bond_centres` at one end (see
    /// [`sample_members`]; required then): the lists built from them are complete for those
    /// particles alone.
    pub fn compute_with_pairs(
        frame: &Frame,
        nb: &Neighbours,
        settings: &RdfSettings,
        short_cutoff: Option<f64>,
        bond_centres: Option<&[u8]>,
        region: Option<&RegionCentres>,
    ) -> Result<(Rdf, Vec<[u32; 2]>), String> {
        let d = frame.mean_diameter();
        let (r_max, dr, nbins) = Self::bins_for(settings, d)?;
        if nb.margin() < r_max {
            return Err(format!(
                "neighbour layer margin {} below r_max {r_max}",
                nb.margin()
            ));
        }
        let window = region.map(|r| (r.region, r.name.as_str()));
        let sampled = settings.centres.is_some();
        if let Some(w) = super::edge::edge_window(frame, settings.edge, sampled, window) {
            return Self::compute_in_window(
                frame,
                nb,
                settings,
                short_cutoff,
                w,
                (r_max, dr, nbins),
            );
        }
        let sel = CentreSelection::new(frame, r_max, region)?;
        let weight: Vec<u8> = (0..nb.point_count())
            .into_par_iter()
            .map(|p| (nb.is_real(p) && (sel.inside)(&nb.points()[p])) as u8)
            .collect();
        let eligible = weight.iter().map(|&w| w as u64).sum::<u64>();
        if eligible == 0 {
            return Err(format!(
                "no particle lies in the centre region ({})",
                sel.description
            ));
        }
        let tally;
        let (counts, pairs, centres, sample) = match settings.centres {
            None => {
                let swept =
                    nb.pair_sweep(&weight, short_cutoff, 0.0, r_max, nbins, settings.precision);
                tally = swept.rounding;
                (swept.hist, swept.pairs, eligible, None)
            }
            Some(cs) => {
                // The bond pairs of the bond centres (all pairs of them: complete lists for
                // those centres) from the same sweep.
                let short = match (short_cutoff, bond_centres) {
                    (Some(c), Some(flags)) if c > 0.0 => Some(ShortPairs { flags, cutoff: c }),
                    (Some(c), None) if c > 0.0 => {
                        return Err(
                            "a subsampled g(r) collects the bonds of sampled centres only".into(),
                        )
                    }
                    _ => None,
                };
                let (group, taken) = sample_centres(nb, &weight, cs, frame.len());
                let (counts, pairs, sample, rounding) = sampled_counts(
                    nb,
                    &group,
                    eligible,
                    short,
                    (r_max, nbins, settings.precision),
                );
                tally = rounding;
                (counts, pairs, taken, Some(sample))
            }
        };
        // ρ_nb from every eligible centre (all particles' density), whichever were used.
        let rho_nb = sel.rho_nb(eligible, frame.len());
        let ideal = (0..nbins)
            .map(|k| {
                let (r0, r1) = (k as f64 * dr, (k + 1) as f64 * dr);
                centres as f64 * rho_nb * 4.0 / 3.0
                    * std::f64::consts::PI
                    * (r1.powi(3) - r0.powi(3))
            })
            .collect();
        Ok((
            Rdf {
                r_max,
                dr,
                mean_diameter: d,
                counts,
                ideal,
                centres,
                frames: 1,
                region: CentreRegion {
                    lo: sel.lo,
                    hi: sel.hi,
                    volume: sel.volume,
                    description: sel.description,
                },
                sample,
                rounding: (settings.precision != Precision::F64).then_some(SweepRounding {
                    precision: settings.precision,
                    tally,
                }),
                shells: None,
            },
            pairs,
        ))
    }

    /// The edge-corrected g(r) of the window `w`: every ordered pair of its particles counted,
    /// each bin normalised by N(N − 1)/|W|² ∫ 4πr² γ̄_W(r) dr. The bond pairs within
    /// `short_cutoff` come from the frame's own layer, as they do without a window.
    fn compute_in_window(
        frame: &Frame,
        nb: &Neighbours,
        settings: &RdfSettings,
        short_cutoff: Option<f64>,
        w: super::edge::EdgeWindow,
        (r_max, dr, nbins): (f64, f64, usize),
    ) -> Result<(Rdf, Vec<[u32; 2]>), String> {
        let own = match &w.members {
            Some(f) => Some(Neighbours::build(f, r_max).map_err(|e| e.to_string())?),
            None => None,
        };
        let layer = own.as_ref().unwrap_or(nb);
        let real = |l: &Neighbours| -> Vec<u8> {
            (0..l.point_count())
                .into_par_iter()
                .map(|p| l.is_real(p) as u8)
                .collect()
        };
        let short_here = if own.is_some() { None } else { short_cutoff };
        let swept = layer.pair_sweep(
            &real(layer),
            short_here,
            0.0,
            r_max,
            nbins,
            settings.precision,
        );
        let pairs = match (&own, short_cutoff) {
            (Some(_), Some(c)) => {
                nb.pair_sweep(&real(nb), Some(c), 0.0, c, 1, Precision::F64)
                    .pairs
            }
            _ => swept.pairs,
        };
        let (n, v) = (w.particles as f64, w.window.volume());
        let pair_density = n * (n - 1.0).max(0.0) / v;
        let covariances = w.corrected.then(|| w.window.shell_covariances(dr, nbins));
        let (ideal, shells): (Vec<f64>, Vec<f64>) = (0..nbins)
            .into_par_iter()
            .map(|k| {
                let (r0, r1) = (k as f64 * dr, (k + 1) as f64 * dr);
                let shell = 4.0 / 3.0 * std::f64::consts::PI * (r1.powi(3) - r0.powi(3));
                let ideal = match &covariances {
                    Some(c) => pair_density / v * c[k],
                    None => pair_density * shell,
                };
                (ideal, pair_density * shell)
            })
            .unzip();
        Ok((
            Rdf {
                r_max,
                dr,
                mean_diameter: frame.mean_diameter(),
                counts: swept.hist,
                ideal,
                centres: w.particles as u64,
                frames: 1,
                region: CentreRegion {
                    lo: w.lo,
                    hi: w.hi,
                    volume: v,
                    description: w.description,
                },
                sample: None,
                rounding: (settings.precision != Precision::F64).then_some(SweepRounding {
                    precision: settings.precision,
                    tally: swept.rounding,
                }),
                shells: Some(shells),
            },
            pairs,
        ))
    }

    /// Standard errors of [`Rdf::metrics`] for a subsampled g(r) (`None` for an exact one), as
    /// an estimate of the g(r) of all its eligible centres in these frames. The chosen centres
    /// are dealt at random into G = [`SAMPLE_GROUPS`] groups; a replicate draws G groups with
    /// replacement (a bootstrap of the groups, Efron & Tibshirani, An Introduction to the
    /// Bootstrap, 1993, ch. 6), sums their counts and reads its metrics θ*_b off it;
    /// SE = sd_b(θ*_b) · √(1 − f) over B = [`BOOTSTRAP_REPLICATES`] replicates, with the
    /// finite-population correction 1 − f for centres drawn without replacement, a fraction f of
    /// the eligible ones (f = 1: the exact g(r), error 0). Unlike the jackknife, the bootstrap
    /// stays consistent for the non-smooth numbers here — the first minimum is an arg-min, and
    /// CN integrates to it — (the delete-a-group jackknife covered CN at 2 SE in only 72 % of
    /// seeds on a 20 000-sphere packing, the bootstrap in 96 %). The replicates' random stream
    /// is fixed, so the errors are reproducible.
    pub fn errors(&self) -> Option<RdfErrors> {
        let sample = self.sample.as_ref()?;
        let g = sample.group_counts.len();
        let full = self.centres as f64;
        let metrics_of = |weights: &[u32]| -> Option<[f64; 5]> {
            let mut r = self.clone();
            r.sample = None;
            r.counts.iter_mut().for_each(|c| *c = 0);
            let mut centres = 0u64;
            for (k, &w) in weights.iter().enumerate() {
                centres += w as u64 * sample.group_centres[k];
                for (c, x) in r.counts.iter_mut().zip(&sample.group_counts[k]) {
                    *c += w as u64 * x;
                }
            }
            for i in r.ideal.iter_mut() {
                *i *= centres as f64 / full;
            }
            if centres == 0 {
                return None;
            }
            r.centres = centres;
            let m = r.metrics();
            Some([
                m.peak_g,
                m.peak_r_over_d,
                m.first_min_g,
                m.first_min_r_over_d,
                m.cn_first_min,
            ])
        };
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        let thetas: Vec<[f64; 5]> = (0..BOOTSTRAP_REPLICATES)
            .filter_map(|_| {
                let mut w = vec![0u32; g];
                for _ in 0..g {
                    w[rng.random_range(0..g)] += 1;
                }
                metrics_of(&w)
            })
            .collect();
        let used = thetas.len() as f64;
        let fraction = self.centres as f64 / sample.eligible as f64;
        let se = |i: usize| {
            if used < 2.0 {
                return f64::NAN;
            }
            let mean = thetas.iter().map(|t| t[i]).sum::<f64>() / used;
            let ss = thetas.iter().map(|t| (t[i] - mean).powi(2)).sum::<f64>();
            (ss / (used - 1.0)).sqrt() * (1.0 - fraction).max(0.0).sqrt()
        };
        Some(RdfErrors {
            peak_g: se(0),
            peak_r_over_d: se(1),
            first_min_g: se(2),
            first_min_r_over_d: se(3),
            cn_first_min: se(4),
            fraction,
        })
    }

    pub fn bins(&self) -> usize {
        self.counts.len()
    }

    /// Adds another frame's counts bin by bin (bins must match in number).
    pub fn add(&mut self, other: &Rdf) -> Result<(), String> {
        if other.bins() != self.bins() {
            return Err(format!(
                "cannot add g(r) with {} bins to one with {}",
                other.bins(),
                self.bins()
            ));
        }
        let f = self.frames as f64;
        self.mean_diameter = (self.mean_diameter * f + other.mean_diameter) / (f + 1.0);
        if self.shells.is_some() || other.shells.is_some() {
            let mine = self.shells.take().unwrap_or_else(|| self.ideal.clone());
            let theirs = other.shells.as_ref().unwrap_or(&other.ideal);
            self.shells = Some(mine.iter().zip(theirs).map(|(a, b)| a + b).collect());
        }
        for k in 0..self.bins() {
            self.counts[k] += other.counts[k];
            self.ideal[k] += other.ideal[k];
        }
        self.centres += other.centres;
        self.frames += 1;
        // Frames sampled alike keep their groups (summed); otherwise there is no error to give.
        self.sample = match (self.sample.take(), &other.sample) {
            (Some(mut a), Some(b)) if a.group_counts.len() == b.group_counts.len() => {
                a.eligible += b.eligible;
                for (x, y) in a.group_centres.iter_mut().zip(&b.group_centres) {
                    *x += y;
                }
                for (x, y) in a.group_counts.iter_mut().zip(&b.group_counts) {
                    for (p, q) in x.iter_mut().zip(y) {
                        *p += q;
                    }
                }
                Some(a)
            }
            _ => None,
        };
        // Frames swept alike keep their tally (summed); a mix says nothing about either.
        self.rounding = match (self.rounding, other.rounding) {
            (Some(a), Some(b)) if a.precision == b.precision => Some(SweepRounding {
                precision: a.precision,
                tally: a.tally.plus(b.tally),
            }),
            _ => None,
        };
        Ok(())
    }

    pub fn g(&self) -> Vec<f64> {
        self.counts
            .iter()
            .zip(&self.ideal)
            .map(|(&c, &i)| c as f64 / i)
            .collect()
    }

    pub fn r_lo(&self, k: usize) -> f64 {
        k as f64 * self.dr
    }

    pub fn r_hi(&self, k: usize) -> f64 {
        (k + 1) as f64 * self.dr
    }

    pub fn r_mid(&self, k: usize) -> f64 {
        (k as f64 + 0.5) * self.dr
    }

    /// Running coordination n(r_hi of bin k) = (pairs closer than r_hi) / N_c, or with the
    /// edge correction the same from g.
    pub fn running_coordination(&self) -> Vec<f64> {
        let Some(shells) = &self.shells else {
            let mut acc = 0u64;
            return self
                .counts
                .iter()
                .map(|&c| {
                    acc += c;
                    acc as f64 / self.centres as f64
                })
                .collect();
        };
        // Edge-corrected: n(r) = Σ g_k · (bulk pairs of bin k) / N_c, the neighbours a centre
        // would have with the window's density and this g all around it.
        let mut acc = 0.0;
        (0..self.bins())
            .map(|k| {
                if self.ideal[k] > 0.0 {
                    acc += self.counts[k] as f64 / self.ideal[k] * shells[k];
                }
                acc / self.centres as f64
            })
            .collect()
    }

    /// Bins of the running mean that locates the peak and the first minimum: the odd number
    /// of bins closest to [`SMOOTHING_WIDTH_D`] mean diameters (5 at the default dr = 0.01 d;
    /// 1, no smoothing, once dr exceeds 0.025 d). A tie between two odd counts takes the smaller.
    pub fn smoothing_bins(&self) -> usize {
        smoothing_bins(SMOOTHING_WIDTH_D * self.mean_diameter / self.dr)
    }

    /// g smoothed by a centred running mean over [`Rdf::smoothing_bins`] bins, used only to
    /// *locate* the first peak's extent and the first minimum against bin noise.
    pub fn smoothed_g(&self) -> Vec<f64> {
        let g = self.g();
        let half = self.smoothing_bins() / 2;
        (0..g.len())
            .map(|k| {
                let (a, b) = (k.saturating_sub(half), (k + half).min(g.len() - 1));
                g[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
            })
            .collect()
    }

    pub fn metrics(&self) -> RdfMetrics {
        // A single particle has no pairs, and a range with no pair in it (particles far apart,
        // r_max below every distance) no peak: g(r) and everything read off it are undefined
        // (CN 0 is still the count of neighbours within the range).
        if self.ideal.iter().all(|&i| i == 0.0) || self.counts.iter().all(|&c| c == 0) {
            let nan = f64::NAN;
            return RdfMetrics {
                peak_g: nan,
                peak_r: nan,
                peak_r_over_d: nan,
                first_min_g: nan,
                first_min_r: nan,
                first_min_r_over_d: nan,
                cn_first_min: 0.0,
                cn_cutoff_r: nan,
                cn_cutoff_r_over_d: nan,
            };
        }
        let g = self.g();
        let sm = self.smoothed_g();
        let d = self.mean_diameter;
        // First peak: the highest raw bin within the first run of smoothed g above 1 (the
        // global maximum if it never exceeds 1), so a lattice's denser outer shells do not
        // outrank its first shell.
        let mut peak = 0;
        match sm.iter().position(|&v| v > 1.0) {
            Some(start) => {
                let mut stop = sm.len();
                for k in start..sm.len() {
                    if sm[k] <= 1.0 {
                        stop = k;
                        break;
                    }
                }
                let half = self.smoothing_bins() / 2;
                let (a, b) = (start.saturating_sub(half), (stop + half).min(g.len()));
                peak = a;
                for k in a..b {
                    if g[k] > g[peak] {
                        peak = k;
                    }
                }
            }
            None => {
                for k in 0..g.len() {
                    if g[k] > g[peak] {
                        peak = k;
                    }
                }
            }
        }
        // First minimum: lowest smoothed g after the peak, before smoothed g climbs back
        // above 1 having fallen below it.
        let mut end = sm.len();
        let mut below = false;
        for k in peak + 1..sm.len() {
            if sm[k] < 1.0 {
                below = true;
            } else if below {
                end = k;
                break;
            }
        }
        let (min_bin, min_g) = if peak + 1 < end {
            let min_g = sm[peak + 1..end]
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min);
            let first = (peak + 1..end)
                .find(|&k| sm[k] == min_g)
                .unwrap_or(peak + 1);
            let mut last = first;
            while last + 1 < end && sm[last + 1] == min_g {
                last += 1;
            }
            ((first + last) / 2, min_g)
        } else {
            (peak, sm[peak])
        };
        let cn = self.running_coordination()[min_bin];
        RdfMetrics {
            peak_g: g[peak],
            peak_r: self.r_mid(peak),
            peak_r_over_d: self.r_mid(peak) / d,
            first_min_g: min_g,
            first_min_r: self.r_mid(min_bin),
            first_min_r_over_d: self.r_mid(min_bin) / d,
            cn_first_min: cn,
            cn_cutoff_r: self.r_hi(min_bin),
            cn_cutoff_r_over_d: self.r_hi(min_bin) / d,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_window_is_the_odd_bin_count_closest_to_a_twentieth_of_d() {
        // dr = 0.01 d: 0.05 d is 5 bins exactly (the old ±round(2.5) gave 7).
        assert_eq!(smoothing_bins(0.05 / 0.01), 5);
        // 10 bins lie as close to 9 as to 11: the smaller wins.
        assert_eq!(smoothing_bins(10.0), 9);
        assert_eq!(smoothing_bins(10.2), 11);
        assert_eq!(smoothing_bins(0.05 / 0.02), 3);
        assert_eq!(smoothing_bins(0.05 / 0.05), 1);
        assert_eq!(smoothing_bins(0.05 / 0.1), 1);
        assert_eq!(smoothing_bins(6.9), 7);
        assert_eq!(smoothing_bins(0.0), 1);
        assert_eq!(smoothing_bins(f64::NAN), 1);
        for w in [1.0f64, 2.2, 3.0, 4.4, 5.0, 7.6, 12.0, 99.0] {
            let b = smoothing_bins(w);
            assert_eq!(b % 2, 1);
            assert!((b as f64 - w).abs() <= 1.0 + 1e-12, "{w} → {b}");
        }
    }
}
