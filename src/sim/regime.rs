//! Whether a growth run stays in the regime it models: a packing that grows slowly enough for
//! its contacts to keep up (quasi-static growth). Two checks at every milestone, each with its
//! stated bound; a run that leaves the regime still finishes, and says so (stderr, `run.json`,
//! the snapshot JSON's `diagnostics.warnings`, the study table's `warnings` column).
//!
//! **Overlap.** A quasi-static packing of frictionless, non-cohesive spheres overlaps for two
//! reasons only: collisions at its current kinetic energy, which reach the Hertz overlap
//! δ_v = (15 m* v²/(16 Y* √R*))^(2/5) at the relative speed v = √2 v_rms,
//! v_rms = √(2 E_kin/(N m)) (Johnson, Contact Mechanics, §11.4), and, above random close
//! packing (φ_J ≈ 0.64), the nominal φ = Σ (4/3)π r_i³ / V itself: compressing a packing at φ_J
//! affinely to φ gives δ/d = 1 − (φ_J/φ)^(1/3) (0.072 at φ 0.8; real packings rearrange and
//! overlap less, 0.056 in the reference run). The bound on the mean δ/d is
//! [`OVERLAP_SLACK`] + δ_v/d + [`OVERLAP_FACTOR`] · max(0, 1 − (φ_J/φ)^(1/3)). The reference
//! study's runs (e 0.1–1, grow_every 10–100) stay below it; a run whose
//! physical time is cut 1000-fold (dt 1e-10 s, φ 0.05) has 0.167 against 0.096.
//!
//! **Growth per collision.** Growth closes every gap at 2ṙ, with ṙ = r ln(R_T/R_0)/(grow_steps
//! dt) on the closed-form schedule. A collision at the relative speed v of the current kinetic
//! energy (v = √2 v_rms, v_rms = √(2 E_kin/(N m))) lasts the Hertz time
//! t_c = 2.868 (m*²/(R* Y*² v))^(1/5) and reaches the overlap δ_v = (15 m* v²/(16 Y* √R*))^(2/5)
//! (Johnson, Contact Mechanics, §11.4). When growth alone adds more than that overlap within one
//! collision, G = 2ṙ t_c / δ_v > 1, the overlaps are set by the growth, not by the contacts. The
//! reference study's runs (e 0.1–1, grow_every 10–100) have G ≤ 0.4 once dense (φ ≥ 0.6) but
//! up to 5.6 while dilute (φ 0.1: rare, slow collisions) — harmless there, since growth then
//! closes gaps rather than compressing contacts, and the overlaps stay at 0.005 d or below.
//! Runs whose physical time is cut 1000-fold have G = 6.5–40 with overlaps of 0.03–0.17 d. The
//! warning therefore needs both G > [`WARN_GROWTH_PER_COLLISION`] = 3 and a mean overlap above
//! [`GROWTH_CHECK_MIN_OVERLAP`] = 0.01 d.
//!
//! **Energy without a source.** Once the radii stop growing, nothing supplies energy: the
//! normal damping and Coulomb friction only dissipate, so the mechanical energy E = E_kin +
//! Σ (8/15) Y* √R* δ^(5/2) (+ rotational) can only fall (or, with e = 1, stay). Velocity Verlet
//! conserves it to O(dt²) on resolved contacts — at the largest timestep a scene accepts
//! (dt just under the Rayleigh time) an elastic (e = 1) packing at φ 0.8 keeps E to 1e-4 over
//! 20 000 relaxation steps. A rise of more than [`ENERGY_RISE_TOLERANCE`] over E at the end of
//! growth, at a relaxation frame or the end, means the integration is feeding energy in
//! (unresolved contacts). Growth itself is a source (it compresses the contacts), so the check
//! starts when it ends; cohesive and frictional scenes hold energy this sum does not count
//! (the cohesive potential, the tangential springs) and are not checked.
//!
//! **Small strain.** Whatever φ, a mean δ/d above [`HERTZ_SMALL_STRAIN_OVERLAP`] = 0.1 is out
//! of Hertz's range (contact radius a = √(R*δ) no longer small against R): warned for every
//! contact law, since each uses Hertz's elastic force.
//!
//! Cohesive models hold an equilibrium overlap of their own (sJKR2: about 0.2 d for the study's
//! material) and slow collisions stick: neither check applies to them.

use super::diagnostics::{Diagnostics, SimWarning, WarningKind};
use super::schedule::GrowthSchedule;

/// Random close packing of frictionless monodisperse spheres (volume fraction).
pub const PHI_JAMMING: f64 = 0.64;
/// Random loose packing, where strongly frictional spheres jam (μ → ∞; Silbert et al. 2002,
/// Song, Wang & Makse 2008: φ_J ≈ 0.55–0.59 for μ = 0.5–∞). Frictional scenes take it as their
/// jamming point, so their overlap bound is never tighter than the truth.
pub const PHI_RANDOM_LOOSE: f64 = 0.55;
/// Mean δ/d always tolerated: overlaps below half a per cent of d never warn.
pub const OVERLAP_SLACK: f64 = 0.005;
/// Margin over the affine-compression overlap above jamming.
pub const OVERLAP_FACTOR: f64 = 1.5;
/// Largest growth-per-collision ratio G before a warning.
pub const WARN_GROWTH_PER_COLLISION: f64 = 3.0;
/// Mean δ/d below which growth cannot be compressing the contacts (no growth warning).
pub const GROWTH_CHECK_MIN_OVERLAP: f64 = 0.01;

/// Mean δ/d beyond which Hertz's law is out of its range, whatever φ: the theory assumes a
/// contact radius small against the sphere (a ≪ R; Johnson, Contact Mechanics, 1985, §4.2),
/// and for equal spheres a² = R*δ = (r/2)·δ gives a/r = 0.32 at δ/d = 0.1.
pub const HERTZ_SMALL_STRAIN_OVERLAP: f64 = 0.1;

/// Largest relative rise of the mechanical energy after growth before a warning.
pub const ENERGY_RISE_TOLERANCE: f64 = 0.01;

/// E_kin + elastic + rotational energy, J.
pub fn mechanical_energy_j(d: &Diagnostics) -> f64 {
    d.kinetic_energy_j + d.elastic_energy_j + d.rotational_kinetic_energy_j.unwrap_or(0.0)
}

/// The warning when the mechanical energy at `now` exceeds that at the end of growth
/// (`after_growth`) by more than [`ENERGY_RISE_TOLERANCE`], or is not finite.
pub fn energy_warning(after_growth: &Diagnostics, now: &Diagnostics) -> Option<SimWarning> {
    let (e0, e) = (mechanical_energy_j(after_growth), mechanical_energy_j(now));
    if e <= e0 * (1.0 + ENERGY_RISE_TOLERANCE) {
        return None;
    }
    let text = format!(
        "energy: the kinetic + elastic energy rose from {e0:.4e} J at the end of growth (step {}) to {e:.4e} J at step {} ({:+.2} %), with nothing to supply it: the integration adds energy (unresolved contacts); lower growth.timestep_s",
        after_growth.step,
        now.step,
        100.0 * (e / e0 - 1.0)
    );
    Some(SimWarning::new(WarningKind::Energy, text))
}

/// The bound on the mean δ/d at nominal volume fraction `phi`, with `collision_overlap` the
/// Hertz overlap δ_v/d of a collision at the current kinetic energy.
pub fn overlap_bound(phi: f64, collision_overlap: f64) -> f64 {
    overlap_bound_from(PHI_JAMMING, phi, collision_overlap)
}

/// [`overlap_bound`] for a packing that jams at `phi_jamming`.
pub fn overlap_bound_from(phi_jamming: f64, phi: f64, collision_overlap: f64) -> f64 {
    let affine = if phi > phi_jamming {
        1.0 - (phi_jamming / phi).cbrt()
    } else {
        0.0
    };
    OVERLAP_SLACK + collision_overlap + OVERLAP_FACTOR * affine
}

/// What the checks need of the material and the schedule.
#[derive(Clone, Copy, Debug)]
pub struct Regime {
    /// Y* = Y/(2(1 − ν²)) of two equal spheres, Pa.
    pub y_eff_pa: f64,
    pub density_kg_m3: f64,
    pub timestep_s: f64,
    /// Whether the contact law is cohesive (no overlap check then).
    pub cohesive: bool,
    /// Whether contacts have friction: the packing then jams at [`PHI_RANDOM_LOOSE`] (overlap
    /// bound), and above it growth compresses a jammed packing by design (no growth check).
    pub frictional: bool,
}

impl Regime {
    /// Mass m, reduced mass and radius, the collision speed v = √2 v_rms and the Hertz overlap
    /// δ_v of a collision at v (m); None when nothing moves.
    fn collision(&self, d: &Diagnostics, count: usize) -> Option<(f64, f64, f64, f64)> {
        let r = d.radius_m;
        let m = self.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let v = std::f64::consts::SQRT_2 * (2.0 * d.kinetic_energy_j / (count as f64 * m)).sqrt();
        if !(v > 0.0) || count == 0 {
            return None;
        }
        let (m_red, r_red) = (m / 2.0, r / 2.0);
        let delta_v = (15.0 * m_red * v * v / (16.0 * self.y_eff_pa * r_red.sqrt())).powf(0.4);
        Some((m_red, r_red, v, delta_v))
    }

    /// The growth-per-collision ratio G at this state, or None when nothing moves or the radius
    /// no longer grows (relaxation after the last growth event).
    pub fn growth_per_collision(
        &self,
        d: &Diagnostics,
        schedule: &GrowthSchedule,
        count: usize,
    ) -> Option<f64> {
        let grow_steps = schedule.events * schedule.grow_every;
        if d.step > grow_steps || grow_steps == 0 {
            return None;
        }
        let (m_red, r_red, v, delta_v) = self.collision(d, count)?;
        let rdot = d.radius_m * (schedule.radius_target_m / schedule.radius_start_m).ln()
            / (grow_steps as f64 * self.timestep_s);
        let t_c = super::contact::hertz_time_s(m_red, r_red, self.y_eff_pa, v);
        Some(2.0 * rdot * t_c / delta_v)
    }

    /// The warnings that apply to this state (empty when none).
    pub fn warnings(
        &self,
        d: &Diagnostics,
        schedule: &GrowthSchedule,
        count: usize,
    ) -> Vec<SimWarning> {
        let mut w = Vec::new();
        if d.mean_overlap_over_diameter > HERTZ_SMALL_STRAIN_OVERLAP {
            w.push(SimWarning::new(WarningKind::SmallStrain, format!(
                "small strain: mean delta/d = {:.4} at volume fraction {:.4} (step {}) is beyond {HERTZ_SMALL_STRAIN_OVERLAP}, where Hertz's small-strain law no longer describes the contacts (contact radius a = √(R*δ) ≥ 0.32 r): the numbers describe a compressed solid more than a packing; lower growth.alpha_target",
                d.mean_overlap_over_diameter, d.volume_fraction, d.step
            )));
        }
        if self.cohesive {
            return w;
        }
        let collision = self
            .collision(d, count)
            .map_or(0.0, |c| c.3 / (2.0 * d.radius_m));
        let phi_jamming = if self.frictional {
            PHI_RANDOM_LOOSE
        } else {
            PHI_JAMMING
        };
        let bound = overlap_bound_from(phi_jamming, d.volume_fraction, collision);
        if d.mean_overlap_over_diameter > bound {
            w.push(SimWarning::new(WarningKind::Overlap, format!(
                "overlap: mean delta/d = {:.4} at volume fraction {:.4} (step {}) exceeds {bound:.4}, what collisions at this kinetic energy ({collision:.4}) and the volume fraction need: the radii grow faster than the contacts push the spheres apart; raise growth.grow_steps or growth.timestep_s",
                d.mean_overlap_over_diameter, d.volume_fraction, d.step
            )));
        }
        let jammed_by_friction = self.frictional && d.volume_fraction > PHI_RANDOM_LOOSE;
        if let Some(g) = self
            .growth_per_collision(d, schedule, count)
            .filter(|_| !jammed_by_friction)
        {
            if g > WARN_GROWTH_PER_COLLISION
                && d.mean_overlap_over_diameter > GROWTH_CHECK_MIN_OVERLAP
            {
                w.push(SimWarning::new(WarningKind::Growth, format!(
                    "growth: the radii grow by {g:.2} times the overlap of one collision within it (2 r' t_c / delta_v at volume fraction {:.4}, step {}; bound {WARN_GROWTH_PER_COLLISION}): growth, not the contacts, sets the overlaps; raise growth.grow_steps or growth.timestep_s",
                    d.volume_fraction, d.step
                )));
            }
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_may_fall_or_stay_but_not_rise_after_growth() {
        let at = |step, kinetic, elastic, rotational| Diagnostics {
            step,
            kinetic_energy_j: kinetic,
            elastic_energy_j: elastic,
            rotational_kinetic_energy_j: rotational,
            ..Default::default()
        };
        let end = at(100, 1.0, 2.0, None);
        assert!(energy_warning(&end, &at(200, 0.5, 1.0, None)).is_none());
        assert!(energy_warning(&end, &at(200, 1.0, 2.02, None)).is_none());
        let w = energy_warning(&end, &at(300, 2.0, 2.0, None)).unwrap();
        assert_eq!(w.kind, WarningKind::Energy);
        let w = w.text;
        assert!(
            w.starts_with("energy:") && w.contains("step 300") && w.contains("+33.33 %"),
            "{w}"
        );
        // Rotation counts: spin taken from translation is no rise.
        let spinning = at(100, 1.0, 2.0, Some(1.0));
        assert!(energy_warning(&spinning, &at(200, 2.0, 2.0, Some(0.0))).is_none());
        // A state gone to NaN or infinity is a rise.
        assert!(energy_warning(&end, &at(200, f64::NAN, 2.0, None)).is_some());
        assert!(energy_warning(&end, &at(200, f64::INFINITY, 2.0, None)).is_some());
        // Nothing moving and nothing touching stays so.
        let rest = at(100, 0.0, 0.0, None);
        assert!(energy_warning(&rest, &at(200, 0.0, 0.0, None)).is_none());
    }

    #[test]
    fn the_overlap_bound_follows_affine_compression_above_jamming() {
        assert_eq!(overlap_bound(0.3, 0.0), OVERLAP_SLACK);
        assert_eq!(overlap_bound(PHI_JAMMING, 0.01), OVERLAP_SLACK + 0.01);
        let at_08 = OVERLAP_SLACK + OVERLAP_FACTOR * (1.0 - (0.8f64 / 0.64).powf(-1.0 / 3.0));
        assert!((overlap_bound(0.8, 0.0) - at_08).abs() < 1e-15);
        assert!((overlap_bound(0.8, 0.0) - 0.1126).abs() < 1e-4);
    }

    #[test]
    fn the_collision_overlap_is_hertz_max_compression() {
        // Johnson §11.4: δ_max = (15 m* v²/(16 E* √R*))^(2/5); for a sphere pair of the study
        // (r = 2e-6 m, ρ = 2500, Y* = 3.1348e6 Pa) at v_rms = 0.1 m/s, computed by hand:
        let r: f64 = 2e-6;
        let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let y = 5e6 / (2.0 * (1.0 - 0.45f64 * 0.45));
        let reg = Regime {
            y_eff_pa: y,
            density_kg_m3: 2500.0,
            timestep_s: 1e-7,
            cohesive: false,
            frictional: false,
        };
        let mut d = Diagnostics::default();
        d.radius_m = r;
        d.kinetic_energy_j = 0.5 * m * 0.1f64.powi(2) * 10.0; // 10 spheres at 0.1 m/s
        let (_, _, v, delta) = reg.collision(&d, 10).unwrap();
        assert!((v - 0.1 * std::f64::consts::SQRT_2).abs() < 1e-15);
        let expect = (15.0 * (m / 2.0) * v * v / (16.0 * y * (r / 2.0).sqrt())).powf(0.4);
        assert!((delta - expect).abs() < 1e-12 * expect);
        // The energy balance it comes from: ½ m* v² = (8/15) E* √R* δ^(5/2).
        let elastic = 8.0 / 15.0 * y * (r / 2.0).sqrt() * delta.powf(2.5);
        assert!((elastic - 0.5 * (m / 2.0) * v * v).abs() < 1e-12 * elastic);
        d.kinetic_energy_j = 0.0;
        assert!(reg.collision(&d, 10).is_none());
    }
}
