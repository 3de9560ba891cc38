//! Normal contact forces as LIGGGHTS codes them (`pair_style gran model hertz tangential off
//! [cohesion sjkr|sjkr2]`; `normal_model_hertz.h`, `cohesion_model_sjkr.h`,
//! `cohesion_model_sjkr2.h`; docs/reference.md §2).
//!
//! The damping and the cohesion are separate policies ([`Damping`], [`Cohesion`]) composed at
//! compile time into a [`ContactLaw`], LIGGGHTS-template style: each of the six combinations
//! is its own monomorphised kernel, so an elastic, cohesionless scene executes no damping or
//! cohesion instruction at all (`ACTIVE` is a constant the optimiser folds away).
//!
//! Pair i, j: d = |x_i − x_j| (minimum image), n = (x_i − x_j)/d, δ = r_i + r_j − d > 0,
//! v_n = (v_i − v_j)·n. Effective values 1/Y* = (1−ν_i²)/Y_i + (1−ν_j²)/Y_j,
//! R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j).
//! Hertz: k_n = (4/3)Y*√(R*δ), S_n = 2Y*√(R*δ), β = ln e/√(ln²e + π²),
//! γ_n = −2√(5/6)β√(S_n m*); F_n = k_n δ − γ_n v_n (not clipped at 0, as LIGGGHTS by default).
//! sJKR: F_coh = −k·A, A = −(π/4)(d−r_i−r_j)(d+r_i−r_j)(d−r_i+r_j)(d+r_i+r_j)/d² = π a²;
//! sJKR2: A = 2π(2R*)δ. Cohesion acts only while δ > 0.

use std::f64::consts::PI;

/// Effective modulus of two identical spheres, Y* = Y/(2(1−ν²)), Pa (3.1348e6 Pa for the
/// reference Y = 5e6 Pa, ν = 0.45).
pub fn effective_modulus_pa(youngs_modulus_pa: f64, poisson_ratio: f64) -> f64 {
    youngs_modulus_pa / (2.0 * (1.0 - poisson_ratio * poisson_ratio))
}

/// β = ln e/√(ln²e + π²), written as −1/√(1 + (π/ln e)²) so that it is continuous on [0, 1]
/// without special cases: e = 1 gives −0 (no damping), e → 0 gives −1 (ln e = −∞).
pub fn damping_beta(restitution: f64) -> f64 {
    let q = PI / restitution.ln();
    -1.0 / (1.0 + q * q).sqrt()
}

/// Rayleigh time T_R = πr√(ρ/G)/(0.1631ν + 0.8766), G = Y/(2(1+ν)), s
/// (LIGGGHTS `fix check/timestep/gran`; 2.52e-7 s for the reference spheres at r = 2e-6 m).
pub fn rayleigh_time_s(radius_m: f64, density_kg_m3: f64, youngs_pa: f64, poisson: f64) -> f64 {
    let shear = youngs_pa / (2.0 * (1.0 + poisson));
    PI * radius_m * (density_kg_m3 / shear).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Hertz contact duration t_c = 2.868·(m*²/(R*·Y*²·v))^(1/5) for an elastic impact at relative
/// normal speed v (Johnson, Contact Mechanics, §11.4), s. Infinite for v = 0.
pub fn hertz_time_s(
    reduced_mass_kg: f64,
    reduced_radius_m: f64,
    y_eff_pa: f64,
    speed_m_s: f64,
) -> f64 {
    2.868
        * (reduced_mass_kg * reduced_mass_kg / (reduced_radius_m * y_eff_pa * y_eff_pa * speed_m_s))
            .powf(0.2)
}

/// sJKR contact-circle area A = π a² for spheres r_i, r_j at centre distance d (general radii,
/// LIGGGHTS `cohesion_model_sjkr.h` with the leading minus that the report dropped).
pub fn sjkr_area_m2(ri: f64, rj: f64, d: f64) -> f64 {
    -(PI / 4.0) * ((d - ri - rj) * (d + ri - rj) * (d - ri + rj) * (d + ri + rj)) / (d * d)
}

/// Normal damping policy.
pub trait Damping: Copy + Send + Sync + 'static {
    const ACTIVE: bool;
    const NAME: &'static str;
    /// −2√(5/6)β (≥ 0); γ_n = this·√(S_n m*).
    fn factor(&self) -> f64;
}

/// e = 1: no damping.
#[derive(Clone, Copy, Debug)]
pub struct Elastic;

/// 0 ≤ e < 1: γ_n = −2√(5/6)β√(S_n m*).
#[derive(Clone, Copy, Debug)]
pub struct Viscoelastic {
    factor: f64,
}

impl Viscoelastic {
    pub fn new(restitution: f64) -> Self {
        Viscoelastic {
            factor: -2.0 * (5.0f64 / 6.0).sqrt() * damping_beta(restitution),
        }
    }
}

impl Damping for Elastic {
    const ACTIVE: bool = false;
    const NAME: &'static str = "elastic";
    fn factor(&self) -> f64 {
        0.0
    }
}

impl Damping for Viscoelastic {
    const ACTIVE: bool = true;
    const NAME: &'static str = "damped";
    fn factor(&self) -> f64 {
        self.factor
    }
}

/// Cohesion policy: the attractive force magnitude k·A while δ > 0.
pub trait Cohesion: Copy + Send + Sync + 'static {
    const ACTIVE: bool;
    const NAME: &'static str;
    /// Attraction (N, ≥ 0) between identical spheres of radius r at distance d, overlap δ.
    fn attraction(&self, radius_m: f64, d: f64, delta: f64) -> f64;
    /// Attraction (N, ≥ 0) between spheres r_i, r_j at distance d, overlap δ, R* = r_i r_j/(r_i + r_j).
    fn attraction_pair(&self, ri: f64, rj: f64, d: f64, delta: f64, rstar: f64) -> f64;
}

#[derive(Clone, Copy, Debug)]
pub struct NoCohesion;

/// sJKR with cohesion energy density k (J/m³).
#[derive(Clone, Copy, Debug)]
pub struct Sjkr {
    pub k_j_m3: f64,
}

/// sJKR2 with cohesion energy density k (J/m³).
#[derive(Clone, Copy, Debug)]
pub struct Sjkr2 {
    pub k_j_m3: f64,
}

impl Cohesion for NoCohesion {
    const ACTIVE: bool = false;
    const NAME: &'static str = "none";
    #[inline(always)]
    fn attraction(&self, _: f64, _: f64, _: f64) -> f64 {
        0.0
    }
    #[inline(always)]
    fn attraction_pair(&self, _: f64, _: f64, _: f64, _: f64, _: f64) -> f64 {
        0.0
    }
}

impl Cohesion for Sjkr {
    const ACTIVE: bool = true;
    const NAME: &'static str = "sjkr";
    /// For r_i = r_j = r the area reduces to (π/4)(2r − d)(2r + d) = (π/4)δ(4r − δ): no division
    /// by d, so it stays finite (π r²) even for coincident centres.
    #[inline(always)]
    fn attraction(&self, radius_m: f64, _d: f64, delta: f64) -> f64 {
        self.k_j_m3 * (PI / 4.0) * delta * (4.0 * radius_m - delta)
    }
    /// The general contact-circle area [`sjkr_area_m2`]; equal radii take the division-free form.
    #[inline(always)]
    fn attraction_pair(&self, ri: f64, rj: f64, d: f64, delta: f64, _rstar: f64) -> f64 {
        if ri == rj {
            self.attraction(ri, d, delta)
        } else {
            self.k_j_m3 * sjkr_area_m2(ri, rj, d)
        }
    }
}

impl Cohesion for Sjkr2 {
    const ACTIVE: bool = true;
    const NAME: &'static str = "sjkr2";
    /// A = 2π(2R*)δ with R* = r/2 for identical spheres.
    #[inline(always)]
    fn attraction(&self, radius_m: f64, _d: f64, delta: f64) -> f64 {
        self.k_j_m3 * 2.0 * PI * radius_m * delta
    }
    #[inline(always)]
    fn attraction_pair(&self, _ri: f64, _rj: f64, _d: f64, delta: f64, rstar: f64) -> f64 {
        self.k_j_m3 * 2.0 * PI * (2.0 * rstar) * delta
    }
}

/// Effective shear modulus of two identical spheres, G* = Y/(4(2−ν)(1+ν)), Pa: LIGGGHTS'
/// 1/G* = 2(2−ν_i)(1+ν_i)/Y_i + 2(2−ν_j)(1+ν_j)/Y_j (`pair gran` documentation).
pub fn effective_shear_modulus_pa(youngs_modulus_pa: f64, poisson_ratio: f64) -> f64 {
    youngs_modulus_pa / (4.0 * (2.0 - poisson_ratio) * (1.0 + poisson_ratio))
}

/// Tangential contact policy (LIGGGHTS `tangential off | history`).
pub trait Tangential: Copy + Send + Sync + 'static {
    /// Whether tangential forces, torques and rotation exist at all.
    const ACTIVE: bool;
    const NAME: &'static str;
    /// Whether the contact points' relative velocity takes the spheres' full radii,
    /// W = r_i ω_i + r_j ω_j, and a wall's torque the full radius, as LAMMPS' `GranularModel`
    /// does (`granular_model.cpp`, for `pair granular` and `fix wall/gran granular`; a pair's
    /// torque there still takes r − δ/2). Otherwise every one of them takes the normal law's
    /// lever arm ([`crate::sim::normal::NormalLaw::lever_m`]: r − δ/2 for Hertz, as LIGGGHTS'
    /// `surface_model_default.h`, and r for Hooke, as LAMMPS' `gran/hooke/history`).
    const FULL_RADIUS_KINEMATICS: bool = false;
    /// The tangential force on i of one contact, updating its elastic displacement `shear`
    /// (m), and whether the contact slid. `en` is the unit normal (from j to i), `vtr` the
    /// tangential relative velocity of the contact points (m/s), `kt` the tangential stiffness
    /// (N/m), `gammat` the tangential damping (kg/s), `normal_force_n` the normal force F_n
    /// without cohesion (N), `dt` the timestep (s).
    #[allow(clippy::too_many_arguments)]
    fn force(
        &self,
        en: [f64; 3],
        vtr: [f64; 3],
        kt: f64,
        gammat: f64,
        normal_force_n: f64,
        dt: f64,
        shear: &mut [f64; 3],
    ) -> ([f64; 3], bool);
}

/// No tangential force (`tangential off`): the frictionless study.
#[derive(Clone, Copy, Debug)]
pub struct Frictionless;

impl Tangential for Frictionless {
    const ACTIVE: bool = false;
    const NAME: &'static str = "frictionless";
    #[inline(always)]
    fn force(
        &self,
        _: [f64; 3],
        _: [f64; 3],
        _: f64,
        _: f64,
        _: f64,
        _: f64,
        _: &mut [f64; 3],
    ) -> ([f64; 3], bool) {
        ([0.0; 3], false)
    }
}

/// LIGGGHTS `tangential history` (`tangential_model_history.h`, documentation "gran
/// tangential history") with friction coefficient μ:
///
/// 1. ξ += v_tr·dt, then ξ −= (ξ·n)n (the displacement is projected onto the current contact
///    plane — rotated without rescaling);
/// 2. F_t = −k_t ξ with k_t = 8G*√(R*δ) (Mindlin's no-slip stiffness);
/// 3. if k_t|ξ| > μ|F_n| the contact slides: F_t ← F_t·μ|F_n|/(k_t|ξ|), ξ = −F_t/k_t, and no
///    damping; otherwise F_t −= γ_t v_tr with γ_t = −2√(5/6)β√(k_t m*).
///
/// |F_n| is the Hertz force with its damping, without cohesion (LIGGGHTS' `sidata.Fn`). The
/// history is zeroed when the spheres separate. Torques: τ_i = −c_i n × F_t, τ_j = −c_j n × F_t
/// with lever arms c = r − δ/2 (`surface_model_default.h`).
///
/// Where LAMMPS differs (`pair granular … tangential mindlin NULL xt μ` with `hertz/material`,
/// the closest model; `gran_sub_mod_tangential.cpp`): k_t = 8G*√(R*δ) and the lever arms
/// r − δ/2 are the same, but (1) LAMMPS first rotates the stored displacement onto the new
/// contact plane *and rescales it to keep its length*, then adds v_tr·dt — LIGGGHTS adds, then
/// projects without rescaling; (2) LAMMPS tests the whole |F_t| including damping against the
/// Coulomb limit and, when sliding, keeps only the elastic part in the history — LIGGGHTS tests
/// the elastic part k_t|ξ| and damps only sticking contacts; (3) LAMMPS' tangential damping is
/// `xt` times the normal model's damping prefactor, LIGGGHTS' is γ_t above, tied to e.
#[derive(Clone, Copy, Debug)]
pub struct HistoryFriction {
    /// Friction coefficient μ (dimensionless).
    pub mu: f64,
}

impl Tangential for HistoryFriction {
    const ACTIVE: bool = true;
    const NAME: &'static str = "history";
    #[inline(always)]
    fn force(
        &self,
        en: [f64; 3],
        vtr: [f64; 3],
        kt: f64,
        gammat: f64,
        normal_force_n: f64,
        dt: f64,
        shear: &mut [f64; 3],
    ) -> ([f64; 3], bool) {
        for c in 0..3 {
            shear[c] += vtr[c] * dt;
        }
        let along = shear[0] * en[0] + shear[1] * en[1] + shear[2] * en[2];
        for c in 0..3 {
            shear[c] -= along * en[c];
        }
        let magnitude = (shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2]).sqrt();
        let mut ft = [-kt * shear[0], -kt * shear[1], -kt * shear[2]];
        let elastic = kt * magnitude;
        let limit = self.mu * normal_force_n.abs();
        if elastic > limit {
            if magnitude != 0.0 {
                let ratio = limit / elastic;
                for c in 0..3 {
                    ft[c] *= ratio;
                    shear[c] = -ft[c] / kt;
                }
            } else {
                ft = [0.0; 3];
            }
            (ft, true)
        } else {
            for c in 0..3 {
                ft[c] -= gammat * vtr[c];
            }
            (ft, false)
        }
    }
}

/// LAMMPS' `tangential mindlin` (`pair_style granular`, `gran_sub_mod_tangential.cpp`,
/// `GranSubModTangentialMindlin::calculate_forces`, after Luding, Granular Matter 10 (2008)
/// 235, eq. 17, and Thornton et al., Powder Technology 223 (2013) 30, eq. 18), friction
/// coefficient μ:
///
/// 1. when ξ has a part along n (|ξ·n|·k_t > 1e-10·μ|F_n|), ξ is projected onto the contact
///    plane *and rescaled to its former length* — before the step's displacement is added;
/// 2. ξ += v_tr·dt;
/// 3. F_t = −k_t ξ − γ_t v_tr, damping included;
/// 4. if |F_t| > μ|F_n| the contact slides: F_t ← F_t·μ|F_n|/|F_t| and ξ keeps only the
///    elastic part of the capped force, ξ = −(F_t + γ_t v_tr)/k_t.
///
/// k_t = 8G*√(R*δ) and γ_t are those of [`HistoryFriction`] (the deck's `xt` makes LAMMPS'
/// damping the same), so the two policies differ only in the order of rotation and
/// increment, the rescaling, and what the Coulomb test sees; |F_n| is the normal force with
/// its damping, as in both engines. This is the law `granpack export lammps` writes for
/// friction, so a scene with it runs the same physics on both engines.
#[derive(Clone, Copy, Debug)]
pub struct MindlinFriction {
    /// Friction coefficient μ (dimensionless).
    pub mu: f64,
}

/// LAMMPS' threshold for rotating the history into the new contact plane (`EPSILON` in
/// `gran_sub_mod_tangential.cpp`).
const MINDLIN_FRAME_EPSILON: f64 = 1e-10;

impl Tangential for MindlinFriction {
    const ACTIVE: bool = true;
    const NAME: &'static str = "mindlin";
    const FULL_RADIUS_KINEMATICS: bool = true;
    #[inline(always)]
    fn force(
        &self,
        en: [f64; 3],
        vtr: [f64; 3],
        kt: f64,
        gammat: f64,
        normal_force_n: f64,
        dt: f64,
        shear: &mut [f64; 3],
    ) -> ([f64; 3], bool) {
        let len = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let limit = self.mu * normal_force_n.abs();
        let along = shear[0] * en[0] + shear[1] * en[1] + shear[2] * en[2];
        if along.abs() * kt > MINDLIN_FRAME_EPSILON * limit {
            let before = len(shear);
            for c in 0..3 {
                shear[c] -= along * en[c];
            }
            let after = len(shear);
            let scale = if after > 0.0 { before / after } else { 0.0 };
            for c in 0..3 {
                shear[c] *= scale;
            }
        }
        for c in 0..3 {
            shear[c] += vtr[c] * dt;
        }
        let damping = [-gammat * vtr[0], -gammat * vtr[1], -gammat * vtr[2]];
        let mut ft = [0, 1, 2].map(|c| -kt * shear[c] + damping[c]);
        let magnitude = len(&ft);
        if magnitude <= limit {
            return (ft, false);
        }
        if len(shear) != 0.0 {
            let ratio = limit / magnitude;
            for c in 0..3 {
                ft[c] *= ratio;
                shear[c] = -(ft[c] - damping[c]) / kt;
            }
        } else {
            ft = [0.0; 3];
        }
        (ft, true)
    }
}

/// The contact law between identical spheres of the current radius, with the
/// radius-dependent factors precomputed once per growth event.
#[derive(Clone, Copy, Debug)]
pub struct ContactLaw<D: Damping, C: Cohesion> {
    pub y_eff_pa: f64,
    pub damping: D,
    pub cohesion: C,
    radius_m: f64,
    mass_kg: f64,
    contact_distance_m: f64,
    contact_distance_sq: f64,
    /// (4/3)Y*√R*: F_hertz = this·δ^(3/2).
    hertz_factor: f64,
    /// −2√(5/6)β√(2Y*√R* m*): γ_n = this·δ^(1/4).
    damping_factor: f64,
}

/// The normal force of one contact and its overlap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairForce {
    /// Force on i (−this on j), N.
    pub force: [f64; 3],
    /// δ = 2r − d, m.
    pub overlap: f64,
}

impl<D: Damping, C: Cohesion> ContactLaw<D, C> {
    pub fn new(y_eff_pa: f64, damping: D, cohesion: C, radius_m: f64, mass_kg: f64) -> Self {
        let mut law = ContactLaw {
            y_eff_pa,
            damping,
            cohesion,
            radius_m: 0.0,
            mass_kg: 0.0,
            contact_distance_m: 0.0,
            contact_distance_sq: 0.0,
            hertz_factor: 0.0,
            damping_factor: 0.0,
        };
        law.set_size(radius_m, mass_kg);
        law
    }

    /// Updates the radius-dependent factors after a growth event.
    pub fn set_size(&mut self, radius_m: f64, mass_kg: f64) {
        let rstar = radius_m / 2.0;
        let mstar = mass_kg / 2.0;
        self.radius_m = radius_m;
        self.mass_kg = mass_kg;
        self.contact_distance_m = 2.0 * radius_m;
        self.contact_distance_sq = self.contact_distance_m * self.contact_distance_m;
        self.hertz_factor = 4.0 / 3.0 * self.y_eff_pa * rstar.sqrt();
        self.damping_factor =
            self.damping.factor() * (2.0 * self.y_eff_pa * rstar.sqrt() * mstar).sqrt();
    }

    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    pub fn contact_distance_m(&self) -> f64 {
        self.contact_distance_m
    }

    /// Elastic energy stored in a Hertz contact, ∫k_n δ dδ = (2/5)(4/3)Y*√R*·δ^(5/2), J.
    pub fn elastic_energy_j(&self, overlap_m: f64) -> f64 {
        0.4 * self.hertz_factor * overlap_m * overlap_m * overlap_m.sqrt()
    }

    /// Force on i from j for separation `dx` = x_i − x_j (minimum image) and relative velocity
    /// `dv` = v_i − v_j; `None` when not touching (δ ≤ 0). Coincident centres have no normal:
    /// they get no force and the full overlap 2r, which the engine's overlap check reports.
    #[inline(always)]
    pub fn pair_force(&self, dx: [f64; 3], dv: [f64; 3]) -> Option<PairForce> {
        let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
        // `!(<)` also rejects NaN.
        if !(r2 < self.contact_distance_sq) {
            return None;
        }
        Some(self.pair_force_or_zero(dx, dv))
    }

    /// [`ContactLaw::pair_force`] without a branch: a pair that does not touch gets δ = 0 and
    /// therefore exactly zero force (every term carries a factor δ), with the same bits as the
    /// branching form for pairs that do. The hot loop uses this form because whether a listed
    /// pair touches is a coin flip in a dense packing, and mispredicted branches would stop the
    /// processor from overlapping the square roots of consecutive pairs.
    #[inline(always)]
    pub fn pair_force_or_zero(&self, dx: [f64; 3], dv: [f64; 3]) -> PairForce {
        let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
        // Coincident centres: d = the smallest positive number keeps n = dx/d = 0 finite.
        let d = r2.sqrt().max(f64::MIN_POSITIVE);
        let delta = (self.contact_distance_m - d).max(0.0);
        let inv_d = 1.0 / d;
        let n = [dx[0] * inv_d, dx[1] * inv_d, dx[2] * inv_d];
        let sqrt_delta = delta.sqrt();
        let mut f = self.hertz_factor * delta * sqrt_delta;
        if D::ACTIVE {
            let vn = dv[0] * n[0] + dv[1] * n[1] + dv[2] * n[2];
            f -= self.damping_factor * sqrt_delta.sqrt() * vn;
        }
        if C::ACTIVE {
            f -= self.cohesion.attraction(self.radius_m, d, delta);
        }
        PairForce {
            force: [f * n[0], f * n[1], f * n[2]],
            overlap: delta,
        }
    }
}

/// A batch of touching pairs in structure-of-arrays form, so that the force arithmetic runs
/// as a vectorisable loop over plain arrays ([`ContactLaw::batch_forces`]); gathering the
/// inputs and scattering the forces stay with the caller.
#[derive(Clone, Debug, Default)]
pub struct ContactBatch {
    /// The caller's pair index of each entry.
    pub pair: Vec<u32>,
    /// x_i − x_j (minimum image), m.
    pub dx: [Vec<f64>; 3],
    /// v_i − v_j, m/s (left at zero by elastic kernels).
    pub dv: [Vec<f64>; 3],
    /// Force on i, N.
    pub force: [Vec<f64>; 3],
    /// δ, m.
    pub overlap: Vec<f64>,
    /// Entries in use.
    pub len: usize,
}

impl ContactBatch {
    /// Makes room for `n` entries (never shrinks; contents are scratch).
    pub fn reserve_entries(&mut self, n: usize) {
        if self.pair.len() < n {
            self.pair.resize(n, 0);
            for c in 0..3 {
                self.dx[c].resize(n, 0.0);
                self.dv[c].resize(n, 0.0);
                self.force[c].resize(n, 0.0);
            }
            self.overlap.resize(n, 0.0);
        }
    }
}

impl<D: Damping, C: Cohesion> ContactLaw<D, C> {
    /// [`ContactLaw::pair_force_or_zero`] for every entry of the batch: the same expression,
    /// so the same bits, but in a loop the compiler vectorises (AVX2 when the processor has
    /// it, chosen at run time; no FMA, which would change the rounding).
    pub fn batch_forces(&self, batch: &mut ContactBatch) {
        #[cfg(target_arch = "x86_64")]
        {
            if crate::simd::Kernel::best().uses_avx2() {
                // SAFETY: the processor supports AVX2 (crate::simd checked it).
                unsafe { self.batch_forces_avx2(batch) };
                return;
            }
        }
        self.batch_forces_portable(batch);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn batch_forces_avx2(&self, batch: &mut ContactBatch) {
        self.batch_forces_portable(batch);
    }

    #[inline(always)]
    fn batch_forces_portable(&self, batch: &mut ContactBatch) {
        let n = batch.len;
        let [dx, dy, dz] = &batch.dx;
        let [vx, vy, vz] = &batch.dv;
        let (dx, dy, dz) = (&dx[..n], &dy[..n], &dz[..n]);
        let (vx, vy, vz) = (&vx[..n], &vy[..n], &vz[..n]);
        let [fx, fy, fz] = &mut batch.force;
        let (fx, fy, fz) = (&mut fx[..n], &mut fy[..n], &mut fz[..n]);
        let overlap = &mut batch.overlap[..n];
        for t in 0..n {
            let dv = if D::ACTIVE {
                [vx[t], vy[t], vz[t]]
            } else {
                [0.0; 3]
            };
            let pf = self.pair_force_or_zero([dx[t], dy[t], dz[t]], dv);
            fx[t] = pf.force[0];
            fy[t] = pf.force[1];
            fz[t] = pf.force[2];
            overlap[t] = pf.overlap;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effective_modulus_matches_notes() {
        assert!((effective_modulus_pa(5e6, 0.45) - 3.1348e6).abs() < 50.0);
    }

    #[test]
    fn beta_is_continuous_on_the_closed_interval() {
        assert_eq!(damping_beta(1.0), 0.0);
        assert_eq!(damping_beta(0.0), -1.0);
        let e: f64 = 0.5;
        let direct = e.ln() / (e.ln().powi(2) + PI * PI).sqrt();
        assert!((damping_beta(e) - direct).abs() < 1e-15);
        assert!((damping_beta(1e-12) + 1.0).abs() < 0.01);
        assert!(damping_beta(1e-300) > -1.0 && damping_beta(1e-300).is_finite());
    }

    #[test]
    fn rayleigh_time_of_the_reference() {
        // docs/reference.md §2: dt = 1e-7 s is 0.4 T_R at r = 2e-6 m and 0.02 T_R at 20× that.
        let t = rayleigh_time_s(2e-6, 2500.0, 5e6, 0.45);
        assert!((1e-7 / t - 0.397).abs() < 0.002, "{}", 1e-7 / t);
        let t = rayleigh_time_s(4e-5, 2500.0, 5e6, 0.45);
        assert!((1e-7 / t - 0.0199).abs() < 0.0005);
    }

    #[test]
    fn equal_sphere_areas_reduce_the_general_formulas() {
        let r = 3e-6;
        for &delta in &[1e-9, 1e-7, 0.5e-6, r, 1.9 * r] {
            let d = 2.0 * r - delta;
            let general = sjkr_area_m2(r, r, d);
            let equal = Sjkr { k_j_m3: 1.0 }.attraction(r, d, delta);
            assert!((general / equal - 1.0).abs() < 1e-9, "{delta}");
            let a2 = Sjkr2 { k_j_m3: 1.0 }.attraction(r, d, delta);
            assert!((a2 - 2.0 * PI * (2.0 * r / 2.0) * delta).abs() < 1e-24);
        }
        // Coincident centres: the full cross-section, finite.
        assert!((Sjkr { k_j_m3: 1.0 }.attraction(r, 0.0, 2.0 * r) - PI * r * r).abs() < 1e-20);
    }

    #[test]
    fn mindlin_rotates_with_rescaling_then_adds_and_caps_the_damped_force() {
        let law = MindlinFriction { mu: 0.5 };
        let en = [0.0, 0.0, 1.0];
        // A stored displacement tilted out of the plane: projected and rescaled to its length
        // 5e-6 before the step adds v_tr·dt = 1e-6 along x.
        let mut shear = [3e-6, 0.0, 4e-6];
        let (kt, gammat, dt) = (1e3, 0.0, 1e-6);
        let (ft, slid) = law.force(en, [1.0, 0.0, 0.0], kt, gammat, 1.0, dt, &mut shear);
        assert!(!slid);
        assert!(
            (shear[0] - 6e-6).abs() < 1e-18 && shear[2] == 0.0,
            "{shear:?}"
        );
        assert!((ft[0] + kt * 6e-6).abs() < 1e-15);
        // LIGGGHTS' history adds first and projects without rescaling: 4e-6.
        let mut liggghts = [3e-6, 0.0, 4e-6];
        HistoryFriction { mu: 0.5 }.force(en, [1.0, 0.0, 0.0], kt, gammat, 1.0, dt, &mut liggghts);
        assert!((liggghts[0] - 4e-6).abs() < 1e-18);
        // Sliding: the damped force is capped at μ|F_n|, the history keeps its elastic part.
        let mut shear = [2e-3, 0.0, 0.0];
        let (vtr, gammat) = ([0.5, 0.0, 0.0], 0.2);
        let (ft, slid) = law.force(en, vtr, kt, gammat, 1.0, dt, &mut shear);
        assert!(slid);
        let elastic = kt * (2e-3 + 0.5e-6);
        let total = elastic + gammat * 0.5;
        assert!((ft[0] + 0.5).abs() < 1e-12, "{ft:?}");
        assert!(
            (shear[0] - (0.5 - gammat * 0.5) / kt).abs() < 1e-15,
            "{shear:?}"
        );
        assert!(total > 0.5);
        // μ = 0: no tangential force at all.
        let mut shear = [1e-6, 0.0, 0.0];
        let (ft, _) = MindlinFriction { mu: 0.0 }.force(en, vtr, kt, gammat, 1.0, dt, &mut shear);
        assert_eq!(ft, [0.0; 3]);
    }

    #[test]
    fn hertz_force_matches_the_general_expression() {
        let (y, r, m) = (effective_modulus_pa(5e6, 0.45), 2e-6, 1e-13);
        let e = 0.3;
        let law = ContactLaw::new(y, Viscoelastic::new(e), Sjkr { k_j_m3: 3e5 }, r, m);
        let d = 1.9e-6 * 2.0;
        let delta = 2.0 * r - d;
        let dv = [0.0, 0.0, -0.05];
        let f = law.pair_force([0.0, 0.0, d], dv).unwrap();
        let (rs, ms) = (r / 2.0, m / 2.0);
        let kn = 4.0 / 3.0 * y * (rs * delta).sqrt();
        let sn = 2.0 * y * (rs * delta).sqrt();
        let gamma = -2.0 * (5.0f64 / 6.0).sqrt() * damping_beta(e) * (sn * ms).sqrt();
        let expect = kn * delta - gamma * (-0.05) - 3e5 * sjkr_area_m2(r, r, d);
        assert!((f.force[2] / expect - 1.0).abs() < 1e-12);
        assert_eq!(f.force[0], 0.0);
        assert!((f.overlap - delta).abs() < 1e-20);
        // No force at a gap, cohesive or not; coincident centres: no force, full overlap.
        assert!(law.pair_force([0.0, 0.0, 2.0 * r * 1.000001], dv).is_none());
        let c = law.pair_force([0.0; 3], dv).unwrap();
        assert_eq!((c.force, c.overlap), ([0.0; 3], 2.0 * r));
        // The branch-free form: identical bits in contact, exact zero outside.
        let dx = [0.3e-6, -0.2e-6, 3.7e-6];
        assert_eq!(law.pair_force(dx, dv), Some(law.pair_force_or_zero(dx, dv)));
        let gap = law.pair_force_or_zero([0.0, 4.1e-6, 0.0], dv);
        assert_eq!((gap.force.map(f64::abs), gap.overlap), ([0.0; 3], 0.0));
    }
}
