//! A pour scene as a LIGGGHTS deck (`granpack export liggghts`): the box with its boundary
//! flags, the material (or a Hooke law's constants) as `fix property/global`, `pair_style gran
//! model hertz` (or `hooke/stiffness`) with the scene's tangential and cohesion models, each wall as a `fix wall/gran` primitive with the
//! same law (no cohesion, as granpack's walls), `fix gravity`, `fix insert/rate/region` with
//! the scene's batches, and a settling loop that writes `settled.dump`. Syntax after the
//! LIGGGHTS manual (`fix insert/rate/region`, `fix wall/gran`, `fix particletemplate/sphere`,
//! `fix particledistribution/discrete`) and its packing tutorial; LIGGGHTS is not on PyPI,
//! so the deck is checked as text, not run.
//!
//! What LIGGGHTS does its own way (the deck's header says so too): its own random positions;
//! constant insertion velocities (no fall speed from the region's top); its settling test
//! leaves out rotation; it has no `mindlin` tangential model (a `mindlin` scene gets
//! `tangential history`, granpack's `history` policy); its Hertz law takes a cylinder wall as
//! flat at each contact, where granpack's R* is LAMMPS' ([`super::pour::Wall::effective_radius_m`]).

use super::deck::{num, Export, ExportError};
use super::export_pour::{
    axis_of_normal, block, boundary_flags, deck_opening, inside_the_walls, settling_loop,
};
use super::pour::WallSpec;
use super::scene::{ContactModel, Scene, TangentialModel};
use super::sizes::RadiusDistribution;
use std::fmt::Write;

/// The LIGGGHTS deck of a validated pour scene.
pub fn liggghts_pour(scene: &Scene) -> Result<Export, ExportError> {
    let b = scene.container.as_ref().expect("a pour has a box");
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let radii = scene
        .particles
        .initial_radii(scene.seed)
        .expect("a validated scene's sizes can be drawn");
    let largest = radii.iter().copied().fold(0.0, f64::max);
    inside_the_walls(scene, largest)?;
    let walls = scene
        .walls
        .iter()
        .map(wall_primitive)
        .collect::<Result<Vec<_>, _>>()?;
    let mut d = header(scene);
    let c = &scene.contact;
    let frictional = c.tangential_in_effect().frictional();
    let _ = writeln!(
        d,
        "units si
atom_style granular
atom_modify map array
boundary {}
newton off
communicate single vel yes
region box block {} units box
create_box 1 box
neighbor {} bin
neigh_modify delay 0",
        boundary_flags(b),
        block(b.lo_m, b.hi_m),
        num(0.1 * 2.0 * largest),
    );
    let normal = normal_law(scene, &mut d);
    if frictional {
        let _ = writeln!(
            d,
            "fix m4 all property/global coefficientFriction peratomtypepair 1 {}",
            num(c.friction_coefficient)
        );
    }
    let cohesion = match c.model {
        ContactModel::HertzSjkr | ContactModel::HertzSjkr2 => {
            let _ = writeln!(
                d,
                "fix m5 all property/global cohesionEnergyDensity peratomtypepair 1 {}",
                num(c.cohesion_energy_density_j_m3)
            );
            if c.model == ContactModel::HertzSjkr {
                " cohesion sjkr"
            } else {
                " cohesion sjkr2"
            }
        }
        _ => "",
    };
    let law = format!(
        "model {normal} tangential {}",
        if frictional { "history" } else { "off" }
    );
    let g = scene.gravity.clone().unwrap_or_default();
    let _ = writeln!(
        d,
        "pair_style gran {law}{cohesion}
pair_coeff * *
timestep {}
fix integrate all nve/sphere
fix gravity all gravity {} vector {} {} {}",
        num(scene.growth.timestep_s),
        num(g.g_m_s2),
        num(g.direction[0]),
        num(g.direction[1]),
        num(g.direction[2]),
    );
    for (k, w) in walls.iter().enumerate() {
        let _ = writeln!(
            d,
            "fix wall_{} all wall/gran {law} primitive type 1 {w}",
            k + 1
        );
    }
    d += &templates(scene)?;
    let count = scene.particles.count;
    let batch = ins.batch_size(count);
    let every = ins.every_steps.max(1);
    let v = ins.velocity_m_s;
    let _ = writeln!(
        d,
        "region insertion block {} units box
fix insert all insert/rate/region seed {} distributiontemplate distribution nparticles {count} particlerate {} insert_every {every} overlapcheck yes all_in yes vel constant {} {} {} region insertion",
        block(ins.region_lo_m, ins.region_hi_m),
        liggghts_prime(scene.seed, 3),
        num(batch as f64 / (every as f64 * scene.growth.timestep_s)),
        num(v[0]),
        num(v[1]),
        num(v[2]),
    );
    d += &settle_and_dump(scene, &radii);
    Ok(Export {
        deck_name: "in.liggghts",
        deck: d,
        data: None,
        dumps: vec![(
            "settled.dump".to_string(),
            scene.settle_or_default().max_steps,
            f64::NAN,
        )],
    })
}

/// The normal law's material properties, written into the deck, and its LIGGGHTS model name:
/// Hertz on Young's modulus, Poisson's ratio and the restitution (`model hertz`), or the
/// Hooke law's four constants (`model hooke/stiffness`, whose damping coefficients are
/// multiplied by the effective mass as LAMMPS' gran/hooke/history's are: the LIGGGHTS manual's
/// `gran model hooke/stiffness`, absolute_damping off, its default).
fn normal_law(scene: &Scene, d: &mut String) -> &'static str {
    if let Some(h) = scene.contact.hooke() {
        for (name, value) in [
            ("kn", h.kn_n_m),
            ("kt", h.kt_n_m),
            ("gamman", h.gamma_n_per_s),
            ("gammat", h.gamma_t_per_s),
        ] {
            let _ = writeln!(
                d,
                "fix hooke_{name} all property/global {name} peratomtypepair 1 {}",
                num(value)
            );
        }
        return "hooke/stiffness";
    }
    let m = &scene.material;
    let _ = writeln!(
        d,
        "fix m1 all property/global youngsModulus peratomtype {}
fix m2 all property/global poissonsRatio peratomtype {}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {}",
        num(m.youngs_modulus_pa),
        num(m.poisson_ratio),
        num(m.restitution),
    );
    "hertz"
}

/// A wall as a `fix wall/gran` primitive: planes normal to an axis, cylinders about one.
fn wall_primitive(w: &WallSpec) -> Result<String, ExportError> {
    match w {
        WallSpec::Plane { point_m, normal } => {
            let Some(a) = axis_of_normal(normal) else {
                return Err(ExportError::Unsupported(
                    "pour walls that are planes not normal to an axis (LIGGGHTS' primitive walls are xplane, yplane and zplane)",
                ));
            };
            Ok(format!("{}plane {}", ["x", "y", "z"][a], num(point_m[a])))
        }
        WallSpec::Cylinder {
            axis,
            centre_m,
            radius_m,
        } => Ok(format!(
            "{}cylinder {} {} {}",
            ["x", "y", "z"][axis.index()],
            num(*radius_m),
            num(centre_m[0]),
            num(centre_m[1])
        )),
    }
}

/// The particle templates and their distribution. LIGGGHTS weighs the templates of
/// `particledistribution/discrete` by mass, so a number fraction f_i of radius r_i becomes
/// f_i r_i³ (normalised).
fn templates(scene: &Scene) -> Result<String, ExportError> {
    let p = &scene.particles;
    let sizes: Vec<(f64, f64)> = match &p.radius_distribution {
        RadiusDistribution::Monodisperse => vec![(p.radius_m, 1.0)],
        RadiusDistribution::Discrete { radii_m, fractions } => {
            let mass: Vec<f64> = radii_m
                .iter()
                .zip(fractions)
                .map(|(r, f)| f * r * r * r)
                .collect();
            let total: f64 = mass.iter().sum();
            radii_m
                .iter()
                .zip(mass)
                .map(|(r, w)| (*r, w / total))
                .collect()
        }
        _ => {
            return Err(ExportError::Unsupported(
                "LIGGGHTS pours of continuous size distributions (the deck takes one size or a discrete list)",
            ))
        }
    };
    let rho = num(p.density_kg_m3);
    let mut out = String::new();
    let mut list = Vec::new();
    for (k, (r, w)) in sizes.iter().enumerate() {
        let _ = writeln!(
            out,
            "fix template_{} all particletemplate/sphere {} atom_type 1 density constant {rho} radius constant {}",
            k + 1,
            liggghts_prime(scene.seed, 10 + k as u64),
            num(*r)
        );
        list.push(format!("template_{} {}", k + 1, num(*w)));
    }
    let _ = writeln!(
        out,
        "fix distribution all particledistribution/discrete {} {} {}",
        liggghts_prime(scene.seed, 5),
        sizes.len(),
        list.join(" ")
    );
    Ok(out)
}

/// The settling loop ([`settling_loop`]) on LIGGGHTS' variables, then the dump (full
/// precision, sorted by id).
fn settle_and_dump(scene: &Scene, radii: &[f64]) -> String {
    let columns = "id type x y z vx vy vz radius omegax omegay omegaz";
    let formats = "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g";
    let settle = settling_loop(scene, radii, |count, threshold| {
        format!("${{present}} == {count} && ${{ke_per_sphere}} < {threshold}")
    });
    format!(
        "thermo_style custom step atoms ke
thermo 0
variable present equal atoms
variable ke_per_sphere equal ke/atoms
{settle}dump settled all custom 1 settled.dump {columns}
dump_modify settled format \"{formats}\" sort id
run 0
undump settled
"
    )
}

/// A prime above 10 000 for the seed and the `salt` of one random stream (LIGGGHTS wants
/// its seeds prime and greater than 10 000).
fn liggghts_prime(seed: u64, salt: u64) -> u64 {
    let is_prime = |n: u64| n >= 2 && (2..).take_while(|d| d * d <= n).all(|d| n % d != 0);
    let start = 10_007 + (seed % 1_000_000) * 97 + salt * 7919;
    (start..)
        .find(|&n| is_prime(n))
        .expect("primes are unbounded")
}

/// The deck's opening comments: what it is, how to run it, the scene, and what differs.
fn header(scene: &Scene) -> String {
    let mut h = deck_opening(scene, "LIGGGHTS", "liggghts", "liggghts -in in.liggghts");
    h.push_str("# Not reproduced here:\n");
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    for c in [
        Some("insert/rate/region chooses its own random positions (the same batches): the beds agree in their statistics, not sphere by sphere"),
        ins.fallen_from_top.then_some("insertion.fallen_from_top: LIGGGHTS inserts every sphere at the constant velocity, without the speed of a fall from the region's top"),
        Some("the settling test uses the translational kinetic energy (ke); granpack's includes rotation"),
        (scene.contact.tangential_in_effect() == TangentialModel::Mindlin).then_some("friction: LIGGGHTS has no tangential mindlin; the deck uses its tangential history, granpack's history policy"),
        (scene.contact.hooke().is_some() && scene.contact.tangential_in_effect().frictional()).then_some("the Hooke law's tangential forces: LIGGGHTS levers them at its contact radius r - delta/2, granpack's Hooke (LAMMPS gran/hooke/history) at r"),
        (scene.contact.hooke().is_none() && scene.walls.iter().any(|w| matches!(w, WallSpec::Cylinder { .. }))).then_some("a cylinder wall: LIGGGHTS' Hertz law takes it as flat at each contact (R* = r); granpack takes it, as LAMMPS does, as a partner of radius -2 R_c (R* = 2 r R_c / (2 R_c - r))"),
    ]
    .into_iter()
    .flatten()
    {
        let _ = writeln!(h, "# - {c}");
    }
    h.push_str("#\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::builtin::builtin;

    #[test]
    fn the_cylinder_pour_is_a_liggghts_deck_of_the_same_law_and_batches() {
        let scene = builtin("pour-cylinder").unwrap().load(&[]).unwrap();
        let deck = liggghts_pour(&scene).unwrap().deck;
        for line in [
            "boundary f f f",
            "pair_style gran model hertz tangential history\n",
            "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
            "primitive type 1 zplane 0.0\n",
            "primitive type 1 zcylinder 0.012 0.0 0.0\n",
            "# - a cylinder wall: LIGGGHTS' Hertz law takes it as flat",
            "fix gravity all gravity 9.81 vector 0.0 0.0 -1.0",
            "particletemplate/sphere",
            "radius constant 0.001",
            "nparticles 2000",
            "dump_modify settled format",
        ] {
            assert!(deck.contains(line), "{line}\n{deck}");
        }
        // particlerate × insert_every × dt is the batch.
        let ins = scene.insertion.as_ref().unwrap();
        let rate: f64 = deck
            .split("particlerate ")
            .nth(1)
            .and_then(|t| t.split_whitespace().next())
            .unwrap()
            .parse()
            .unwrap();
        let per_insertion = rate * ins.every_steps as f64 * scene.growth.timestep_s;
        assert!(
            (per_insertion - ins.batch as f64).abs() < 1e-9,
            "{per_insertion}"
        );
    }

    #[test]
    fn seeds_are_primes_above_ten_thousand_and_differ_by_stream() {
        let a = liggghts_prime(1, 3);
        let b = liggghts_prime(1, 5);
        assert!(a > 10_000 && b > 10_000 && a != b);
        assert!((2..a).take_while(|d| d * d <= a).all(|d| a % d != 0));
    }

    #[test]
    fn the_lammps_pour_example_is_a_liggghts_deck_of_hooke_stiffness() {
        let scene = builtin("pour-lammps").unwrap().load(&[]).unwrap();
        let e = crate::sim::export::export(&scene, crate::sim::export::Engine::Liggghts);
        let deck = e.unwrap().deck;
        // in.pour's gran/hooke/history 2000 NULL 50 NULL 0.5 0: k_t = 2/7 k_n, γ_t = 0.
        for line in [
            "fix hooke_kn all property/global kn peratomtypepair 1 2000.0\n",
            &format!(
                "fix hooke_kt all property/global kt peratomtypepair 1 {}\n",
                num(2000.0 * 2.0 / 7.0)
            ),
            "fix hooke_gamman all property/global gamman peratomtypepair 1 50.0\n",
            "fix hooke_gammat all property/global gammat peratomtypepair 1 0.0\n",
            "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
            "pair_style gran model hooke/stiffness tangential history\n",
            "wall/gran model hooke/stiffness tangential history primitive type 1 zplane 0.0",
            "levers them at its contact radius",
        ] {
            assert!(deck.contains(line), "{line}\n{deck}");
        }
        assert!(!deck.contains("youngsModulus"), "{deck}");
    }

    #[test]
    fn tilted_walls_have_no_liggghts_pour() {
        let mut scene = builtin("pour-box").unwrap().load(&[]).unwrap();
        scene.walls[0] = WallSpec::Plane {
            point_m: [0.0; 3],
            normal: [0.0, 0.6, 0.8],
        };
        assert!(liggghts_pour(&scene).is_err());
    }
}
