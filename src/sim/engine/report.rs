//! What a simulation reports between steps: full-step velocities, diagnostics, timestep
//! warnings and the state in id order.

use super::Simulation;
use crate::sim::diagnostics::{
    Diagnostics, SimWarning, WarningKind, WARN_DT_OVER_HERTZ, WARN_DT_OVER_RAYLEIGH,
};
use crate::sim::kernel::Kernel;
use crate::sim::regime::Regime;
use std::time::Instant;

/// A simulation's state in id order: ids, centres (snapshot coordinates), velocities, angular
/// velocities (m/s, rad/s, full step) and radii (m).
pub type StateById = (
    Vec<u32>,
    Vec<[f64; 3]>,
    Vec<[f64; 3]>,
    Vec<[f64; 3]>,
    Vec<f64>,
);

/// One touching pair of the last force evaluation: its ids (the smaller first), the force on
/// the first by the second and that force's normal part, N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairContact {
    pub ids: [u32; 2],
    pub force_n: [f64; 3],
    pub normal_force_n: [f64; 3],
}

impl<K: Kernel> Simulation<K> {
    /// The touching pairs of the last force evaluation in id order, `None` unless the run
    /// records its pair forces (`output.contacts`). With a tangential law the normal part is
    /// the force projected on the unit vector between the centres, as the evaluation saw them.
    pub fn contacts_by_id(&self) -> Option<Vec<PairContact>> {
        let s = &self.state;
        if !s.records_pair_forces {
            return None;
        }
        let list = &self.list;
        let touching = s
            .pair_forces
            .iter()
            .enumerate()
            .filter(|(_, f)| !f[0].is_nan());
        let mut contacts: Vec<PairContact> = touching
            .map(|(k, &force)| {
                let (i, j) = (list.owners[k] as usize, list.partners[k] as usize);
                let shift = &list.shift_table[list.shifts[k] as usize];
                let d = [0, 1, 2].map(|c| (s.positions[i][c] - s.positions[j][c]) - shift[c]);
                let length = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let n = d.map(|x| if length > 0.0 { x / length } else { 0.0 });
                let along = force[0] * n[0] + force[1] * n[1] + force[2] * n[2];
                // Without a tangential law the force is normal by construction: exactly so.
                let normal = if K::ROTATES {
                    n.map(|x| along * x)
                } else {
                    force
                };
                let (a, b) = (s.ids[i], s.ids[j]);
                let (ids, sign) = if a < b { ([a, b], 1.0) } else { ([b, a], -1.0) };
                PairContact {
                    ids,
                    force_n: force.map(|x| sign * x),
                    normal_force_n: normal.map(|x| sign * x),
                }
            })
            .collect();
        contacts.sort_unstable_by_key(|c| c.ids);
        Some(contacts)
    }

    /// v(t) and ω(t) from the stored half-step values (velocity Verlet's second half kicks,
    /// v(t) = v(t − dt/2) + F(t)·dt/(2m)).
    pub fn velocities_full_step(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let s = &self.state;
        if !s.at_half_step {
            return (s.velocities.clone(), s.angular_velocities.clone());
        }
        let half = 0.5 * self.timestep_s;
        let v = (0..s.len())
            .map(|i| {
                let k = half / s.masses[i];
                let (v, f) = (&s.velocities[i], &s.forces[i]);
                [v[0] + f[0] * k, v[1] + f[1] * k, v[2] + f[2] * k]
            })
            .collect();
        let w = (0..s.len())
            .map(|i| {
                if !K::ROTATES {
                    return s.angular_velocities[i];
                }
                let k = half / s.moment_of_inertia(i);
                let (w, t) = (&s.angular_velocities[i], &s.torques[i]);
                [w[0] + t[0] * k, w[1] + t[1] * k, w[2] + t[2] * k]
            })
            .collect();
        (v, w)
    }

    /// dt over the Rayleigh time and over the collision time, for the smallest spheres (the
    /// shortest times) at the fastest relative speed `max_speed` allows: twice it in a growth
    /// (two spheres head-on, their directions random), `max_speed` itself in a pour, whose
    /// fastest collisions are spheres falling onto a bed or a floor at rest.
    fn timestep_ratios(&self, max_speed: f64) -> (f64, f64) {
        let material = (self.density_kg_m3, self.youngs_pa, self.poisson);
        let relative = if self.is_pour() {
            max_speed
        } else {
            2.0 * max_speed
        };
        let r = self.smallest_radius_m;
        self.kernel
            .timestep_ratios(material, self.timestep_s, r, relative)
    }

    /// The timestep warnings that apply now (empty when none), for growth events with contacts.
    pub fn timestep_warnings(&self) -> Vec<SimWarning> {
        let mut w = Vec::new();
        if self.last_contacts == 0 {
            return w;
        }
        let (rayleigh, collision) = self.timestep_ratios(self.last_max_speed);
        let whom = if self.smallest_radius_m < self.largest_radius_m {
            " for the smallest spheres"
        } else {
            ""
        };
        let (step, phi) = (self.step, self.volume_fraction());
        if rayleigh > WARN_DT_OVER_RAYLEIGH {
            w.push(SimWarning::new(WarningKind::RayleighTime, format!(
                "dt/T_Rayleigh = {rayleigh:.3} > {WARN_DT_OVER_RAYLEIGH}{whom} with contacts (step {step}, volume fraction {phi:.4}): contacts are poorly resolved"
            )));
        }
        if collision > WARN_DT_OVER_HERTZ {
            w.push(SimWarning::new(WarningKind::HertzTime, format!(
                "dt/T_{} = {collision:.3} > {WARN_DT_OVER_HERTZ}{whom} with contacts (step {step}, volume fraction {phi:.4}): fewer than 10 steps per collision",
                K::COLLISION,
            )));
        }
        w
    }

    /// Energies, contacts, overlaps, speeds and timestep ratios now. `radius_m` is the largest
    /// radius; overlaps are δ over the pair's mean diameter r_i + r_j.
    pub fn diagnostics(&mut self) -> Diagnostics {
        let t = Instant::now();
        let pairs = self
            .kernel
            .pair_sums(&self.state, &self.list, self.schedule.box_edge_m);
        let (v, w) = self.velocities_full_step();
        let s = &self.state;
        let (mut kinetic, mut rotational, mut max_speed_sq) = (0.0, 0.0, 0.0f64);
        let mut momentum = [0.0; 3];
        for i in 0..s.len() {
            let speed_sq = v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2];
            kinetic += 0.5 * s.masses[i] * speed_sq;
            max_speed_sq = max_speed_sq.max(speed_sq);
            for c in 0..3 {
                momentum[c] += s.masses[i] * v[i][c];
            }
            if K::ROTATES {
                let o = w[i][0] * w[i][0] + w[i][1] * w[i][1] + w[i][2] * w[i][2];
                rotational += 0.5 * s.moment_of_inertia(i) * o;
            }
        }
        let max_speed = max_speed_sq.sqrt();
        let (rayleigh, hertz) = self.timestep_ratios(max_speed);
        let mut diagnostics = Diagnostics {
            step: self.step,
            time_s: self.step as f64 * self.timestep_s,
            growth_event: self.event,
            volume_fraction: self.volume_fraction(),
            radius_m: self.largest_radius_m,
            kinetic_energy_j: kinetic,
            elastic_energy_j: pairs.elastic_j,
            contacts: pairs.contacts,
            contacts_per_particle: if s.is_empty() {
                0.0
            } else {
                2.0 * pairs.contacts as f64 / s.len() as f64
            },
            mean_overlap_over_diameter: pairs.mean_overlap_over_d,
            max_overlap_over_diameter: pairs.max_overlap_over_d,
            max_speed_m_s: max_speed,
            momentum_kg_m_s: momentum,
            dt_over_rayleigh_time: rayleigh,
            dt_over_hertz_time: hertz,
            warnings: Vec::new(),
            wall_contacts: self.wall_contacts(),
            ..Default::default()
        };
        if K::ROTATES {
            diagnostics.rotational_kinetic_energy_j = Some(rotational);
            diagnostics.sliding_contacts = Some(self.last_sliding);
            diagnostics.friction_work_j = Some(self.friction_work_j);
        }
        // The regime bounds are calibrated on identical spheres (docs/physics.md), and they
        // are Hertz's: a law of given stiffnesses has none.
        let material = self.kernel.material_modulus_pa();
        if let (None, Some(y_eff_pa)) = (self.schedule.polydisperse_volume_m3, material) {
            let regime = Regime {
                y_eff_pa,
                density_kg_m3: self.density_kg_m3,
                timestep_s: self.timestep_s,
                cohesive: K::COHESIVE,
                frictional: K::ROTATES,
            };
            diagnostics.warnings = regime.warnings(&diagnostics, &self.schedule, self.len());
        }
        self.counters.diagnostics_s += t.elapsed().as_secs_f64();
        diagnostics
    }

    /// The storage rows in id order.
    fn rows_by_id(&self) -> Vec<usize> {
        let ids = &self.state.ids;
        let mut order: Vec<usize> = (0..ids.len()).collect();
        order.sort_unstable_by_key(|&i| ids[i]);
        order
    }

    /// The net force of the last evaluation on each sphere (pairs, walls and gravity), N, in
    /// id order.
    pub fn forces_by_id(&self) -> Vec<[f64; 3]> {
        let f = &self.state.forces;
        self.rows_by_id().into_iter().map(|i| f[i]).collect()
    }

    /// Ids, snapshot positions, velocities, angular velocities and radii, sorted by id.
    pub fn state_by_id(&self) -> StateById {
        let s = &self.state;
        let order = self.rows_by_id();
        let (v, w) = self.velocities_full_step();
        (
            order.iter().map(|&i| s.ids[i]).collect(),
            order.iter().map(|&i| self.place(&s.positions[i])).collect(),
            order.iter().map(|&i| v[i]).collect(),
            order.iter().map(|&i| w[i]).collect(),
            order.iter().map(|&i| s.radii[i]).collect(),
        )
    }
}
