//! What a pour adds to the engine ([`crate::sim::pour`]): a container with walls, gravity,
//! batches inserted into a region, and the settling test that ends the run. Growth scenes
//! carry `pour: None` and pay nothing for it.

use super::Simulation;
use crate::frame::SimBox;
use crate::sim::contact::{Cohesion, Tangential};
use crate::sim::diagnostics::BlowUp;
use crate::sim::kernel::{Individual, Kernel};
use crate::sim::normal::NormalLaw;
use crate::sim::pour::{place_batch, Container, Insertion, Settle, Wall, SETTLE_CHECK_EVERY};
use crate::sim::scene::{EngineOptions, Scene};
use crate::sim::schedule::{spheres_volume_m3, GrowthSchedule};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A pour's world. Positions are internal coordinates (the container inside the list's cube).
pub(super) struct PourWorld {
    container: Container,
    pub(super) gravity_m_s2: [f64; 3],
    pub(super) walls: Vec<Wall>,
    /// Tangential history of each (sphere, wall) pair, sphere-major (storage order), m.
    pub(super) wall_shear: Vec<[f64; 3]>,
    /// Every sphere's radius in id order, m; the first `inserted` are in the box.
    radii_by_id: Vec<f64>,
    inserted: usize,
    insertion: Insertion,
    region: ([f64; 3], [f64; 3]),
    rng: ChaCha8Rng,
    settle: Settle,
    /// The settling threshold: kinetic_energy_over_mgd · m̄ g d̄, J per sphere.
    quiet_energy_j: f64,
    quiet_since: Option<u64>,
    settled: bool,
    pub(super) last_wall_contacts: u64,
}

impl PourWorld {
    /// The spheres of the whole pour, inserted or not.
    pub(super) fn count(&self) -> usize {
        self.radii_by_id.len()
    }

    /// The wall histories in a list build's new particle `order` (a row of walls per sphere).
    pub(super) fn permute_wall_histories(&mut self, order: &[u32], scratch: &mut Vec<[f64; 3]>) {
        let width = self.walls.len();
        if width == 0 {
            return;
        }
        scratch.clear();
        for &o in order {
            let o = o as usize * width;
            scratch.extend_from_slice(&self.wall_shear[o..o + width]);
        }
        self.wall_shear[..scratch.len()].copy_from_slice(scratch);
    }
}

impl<N: NormalLaw, C: Cohesion, T: Tangential> Simulation<Individual<N, C, T>> {
    /// A pour of `scene` (validated, [`Scene::is_pour`]) for spheres of `radii` (id order, m),
    /// with its first batch inserted. Only this kernel pours: walls need each sphere's size.
    pub fn new_pour(
        scene: &Scene,
        kernel: Individual<N, C, T>,
        radii: Vec<f64>,
        options: EngineOptions,
    ) -> Result<Self, BlowUp> {
        let mut sim = Simulation::new(scene, kernel, Vec::new(), Vec::new(), Vec::new(), options);
        let largest = radii.iter().copied().fold(0.0f64, f64::max);
        let skin_m = scene.neighbours.skin_diameters * 2.0 * largest;
        let b = scene
            .container
            .as_ref()
            .expect("a validated pour has a box");
        let container = Container::new(b, largest, skin_m).expect("a validated pour's box embeds");
        let gravity = scene.gravity.clone().unwrap_or_default();
        let insertion = scene.insertion.clone().expect("a pour has an insertion");
        let settle = scene.settle_or_default();
        sim.schedule = GrowthSchedule::fixed(
            radii.len(),
            container.cube_edge_m,
            largest,
            spheres_volume_m3(&radii),
        );
        sim.total_steps = settle.max_steps;
        let quiet_energy_j = crate::sim::pour_scene::quiet_energy_j(scene, &radii);
        sim.pour = Some(Box::new(PourWorld {
            walls: scene
                .walls
                .iter()
                .map(|w| Wall::new(w, &container))
                .collect(),
            region: (
                container.to_internal(insertion.region_lo_m),
                container.to_internal(insertion.region_hi_m),
            ),
            container,
            gravity_m_s2: gravity.vector_m_s2(),
            wall_shear: Vec::new(),
            radii_by_id: radii,
            inserted: 0,
            insertion,
            rng: ChaCha8Rng::seed_from_u64(scene.seed),
            quiet_energy_j,
            settle,
            quiet_since: None,
            settled: false,
            last_wall_contacts: 0,
        }));
        sim.insert_batch()?;
        Ok(sim)
    }
}

impl<K: Kernel> Simulation<K> {
    /// Whether this is a pour.
    pub fn is_pour(&self) -> bool {
        self.pour.is_some()
    }

    /// Nominal Σ(4/3)πr³ over the box volume: the growth cube's, or a pour's box (spheres
    /// inserted so far).
    pub fn volume_fraction(&self) -> f64 {
        match &self.pour {
            None => self.schedule.phi_at(self.event),
            Some(p) => spheres_volume_m3(&p.radii_by_id[..p.inserted]) / p.container.volume_m3(),
        }
    }

    /// Inserts the next batch of a pour: random non-overlapping positions in the region, the
    /// insertion velocity, ids in order; then a list build.
    fn insert_batch(&mut self) -> Result<(), BlowUp> {
        let pour = self.pour.as_mut().expect("a pour");
        let count = pour.radii_by_id.len();
        let k = pour.insertion.batch_size(count).min(count - pour.inserted);
        let radii = &pour.radii_by_id[pour.inserted..pour.inserted + k];
        let placed = place_batch(
            &mut pour.rng,
            radii,
            pour.region,
            (&self.state.positions, &self.state.radii),
            (&pour.walls, pour.insertion.fall_axis(pour.gravity_m_s2)),
            pour.container.cube_edge_m,
        );
        let placed = match placed {
            Ok(p) => p,
            Err(reason) => return Err(self.blow_up(reason)),
        };
        // A fix pour batch may end short (`place_batch`); its rest waits for the next batch.
        let k = placed.len();
        let pour = self.pour.as_mut().expect("a pour");
        let radii = &pour.radii_by_id[pour.inserted..pour.inserted + k];
        let (ins, region, g) = (&pour.insertion, pour.region, pour.gravity_m_s2);
        let velocities = placed
            .iter()
            .map(|&x| ins.velocity_at(x, region, g))
            .collect();
        self.state.extend(radii, placed, velocities);
        pour.inserted += k;
        pour.wall_shear
            .resize(pour.inserted * pour.walls.len(), [0.0; 3]);
        self.set_sizes();
        self.rebuild();
        self.compute_forces();
        Ok(())
    }

    /// After a step of a pour: the next batch when it is due, and the settling condition.
    pub(super) fn pour_stage(&mut self) -> Result<(), BlowUp> {
        let Some(pour) = self.pour.as_ref() else {
            return Ok(());
        };
        let count = pour.radii_by_id.len();
        if pour.inserted < count {
            if self.step % pour.insertion.every_steps.max(1) == 0 {
                self.insert_batch()?;
            }
            return Ok(());
        }
        if self.step % SETTLE_CHECK_EVERY != 0 {
            return Ok(());
        }
        let kinetic = self.kinetic_energy_half_step_j() / self.len() as f64;
        let step = self.step;
        let pour = self.pour.as_mut().expect("a pour");
        if kinetic < pour.quiet_energy_j {
            let since = *pour.quiet_since.get_or_insert(step);
            pour.settled = step - since >= pour.settle.quiet_steps;
        } else {
            pour.quiet_since = None;
        }
        Ok(())
    }

    /// Σ (1/2)m v² + (1/2)Iω² from the half-step velocities, J: a settling test's measure, one
    /// pass without the second half kick.
    fn kinetic_energy_half_step_j(&self) -> f64 {
        let s = &self.state;
        let mut e = 0.0;
        for i in 0..s.len() {
            let v = &s.velocities[i];
            e += 0.5 * s.masses[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if K::ROTATES {
                let w = &s.angular_velocities[i];
                e += 0.5 * s.moment_of_inertia(i) * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
            }
        }
        e
    }

    /// The spheres of a pour still to be inserted; 0 for growth.
    pub fn spheres_to_insert(&self) -> usize {
        self.pour.as_ref().map_or(0, |p| p.count() - p.inserted)
    }

    /// Whether a pour's bed has come to rest ([`Settle`]); always false for growth.
    pub fn settled(&self) -> bool {
        self.pour.as_ref().is_some_and(|p| p.settled)
    }

    /// The box the snapshots are written in: a pour's own box, or the growth's periodic cube.
    pub fn simbox(&self) -> SimBox {
        match &self.pour {
            None => SimBox::periodic_cube(self.schedule.box_edge_m),
            Some(p) => {
                let c = &p.container;
                SimBox::new(
                    c.lo_m,
                    [0, 1, 2].map(|a| c.lo_m[a] + c.lengths_m[a]),
                    c.periodic,
                )
            }
        }
    }

    /// A centre in the snapshot's coordinates: wrapped into the growth cube, or a pour's scene
    /// coordinates.
    pub(super) fn place(&self, p: &[f64; 3]) -> [f64; 3] {
        match &self.pour {
            None => p.map(|x| crate::sim::verlet::wrap(x, self.schedule.box_edge_m)),
            Some(pour) => pour.container.to_scene(*p),
        }
    }

    /// A pour's spheres are inside its box along the fixed axes (checked before each list
    /// build: between builds no centre moves farther than half a skin, well inside the margin).
    pub(super) fn stay_in_the_box(&self) -> Result<(), BlowUp> {
        let Some(p) = &self.pour else {
            return Ok(());
        };
        let escaped = self
            .state
            .positions
            .iter()
            .zip(&self.state.radii)
            .find_map(|(x, &r)| p.container.escaped(x, r));
        match escaped {
            None => Ok(()),
            Some((axis, side)) => Err(self.blow_up(format!(
                "a sphere left the box through its fixed {side} face along {}: add a wall there (a floor, a lid) or enlarge the box",
                ["x", "y", "z"][axis]
            ))),
        }
    }

    /// The wall contacts of the last force evaluation, for a pour.
    pub(super) fn wall_contacts(&self) -> Option<u64> {
        self.pour.as_ref().map(|p| p.last_wall_contacts)
    }
}
