//! The growth schedule of `fix adapt` radius growth, landing exactly on the target.
//!
//! Report §2: Rgrowrate = (α_target/α_start)^(growevery/(3·growts)), R_i = R_0·Rgrowrate^i.
//! LIGGGHTS also grows once at the start of the run and so overshoots (0.8072 for growevery 50,
//! docs/reference.md §2); here event k (k = 1…K, K = growts/growevery) happens at step k·growevery and
//! sets R_k = R_0·(R_target/R_0)^(k/K), computed from k rather than by repeated multiplication so
//! that thousands of events do not accumulate round-off, with R_K = R_target exactly.

use super::scene::Scene;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct GrowthSchedule {
    pub count: usize,
    /// Edge of the periodic cube, m: L = (N·(4/3)πR_0³/α_start)^(1/3).
    pub box_edge_m: f64,
    pub radius_start_m: f64,
    /// R_target = (α_target·L³/(N·(4/3)π))^(1/3), m.
    pub radius_target_m: f64,
    /// Number of growth events K = grow_steps / grow_every.
    pub events: u64,
    pub grow_every: u64,
    /// The report's Rgrowrate = (α_target/α_start)^(grow_every/(3·grow_steps)).
    pub rate: f64,
    pub milestones: Vec<Milestone>,
    /// Σ(4/3)πb_i³ of the initial radii b_i when they differ (m³); `None` for identical
    /// spheres, whose φ is computed as N(4/3)πr³/L³ as it always was. For polydisperse
    /// scenes `radius_start_m`/`radius_target_m` are the largest sphere's radii and every
    /// radius scales by `radius_at(k)/radius_start_m`.
    pub polydisperse_volume_m3: Option<f64>,
}

/// The first growth event whose volume fraction reaches a milestone.
#[derive(Clone, Debug, PartialEq)]
pub struct Milestone {
    /// The requested nominal volume fraction.
    pub target: f64,
    /// Growth event index (0 = the initial state).
    pub event: u64,
    pub step: u64,
    /// The exact nominal volume fraction at that event.
    pub phi: f64,
}

/// Relative slack when deciding that a volume fraction "reaches" a milestone: φ_k is computed
/// through a cube root and back, so the final event may read 0.7999999999999999 for 0.8.
pub const REACHED_RELATIVE_TOLERANCE: f64 = 1e-12;

impl GrowthSchedule {
    /// The schedule of a validated scene (its radii drawn again for polydisperse scenes).
    pub fn new(scene: &Scene) -> Self {
        if scene.particles.radius_distribution.is_monodisperse() {
            return GrowthSchedule::build(scene, None);
        }
        let radii = scene
            .particles
            .initial_radii(scene.seed)
            .expect("a validated scene's radius distribution can be sampled");
        GrowthSchedule::with_radii(scene, &radii)
    }

    /// The schedule for the given initial radii (id order, m).
    pub fn with_radii(scene: &Scene, radii: &[f64]) -> Self {
        if scene.particles.radius_distribution.is_monodisperse() {
            return GrowthSchedule::build(scene, None);
        }
        let largest = radii.iter().copied().fold(0.0f64, f64::max);
        let volume: f64 = radii.iter().map(|&r| sphere_volume(r)).sum();
        GrowthSchedule::build(scene, Some((largest, volume)))
    }

    /// The schedule of a run that does not grow (a pour): no growth event, no milestone, the
    /// spheres of total volume `volume_m3` (largest radius `largest_m`) in a broad-phase cube of
    /// edge `cube_edge_m`.
    pub fn fixed(count: usize, cube_edge_m: f64, largest_m: f64, volume_m3: f64) -> Self {
        GrowthSchedule {
            count,
            box_edge_m: cube_edge_m,
            radius_start_m: largest_m,
            radius_target_m: largest_m,
            events: 0,
            grow_every: 1,
            rate: 1.0,
            milestones: Vec::new(),
            polydisperse_volume_m3: Some(volume_m3),
        }
    }

    fn build(scene: &Scene, poly: Option<(f64, f64)>) -> Self {
        let n = scene.particles.count;
        let g = &scene.growth;
        let (r0, v0) = match poly {
            Some((largest, volume)) => (largest, volume),
            None => {
                let r0 = scene.particles.radius_m;
                (r0, n as f64 * sphere_volume(r0))
            }
        };
        let box_edge_m = (v0 / g.alpha_start).cbrt();
        let radius_target_m = match poly {
            None => (g.alpha_target * box_edge_m.powi(3) / (n as f64 * 4.0 / 3.0 * PI)).cbrt(),
            Some(_) => r0 * (g.alpha_target * box_edge_m.powi(3) / v0).cbrt(),
        };
        let events = g.grow_steps / g.grow_every.max(1);
        let rate = (g.alpha_target / g.alpha_start)
            .powf(g.grow_every as f64 / (3.0 * g.grow_steps as f64));
        let mut s = GrowthSchedule {
            count: n,
            box_edge_m,
            radius_start_m: r0,
            radius_target_m,
            events,
            grow_every: g.grow_every,
            rate,
            milestones: Vec::new(),
            polydisperse_volume_m3: poly.map(|p| p.1),
        };
        let mut milestones = Vec::new();
        for &target in &scene.output.milestones {
            if let Some(k) = s.first_event_reaching(target) {
                milestones.push(Milestone {
                    target,
                    event: k,
                    step: k * s.grow_every,
                    phi: s.phi_at(k),
                });
            }
        }
        s.milestones = milestones;
        s
    }

    /// Radius after growth event k (k = 0: initial), m.
    pub fn radius_at(&self, k: u64) -> f64 {
        if k >= self.events {
            return self.radius_target_m;
        }
        if k == 0 {
            return self.radius_start_m;
        }
        let ratio = self.radius_target_m / self.radius_start_m;
        self.radius_start_m * ratio.powf(k as f64 / self.events as f64)
    }

    /// The factor s_k by which every initial radius has grown after event k.
    pub fn scale_at(&self, k: u64) -> f64 {
        self.radius_at(k) / self.radius_start_m
    }

    /// Nominal volume fraction Σ(4/3)πr³/L³ after event k.
    pub fn phi_at(&self, k: u64) -> f64 {
        match self.polydisperse_volume_m3 {
            None => self.count as f64 * sphere_volume(self.radius_at(k)) / self.box_edge_m.powi(3),
            Some(v0) => v0 * self.scale_at(k).powi(3) / self.box_edge_m.powi(3),
        }
    }

    /// Percentage growth of the radius per event, 100·(Rgrowrate − 1).
    pub fn percent_per_event(&self) -> f64 {
        100.0 * (self.rate - 1.0)
    }

    fn first_event_reaching(&self, target: f64) -> Option<u64> {
        let reached = |k: u64| self.phi_at(k) >= target * (1.0 - REACHED_RELATIVE_TOLERANCE);
        if !reached(self.events) {
            return None;
        }
        // φ_k increases with k: bisect for the first k that reaches.
        let (mut lo, mut hi) = (0u64, self.events);
        if reached(0) {
            return Some(0);
        }
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if reached(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    }
}

/// (4/3)πr³, m³.
pub fn sphere_volume(radius_m: f64) -> f64 {
    4.0 / 3.0 * PI * radius_m.powi(3)
}

/// Σ(4/3)πr³ of spheres of `radii`, m³ (0 for none).
pub fn spheres_volume_m3(radii: &[f64]) -> f64 {
    radii.iter().fold(0.0, |v, &r| v + sphere_volume(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule(grow_every: u64) -> GrowthSchedule {
        let mut s = Scene::default();
        s.growth.grow_every = grow_every;
        GrowthSchedule::new(&s)
    }

    #[test]
    fn reproduces_the_reports_table() {
        // internship-report.txt, "Grow Every / Number of Operations / RGrowthRate / % Growth".
        let table = [
            (10, 5000, 1.000599326, 0.05993259788),
            (25, 2000, 1.001498988, 0.1498988499),
            (40, 1250, 1.002399460, 0.2399459926),
            (50, 1000, 1.003000224, 0.3000223964),
            (80, 625, 1.004804677, 0.480467726),
            (100, 500, 1.006009449, 0.6009449271),
        ];
        for (every, events, rate, percent) in table {
            let s = schedule(every);
            assert_eq!(s.events, events);
            assert!((s.rate - rate).abs() < 5e-10, "{every}: {}", s.rate);
            assert!((s.percent_per_event() - percent).abs() < 5e-9, "{every}");
        }
    }

    #[test]
    fn lands_on_target_and_milestones_are_first_reaching_events() {
        let s = schedule(50);
        let last = s.phi_at(s.events);
        assert!((last - 0.8).abs() <= 4.0 * f64::EPSILON, "{last}");
        // The closed form agrees with repeated multiplication by Rgrowrate to round-off.
        let mut r = s.radius_start_m;
        for _ in 0..s.events {
            r *= s.rate;
        }
        assert!((r / s.radius_at(s.events) - 1.0).abs() < 1e-12);
        assert_eq!(s.milestones.len(), 8);
        for m in &s.milestones {
            assert!(m.phi >= m.target * (1.0 - REACHED_RELATIVE_TOLERANCE));
            if m.event > 0 {
                assert!(s.phi_at(m.event - 1) < m.target);
            }
            assert_eq!(m.step, m.event * 50);
        }
        assert_eq!(s.milestones[7].event, 1000);
        assert_eq!(s.milestones[7].step, 50_000);
    }
}
