//! The normal contact law of the `Individual` kernel, as a compile-time policy ([`NormalLaw`]):
//! Hertz on material constants (LIGGGHTS `model hertz`, the study's law) or the linear
//! spring–dashpot of LAMMPS `pair_style gran/hooke/history` ([`Hooke`]).
//!
//! A normal law gives each contact four things: the normal force (elastic and damping parts,
//! cohesion apart), the tangential stiffness k_t and damping γ_t that the tangential policy
//! uses, and the lever arm from a centre to the contact point. Each combination of normal,
//! cohesion and tangential policy is its own monomorphised kernel, so a scene pays only for
//! the law it names.
//!
//! Where the engines differ, and what granpack follows:
//! - Hertz: LIGGGHTS `normal_model_hertz.h` with `surface_model_default.h`'s lever r − δ/2
//!   (LAMMPS `pair_style granular … hertz/material` uses the same lever);
//! - Hooke: LAMMPS `pair_gran_hooke_history.cpp`, whose lever is the full radius r and whose
//!   stiffnesses and damping rates are given, not derived from a material (LIGGGHTS' `model
//!   hooke` derives k_n from Y*, R* and a characteristic velocity instead; that law is not
//!   here).

use super::contact::{effective_modulus_pa, effective_shear_modulus_pa, hertz_time_s, Damping};
use std::f64::consts::PI;

/// One contact's normal law at overlap δ.
#[derive(Clone, Copy, Debug)]
pub struct NormalContact {
    /// F_n along the unit normal (towards the owner), elastic plus damping, no cohesion, N.
    pub force_n: f64,
    /// Tangential stiffness k_t, N/m.
    pub kt_n_m: f64,
    /// Tangential damping γ_t (force per velocity), kg/s.
    pub gammat_kg_s: f64,
}

/// A normal contact law.
pub trait NormalLaw: Copy + Send + Sync + 'static {
    const NAME: &'static str;
    /// The normal damping's name in kernel names ("elastic", "damped").
    const DAMPING: &'static str;
    /// The collision time's name in messages (`dt/T_Hertz`).
    const COLLISION: &'static str;
    /// The law at overlap `delta_m` > 0 for R* `rstar_m`, m* `mstar_kg` and normal relative
    /// velocity `vn_m_s` (owner minus partner, along the normal).
    fn contact(&self, delta_m: f64, rstar_m: f64, mstar_kg: f64, vn_m_s: f64) -> NormalContact;
    /// Distance from a sphere's centre to the contact point, m.
    fn lever_m(&self, radius_m: f64, delta_m: f64) -> f64;
    /// Elastic energy stored at overlap δ, ∫F_el dδ, J.
    fn elastic_energy_j(&self, delta_m: f64, rstar_m: f64) -> f64;
    /// Duration of a collision at relative normal speed `speed_m_s`, s (for the timestep
    /// checks: a step should be a small part of it).
    fn collision_time_s(&self, mstar_kg: f64, rstar_m: f64, speed_m_s: f64) -> f64;
    /// Y* of two identical spheres, Pa, when the law is built on a material (the Rayleigh
    /// check and the regime bounds need it); `None` for given stiffnesses.
    fn material_modulus_pa(&self) -> Option<f64>;
}

/// Hertz on material constants (LIGGGHTS `normal_model_hertz.h`): k_n = (4/3)Y*√(R*δ),
/// S_n = 2Y*√(R*δ), F_n = k_n δ − γ_n v_n with γ_n = −2√(5/6)β√(S_n m*); the tangential
/// stiffness k_t = 8G*√(R*δ) and damping γ_t = −2√(5/6)β√(k_t m*) (β from the restitution,
/// [`super::contact::damping_beta`]).
#[derive(Clone, Copy, Debug)]
pub struct Hertz<D: Damping> {
    /// Y*, Pa.
    pub y_eff_pa: f64,
    /// G*, Pa.
    pub g_eff_pa: f64,
    pub damping: D,
}

impl<D: Damping> Hertz<D> {
    /// The law of spheres of Young's modulus Y (Pa) and Poisson ratio ν, with damping `d`.
    pub fn on_material(youngs_modulus_pa: f64, poisson_ratio: f64, damping: D) -> Self {
        Hertz {
            y_eff_pa: effective_modulus_pa(youngs_modulus_pa, poisson_ratio),
            g_eff_pa: effective_shear_modulus_pa(youngs_modulus_pa, poisson_ratio),
            damping,
        }
    }
}

impl<D: Damping> NormalLaw for Hertz<D> {
    const NAME: &'static str = "hertz";
    const DAMPING: &'static str = D::NAME;
    const COLLISION: &'static str = "Hertz";
    #[inline(always)]
    fn contact(&self, delta: f64, rstar: f64, mstar: f64, vn: f64) -> NormalContact {
        let (y, dfac) = (self.y_eff_pa, self.damping.factor());
        let sqrtval = (rstar * delta).sqrt();
        let mut force_n = 4.0 / 3.0 * y * sqrtval * delta;
        if D::ACTIVE {
            force_n -= dfac * (2.0 * y * sqrtval * mstar).sqrt() * vn;
        }
        let kt = 8.0 * self.g_eff_pa * sqrtval;
        NormalContact {
            force_n,
            kt_n_m: kt,
            gammat_kg_s: if D::ACTIVE {
                dfac * (kt * mstar).sqrt()
            } else {
                0.0
            },
        }
    }
    #[inline(always)]
    fn lever_m(&self, radius_m: f64, delta_m: f64) -> f64 {
        radius_m - 0.5 * delta_m
    }
    /// (2/5)(4/3)Y*√R*·δ^(5/2).
    fn elastic_energy_j(&self, delta: f64, rstar: f64) -> f64 {
        0.4 * 4.0 / 3.0 * self.y_eff_pa * rstar.sqrt() * delta * delta * delta.sqrt()
    }
    fn collision_time_s(&self, mstar: f64, rstar: f64, speed: f64) -> f64 {
        hertz_time_s(mstar, rstar, self.y_eff_pa, speed)
    }
    fn material_modulus_pa(&self) -> Option<f64> {
        Some(self.y_eff_pa)
    }
}

/// The linear spring–dashpot of LAMMPS `pair_style gran/hooke/history k_n k_t γ_n γ_t μ
/// dampflag` (`pair_gran_hooke_history.cpp`, `pair_gran` manual page):
/// F_n = k_n δ − m* γ_n v_n, tangential spring k_t and damping m* γ_t, lever arm r.
/// `fix wall/gran hooke/history` applies the same law to a wall with m* = m.
#[derive(Clone, Copy, Debug)]
pub struct Hooke {
    /// k_n, N/m.
    pub kn_n_m: f64,
    /// k_t, N/m.
    pub kt_n_m: f64,
    /// γ_n, 1/s (a rate: the force is m* γ_n v_n).
    pub gamma_n_per_s: f64,
    /// γ_t, 1/s.
    pub gamma_t_per_s: f64,
}

impl NormalLaw for Hooke {
    const NAME: &'static str = "hooke";
    const DAMPING: &'static str = "damped";
    const COLLISION: &'static str = "Hooke";
    #[inline(always)]
    fn contact(&self, delta: f64, _rstar: f64, mstar: f64, vn: f64) -> NormalContact {
        NormalContact {
            force_n: self.kn_n_m * delta - mstar * self.gamma_n_per_s * vn,
            kt_n_m: self.kt_n_m,
            gammat_kg_s: mstar * self.gamma_t_per_s,
        }
    }
    #[inline(always)]
    fn lever_m(&self, radius_m: f64, _delta_m: f64) -> f64 {
        radius_m
    }
    /// k_n δ²/2.
    fn elastic_energy_j(&self, delta: f64, _rstar: f64) -> f64 {
        0.5 * self.kn_n_m * delta * delta
    }
    /// Half a period of the damped oscillator m*δ̈ = −k_n δ − m*γ_n δ̇: π/√(k_n/m* − γ_n²/4)
    /// (infinite when overdamped: the spheres never part by the spring alone).
    fn collision_time_s(&self, mstar: f64, _rstar: f64, _speed: f64) -> f64 {
        let g = self.gamma_n_per_s;
        let omega_sq = self.kn_n_m / mstar - 0.25 * g * g;
        if omega_sq > 0.0 {
            PI / omega_sq.sqrt()
        } else {
            f64::INFINITY
        }
    }
    fn material_modulus_pa(&self) -> Option<f64> {
        None
    }
}

impl Hooke {
    /// The coefficient of restitution of a head-on collision of effective mass m*, gravity
    /// and cohesion aside: e = exp(−γ_n t_c/2) with t_c the half period
    /// ([`NormalLaw::collision_time_s`]); 0 when overdamped.
    pub fn restitution(&self, mstar_kg: f64) -> f64 {
        let t = self.collision_time_s(mstar_kg, 0.0, 0.0);
        (-0.5 * self.gamma_n_per_s * t).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::{damping_beta, Viscoelastic};

    #[test]
    fn hertz_matches_the_liggghts_expressions() {
        let (y, g, e) = (3.1e6, 1.2e6, 0.4);
        let law = Hertz {
            y_eff_pa: y,
            g_eff_pa: g,
            damping: Viscoelastic::new(e),
        };
        let (delta, rstar, mstar, vn) = (1e-6, 5e-4, 2e-6, -0.03);
        let c = law.contact(delta, rstar, mstar, vn);
        let beta = damping_beta(e);
        let sn = 2.0 * y * (rstar * delta).sqrt();
        let gamma_n = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (sn * mstar).sqrt();
        let expect = 4.0 / 3.0 * y * (rstar * delta).sqrt() * delta - gamma_n * vn;
        assert!((c.force_n / expect - 1.0).abs() < 1e-13);
        let kt = 8.0 * g * (rstar * delta).sqrt();
        assert!((c.kt_n_m / kt - 1.0).abs() < 1e-13);
        let gamma_t = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (kt * mstar).sqrt();
        assert!((c.gammat_kg_s / gamma_t - 1.0).abs() < 1e-13);
        assert_eq!(law.lever_m(1e-3, 2e-6), 1e-3 - 1e-6);
    }

    #[test]
    fn hooke_is_the_lammps_spring_dashpot() {
        let law = Hooke {
            kn_n_m: 2000.0,
            kt_n_m: 2000.0 * 2.0 / 7.0,
            gamma_n_per_s: 50.0,
            gamma_t_per_s: 0.0,
        };
        let (delta, mstar, vn) = (1e-3, 0.25, -0.7);
        let c = law.contact(delta, 0.5, mstar, vn);
        assert!((c.force_n - (2000.0 * 1e-3 + 0.25 * 50.0 * 0.7)).abs() < 1e-12);
        assert_eq!((c.kt_n_m, c.gammat_kg_s), (2000.0 * 2.0 / 7.0, 0.0));
        assert_eq!(law.lever_m(0.5, 1e-3), 0.5);
        assert!((law.elastic_energy_j(1e-3, 0.5) - 1e-3).abs() < 1e-15);
        // The damped oscillator's restitution against its defining ODE, integrated finely:
        // a head-on collision at 1 m/s leaves at e m/s.
        let e = law.restitution(mstar);
        let (mut x, mut v, dt) = (0.0f64, 1.0f64, 1e-7);
        loop {
            // Velocity Verlet of ẍ = −(k/m*)x − γ ẋ is enough at this dt (error ~dt²).
            let a = -(2000.0 / mstar) * x - 50.0 * v;
            let vh = v + 0.5 * dt * a;
            x += dt * vh;
            let a2 = -(2000.0 / mstar) * x - 50.0 * vh;
            v = vh + 0.5 * dt * a2;
            if x <= 0.0 {
                break;
            }
        }
        assert!((-v / e - 1.0).abs() < 1e-4, "{} vs {e}", -v);
        // Overdamped: no half period, no rebound.
        let stiff = Hooke {
            gamma_n_per_s: 1e6,
            ..law
        };
        assert_eq!(stiff.collision_time_s(mstar, 0.0, 0.0), f64::INFINITY);
        assert_eq!(stiff.restitution(mstar), 0.0);
    }
}
