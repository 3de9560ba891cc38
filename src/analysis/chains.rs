//! Force chains: quasi-linear strings of highly stressed particles, after Peters, Muthuswamy,
//! Wibowo & Tordesillas, Phys. Rev. E 72, 041307 (2005).
//!
//! - Each particle's stress σ_p = (1/V_p) Σ_c (r_p n_c) ⊗ f_c over its contacts, n_c the unit
//!   vector from its partner's centre to its own and f_c the force on it (compression
//!   positive, as in [`super::load`]), V_p its sphere's volume; its symmetric part's largest
//!   eigenvalue σ₁ is the most compressive principal stress, along the major axis e₁.
//! - A particle is highly stressed when σ₁ exceeds the mean σ₁ of the analysed particles.
//! - Two touching, highly stressed particles are linked when the branch between them lies
//!   within `angle` (45°) of both major axes. Each particle keeps at most one link on each side
//!   of its major axis, the best aligned, and a link stands when both its ends keep it, so
//!   that chains are strings, not networks.
//! - A chain is a string of at least [`MIN_LENGTH`] linked particles.
//!
//! Deterministic: each choice is the best alignment, ties to the lower contact index, and the
//! strings are read off in particle order.

use serde::Serialize;

/// The fewest particles a chain has.
pub const MIN_LENGTH: usize = 3;

/// A particle's most compressive principal stress and its axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Major {
    pub stress: f64,
    pub axis: [f64; 3],
}

/// The chains of a frame.
#[derive(Clone, Debug, Serialize)]
pub struct Chains {
    /// The largest angle between a link's branch and either end's major axis, degrees.
    pub angle_deg: f64,
    /// The mean σ₁ a particle must exceed to be highly stressed (file force over length²).
    pub threshold: f64,
    /// Highly stressed particles, and those in chains (each over the analysed particles).
    pub stressed_fraction: f64,
    pub in_chains_fraction: f64,
    pub chains: usize,
    pub mean_length: f64,
    pub longest: usize,
    /// (length, chains of that length), by length.
    pub lengths: Vec<(usize, usize)>,
    /// Each particle's chain, numbered from 1 in particle order (0: none).
    #[serde(skip)]
    pub chain_of: Vec<u32>,
}

/// The chains of particles `major` (by particle), over the contacts `pairs` with unit branches
/// `normal` (from the second particle's centre to the first's), among the `analysed` ones.
pub fn chains(
    major: &[Major],
    pairs: &[[u32; 2]],
    normal: &[[f64; 3]],
    analysed: impl Fn(usize) -> bool,
    angle_deg: f64,
) -> Chains {
    let n = major.len();
    let members: Vec<usize> = (0..n).filter(|&p| analysed(p)).collect();
    let threshold = members.iter().map(|&p| major[p].stress).sum::<f64>() / members.len() as f64;
    let stressed: Vec<bool> = (0..n)
        .map(|p| analysed(p) && major[p].stress > threshold)
        .collect();
    let cos_max = angle_deg.to_radians().cos();
    // Per particle, the best-aligned candidate on each side of its axis: (|cos|, contact).
    let mut best = vec![[None::<(f64, usize)>; 2]; n];
    for (c, (&[i, j], nij)) in pairs.iter().zip(normal).enumerate() {
        let (i, j) = (i as usize, j as usize);
        if !(stressed[i] && stressed[j]) {
            continue;
        }
        let (ci, cj) = (dot(major[i].axis, *nij), dot(major[j].axis, *nij));
        if ci.abs() < cos_max || cj.abs() < cos_max {
            continue;
        }
        // Seen from i the partner lies along −n, from j along +n.
        for (p, side, cos) in [
            (i, (ci < 0.0) as usize, ci.abs()),
            (j, (cj > 0.0) as usize, cj.abs()),
        ] {
            if best[p][side].is_none_or(|(b, _)| cos > b) {
                best[p][side] = Some((cos, c));
            }
        }
    }
    let kept = |p: usize, c: usize| best[p].iter().any(|b| b.is_some_and(|(_, k)| k == c));
    let mut links = vec![Vec::new(); n];
    for (c, &[i, j]) in pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        if kept(i, c) && kept(j, c) {
            links[i].push(j);
            links[j].push(i);
        }
    }
    let strings = strings(&links);
    summarise(strings, n, &stressed, members.len(), (threshold, angle_deg))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The connected strings of the link graph (every particle has at most two links), each
/// listed from its lowest particle, in particle order.
fn strings(links: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut seen = vec![false; links.len()];
    let mut out = Vec::new();
    for start in 0..links.len() {
        if seen[start] || links[start].is_empty() {
            continue;
        }
        let mut string = Vec::new();
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(p) = stack.pop() {
            string.push(p);
            for &q in &links[p] {
                if !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        string.sort_unstable();
        out.push(string);
    }
    out
}

fn summarise(
    strings: Vec<Vec<usize>>,
    n: usize,
    stressed: &[bool],
    members: usize,
    (threshold, angle_deg): (f64, f64),
) -> Chains {
    let chains: Vec<Vec<usize>> = strings
        .into_iter()
        .filter(|s| s.len() >= MIN_LENGTH)
        .collect();
    let mut chain_of = vec![0u32; n];
    for (k, s) in chains.iter().enumerate() {
        s.iter().for_each(|&p| chain_of[p] = k as u32 + 1);
    }
    let in_chains: usize = chains.iter().map(Vec::len).sum();
    let mut lengths = std::collections::BTreeMap::new();
    chains
        .iter()
        .for_each(|s| *lengths.entry(s.len()).or_insert(0) += 1);
    Chains {
        angle_deg,
        threshold,
        stressed_fraction: stressed.iter().filter(|&&s| s).count() as f64 / members as f64,
        in_chains_fraction: in_chains as f64 / members as f64,
        chains: chains.len(),
        mean_length: in_chains as f64 / chains.len() as f64,
        longest: chains.iter().map(Vec::len).max().unwrap_or(0),
        lengths: lengths.into_iter().collect(),
        chain_of,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UP: [f64; 3] = [0.0, 0.0, 1.0];

    #[test]
    fn a_loaded_column_is_one_chain_and_a_crooked_string_is_none() {
        // Particles 0–4: a vertical column, each stressed 10 along z, contacts along z.
        // 5–8: a string whose branches run along x while their major axes point up (stressed
        // 10 too), so no link aligns. 9–11: unloaded, stress 0. Mean stress 90/12 = 7.5.
        let mut major = vec![
            Major {
                stress: 10.0,
                axis: UP
            };
            9
        ];
        major.extend(
            [Major {
                stress: 0.0,
                axis: UP,
            }; 3],
        );
        let mut pairs = Vec::new();
        let mut normal = Vec::new();
        for k in 1..5u32 {
            pairs.push([k, k - 1]);
            normal.push(UP);
        }
        for k in 6..9u32 {
            pairs.push([k, k - 1]);
            normal.push([1.0, 0.0, 0.0]);
        }
        pairs.push([9, 0]);
        normal.push([0.0, 0.0, -1.0]);
        let c = chains(&major, &pairs, &normal, |_| true, 45.0);
        assert_eq!(
            (c.chains, c.longest, c.lengths.clone()),
            (1, 5, vec![(5, 1)])
        );
        assert_eq!(c.threshold, 7.5);
        assert_eq!(c.chain_of[..6], [1, 1, 1, 1, 1, 0]);
        assert!((c.in_chains_fraction - 5.0 / 12.0).abs() < 1e-15);
        assert!((c.stressed_fraction - 9.0 / 12.0).abs() < 1e-15);
    }

    #[test]
    fn a_branch_keeps_only_the_best_aligned_link_on_each_side() {
        // A fork: particle 0 on top of 1 (straight down) and of 2 (30° off); 1 and 2 each rest
        // on one more straight below (3 under 1, 4 under 2). Every major axis points up.
        let major = vec![
            Major {
                stress: 1.0,
                axis: UP
            };
            5
        ];
        let tilted = [-(30f64.to_radians().sin()), 0.0, 30f64.to_radians().cos()];
        let pairs = [[0, 1], [0, 2], [1, 3], [2, 4]];
        let normal = [UP, tilted, UP, UP];
        // All stressed equally: none exceeds the mean, so none is highly stressed.
        assert_eq!(chains(&major, &pairs, &normal, |_| true, 45.0).chains, 0);
        let mut loaded = major.clone();
        loaded.push(Major {
            stress: 0.0,
            axis: UP,
        });
        let c = chains(&loaded, &pairs, &normal, |_| true, 45.0);
        // 0 keeps 1 below it (straight), not 2: chain 0-1-3; 2-4 is too short.
        assert_eq!((c.chains, c.lengths.clone()), (1, vec![(3, 1)]));
        assert_eq!(c.chain_of, vec![1, 1, 0, 1, 0, 0]);
    }
}
