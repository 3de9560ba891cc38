//! What a simulation advances, kept apart from the workspace that advances it (rapier's split
//! of bodies from pipeline): the particles and how they move. The engine's stages and the
//! force kernels read and write this; the Verlet list, the batches and the counters are theirs.
//!
//! Rows are in storage order, which every list build re-sorts spatially (so that neighbours
//! sit close in memory); `ids` says whose row is whose, and results leave in id order.

use super::verlet::permute;

/// The particles of one simulation, row i of every field belonging to one sphere.
#[derive(Clone, Debug, Default)]
pub struct State {
    /// Particle ids (1-based).
    pub ids: Vec<u32>,
    /// Centres, m (periodic coordinates wrapped only at list builds).
    pub positions: Vec<[f64; 3]>,
    /// v(t − dt/2) once stepping has started (what the damping sees, as in LIGGGHTS), m/s.
    pub velocities: Vec<[f64; 3]>,
    /// ω at the same half step, rad/s; zero and never kicked without a tangential law.
    pub angular_velocities: Vec<[f64; 3]>,
    /// Force of the last evaluation, N.
    pub forces: Vec<[f64; 3]>,
    /// Torque of the last evaluation, N·m (zero without a tangential law).
    pub torques: Vec<[f64; 3]>,
    /// Initial radii b_i, m: radius i is b_i·s_k after growth event k.
    pub base_radii: Vec<f64>,
    /// Current radii r_i, m.
    pub radii: Vec<f64>,
    /// m_i = ρ(4/3)πr_i³, kg.
    pub masses: Vec<f64>,
    /// 1/m_i and 1/I_i with I_i = (2/5)m_i r_i², so that the kicks multiply.
    pub inverse_masses: Vec<f64>,
    pub inverse_inertias: Vec<f64>,
    /// Elastic tangential displacement of each listed pair, m (list order; empty or zeros
    /// without a tangential law).
    pub shear: Vec<[f64; 3]>,
    /// Whether `velocities` are half-step values (stepping has started).
    pub at_half_step: bool,
    /// Whether each evaluation keeps its pair forces in `pair_forces` (a run that writes
    /// contact files); off, the kernels skip the copy and the vector stays empty.
    pub records_pair_forces: bool,
    /// The force on each listed pair's owner by its partner at the last evaluation, N (list
    /// order; NaN where the pair does not touch).
    pub pair_forces: Vec<[f64; 3]>,
}

impl State {
    /// Spheres of initial radii `radii` at `positions` with `velocities` (ids 1…N in this
    /// order), at rest in rotation; sizes are set by the kernel before the first step.
    pub fn new(radii: Vec<f64>, positions: Vec<[f64; 3]>, velocities: Vec<[f64; 3]>) -> Self {
        let n = positions.len();
        assert_eq!(velocities.len(), n);
        assert_eq!(radii.len(), n);
        State {
            ids: (1..=n as u32).collect(),
            positions,
            velocities,
            angular_velocities: vec![[0.0; 3]; n],
            forces: vec![[0.0; 3]; n],
            torques: vec![[0.0; 3]; n],
            base_radii: radii,
            radii: vec![0.0; n],
            masses: vec![0.0; n],
            inverse_masses: vec![0.0; n],
            inverse_inertias: vec![0.0; n],
            shear: Vec::new(),
            at_half_step: false,
            records_pair_forces: false,
            pair_forces: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// I = (2/5) m r² of a solid sphere, kg·m².
    pub fn moment_of_inertia(&self, i: usize) -> f64 {
        0.4 * self.masses[i] * self.radii[i] * self.radii[i]
    }

    /// 1/m_i and 1/I_i from the current masses and radii.
    pub fn set_inverses(&mut self) {
        for i in 0..self.masses.len() {
            self.inverse_masses[i] = 1.0 / self.masses[i];
            self.inverse_inertias[i] = 1.0 / self.moment_of_inertia(i);
        }
    }

    /// Re-orders the rows a list build does not move itself (it moves ids, positions,
    /// velocities, forces and, for spheres of several sizes, radii) into the build's `order`.
    pub fn permute_the_rest(
        &mut self,
        order: &[u32],
        scratch: &mut Vec<f64>,
        scratch3: &mut Vec<[f64; 3]>,
    ) {
        permute(order, &mut self.base_radii, scratch);
        permute(order, &mut self.masses, scratch);
        permute(order, &mut self.inverse_masses, scratch);
        permute(order, &mut self.inverse_inertias, scratch);
        permute(order, &mut self.angular_velocities, scratch3);
        permute(order, &mut self.torques, scratch3);
    }

    /// Adds `k` spheres (a pour's batch) with the next ids, at rest in rotation.
    pub fn extend(&mut self, radii: &[f64], positions: Vec<[f64; 3]>, velocities: Vec<[f64; 3]>) {
        let first_id = self.ids.len() as u32 + 1;
        self.ids.extend(first_id..first_id + radii.len() as u32);
        self.base_radii.extend_from_slice(radii);
        self.positions.extend(positions);
        self.velocities.extend(velocities);
        let n = self.ids.len();
        for a in [
            &mut self.angular_velocities,
            &mut self.forces,
            &mut self.torques,
        ] {
            a.resize(n, [0.0; 3]);
        }
        for a in [
            &mut self.radii,
            &mut self.masses,
            &mut self.inverse_masses,
            &mut self.inverse_inertias,
        ] {
            a.resize(n, 0.0);
        }
    }
}
