//! The ideal-gas expectation of g(ξ) in a window, for the edge-corrected g(ξ).
//!
//! With every particle of the window W a centre and only W's particles as neighbours, a pair
//! of radii (r_g, r_h) at distance r is seen with the chance γ̄_W(r)/|W|² per pair of
//! positions ([`super::window`]). Its ξ bin [ξ₀, ξ₁) is the distance interval [ξ₀ σ, ξ₁ σ),
//! σ = r_g + r_h, so the bin's expected ordered pairs of classes (a, b) are
//!
//!   E_k = Σ_{g ∈ a, h ∈ b} n_g (n_h − δ_gh) / |W|² · ∫_{ξ₀σ}^{ξ₁σ} 4π r² γ̄_W(r) dr,
//!
//! the sum over the window's radii grouped by value (Ohser 1983 for the weight; the marks
//! independent of the positions, as for g(r) of each size pair). The same pairs in an
//! unbounded space with the window's density, S_k = Σ n_g (n_h − δ_gh)/|W| · (4π/3)(ξ₁³ − ξ₀³)σ³,
//! turn g back into neighbours per centre for the CN, as the edge-corrected g(r) does.
//!
//! Exact when the window holds at most [`MAX_GROUPS`] distinct radii (a LIGGGHTS bed of 21
//! sizes, a three-size pour); a continuous distribution is grouped into that many runs of
//! equal count within each size class, at each run's mean radius, which errs at second order
//! in a run's spread.

use super::window::ShellTable;

/// The most radius groups the expectation sums over (its cost grows with their square).
pub const MAX_GROUPS: usize = 64;

/// The window's radii grouped by value: a group's class, radius and count.
pub(super) struct RadiusGroups {
    pub class: Vec<u16>,
    pub radius: Vec<f64>,
    pub count: Vec<f64>,
}

impl RadiusGroups {
    /// Groups of `radii` (the window's particles), each of one class (`class_of`).
    pub fn of(radii: &[f64], class_of: impl Fn(f64) -> u16) -> RadiusGroups {
        let mut sorted: Vec<(u16, f64)> = radii.iter().map(|&r| (class_of(r), r)).collect();
        sorted.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut distinct = sorted.clone();
        distinct.dedup();
        let mut groups = RadiusGroups {
            class: Vec::new(),
            radius: Vec::new(),
            count: Vec::new(),
        };
        if distinct.len() <= MAX_GROUPS {
            for run in sorted.chunk_by(|a, b| a == b) {
                groups.push(run[0].0, run[0].1, run.len());
            }
            return groups;
        }
        let n = sorted.len() as f64;
        for class in sorted.chunk_by(|a, b| a.0 == b.0) {
            let runs = ((MAX_GROUPS as f64 * class.len() as f64 / n).floor() as usize).max(1);
            let per = class.len().div_ceil(runs);
            for run in class.chunks(per) {
                let mean = run.iter().map(|x| x.1).sum::<f64>() / run.len() as f64;
                groups.push(run[0].0, mean, run.len());
            }
        }
        groups
    }

    fn push(&mut self, class: u16, radius: f64, count: usize) {
        self.class.push(class);
        self.radius.push(radius);
        self.count.push(count as f64);
    }

    /// (E_k, S_k) of the class pair (a, b) over `bins` bins of width `dxi`, in a window of
    /// volume `volume` whose shell integrals `table` holds.
    pub fn expectations(
        &self,
        (a, b): (u16, u16),
        (bins, dxi): (usize, f64),
        table: &ShellTable,
        volume: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let mut ideal = vec![0.0; bins];
        let mut bulk = vec![0.0; bins];
        let members = |c: u16| (0..self.class.len()).filter(move |&g| self.class[g] == c);
        for g in members(a) {
            for h in members(b) {
                let pairs = self.count[g] * (self.count[h] - (g == h) as u8 as f64);
                if pairs <= 0.0 {
                    continue;
                }
                let sigma = self.radius[g] + self.radius[h];
                for k in 0..bins {
                    let (x0, x1) = (k as f64 * dxi, (k + 1) as f64 * dxi);
                    ideal[k] += pairs / (volume * volume) * table.shell(x0 * sigma, x1 * sigma);
                    bulk[k] += pairs / volume * 4.0 / 3.0
                        * std::f64::consts::PI
                        * (x1.powi(3) - x0.powi(3))
                        * sigma.powi(3);
                }
            }
        }
        (ideal, bulk)
    }
}

#[cfg(test)]
mod tests {
    use super::super::window::{Side, Window};
    use super::*;

    /// A window without faces: E_k is S_k (the table's shells are |W| times the bulk ones).
    #[test]
    fn a_periodic_window_expects_the_bulk_pairs() {
        let p = Side {
            length: 6.0,
            periodic: true,
        };
        let w = Window::Box([p; 3]);
        let groups = RadiusGroups::of(&[0.4, 0.5, 0.5, 0.6, 0.4, 0.6, 0.6], |r| (r > 0.45) as u16);
        assert_eq!(groups.radius, vec![0.4, 0.5, 0.6]);
        let table = w.shell_table(2.5 * 1.2);
        for pair in [(0, 0), (0, 1), (1, 1)] {
            let (e, s) = groups.expectations(pair, (250, 0.01), &table, w.volume());
            for k in 40..250 {
                assert!((e[k] / s[k] - 1.0).abs() < 1e-6, "{pair:?} bin {k}");
            }
        }
    }

    /// Many distinct radii are grouped within their classes, and the counts add up.
    #[test]
    fn a_continuous_distribution_is_grouped_within_classes() {
        let radii: Vec<f64> = (0..1000).map(|i| 0.4 + 0.0002 * i as f64).collect();
        let g = RadiusGroups::of(&radii, |r| (r >= 0.5) as u16);
        assert!(g.radius.len() <= MAX_GROUPS);
        assert_eq!(g.count.iter().sum::<f64>(), 1000.0);
        for k in 0..g.radius.len() {
            assert_eq!(g.class[k], (g.radius[k] >= 0.5) as u16);
        }
    }
}
