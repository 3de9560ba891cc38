//! Rattlers: particles that carry no load in a jammed packing.
//!
//! A frictionless sphere needs at least d + 1 = 4 contacts to be mechanically stable in three
//! dimensions (isostaticity: O'Hern, Silbert, Liu & Nagel, Phys. Rev. E 68, 011306 (2003));
//! one with fewer is a rattler. Removing a rattler takes its contacts away from its
//! neighbours, which can make them rattlers too, so the removal repeats until every remaining
//! particle has at least `z_min` contacts among the remaining ones — the `z_min`-core of the
//! contact graph. The result does not depend on the order of removal (the k-core is unique),
//! so the peeling below is deterministic.
//!
//! `granpack analyse --rattlers` runs it on the contact graph of a frame (the pipeline's
//! contacts stage); this is the algorithm and its tests.

/// Which particles are rattlers, given each particle's contact list (symmetric: j in i's list
/// exactly when i is in j's, as contact lists are; repeated entries count as repeated
/// contacts). `neighbours(i)` lists i's contacts, `anchored(i)` counts its contacts with
/// walls, which hold whatever is removed: a wall is the k-core's permanent member.
pub fn rattlers<'a>(
    n: usize,
    neighbours: impl Fn(usize) -> &'a [u32],
    anchored: impl Fn(usize) -> u32,
    z_min: u32,
) -> Vec<bool> {
    let mut degree: Vec<u32> = (0..n)
        .map(|i| neighbours(i).len() as u32 + anchored(i))
        .collect();
    let mut rattler = vec![false; n];
    // A stack of particles found below z_min, each removed once.
    let mut stack: Vec<usize> = (0..n).filter(|&i| degree[i] < z_min).collect();
    for &i in &stack {
        rattler[i] = true;
    }
    while let Some(i) = stack.pop() {
        for &j in neighbours(i) {
            let j = j as usize;
            if rattler[j] {
                continue;
            }
            degree[j] -= 1;
            if degree[j] < z_min {
                rattler[j] = true;
                stack.push(j);
            }
        }
    }
    rattler
}

/// The isostatic contact number a rattler threshold stands for in three dimensions, against
/// which `delta_z` is measured. A threshold of d + 1 = 4 or more is the frictionless criterion,
/// and jammed frictionless spheres are isostatic at Z = 2d = 6; a lower threshold is a
/// frictional one, and frictional packings approach Z = d + 1 = 4 as the friction grows (Song,
/// Wang & Makse, Nature 453, 629 (2008): Z falls from 6 at μ = 0 to 4 at μ → ∞). A pure
/// function of the threshold, so the same threshold always states the same reference.
pub fn isostatic_z(z_min: u32) -> f64 {
    if z_min >= 4 {
        6.0
    } else {
        4.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Symmetric adjacency lists from undirected edges.
    fn graph(n: usize, edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
        let mut adj = vec![Vec::new(); n];
        for &(a, b) in edges {
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
        adj
    }

    /// The k-core by definition: repeatedly drop every particle below z_min, all at once, until
    /// nothing changes (an independent, slower formulation).
    fn by_rounds(adj: &[Vec<u32>], z_min: u32) -> Vec<bool> {
        let mut out = vec![false; adj.len()];
        loop {
            let next: Vec<bool> = (0..adj.len())
                .map(|i| {
                    out[i] || adj[i].iter().filter(|&&j| !out[j as usize]).count() < z_min as usize
                })
                .collect();
            if next == out {
                return out;
            }
            out = next;
        }
    }

    #[test]
    fn a_rattler_whose_removal_makes_its_neighbour_a_rattler() {
        // 0..=4: a complete graph K5 (every particle has 4 contacts: stable).
        // 5 touches 0, 1, 2 and 6 (4 contacts); 6 touches only 5 (1 contact: a rattler).
        // Removing 6 leaves 5 with 3 contacts: 5 becomes a rattler in the second round.
        let mut edges = Vec::new();
        for a in 0..5u32 {
            for b in a + 1..5 {
                edges.push((a, b));
            }
        }
        edges.extend([(5, 0), (5, 1), (5, 2), (5, 6)]);
        let adj = graph(7, &edges);
        let r = rattlers(7, |i| &adj[i], |_| 0, 4);
        assert_eq!(r, vec![false, false, false, false, false, true, true]);
        assert_eq!(r, by_rounds(&adj, 4));
    }

    #[test]
    fn peeling_equals_the_definition_on_random_graphs() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..200 {
            let n = rng.random_range(1..60);
            let m = rng.random_range(0..4 * n);
            let edges: Vec<(u32, u32)> = (0..m)
                .map(|_| (rng.random_range(0..n) as u32, rng.random_range(0..n) as u32))
                .filter(|(a, b)| a != b)
                .collect();
            let adj = graph(n, &edges);
            for z in [1, 3, 4, 6] {
                assert_eq!(
                    rattlers(n, |i| &adj[i], |_| 0, z),
                    by_rounds(&adj, z),
                    "case {case}, z {z}"
                );
            }
        }
    }

    /// A floor layer: a square of four particles, each touching its two neighbours in the
    /// square and the floor, is a rattler set without the floor (2 contacts each) and stable
    /// with it counted at z_min 3; a particle on top of them touching all four stays too.
    #[test]
    fn wall_contacts_hold_a_floor_layer() {
        let adj = graph(
            5,
            &[
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 0),
                (4, 0),
                (4, 1),
                (4, 2),
                (4, 3),
            ],
        );
        assert!(rattlers(5, |i| &adj[i], |_| 0, 4).iter().all(|&r| r));
        let floor = |i: usize| (i < 4) as u32;
        assert!(rattlers(5, |i| &adj[i], floor, 4).iter().all(|&r| !r));
        // Without the top particle each floor particle has 2 + 1 < 4: all rattlers.
        let square = graph(4, &[(0, 1), (1, 2), (2, 3), (3, 0)]);
        assert!(rattlers(4, |i| &square[i], floor, 4).iter().all(|&r| r));
    }

    #[test]
    fn a_crystal_has_no_rattlers_and_isolated_particles_are_rattlers() {
        // A ring of 6 where each particle touches its 2 nearest on either side: 4 contacts each.
        let edges: Vec<(u32, u32)> = (0..6u32)
            .flat_map(|i| [(i, (i + 1) % 6), (i, (i + 2) % 6)])
            .collect();
        let adj = graph(6, &edges);
        assert!(rattlers(6, |i| &adj[i], |_| 0, 4).iter().all(|&r| !r));
        let lone = graph(3, &[]);
        assert!(rattlers(3, |i| &lone[i], |_| 0, 4).iter().all(|&r| r));
        assert!(rattlers(3, |i| &lone[i], |_| 0, 0).iter().all(|&r| !r));
    }

    #[test]
    fn the_isostatic_reference_follows_the_threshold() {
        assert_eq!(isostatic_z(4), 6.0);
        assert_eq!(isostatic_z(5), 6.0);
        assert_eq!(isostatic_z(3), 4.0);
        assert_eq!(isostatic_z(2), 4.0);
    }
}
