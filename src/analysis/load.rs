//! How the load is carried: a frame's contact forces (read from a contact file) and what they
//! add up to.
//!
//! - **Love–Weber stress** σ_ab = (1/V) Σ_c l_a f_b (Love 1927; Weber 1966; Christoffersen, Mehrabadi
//!   & Nemat-Nasser, J. Appl. Mech. 48, 339 (1981)), l = x_i − x_j the branch and f the force on i
//!   by j, so that compression is positive. It is LAMMPS' pair virial divided by V: `compute
//!   pressure NULL virial` sums the same products (xy is Σ l_x f_y, as LAMMPS tallies it).
//!   p = tr σ/3, and q = √((3/2) s:s) of the deviator s of σ's symmetric part.
//! - **Force distribution** P(f/⟨f⟩) of the normal forces, and its exponential tail above the
//!   mean, P ∝ exp(−β f/⟨f⟩) (Radjai, Jean, Moreau & Roux, Phys. Rev. Lett. 77, 274 (1996);
//!   Mueth, Jaeger & Nagel, Phys. Rev. E 57, 3164 (1998)), β fitted by maximum likelihood:
//!   1/β is the mean of f/⟨f⟩ − 1 over the contacts above the mean.
//! - **Strong network**: the contacts whose normal force exceeds the mean, which carry most of
//!   the load and are oriented along it (Radjai, Wolf, Jean & Moreau, Phys. Rev. Lett. 80, 61
//!   (1998)); their share, the share of Σ f_n they carry, and their own fabric.
//!
//! - **Force chains** ([`super::chains`], Peters et al. 2005) from each particle's stress.
//!
//! A contact counts by its ends (as in [`super::fabric`]): whole when both particles are
//! analysed, half when one is, so that the stress of a region is its contacts' share.

use super::fabric::{self, End, Fabric, Sym};
use crate::frame::Frame;
use crate::io::contacts::ContactFrame;
use rayon::prelude::*;
use serde::Serialize;

/// One frame's contact forces, by particle (file order of the atom frame).
#[derive(Clone, Debug, Default)]
pub struct ContactForces {
    pub pairs: Vec<[u32; 2]>,
    /// x_i − x_j, the minimum image (file length units).
    pub branch: Vec<[f64; 3]>,
    /// The force on i by j (file force units).
    pub force: Vec<[f64; 3]>,
    /// Its normal component f·n, n = l/|l| (positive pushing apart).
    pub normal: Vec<f64>,
    /// The magnitude of its tangential part.
    pub tangential: Vec<f64>,
    /// Entries of the file with zero force (neighbour pairs), left out.
    pub neighbour_pairs: usize,
}

impl ContactForces {
    /// The file's contacts on the atom frame of the same timestep: ids to rows, branches by
    /// the minimum image. An id the frame lacks is named with its line.
    pub fn resolve(frame: &Frame, contacts: &ContactFrame) -> Result<ContactForces, String> {
        let rows = Rows::of(&frame.ids);
        let located =
            |k: usize, what: String| format!("{}:{}: {what}", contacts.source, contacts.lines[k]);
        let one = |k: usize| -> Result<([u32; 2], [f64; 3], f64, f64), String> {
            let row = |id: u64| {
                rows.get(id).ok_or_else(|| {
                    let at = format!(
                        "{} frame {} (timestep {})",
                        frame.source, frame.index_in_file, frame.timestep
                    );
                    located(k, format!("particle id {id} is not in {at}"))
                })
            };
            let (i, j) = (row(contacts.id1[k])?, row(contacts.id2[k])?);
            let (xi, xj) = (frame.positions[i as usize], frame.positions[j as usize]);
            let l = frame.simbox.minimum_image(xj, xi);
            let length = dot(l, l).sqrt();
            if !(length > 0.0) {
                let (a, b) = (contacts.id1[k], contacts.id2[k]);
                return Err(located(
                    k,
                    format!(
                        "particles {a} and {b} are at the same place: a contact needs a direction"
                    ),
                ));
            }
            let n = l.map(|x| x / length);
            let f = contacts.force[k];
            let normal_part = match &contacts.normal {
                Some(given) => given[k],
                None => n.map(|x| x * dot(f, n)),
            };
            let t = [0, 1, 2].map(|a| f[a] - normal_part[a]);
            Ok(([i, j], l, dot(normal_part, n), dot(t, t).sqrt()))
        };
        // In parallel blocks, joined in order: the first bad entry is the one named.
        let m = contacts.id1.len();
        let blocks: Vec<Result<Vec<_>, String>> = (0..m.div_ceil(RESOLVE_BLOCK))
            .into_par_iter()
            .map(|b| {
                (b * RESOLVE_BLOCK..((b + 1) * RESOLVE_BLOCK).min(m))
                    .map(one)
                    .collect()
            })
            .collect();
        let mut out = ContactForces {
            neighbour_pairs: contacts.neighbour_pairs,
            force: contacts.force.clone(),
            ..Default::default()
        };
        for block in blocks {
            for (pair, l, normal, tangential) in block? {
                out.pairs.push(pair);
                out.branch.push(l);
                out.normal.push(normal);
                out.tangential.push(tangential);
            }
        }
        Ok(out)
    }

    /// Contact c's end at its first particle (the other end's n⊗n and forces are the same).
    fn end(&self, c: usize) -> End {
        End {
            branch: self.branch[c],
            forces: Some((self.normal[c], self.tangential[c])),
        }
    }
}

/// Contacts each thread resolves at a time.
const RESOLVE_BLOCK: usize = 1 << 14;

/// A particle's row from its id: a table when the ids are dense (LAMMPS numbers them 1..N),
/// else a hash map.
enum Rows {
    Table(Vec<u32>),
    Map(std::collections::HashMap<u64, u32>),
}

impl Rows {
    fn of(ids: &[u64]) -> Rows {
        let top = ids.iter().copied().max().unwrap_or(0);
        if top as usize <= 4 * ids.len() + 16 {
            let mut table = vec![u32::MAX; top as usize + 1];
            ids.iter()
                .enumerate()
                .for_each(|(k, &id)| table[id as usize] = k as u32);
            Rows::Table(table)
        } else {
            Rows::Map(
                ids.iter()
                    .enumerate()
                    .map(|(k, &id)| (id, k as u32))
                    .collect(),
            )
        }
    }

    fn get(&self, id: u64) -> Option<u32> {
        match self {
            Rows::Table(t) => t.get(id as usize).copied().filter(|&r| r != u32::MAX),
            Rows::Map(m) => m.get(&id).copied(),
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// What the contact forces of a frame add up to.
#[derive(Clone, Debug, Serialize)]
pub struct LoadSummary {
    /// Contacts with a force (ends over two: see the module).
    pub contacts: f64,
    /// Entries of the file with zero force, left out.
    pub neighbour_pairs: usize,
    /// The volume V the stress is over (file length units³), and what it is.
    pub volume: f64,
    pub volume_of: String,
    /// σ (file force over file length²), xx yy zz xy xz yz.
    pub stress: Sym,
    pub pressure: f64,
    pub deviatoric_stress: f64,
    pub q_over_p: f64,
    /// ⟨f_n⟩ over the contacts.
    pub mean_normal_force: f64,
    pub force_distribution: ForceDistribution,
    pub strong: StrongNetwork,
    pub chains: super::chains::Chains,
    /// Each particle's σ₁ (file order), over its `particle_volume`.
    #[serde(skip)]
    pub sigma1: Vec<f64>,
    pub particle_volume: &'static str,
}

/// P(f/⟨f⟩) in bins of 0.1 from 0, and its exponential tail.
#[derive(Clone, Debug, Serialize)]
pub struct ForceDistribution {
    pub bin_width: f64,
    /// The probability density in each bin (Σ p · width = 1).
    pub density: Vec<f64>,
    /// β of P ∝ exp(−β f/⟨f⟩) above the mean, the contacts it is fitted to, and their share
    /// of the weight (so that the fit above the mean is tail_share · β e^(−β(x − 1))).
    pub tail_beta: f64,
    pub tail_contacts: usize,
    pub tail_share: f64,
}

impl ForceDistribution {
    /// The fitted tail's mean density over bin `k` (NaN below the mean or without a tail):
    /// tail_share (e^(−β(lo − 1)) − e^(−β(hi − 1)))/width, what the fit puts in the bin.
    pub fn tail_fit(&self, k: usize) -> f64 {
        let (lo, hi) = (k as f64 * self.bin_width, (k + 1) as f64 * self.bin_width);
        if lo < 1.0 - 1e-12 || self.tail_contacts == 0 {
            return f64::NAN;
        }
        let e = |x: f64| (-self.tail_beta * (x - 1.0)).exp();
        self.tail_share * (e(lo) - e(hi)) / self.bin_width
    }
}

/// The contacts whose normal force exceeds the mean.
#[derive(Clone, Debug, Serialize)]
pub struct StrongNetwork {
    pub contact_share: f64,
    pub force_share: f64,
    pub fabric: Fabric,
}

/// The width of P(f/⟨f⟩)'s bins.
pub const FORCE_BIN: f64 = 0.1;

/// What a particle's stress is taken over: its radical Voronoi cell (the and Bagi's
/// choice, so that the cells tile the packing and their volume-weighted stresses add up to the
/// Love–Weber stress), or, without cells, its sphere.
pub enum ParticleVolumes<'a> {
    Cells(&'a [f64]),
    Spheres,
}

impl ParticleVolumes<'_> {
    /// V_p of particle `p` of radius `r`.
    fn of(&self, p: usize, r: f64) -> f64 {
        match self {
            ParticleVolumes::Cells(v) => v[p],
            ParticleVolumes::Spheres => 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
        }
    }

    fn name(&self) -> &'static str {
        match self {
            ParticleVolumes::Cells(_) => "radical Voronoi cell",
            ParticleVolumes::Spheres => "sphere",
        }
    }
}

/// The summary of `forces` over the particles `analysed` counts (file order; `radii` theirs),
/// the stress over `volume` (what it is: `volume_of`), each particle's over `cells`.
pub fn summarise(
    forces: &ContactForces,
    (radii, cells): (&[f64], ParticleVolumes),
    analysed: impl Fn(usize) -> bool + Sync,
    (volume, volume_of): (f64, String),
) -> (Fabric, LoadSummary) {
    // Each contact's weight: ½ per analysed end.
    let weight: Vec<f64> = forces
        .pairs
        .iter()
        .map(|&[i, j]| 0.5 * (analysed(i as usize) as u8 + analysed(j as usize) as u8) as f64)
        .collect();
    let counted = weight.iter().sum::<f64>();
    let mean = weighted_mean(&forces.normal, &weight);
    // Contact by contact: its analysed ends (2w) alike, read in order.
    let over = |keep: &(dyn Fn(usize) -> bool + Sync)| {
        fabric::fabric(forces.pairs.len(), |c, visit| {
            if weight[c] > 0.0 && keep(c) {
                visit(forces.end(c), 2.0 * weight[c]);
            }
        })
    };
    let all = over(&|_| true);
    let strong_fabric = over(&|c| forces.normal[c] > mean);
    let stress = love_weber(forces, &weight, volume);
    let (pressure, q) = invariants(&stress);
    let majors = particle_majors(forces, radii, &cells);
    let strong = StrongNetwork {
        contact_share: share(&weight, |c| forces.normal[c] > mean, |_| 1.0),
        force_share: share(&weight, |c| forces.normal[c] > mean, |c| forces.normal[c]),
        fabric: strong_fabric,
    };
    let summary = LoadSummary {
        contacts: counted,
        neighbour_pairs: forces.neighbour_pairs,
        volume,
        volume_of,
        stress,
        pressure,
        deviatoric_stress: q,
        q_over_p: q / pressure,
        mean_normal_force: mean,
        force_distribution: distribution(&forces.normal, &weight, mean),
        strong,
        sigma1: majors.iter().map(|m| m.stress).collect(),
        particle_volume: cells.name(),
        chains: super::chains::chains(
            &majors,
            &forces.pairs,
            &forces
                .branch
                .iter()
                .map(|&l| fabric::unit(l))
                .collect::<Vec<_>>(),
            &analysed,
            CHAIN_ANGLE_DEG,
        ),
    };
    (all, summary)
}

/// The largest angle between a chain link's branch and its ends' major axes (Peters et al.).
pub const CHAIN_ANGLE_DEG: f64 = 45.0;

/// Each particle's most compressive principal stress and axis: σ_p = (1/V_p) Σ_c r_p n⊗f, n
/// from the partner's centre to p's and f the force on p. Both ends of a contact see the same
/// n⊗f (n and f both turn), symmetrised; V_p the particle's `cells` volume.
fn particle_majors(
    forces: &ContactForces,
    radii: &[f64],
    cells: &ParticleVolumes,
) -> Vec<super::chains::Major> {
    let mut stress = vec![[0.0; 6]; radii.len()];
    for (c, &[i, j]) in forces.pairs.iter().enumerate() {
        let (n, f) = (fabric::unit(forces.branch[c]), forces.force[c]);
        let (nf, fn_) = (fabric::dyad(n, f), fabric::dyad(f, n));
        let nf: Sym = std::array::from_fn(|k| 0.5 * (nf[k] + fn_[k]));
        for p in [i as usize, j as usize] {
            let r = radii[p];
            let v = cells.of(p, r);
            stress[p]
                .iter_mut()
                .zip(nf)
                .for_each(|(s, x)| *s += r * x / v);
        }
    }
    stress
        .par_iter()
        .map(|s| {
            let p = fabric::principal(s);
            super::chains::Major {
                stress: p.values[0],
                axis: p.axes[0],
            }
        })
        .collect()
}

fn weighted_mean(values: &[f64], weight: &[f64]) -> f64 {
    let w: f64 = weight.iter().sum();
    values.iter().zip(weight).map(|(v, w)| v * w).sum::<f64>() / w
}

/// The weighted share of `amount` carried by the contacts `keep` picks.
fn share(weight: &[f64], keep: impl Fn(usize) -> bool, amount: impl Fn(usize) -> f64) -> f64 {
    let (mut part, mut all) = (0.0, 0.0);
    for (c, w) in weight.iter().enumerate() {
        all += w * amount(c);
        if keep(c) {
            part += w * amount(c);
        }
    }
    part / all
}

/// σ_ab = (1/V) Σ_c w_c l_a f_b, as xx yy zz xy xz yz.
pub fn love_weber(forces: &ContactForces, weight: &[f64], volume: f64) -> Sym {
    let mut s = [0.0; 6];
    for (c, w) in weight.iter().enumerate() {
        let terms = fabric::dyad(forces.branch[c], forces.force[c]);
        s.iter_mut().zip(terms).for_each(|(a, t)| *a += w * t);
    }
    s.map(|x| x / volume)
}

/// p = tr σ/3 and q = √((3/2) s:s), s the deviator of σ (its off-diagonal entries taken as the
/// symmetric part's).
pub fn invariants(stress: &Sym) -> (f64, f64) {
    let s = fabric::deviator(stress);
    (
        fabric::trace(stress) / 3.0,
        (1.5 * fabric::contract(&s, &s)).sqrt(),
    )
}

/// P(f/⟨f⟩) of the positive normal forces in bins of [`FORCE_BIN`], with the tail's β.
pub fn distribution(normal: &[f64], weight: &[f64], mean: f64) -> ForceDistribution {
    let x: Vec<(f64, f64)> = normal
        .iter()
        .zip(weight)
        .filter(|(_, &w)| w > 0.0)
        .map(|(f, &w)| (f / mean, w))
        .collect();
    let top = x.iter().map(|p| p.0).fold(0.0, f64::max);
    let bins = ((top / FORCE_BIN).floor() as usize + 1).min(10_000);
    let total: f64 = x.iter().map(|p| p.1).sum();
    let mut density = vec![0.0; bins];
    for &(v, w) in &x {
        let b = ((v.max(0.0) / FORCE_BIN) as usize).min(bins - 1);
        density[b] += w / (total * FORCE_BIN);
    }
    let tail: Vec<&(f64, f64)> = x.iter().filter(|p| p.0 > 1.0).collect();
    let tail_weight: f64 = tail.iter().map(|p| p.1).sum();
    let excess: f64 = tail.iter().map(|p| (p.0 - 1.0) * p.1).sum::<f64>() / tail_weight;
    ForceDistribution {
        bin_width: FORCE_BIN,
        density,
        tail_beta: 1.0 / excess,
        tail_contacts: tail.len(),
        tail_share: tail_weight / total,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of `k` spheres along z, each pair pressed with force `f` along the line and
    /// sheared with `t` along x.
    fn column(k: usize, f: f64, t: f64) -> (Frame, ContactForces) {
        let pos: Vec<[f64; 3]> = (0..k).map(|z| [0.5, 0.5, 0.5 + z as f64]).collect();
        let simbox = crate::frame::SimBox::new([0.0; 3], [1.0, 1.0, k as f64], [false; 3]);
        let frame = Frame::new(simbox, pos, vec![0.5; k]);
        let mut c = ContactFrame::default();
        for z in 1..k {
            // The force on the upper sphere (id z + 1) by the lower one pushes it up.
            c.id1.push(z as u64 + 1);
            c.id2.push(z as u64);
            c.force.push([t, 0.0, f]);
            c.lines.push(z);
        }
        let forces = ContactForces::resolve(&frame, &c).unwrap();
        (frame, forces)
    }

    #[test]
    fn a_loaded_column_has_its_exact_stress_and_force_tensors() {
        let (frame, forces) = column(5, 2.0, 0.5);
        assert_eq!(forces.normal, vec![2.0; 4]);
        assert_eq!(forces.tangential, vec![0.5; 4]);
        let sizes = (&frame.radii[..], ParticleVolumes::Spheres);
        let (fab, load) = summarise(&forces, sizes, |_| true, (5.0, "box".into()));
        // σ_zz = Σ l_z f_z / V = 4 · 1 · 2 / 5, σ_zx = Σ l_z f_x... stored as xz = Σ l_x f_z = 0.
        assert_eq!(load.stress, [0.0, 0.0, 1.6, 0.0, 0.0, 0.0]);
        assert!((load.pressure - 1.6 / 3.0).abs() < 1e-15);
        assert!((load.q_over_p - 3.0).abs() < 1e-12, "{load:?}");
        // Normals along z: X_n = diag(0, 0, 2/6) and X_t = diag(0, 0, 0.5/6), so the normal
        // tensor is (5/2) diag(−1, −1, 2) and the tangential one 15 (X_t − I/36).
        let (n, t) = (
            fab.normal_force_tensor.unwrap(),
            fab.tangential_force_tensor.unwrap(),
        );
        let expect_t = [-15.0 / 36.0, -15.0 / 36.0, 30.0 / 36.0];
        for k in 0..3 {
            assert!((n[k] - [-2.5, -2.5, 5.0][k]).abs() < 1e-12, "{n:?}");
            assert!((t[k] - expect_t[k]).abs() < 1e-12, "{t:?}");
        }
        // Equal forces: none above the mean. The three inner spheres are stressed twice as
        // much as the two ends: one chain of those three.
        assert_eq!((load.chains.chains, load.chains.longest), (1, 3));
        assert_eq!(load.strong.contact_share, 0.0);
        assert_eq!(load.force_distribution.tail_contacts, 0);
    }

    #[test]
    fn the_force_distribution_of_a_given_list_and_its_tail() {
        // Forces 1, 1, 2, 4 (mean 2): f/<f> = 0.5, 0.5, 1, 2; the tail above the mean is {2},
        // so β = 1/(2 − 1) = 1; bins of 0.1 up to 2.0.
        let normal = [1.0, 1.0, 2.0, 4.0];
        let d = distribution(&normal, &[1.0; 4], 2.0);
        assert_eq!(
            (d.density.len(), d.tail_contacts, d.tail_beta),
            (21, 1, 1.0)
        );
        let expect = |b: usize| match b {
            5 => 2.0 / 4.0 / 0.1,
            10 | 20 => 1.0 / 4.0 / 0.1,
            _ => 0.0,
        };
        for (b, p) in d.density.iter().enumerate() {
            assert!((p - expect(b)).abs() < 1e-12, "bin {b}: {p}");
        }
        let total: f64 = d.density.iter().sum::<f64>() * 0.1;
        assert!((total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_region_counts_contacts_with_particles_outside_half() {
        // The column's top sphere left out: the top contact counts ½.
        let (frame, forces) = column(4, 1.0, 0.0);
        let sizes = (&frame.radii[..], ParticleVolumes::Spheres);
        let (_, load) = summarise(&forces, sizes, |r| r < 3, (1.0, "region".into()));
        assert_eq!(load.contacts, 2.5);
        assert_eq!(load.stress[2], 2.5);
    }

    #[test]
    fn an_id_the_atom_frame_lacks_is_named_with_its_line() {
        let (frame, _) = column(3, 1.0, 0.0);
        let c = ContactFrame {
            source: "pairs.dump".into(),
            id1: vec![1],
            id2: vec![9],
            force: vec![[1.0; 3]],
            lines: vec![12],
            ..Default::default()
        };
        let e = ContactForces::resolve(&frame, &c).unwrap_err();
        assert!(
            e.starts_with("pairs.dump:12: particle id 9 is not in synthetic frame 0"),
            "{e}"
        );
    }
}
