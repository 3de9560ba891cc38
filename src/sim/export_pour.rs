//! A pour scene as a LAMMPS deck: the box with its boundary flags (`create_box`, no data file),
//! the spheres' law as `pair_style granular` (as the growth export writes it) or, for the Hooke
//! law, `gran/hooke/history`, each wall as a `fix wall/gran granular` with the same law (for
//! Hooke too: [`PairLaw::wall_law`] says why), `fix gravity`, `fix pour` in the insertion
//! region, and a settling loop that writes `settled.dump`.
//!
//! What LAMMPS does its own way (the deck's header says so too):
//! - `fix pour` picks its own random positions and insertion times (a new batch each time the
//!   previous one has fallen through the region), so the two engines' beds agree in their
//!   statistics, not sphere by sphere;
//! - its heights and its fall speeds from the region's top are fix pour's, which a scene
//!   follows only with `insertion.fallen_from_top`;
//! - its settling test uses the translational kinetic energy (`ke`), granpack's includes
//!   rotation;
//! - `zcylinder` is centred on the z axis, so a cylinder elsewhere, a cylinder about another
//!   axis, or a plane not normal to an axis has no deck.
//!
//! From the same state the laws give the same trajectories to rounding, Hertz with
//! `tangential = "mindlin"` and Hooke with `history`
//! (`python/tests/test_lammps.py::test_a_pour_step_by_step_is_lammps_to_rounding`).

use super::deck::{mindlin_xt, num, Export, ExportError};
use super::pour::{BoxSettings, Container, Wall, WallSpec};
use super::scene::{Scene, TangentialModel};
use super::sizes::RadiusDistribution;
use std::fmt::Write;

/// The LAMMPS deck of a validated pour scene.
pub fn lammps_pour(scene: &Scene) -> Result<Export, ExportError> {
    let b = scene.container.as_ref().expect("a pour has a box");
    let g = scene.gravity.clone().unwrap_or_default();
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let settle = scene.settle_or_default();
    let radii = scene
        .particles
        .initial_radii(scene.seed)
        .expect("a validated scene's sizes can be drawn");
    let largest = radii.iter().copied().fold(0.0, f64::max);
    gravity_down(scene)?;
    if scene.contact.hooke().is_some()
        && scene.contact.tangential_in_effect() == TangentialModel::Mindlin
    {
        return Err(ExportError::Unsupported(
            "Hooke pours with tangential mindlin (gran/hooke/history's friction is the history law; use contact.tangential = \"history\")",
        ));
    }
    if scene
        .contact
        .hooke()
        .is_some_and(|h| h.gamma_t_per_s > 0.0 && h.gamma_n_per_s == 0.0)
    {
        return Err(ExportError::Unsupported(
            "Hooke pours with tangential damping and no normal damping (fix wall/gran granular gives the tangential damping as a multiple of the normal one)",
        ));
    }
    let law = PairLaw::of(scene);
    let mut d = header(scene);
    let box_args = block(b.lo_m, b.hi_m);
    let _ = write!(
        d,
        "units si
atom_style sphere 1
atom_modify map array
boundary {}
newton off
comm_modify vel yes
region box block {box_args} units box
create_box 1 box
{}
timestep {}
fix integrate all nve/sphere
fix gravity all gravity {} vector {} {} {}
",
        boundary_flags(b),
        law.pair_lines(),
        num(scene.growth.timestep_s),
        num(g.g_m_s2),
        num(g.direction[0]),
        num(g.direction[1]),
        num(g.direction[2]),
    );
    for (k, w) in scene.walls.iter().enumerate() {
        let _ = writeln!(
            d,
            "fix wall_{} all wall/gran {} {}",
            k + 1,
            law.wall_law(),
            wall_style(w)?
        );
    }
    inside_the_walls(scene, largest)?;
    let region = block(ins.region_lo_m, ins.region_hi_m);
    let v = ins.velocity_m_s;
    let rho = num(scene.particles.density_kg_m3);
    let _ = write!(
        d,
        "region insertion block {region} units box
fix pour all pour {} 1 {} region insertion diam {} dens {rho} {rho} vol {} 50 vel {} {} {} {} {}
compute_modify thermo_temp dynamic/dof yes
neighbor {} bin
neigh_modify delay 0
thermo_style custom step atoms ke
thermo 0
",
        scene.particles.count,
        lammps_seed(scene.seed),
        diameters(scene)?,
        num(volume_fraction_per_batch(scene)),
        num(v[0]),
        num(v[0]),
        num(v[1]),
        num(v[1]),
        num(v[2]),
        num(0.1 * 2.0 * largest),
    );
    d += &settling_loop(scene, &radii, |count, threshold| {
        format!("$(atoms) == {count} && $(ke/atoms) < {threshold}")
    });
    d += "write_dump all custom settled.dump id type x y z vx vy vz radius omegax omegay omegaz modify sort id format float %.17g\n";
    Ok(Export {
        deck_name: "in.granpack",
        deck: d,
        data: None,
        dumps: vec![("settled.dump".to_string(), settle.max_steps, f64::NAN)],
    })
}

/// The spheres' contact law in LAMMPS words, for the pair style and each wall.
enum PairLaw {
    /// `pair_style granular` with these `pair_coeff` words (Hertz on the material).
    Granular(String),
    /// `gran/hooke/history` with these arguments (k_n k_t γ_n γ_t μ dampflag), and the same
    /// law in `fix wall/gran granular` words for the walls.
    HookeHistory { pair: String, wall: String },
}

impl PairLaw {
    fn of(scene: &Scene) -> PairLaw {
        let c = &scene.contact;
        let mu = match c.tangential_in_effect() {
            TangentialModel::None => 0.0,
            _ => c.friction_coefficient,
        };
        if let Some(h) = c.hooke() {
            // dampflag 0 switches LAMMPS' tangential damping off whatever γ_t says.
            let dampflag = u8::from(h.gamma_t_per_s > 0.0);
            let pair = format!(
                "{} {} {} {} {} {dampflag}",
                num(h.kn_n_m),
                num(h.kt_n_m),
                num(h.gamma_n_per_s),
                num(h.gamma_t_per_s),
                num(mu)
            );
            // The granular words' tangential damping is x_t times the normal one, m γ_n.
            let xt = if h.gamma_t_per_s > 0.0 {
                h.gamma_t_per_s / h.gamma_n_per_s
            } else {
                0.0
            };
            let wall = format!(
                "hooke {} {} damping mass_velocity tangential linear_history {} {} {}",
                num(h.kn_n_m),
                num(h.gamma_n_per_s),
                num(h.kt_n_m),
                num(xt),
                num(mu)
            );
            return PairLaw::HookeHistory { pair, wall };
        }
        let m = &scene.material;
        let tangential = match c.tangential_in_effect() {
            TangentialModel::History | TangentialModel::Mindlin => format!(
                "mindlin NULL {} {}",
                num(mindlin_xt(m.poisson_ratio)),
                num(mu)
            ),
            TangentialModel::None => "linear_nohistory 0.0 0.0".to_string(),
        };
        PairLaw::Granular(format!(
            "hertz/material {} {} {} damping coeff_restitution tangential {tangential}",
            num(m.youngs_modulus_pa),
            num(m.restitution),
            num(m.poisson_ratio)
        ))
    }

    fn pair_lines(&self) -> String {
        match self {
            PairLaw::Granular(w) => format!("pair_style granular\npair_coeff * * {w}"),
            PairLaw::HookeHistory { pair, .. } => {
                format!("pair_style gran/hooke/history {pair}\npair_coeff * *")
            }
        }
    }

    /// A wall's law: always in `granular` words. LAMMPS 22 Jul 2025's `fix wall/gran
    /// hooke/history` multiplies k_t by the contact radius √(rδ) (its classic linear history
    /// keeps the Hertz flag; `pair gran/hooke/history` does not), which left the floor of
    /// LAMMPS' own pour example with about a thirtieth of its friction; the granular words
    /// give the pair style's law.
    fn wall_law(&self) -> String {
        match self {
            PairLaw::Granular(w) => format!("granular {w}"),
            PairLaw::HookeHistory { wall, .. } => format!("granular {wall}"),
        }
    }
}

/// A wall as `fix wall/gran`'s wall style and arguments.
fn wall_style(w: &WallSpec) -> Result<String, ExportError> {
    match w {
        WallSpec::Plane { point_m, normal } => {
            let Some(a) = axis_of_normal(normal) else {
                return Err(ExportError::Unsupported(
                    "pour walls that are planes not normal to an axis (fix wall/gran has xplane, yplane and zplane only)",
                ));
            };
            let at = num(point_m[a]);
            let (lo, hi) = if normal[a] > 0.0 {
                (at.as_str(), "NULL")
            } else {
                ("NULL", at.as_str())
            };
            Ok(format!("{}plane {lo} {hi}", ["x", "y", "z"][a]))
        }
        WallSpec::Cylinder {
            axis,
            centre_m,
            radius_m,
        } => {
            if axis.index() != 2 || *centre_m != [0.0, 0.0] {
                return Err(ExportError::Unsupported(
                    "pour cylinders other than about the z axis through x = y = 0 (fix wall/gran's zcylinder)",
                ));
            }
            Ok(format!("zcylinder {}", num(*radius_m)))
        }
    }
}

/// granpack draws insertion positions in the region and keeps those a radius inside every
/// wall; `fix pour` takes the whole region (a block or a cylinder) and tests overlaps with
/// spheres only. The deck is the same pour only when every point of the region that a centre
/// can take is at least the largest radius inside every wall.
pub(super) fn inside_the_walls(scene: &Scene, largest_m: f64) -> Result<(), ExportError> {
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let b = scene.container.as_ref().expect("a pour has a box");
    let skin_m = scene.neighbours.skin_diameters * 2.0 * largest_m;
    let container = Container::new(b, largest_m, skin_m).expect("a validated pour's box embeds");
    let walls: Vec<Wall> = scene
        .walls
        .iter()
        .map(|w| Wall::new(w, &container))
        .collect();
    let (lo, hi) = (ins.region_lo_m, ins.region_hi_m);
    let corners = (0..8).map(|k| [0, 1, 2].map(|a| if k >> a & 1 == 0 { lo[a] } else { hi[a] }));
    // Planes and a disc are convex: the region is clear when its corners are.
    let clear = |p: [f64; 3]| {
        walls
            .iter()
            .all(|w| w.gap(&container.to_internal(p)).0 >= largest_m)
    };
    if corners.into_iter().all(clear) {
        Ok(())
    } else {
        Err(ExportError::Unsupported(
            "pours whose insertion region reaches closer to a wall than the largest radius (fix pour would place spheres into the wall; granpack keeps them out): shrink insertion.region_lo_m/hi_m to lie inside the walls",
        ))
    }
}

/// `fix pour`'s `diam` keyword for the scene's sizes.
fn diameters(scene: &Scene) -> Result<String, ExportError> {
    let p = &scene.particles;
    match &p.radius_distribution {
        RadiusDistribution::Monodisperse => Ok(format!("one {}", num(2.0 * p.radius_m))),
        RadiusDistribution::Uniform { min_m, max_m } => {
            Ok(format!("range {} {}", num(2.0 * min_m), num(2.0 * max_m)))
        }
        RadiusDistribution::Discrete { radii_m, fractions } => {
            let pairs: Vec<String> = radii_m
                .iter()
                .zip(fractions)
                .map(|(r, f)| format!("{} {}", num(2.0 * r), num(*f)))
                .collect();
            Ok(format!("poly {} {}", radii_m.len(), pairs.join(" ")))
        }
        _ => Err(ExportError::Unsupported(
            "pours of lognormal sizes (fix pour draws one, a range or a list of diameters)",
        )),
    }
}

/// `fix pour` inserts along −z only (in 3-d it stops with "Gravity must point in -z").
fn gravity_down(scene: &Scene) -> Result<(), ExportError> {
    let gravity = scene.gravity.clone().unwrap_or_default();
    let g = gravity.vector_m_s2().map(|c| c / gravity.g_m_s2);
    if g[0].abs() < 1e-9 && g[1].abs() < 1e-9 && g[2] < 0.0 {
        Ok(())
    } else {
        Err(ExportError::Unsupported(
            "pours whose gravity does not point along −z (fix pour inserts along −z only)",
        ))
    }
}

/// `fix pour`'s `vol` that makes each of its insertions the scene's batch. fix pour inserts
/// int(vol·V/v₁) spheres each time, with V the region's volume and v₁ the largest sphere's
/// volume (`one`, `range`) or the mean over the `poly` fractions (`fix_pour.cpp`; LAMMPS 22
/// Jul 2025 prints "Particle insertion: N every M steps", which the LAMMPS tests check); half
/// a sphere more keeps the truncation from dropping one.
fn volume_fraction_per_batch(scene: &Scene) -> f64 {
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let p = &scene.particles;
    let batch = if ins.batch == 0 { p.count } else { ins.batch };
    let side = |a: usize| ins.region_hi_m[a] - ins.region_lo_m[a];
    let volume = side(0) * side(1) * side(2);
    let cube = super::schedule::sphere_volume;
    let one = match &p.radius_distribution {
        RadiusDistribution::Uniform { max_m, .. } => cube(*max_m),
        RadiusDistribution::Discrete { radii_m, fractions } => radii_m
            .iter()
            .zip(fractions)
            .map(|(r, f)| f * cube(*r))
            .sum(),
        _ => cube(p.radius_m),
    };
    (batch as f64 + 0.5) * one / volume
}

/// The steps between `fix pour`'s insertions: the time a sphere takes to fall through the
/// region from its top at the insertion speed, t = (−v_z − √(v_z² + 2gΔz))/(−g), rounded
/// (`fix_pour.cpp`).
fn lammps_insertion_interval(scene: &Scene) -> u64 {
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let g = -scene.gravity.clone().unwrap_or_default().g_m_s2;
    let vz = ins.velocity_m_s[2];
    let dz = ins.region_hi_m[2] - ins.region_lo_m[2];
    let t = (-vz - (vz * vz - 2.0 * g * dz).sqrt()) / g;
    (t / scene.growth.timestep_s + 0.5) as u64
}

/// LAMMPS seeds are positive 31-bit integers.
fn lammps_seed(seed: u64) -> u64 {
    1 + seed % 2_147_483_646
}

/// Runs of `settle.quiet_steps` until `rest(count, threshold)` holds (every sphere in and the
/// translational kinetic energy per sphere below the scene's threshold, in the deck's words),
/// at most `settle.max_steps` in all; the deck's dump follows `label settled`. The runs skip
/// their setup (`pre no`, after one `run 0` that does it): a run's setup restarts fix pour's
/// clock (its `setup_pre_exchange` inserts a batch on the run's first step), so that runs of
/// 2000 steps made pour-lammps' batches come every 2000 steps instead of every 3162.
pub(super) fn settling_loop(
    scene: &Scene,
    radii: &[f64],
    rest: impl Fn(usize, String) -> String,
) -> String {
    let settle = scene.settle_or_default();
    let quiet = settle.quiet_steps.max(1);
    let threshold = num(super::pour_scene::quiet_energy_j(scene, radii));
    format!(
        "run 0 post no
variable k loop {}
label settle
run {quiet} pre no post no
if \"{}\" then \"jump SELF settled\"
next k
jump SELF settle
print \"granpack: the bed did not come to rest in settle.max_steps\"
label settled
",
        settle.max_steps.div_ceil(quiet),
        rest(scene.particles.count, threshold),
    )
}

/// The box's boundary flags in LAMMPS and LIGGGHTS words (`p p f`).
pub(super) fn boundary_flags(b: &BoxSettings) -> String {
    let flags: Vec<&str> = b.boundary.iter().map(|a| a.name()).collect();
    flags.join(" ")
}

/// A block region's corners as `xlo xhi ylo yhi zlo zhi`.
pub(super) fn block(lo: [f64; 3], hi: [f64; 3]) -> String {
    (0..3)
        .map(|a| format!("{} {}", num(lo[a]), num(hi[a])))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The axis a plane's normal lies along, if it lies along one (the decks' planes must).
pub(super) fn axis_of_normal(normal: &[f64; 3]) -> Option<usize> {
    (0..3).find(|&a| normal[a] != 0.0 && (0..3).all(|b| b == a || normal[b] == 0.0))
}

/// A pour deck's first comments: what wrote it, how to run it, and the scene as resolved.
pub(super) fn deck_opening(scene: &Scene, engine: &str, command: &str, run: &str) -> String {
    let mut h = format!(
        "# {engine} input written by granpack {} (`granpack export {command}`): {} spheres poured (seed {}) and run until at rest.\n# Run it in this folder: {run}; it writes settled.dump.\n#\n# The scene as resolved (granpack scene TOML):\n",
        env!("CARGO_PKG_VERSION"),
        scene.particles.count,
        scene.seed
    );
    for line in scene.to_toml().lines() {
        let _ = writeln!(h, "#   {line}");
    }
    h.push_str("#\n");
    h
}

/// The deck's opening comments: what it is, how to run it, the scene, and what differs.
fn header(scene: &Scene) -> String {
    let mut h = deck_opening(scene, "LAMMPS", "lammps", "lmp -in in.granpack");
    h.push_str("# Not reproduced here:\n");
    let friction = match scene.contact.hooke() {
        None if scene.contact.tangential_in_effect() != TangentialModel::History => None,
        None => Some("friction: LAMMPS' tangential mindlin rotates and rescales the stored displacement and tests the damped force against the Coulomb limit; granpack follows LIGGGHTS' tangential history"),
        Some(h) if h.gamma_t_per_s > 0.0 => Some("friction with tangential damping: gran/hooke/history tests the damped tangential force against the Coulomb limit, granpack's history the elastic part (the same law when the tangential damping is 0)"),
        Some(_) => None,
    };
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let (theirs, ours) = (lammps_insertion_interval(scene), ins.every_steps);
    let interval = (ins.batch != 0 && ins.batch < scene.particles.count && theirs != ours)
        .then(|| format!("fix pour inserts a batch every {theirs} steps (the time a sphere takes to fall through the region), the scene every {ours} (insertion.every_steps)"));
    for c in [
        Some("fix pour chooses its own random positions (the same batches): the beds agree in their statistics, not sphere by sphere"),
        interval.as_deref(),
        (!ins.fallen_from_top).then_some("fix pour places its spheres at heights that crowd towards the region's top and adds to the insertion velocity the speed of a fall from the top, √(2g(z_top − z)); this scene places them uniformly, every sphere at insertion.velocity_m_s (insertion.fallen_from_top = true gives fix pour's rule)"),
        Some("the settling test uses the translational kinetic energy (ke); granpack's includes rotation"),
        friction,
    ]
    .into_iter()
    .flatten()
    {
        let _ = writeln!(h, "# - {c}");
    }
    h.push_str("#\n");
    h
}
