//! The gather stage: the stages' results, by rank, turned into a frame's results in file
//! order (the particle table, the summaries and the frame's description).

use super::frame::{
    analysed_cells, FrameAnalysis, FrameInfo, ParticleSample, ParticleTable, RegionSummary,
    SteinhardtReport, VoronoiColumns, VoronoiSummary,
};
use super::made::{Made, Order, Scope, Touching};
use super::settings::AnalysisSettings;
use super::voronoi::Tessellation;
use super::xi::XiRdf;
use crate::frame::Frame;
use crate::neighbours::Neighbours;
use rayon::prelude::*;

/// The results of the frame from what the stages made.
pub(super) fn gather(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
    nb: &Neighbours,
    made: Made,
) -> FrameAnalysis {
    let Made {
        tess,
        pairs,
        touching,
        mut order,
        mut warnings,
    } = made;
    let in_region = scope.in_region();
    let n = frame.len();
    let particle_sample = pairs.sample.as_ref().map(|&(_, taken, eligible)| {
        let m = pairs.mask.as_deref().expect("a sample masks the ranks");
        ParticleSample::of(taken, eligible, m, &touching.contacts, &order.stein)
    });
    // The table's rows: every particle, or (with --centres) the sampled ones alone, whose
    // bonds are complete; gathered directly, so that the cost follows the sample.
    let rows: Option<Vec<usize>> = pairs.sample.as_ref().map(|(flags, _, _)| {
        (0..n)
            .into_par_iter()
            .filter(|&i| flags[nb.point_of_rank(nb.rank_of_particle(i))] > 0)
            .collect()
    });
    let voronoi = tess
        .as_ref()
        .filter(|_| settings.voronoi)
        .map(|t| voronoi_columns(frame, nb, t, scope.surface_reach));
    let voronoi_summary = voronoi.as_ref().map(|c| {
        let mut s = voronoi_summary(c, &frame.radii, in_region);
        s.surface_reach = scope.surface_reach;
        if frame.has_several_sizes() {
            s.k_gamma = None;
        }
        s
    });
    warnings.extend(
        voronoi_summary
            .as_ref()
            .and_then(super::checks::surface_warning),
    );
    let mut xi = order.xi.take();
    if let (Some(x), Some(v)) = (xi.as_mut(), voronoi.as_ref()) {
        class_cells(x, v, &frame.radii, in_region);
    }
    let mut particles = particle_table(frame, nb, &rows, &touching, &order, in_region);
    particles.voronoi = voronoi.map(|mut v| {
        if let Some(r) = &rows {
            let mut keep = vec![false; n];
            r.iter().for_each(|&i| keep[i] = true);
            v.retain_rows(&keep);
        }
        v
    });
    let steinhardt = steinhardt_report(scope, &order, particle_sample.as_ref(), n);
    FrameAnalysis {
        times: Default::default(),
        info: frame_info(frame, scope.d, touching.contacts.coincident),
        rdf: pairs.rdf,
        rdf_metrics: pairs.metrics,
        contacts: touching.contacts.summary,
        steinhardt,
        particles,
        region: region_summary(frame, settings, scope),
        voronoi: voronoi_summary,
        rattlers: touching.rattlers.map(|(_, s)| s),
        fabric: touching.fabric,
        load: None,
        xi,
        profile: None,
        sample: particle_sample,
        fast: None,
        warnings,
    }
}

/// Each particle's cell, in file order; an unclipped cell reaching farther than
/// `surface_reach` is a surface cell.
fn voronoi_columns(
    frame: &Frame,
    nb: &Neighbours,
    tess: &Tessellation,
    surface_reach: f64,
) -> VoronoiColumns {
    let n = frame.len();
    let by_file = |i: usize| nb.rank_of_particle(i);
    VoronoiColumns {
        volume: (0..n)
            .into_par_iter()
            .map(|i| tess.volume[by_file(i)])
            .collect(),
        local_phi: (0..n)
            .into_par_iter()
            .map(|i| sphere_volume(frame.radii[i]) / tess.volume[by_file(i)])
            .collect(),
        faces: (0..n)
            .into_par_iter()
            .map(|i| tess.faces[by_file(i)])
            .collect(),
        area: (0..n)
            .into_par_iter()
            .map(|i| tess.area[by_file(i)])
            .collect(),
        wall: (0..n)
            .into_par_iter()
            .map(|i| tess.wall[by_file(i)])
            .collect(),
        surface: (0..n)
            .into_par_iter()
            .map(|i| !tess.wall[by_file(i)] && tess.reach[by_file(i)] > surface_reach)
            .collect(),
    }
}

/// The mean local φ and the k-Gamma shape of each size class over its analysed cells that
/// are not left out (clipped by a wall, or open at a surface).
fn class_cells(x: &mut XiRdf, v: &VoronoiColumns, radii: &[f64], in_region: Option<&[bool]>) {
    let n = v.local_phi.len();
    for (c, class) in x.classes.iter_mut().enumerate() {
        let (phis, reduced): (Vec<f64>, Vec<f64>) = (0..n)
            .filter(|&i| {
                x.class_of[i] as usize == c && !v.left_out(i) && in_region.is_none_or(|k| k[i])
            })
            .map(|i| (v.local_phi[i], v.volume[i] / (2.0 * radii[i]).powi(3)))
            .unzip();
        class.local_phi_mean =
            (!phis.is_empty()).then(|| phis.iter().sum::<f64>() / phis.len() as f64);
        class.k_gamma = super::voronoi::k_gamma(&reduced);
    }
}

/// The per-particle rows (all, or the sampled ones), rank order turned into file order.
fn particle_table(
    frame: &Frame,
    nb: &Neighbours,
    rows: &Option<Vec<usize>>,
    touching: &Touching,
    order: &Order,
    in_region: Option<&[bool]>,
) -> ParticleTable {
    let n = frame.len();
    let rank = |i: usize| nb.rank_of_particle(i);
    let gather = |f: &(dyn Fn(usize) -> f64 + Sync)| -> Vec<f64> { by_rows(rows, n, f) };
    let (contacts, stein) = (&touching.contacts, &order.stein);
    let mut particles = ParticleTable {
        ids: by_rows(rows, n, &|i| frame.ids[i]),
        types: frame.types.as_ref().map(|t| by_rows(rows, n, &|i| t[i])),
        radii: gather(&|i| frame.radii[i]),
        positions: by_rows(rows, n, &|i| frame.positions[i]),
        contacts: by_rows(rows, n, &|i| contacts.count(rank(i)) as u32),
        neighbours: by_rows(rows, n, &|i| stein.neighbour_count[rank(i)]),
        orders: Vec::new(),
        averaged_w: Vec::new(),
        in_region: in_region.map(|k| by_rows(rows, n, &|i| k[i])),
        rattler: touching
            .rattlers
            .as_ref()
            .map(|(r, _)| by_rows(rows, n, &|i| r[rank(i)])),
        voronoi: None,
        load: None,
    };
    for o in &stein.per_l {
        // Rank order to file order: random reads, so both cores share them.
        let by_particle = |v: &Vec<f64>| gather(&|i| v[rank(i)]);
        particles.orders.push((
            o.l,
            by_particle(&o.q),
            by_particle(&o.q_avg),
            o.w.as_ref().map(by_particle),
        ));
        if let Some(w) = &o.w_avg {
            particles.averaged_w.push((o.l, by_particle(w)));
        }
    }
    particles
}

/// What the frame is: its source, box and the scales every metric depends on.
fn frame_info(frame: &Frame, d: f64, coincident_pairs: usize) -> FrameInfo {
    let b = &frame.simbox;
    FrameInfo {
        file: frame.source.clone(),
        frame_in_file: frame.index_in_file,
        timestep: frame.timestep,
        n: frame.len(),
        boundary: b.flags_string(),
        box_lo: b.lo,
        box_hi: b.hi,
        box_tilt: b.tilt,
        volume: b.volume(),
        number_density: frame.number_density(),
        mean_diameter: d,
        phi_nominal: frame.phi_nominal(),
        coincident_pairs,
    }
}

/// The bond rule as resolved on the frame, and the orders' frame numbers.
fn steinhardt_report(
    scope: &Scope,
    order: &Order,
    sample: Option<&ParticleSample>,
    n: usize,
) -> SteinhardtReport {
    let stein = &order.stein;
    let centres = sample.map_or(scope.region.as_ref().map_or(n, |(_, _, k)| *k), |p| {
        p.particles as usize
    });
    SteinhardtReport {
        neighbours: scope.plan.rule.to_string(),
        cutoff: order.cutoff,
        cutoff_over_d: order.cutoff.map(|c| c / scope.d),
        normalisation: "q_l = sqrt(4π/(2l+1) Σ_m |q_lm|²), q_lm averaged over the N_b neighbours; averaged = Lechner–Dellago over the particle and the same neighbours (divisor N_b+1); global = q_lm summed over all bonds of the frame",
        mean_neighbours: stein.bonds as f64 / centres as f64,
        bonds: stein.bonds,
        zero_length_bonds: stein.zero_length_bonds,
        orders: stein.per_l.iter().map(|o| o.summary.clone()).collect(),
    }
}

/// The region's particles, volume, density and φ.
fn region_summary(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
) -> Option<RegionSummary> {
    let given = settings.region.as_ref()?;
    let (reg, inside, particles) = scope.region.as_ref()?;
    let volume = reg.volume();
    let spheres: f64 = frame
        .radii
        .iter()
        .zip(inside)
        .filter(|&(_, &k)| k)
        .map(|(&r, _)| sphere_volume(r))
        .sum();
    let resolved = given
        .concrete(frame, frame.mean_diameter())
        .map_or_else(|_| given.to_string(), |r| r.to_string());
    Some(RegionSummary {
        region: given.to_string(),
        resolved,
        particles: *particles,
        volume,
        number_density: *particles as f64 / volume,
        phi: spheres / volume,
    })
}

/// The values `f(i)` of the rows `rows` (particle indices in file order), or of every particle.
fn by_rows<T: Send>(
    rows: &Option<Vec<usize>>,
    n: usize,
    f: &(dyn Fn(usize) -> T + Sync),
) -> Vec<T> {
    match rows {
        Some(r) => r.par_iter().map(|&i| f(i)).collect(),
        None => (0..n).into_par_iter().map(f).collect(),
    }
}

/// (4/3) π r³.
fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// The tessellation's frame numbers over the analysed particles (`inside`, or all): Σ V over
/// them; φ_Voronoi, local φ and k over those whose cell no wall clipped.
fn voronoi_summary(c: &VoronoiColumns, radii: &[f64], inside: Option<&[bool]>) -> VoronoiSummary {
    let (mut volume_sum, mut spheres, mut cells_volume) = (0.0, 0.0, 0.0);
    let (mut wall_cells, mut surface_cells) = (0usize, 0usize);
    for i in 0..radii.len() {
        if inside.is_some_and(|k| !k[i]) {
            continue;
        }
        volume_sum += c.volume[i];
        wall_cells += c.wall[i] as usize;
        surface_cells += c.surface[i] as usize;
        if c.left_out(i) {
            continue;
        }
        spheres += sphere_volume(radii[i]);
        cells_volume += c.volume[i];
    }
    let (phis, reduced) = analysed_cells(c, radii, inside);
    let cells = phis.len();
    let m = phis.len() as f64;
    let mean = phis.iter().sum::<f64>() / m;
    let sd = (phis.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    VoronoiSummary {
        volume_sum,
        phi_voronoi: spheres / cells_volume,
        local_phi_mean: mean,
        local_phi_sd: sd,
        k_gamma: super::voronoi::k_gamma(&reduced),
        cells,
        wall_cells,
        surface_cells,
        surface_reach: f64::NAN,
    }
}
