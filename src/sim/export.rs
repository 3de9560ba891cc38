//! A scene as input for another engine: a LAMMPS deck (`pair_style granular`), or the LIGGGHTS
//! deck of the original study (`pair_style gran`), each with a data file of the same initial
//! state `granpack generate` starts from, the same closed-form growth schedule, and a dump at
//! exactly each milestone step named as granpack names its snapshots (`phi_0.8.dump`).
//!
//! The facts the decks rely on (docs/reference.md §10):
//! - growth: `fix adapt N atom diameter v_d` with v_d = d_0 (d_T/d_0)^(min(⌊step/N⌋, K)/K) (as
//!   `ternary(step<K·N, floor(step/N), K)`: LAMMPS has no scalar `min`), the
//!   diameter granpack's schedule gives event k = ⌊step/N⌋ (K events), evaluated from the step
//!   so that a new `run` (which re-applies the variable) changes nothing;
//! - LAMMPS sizes the granular cutoff and the neighbour skin only at the start of a `run`, and
//!   its rebuild test ignores radius growth, so the growth runs as segments of at most
//!   [`SEGMENT_STEPS`] steps, cut at the milestones, each with a skin of half the radius at its
//!   end plus its growth and bins of one neighbour cutoff (the default half-cutoff bins of a
//!   dilute box cost gigabytes);
//! - LAMMPS' `hertz/material E e ν damping coeff_restitution` is granpack's Hertz law with the
//!   LIGGGHTS damping −2√(5/6) β √(S_n m*) v_n; a tangential model is mandatory and
//!   `linear_nohistory 0 0` gives exactly zero tangential force;
//! - LAMMPS has no sJKR and refuses `coeff_restitution` with a cohesive model: a cohesive scene
//!   has no LAMMPS deck (LIGGGHTS' `cohesion sjkr|sjkr2` is its engine).

use super::deck::{mindlin_xt, num};
pub use super::deck::{Export, ExportError};
use super::scene::TangentialModel;
use super::scene::{ContactModel, Scene};
use super::schedule::GrowthSchedule;
use crate::named::named_choices;
use std::fmt::Write;

/// Longest run segment, steps: the radius grows by (R_T/R_0)^(SEGMENT_STEPS/grow_steps) within
/// one, well inside the skin.
pub const SEGMENT_STEPS: u64 = 250;

/// The engines a scene exports to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    Lammps,
    Liggghts,
}

named_choices!(Engine, "engine", [Lammps => "lammps", Liggghts => "liggghts"]);

impl Engine {
    /// The input deck's file name.
    pub fn deck_name(self) -> &'static str {
        match self {
            Engine::Lammps => "in.granpack",
            Engine::Liggghts => "in.liggghts",
        }
    }
}

/// The radius after growth event k, as the deck's variable computes it.
fn diameter_formula(s: &GrowthSchedule) -> String {
    let ratio = s.radius_target_m / s.radius_start_m;
    // LAMMPS has no scalar min(); ternary(c, a, b) is a if c else b.
    format!(
        "{}*{}^(ternary(step<{},floor(step/{}),{})/{})",
        num(2.0 * s.radius_start_m),
        num(ratio),
        s.events * s.grow_every,
        s.grow_every,
        s.events,
        s.events
    )
}

/// The factor s_k by which every initial diameter has grown after event k (for `fix adapt …
/// scale yes`, polydisperse scenes).
fn scale_formula(s: &GrowthSchedule) -> String {
    format!(
        "{}^(ternary(step<{},floor(step/{}),{})/{})",
        num(s.radius_target_m / s.radius_start_m),
        s.events * s.grow_every,
        s.grow_every,
        s.events,
        s.events
    )
}

/// The steps at which a segment ends: every SEGMENT_STEPS, every milestone, the end of growth
/// and the end of the run.
fn segment_ends(scene: &Scene, s: &GrowthSchedule) -> Vec<u64> {
    let grow = s.events * s.grow_every;
    let total = grow + scene.growth.relax_steps;
    let mut ends: Vec<u64> = (1..)
        .map(|k| k * SEGMENT_STEPS)
        .take_while(|&e| e < total)
        .collect();
    ends.extend(s.milestones.iter().map(|m| m.step).filter(|&e| e > 0));
    ends.push(grow);
    ends.push(total);
    ends.retain(|&e| e > 0);
    ends.sort_unstable();
    ends.dedup();
    ends
}

/// The header common to both decks: provenance, the scene as resolved, what the engine does not
/// reproduce.
fn header(engine: Engine, scene: &Scene, s: &GrowthSchedule, caveats: &[&str]) -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "# {} input written by granpack {} (`granpack export {}`): {} spheres grown from phi {} to {} in {} steps, seed {}.",
        engine.name(),
        env!("CARGO_PKG_VERSION"),
        engine.name(),
        s.count,
        scene.growth.alpha_start,
        scene.growth.alpha_target,
        s.events * s.grow_every,
        scene.seed
    );
    let _ = writeln!(
        h,
        "# Run it in this folder: lmp -in {} (under mpirun -np K for K ranks); it writes one dump per milestone.",
        engine.deck_name()
    );
    h.push_str("#\n# The scene as resolved (granpack scene TOML):\n");
    for line in scene.to_toml().lines() {
        let _ = writeln!(h, "#   {line}");
    }
    h.push_str("#\n# Not reproduced here:\n");
    for c in caveats {
        let _ = writeln!(h, "# - {c}");
    }
    h.push_str("#\n");
    h
}

/// The data file: box, and every sphere with its diameter, density and centre (and velocity
/// when the scene starts moving), ids 1…N in granpack's order.
fn data_file(
    scene: &Scene,
    s: &GrowthSchedule,
    radii: &[f64],
    x: &[[f64; 3]],
    v: &[[f64; 3]],
    style: &str,
) -> String {
    let mut d = String::new();
    let l = num(s.box_edge_m);
    let _ = writeln!(
        d,
        "granpack {} initial state: {} spheres, seed {}, {} {} m, density {} kg/m^3 (atom_style {style})\n",
        env!("CARGO_PKG_VERSION"),
        s.count,
        scene.seed,
        if s.polydisperse_volume_m3.is_some() {
            "largest radius"
        } else {
            "radius"
        },
        num(s.radius_start_m),
        num(scene.particles.density_kg_m3)
    );
    let _ = writeln!(d, "{} atoms\n1 atom types\n", s.count);
    for a in ["x", "y", "z"] {
        let _ = writeln!(d, "0.0 {l} {a}lo {a}hi");
    }
    let _ = writeln!(d, "\nAtoms # {style}\n");
    let rho = num(scene.particles.density_kg_m3);
    for (i, p) in x.iter().enumerate() {
        let _ = writeln!(
            d,
            "{} 1 {} {rho} {} {} {}",
            i + 1,
            num(2.0 * radii[i]),
            num(p[0]),
            num(p[1]),
            num(p[2])
        );
    }
    if v.iter().any(|w| w.iter().any(|&c| c != 0.0)) {
        d.push_str("\nVelocities\n\n");
        for (i, w) in v.iter().enumerate() {
            let _ = writeln!(
                d,
                "{} {} {} {} 0.0 0.0 0.0",
                i + 1,
                num(w[0]),
                num(w[1]),
                num(w[2])
            );
        }
    }
    d
}

/// Whether `engine` has a deck for the contact model `model` in a pour (`pour`) or growth
/// scene: LAMMPS has no simplified JKR, and the Hooke law is written for LAMMPS pours only.
pub fn model_has_deck(model: ContactModel, pour: bool, engine: Engine) -> Result<(), ExportError> {
    match model {
        ContactModel::Hooke if !pour => Err(ExportError::Unsupported(
            "growth scenes with contact.model = \"hooke\" (pours export: gran/hooke/history to LAMMPS, hooke/stiffness to LIGGGHTS)",
        )),
        ContactModel::HertzSjkr | ContactModel::HertzSjkr2 if engine == Engine::Lammps => {
            Err(ExportError::Cohesive(model))
        }
        _ => Ok(()),
    }
}

/// The scene's files for `engine`.
pub fn export(scene: &Scene, engine: Engine) -> Result<Export, ExportError> {
    model_has_deck(scene.contact.model, scene.is_pour(), engine)?;
    if scene.is_pour() {
        return match engine {
            Engine::Lammps => super::export_pour::lammps_pour(scene),
            Engine::Liggghts => super::export_pour_liggghts::liggghts_pour(scene),
        };
    }
    let polydisperse = !scene.particles.radius_distribution.is_monodisperse();
    if polydisperse && engine == Engine::Liggghts {
        return Err(ExportError::Unsupported(
            "polydisperse scenes for LIGGGHTS (its fix adapt sets one diameter for every sphere; export them to LAMMPS)",
        ));
    }
    let radii = scene
        .particles
        .initial_radii(scene.seed)
        .map_err(ExportError::Placement)?;
    let s = GrowthSchedule::with_radii(scene, &radii);
    let (x, v) =
        super::placement::random_state(scene, &s, &radii).map_err(ExportError::Placement)?;
    let dumps: Vec<(String, u64, f64)> = s
        .milestones
        .iter()
        .map(|m| {
            (
                format!("{}.dump", super::output::snapshot_stem(m.target)),
                m.step,
                m.phi,
            )
        })
        .collect();
    let (deck, style) = match engine {
        Engine::Lammps => (lammps_deck(scene, &s, &dumps), "sphere"),
        Engine::Liggghts => (liggghts_deck(scene, &s, &dumps), "granular"),
    };
    Ok(Export {
        deck_name: engine.deck_name(),
        deck,
        data: Some(("data.granpack", data_file(scene, &s, &radii, &x, &v, style))),
        dumps,
    })
}

/// Per segment: the skin and bin size for its largest radius, the run, and the milestone dumps
/// that fall on its end.
fn segments(
    scene: &Scene,
    s: &GrowthSchedule,
    dumps: &[(String, u64, f64)],
    mut dump_at: impl FnMut(&mut String, &str),
    neighbour: impl Fn(&mut String, f64, f64),
) -> String {
    let mut out = String::new();
    let mut start = 0u64;
    let event = |step: u64| (step / s.grow_every).min(s.events);
    for end in segment_ends(scene, s) {
        let (r0, r1) = (s.radius_at(event(start)), s.radius_at(event(end)));
        let (skin, bin) = skin_and_bin(r0, r1);
        let _ = writeln!(
            out,
            "# steps {start} -> {end}: radius {} -> {} m",
            num(r0),
            num(r1)
        );
        neighbour(&mut out, skin, bin);
        let _ = writeln!(out, "run {}", end - start);
        for (name, step, phi) in dumps {
            if *step == end {
                let _ = writeln!(out, "# milestone phi = {} (step {step})", num(*phi));
                dump_at(&mut out, name);
            }
        }
        start = end;
    }
    out
}

fn lammps_deck(scene: &Scene, s: &GrowthSchedule, dumps: &[(String, u64, f64)]) -> String {
    let frictional = scene.contact.tangential.frictional();
    let polydisperse = s.polydisperse_volume_m3.is_some();
    let mut caveats = vec![
        "granpack skips integrating while every sphere is at rest and none touches (exact: the kick and drift would add zeros); LAMMPS integrates every step",
    ];
    if scene.contact.tangential == TangentialModel::Mindlin {
        caveats.push("friction: the scene's tangential mindlin is LAMMPS' (k_t = 8G*a, damping xt = sqrt(2(1-nu)/(2-nu)) times the normal one): the same law on both engines");
    } else if frictional {
        caveats.push("friction: LAMMPS' tangential mindlin (k_t = 8G*a as LIGGGHTS' history, damping xt = sqrt(2(1-nu)/(2-nu)) times the normal one, which is LIGGGHTS' gamma_t) rotates the stored displacement and rescales it to keep its length, tests the whole tangential force including damping against mu|F_n| and keeps only its elastic part when sliding; granpack follows LIGGGHTS (projection without rescaling, Coulomb test on the elastic part, damping only while sticking)");
    } else {
        caveats.push("LAMMPS' tangential model is mandatory: linear_nohistory with zero stiffness and damping adds exactly no force");
    }
    if polydisperse {
        caveats.push("sizes: set after each growth event's run gives d_i = 2 b_i s_k, so the second half kick of a growth step sees the forces of the old sizes (granpack grows before the force evaluation, as fix adapt does in pre_force); every run's setup recomputes forces and neighbours");
    }
    caveats.push("LAMMPS sums forces in its own order, so trajectories agree with granpack's to rounding at first and statistically after the packing forms (chaos); the milestones' volume fractions are the schedule's exactly");
    let mut d = header(Engine::Lammps, scene, s, &caveats);
    let m = &scene.material;
    let tangential = if frictional {
        format!(
            "mindlin NULL {} {}",
            num(mindlin_xt(m.poisson_ratio)),
            num(scene.contact.friction_coefficient)
        )
    } else {
        "linear_nohistory 0.0 0.0".to_string()
    };
    let (integrator, columns) = if frictional {
        (
            "nve/sphere",
            "id type x y z vx vy vz radius omegax omegay omegaz",
        )
    } else {
        ("nve", "id type x y z vx vy vz radius")
    };
    let growth = if polydisperse {
        // fix adapt sets one diameter for all (and its `scale yes` compounds at every run's
        // setup on LAMMPS 2025): each sphere's initial radius is stored once and `set` applies
        // d_i = 2 b_i s_k after every growth event, then restores the density's mass.
        format!(
            "fix initial_radius all store/state 0 radius\nvariable s equal {}\nvariable d atom 2.0*f_initial_radius*v_s",
            scale_formula(s)
        )
    } else {
        format!(
            "variable d equal {}\nfix grow all adapt {} atom diameter v_d scale no reset no mass yes",
            diameter_formula(s),
            s.grow_every
        )
    };
    let _ = write!(
        d,
        "units si
atom_style sphere 1
atom_modify map array
boundary p p p
comm_modify vel yes
read_data data.granpack
pair_style granular
pair_coeff * * hertz/material {} {} {} damping coeff_restitution tangential {tangential}
timestep {}
fix integrate all {integrator}
{growth}
thermo_style custom step atoms ke
thermo 0
",
        num(m.youngs_modulus_pa),
        num(m.restitution),
        num(m.poisson_ratio),
        num(scene.growth.timestep_s),
    );
    let dump_line = format!("write_dump all custom {{}} {columns} modify format float %.17g");
    for (name, step, _) in dumps.iter().filter(|d| d.1 == 0) {
        let _ = writeln!(d, "# milestone at step {step}");
        let _ = writeln!(d, "{}", dump_line.replace("{}", name));
    }
    if polydisperse {
        d += &event_runs(scene, s, dumps, &dump_line);
        return d;
    }
    d += &segments(
        scene,
        s,
        dumps,
        |out, name| {
            let _ = writeln!(out, "{}", dump_line.replace("{}", name));
        },
        lammps_neighbour,
    );
    d
}

/// LAMMPS' neighbour settings for a run: skin, bin size, and the spatial sort by bins.
fn lammps_neighbour(out: &mut String, skin: f64, bin: f64) {
    let _ = writeln!(out, "neighbor {} bin", num(skin));
    let _ = writeln!(
        out,
        "neigh_modify delay 0 every 1 check yes binsize {}",
        num(bin)
    );
    let _ = writeln!(out, "atom_modify sort 1000 {}", num(bin));
}

/// Half the radius at the run's end, plus what a pair distance can gain by growth within it
/// (the rebuild test counts displacement only), and the bin size of one cutoff.
fn skin_and_bin(r0: f64, r1: f64) -> (f64, f64) {
    let skin = 0.5 * r1 + 2.0 * (r1 - r0);
    (skin, 2.0 * r1 + skin)
}

/// Polydisperse LAMMPS decks: one `run` per growth event (its neighbour skin and bins sized for
/// the largest sphere at its end), the sizes set after it, the milestone dumps, then the
/// relaxation.
fn event_runs(
    scene: &Scene,
    s: &GrowthSchedule,
    dumps: &[(String, u64, f64)],
    dump_line: &str,
) -> String {
    let mut out = String::new();
    let rho = num(scene.particles.density_kg_m3);
    let neighbour = |out: &mut String, r0: f64, r1: f64| {
        let (skin, bin) = skin_and_bin(r0, r1);
        lammps_neighbour(out, skin, bin);
    };
    for k in 1..=s.events {
        let (r0, r1) = (s.radius_at(k - 1), s.radius_at(k));
        neighbour(&mut out, r0, r1);
        let _ = writeln!(out, "run {}", s.grow_every);
        let _ = writeln!(
            out,
            "set group all diameter v_d\nset group all density {rho}"
        );
        for (name, step, phi) in dumps {
            if *step == k * s.grow_every {
                let _ = writeln!(out, "# milestone phi = {} (step {step})", num(*phi));
                let _ = writeln!(out, "{}", dump_line.replace("{}", name));
            }
        }
    }
    if scene.growth.relax_steps > 0 {
        let r = s.radius_at(s.events);
        neighbour(&mut out, r, r);
        let _ = writeln!(out, "run {}", scene.growth.relax_steps);
    }
    out
}

fn liggghts_deck(scene: &Scene, s: &GrowthSchedule, dumps: &[(String, u64, f64)]) -> String {
    let mut caveats = vec![
        "granpack skips integrating while every sphere is at rest and none touches (exact); LIGGGHTS integrates every step",
        "on growth steps LIGGGHTS lets pairs across the periodic boundary see the partner's old radius for one step (an artefact granpack does not have)",
        "the diameter comes from the step (closed form), so the growth LIGGGHTS applies at the start of every run changes nothing and the final volume fraction is the target, not the study's overshoot (0.8072 for grow_every 50)",
    ];
    if scene.contact.tangential_in_effect() == TangentialModel::Mindlin {
        caveats.push("friction: LIGGGHTS has no tangential mindlin (LAMMPS' rotation and rescaling of the history, Coulomb test on the damped force); the deck uses its tangential history, granpack's history policy");
    }
    let mut d = header(Engine::Liggghts, scene, s, &caveats);
    let m = &scene.material;
    let cohesion = match scene.contact.model {
        ContactModel::Hertz => "",
        ContactModel::HertzSjkr => " cohesion sjkr",
        ContactModel::HertzSjkr2 => " cohesion sjkr2",
        ContactModel::Hooke => unreachable!("hooke scenes have no LIGGGHTS deck"),
    };
    let _ = write!(
        d,
        "units si
atom_style granular
atom_modify map array
boundary p p p
newton off
communicate single vel yes
read_data data.granpack
fix m1 all property/global youngsModulus peratomtype {}
fix m2 all property/global poissonsRatio peratomtype {}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {}
",
        num(m.youngs_modulus_pa),
        num(m.poisson_ratio),
        num(m.restitution),
    );
    if scene.contact.model != ContactModel::Hertz {
        let _ = writeln!(
            d,
            "fix m4 all property/global cohesionEnergyDensity peratomtypepair 1 {}",
            num(scene.contact.cohesion_energy_density_j_m3)
        );
    }
    let frictional = scene.contact.tangential.frictional();
    if frictional {
        let _ = writeln!(
            d,
            "fix m5 all property/global coefficientFriction peratomtypepair 1 {}",
            num(scene.contact.friction_coefficient)
        );
    }
    let tangential = if frictional { "history" } else { "off" };
    let _ = write!(
        d,
        "pair_style gran model hertz tangential {tangential}{cohesion}
pair_coeff * *
timestep {}
fix integrate all nve/sphere
variable d equal {}
fix grow all adapt {} atom diameter v_d reset no
thermo_style custom step atoms ke
thermo 0
",
        num(scene.growth.timestep_s),
        diameter_formula(s),
        s.grow_every,
    );
    // LIGGGHTS' dumps print %g (6 digits) by default: full precision, so that granpack reads
    // the milestones losslessly.
    let (columns, formats) = if frictional {
        (
            "id type x y z vx vy vz radius omegax omegay omegaz",
            "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g",
        )
    } else {
        (
            "id type x y z vx vy vz radius",
            "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g",
        )
    };
    let dump = |out: &mut String, name: &str| {
        let _ = writeln!(
            out,
            "dump milestone all custom 1 {name} {columns}
dump_modify milestone format \"{formats}\"
run 0
undump milestone"
        );
    };
    for (name, _, _) in dumps.iter().filter(|d| d.1 == 0) {
        dump(&mut d, name);
    }
    d += &segments(scene, s, dumps, dump, |out, skin, bin| {
        let _ = writeln!(out, "neighbor {} bin", num(skin));
        let _ = writeln!(out, "neigh_modify delay 0 binsize {}", num(bin));
    });
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_end_at_every_milestone_and_never_exceed_the_limit() {
        let scene = Scene::default();
        let s = GrowthSchedule::new(&scene);
        let ends = segment_ends(&scene, &s);
        let mut last = 0;
        for &e in &ends {
            assert!(e - last <= SEGMENT_STEPS && e > last);
            last = e;
        }
        assert_eq!(last, scene.growth.grow_steps);
        for m in &s.milestones {
            assert!(ends.contains(&m.step) || m.step == 0);
        }
    }

    #[test]
    fn cohesive_scenes_have_no_lammps_deck_but_a_liggghts_one() {
        let mut scene = Scene::default();
        scene.contact.model = ContactModel::HertzSjkr;
        let e = export(&scene, Engine::Lammps).unwrap_err();
        assert!(e.to_string().contains("no simplified JKR"));
        let l = export(&scene, Engine::Liggghts).unwrap();
        assert!(l.deck.contains("cohesion sjkr\n"));
        assert!(l
            .deck
            .contains("cohesionEnergyDensity peratomtypepair 1 300000.0"));
    }

    #[test]
    fn the_diameter_variable_reads_back_the_schedule() {
        let scene = Scene::default();
        let s = GrowthSchedule::new(&scene);
        let f = diameter_formula(&s);
        // Evaluate the formula as LAMMPS does: d0 * ratio^(min(floor(step/N), K)/K).
        assert!(
            f.contains("ternary(step<50000,floor(step/50),1000)/1000"),
            "{f}"
        );
        let parts: Vec<&str> = f.split(['*', '^']).collect();
        let (d0, ratio): (f64, f64) = (parts[0].parse().unwrap(), parts[1].parse().unwrap());
        for k in [0u64, 1, 7, 500, 999, 1000] {
            let d = d0 * ratio.powf(k.min(s.events) as f64 / s.events as f64);
            let r = s.radius_at(k);
            assert!((d / 2.0 - r).abs() <= 2.0 * f64::EPSILON * r, "event {k}");
        }
    }
}
