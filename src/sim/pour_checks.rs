//! The checks of a pour scene ([`super::pour`]): its box, gravity, walls, insertion and
//! settling, and the growth keys it does not read. Apart from the sections' types, so that
//! the scene's data and its checks do not import each other.

use super::pour::{BoxSettings, Container, Insertion, Wall, WallSpec};
use super::scene::{Growth, Output, Scene};

/// Sections that only a pour reads, given in a scene without `[insertion]`.
pub fn pour_sections_without_insertion(scene: &Scene) -> Vec<String> {
    let given: Vec<&str> = [
        ("[box]", scene.container.is_some()),
        ("[gravity]", scene.gravity.is_some()),
        ("[[walls]]", !scene.walls.is_empty()),
        ("[settle]", scene.settle.is_some()),
    ]
    .into_iter()
    .filter_map(|(name, present)| present.then_some(name))
    .collect();
    if given.is_empty() {
        return Vec::new();
    }
    vec![format!(
        "{} apply to pour scenes only; add an [insertion] section (or leave them out for a growth scene)",
        given.join(", ")
    )]
}

/// Every reason a pour scene cannot run; `largest_m` is its largest radius.
pub fn problems(scene: &Scene, largest_m: f64) -> Vec<String> {
    let mut p = growth_keys_given(scene);
    let finite3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
    let Some(b) = &scene.container else {
        p.push("a pour scene needs a [box] with lo_m, hi_m and boundary".into());
        return p;
    };
    if !finite3(&b.lo_m) || !finite3(&b.hi_m) || (0..3).any(|a| !(b.hi_m[a] > b.lo_m[a])) {
        p.push(format!(
            "box: hi_m = {:?} must exceed lo_m = {:?} on every axis",
            b.hi_m, b.lo_m
        ));
        return p;
    }
    let skin_m = scene.neighbours.skin_diameters * 2.0 * largest_m;
    let container = match Container::new(b, largest_m, skin_m) {
        Ok(c) => c,
        Err(e) => {
            p.push(e);
            return p;
        }
    };
    match &scene.gravity {
        None => p.push("a pour scene needs [gravity] (g_m_s2, direction)".into()),
        Some(g) => {
            let d = g.direction;
            if !(g.g_m_s2.is_finite() && g.g_m_s2 > 0.0)
                || !finite3(&d)
                || d.iter().all(|&x| x == 0.0)
            {
                p.push(format!(
                    "gravity: g_m_s2 = {} must be > 0 and direction = {d:?} a non-zero vector",
                    g.g_m_s2
                ));
            }
        }
    }
    p.extend(wall_problems(&scene.walls));
    if let Some(ins) = &scene.insertion {
        p.extend(insertion_problems(scene, ins, b, (&container, largest_m)));
    }
    let s = scene.settle_or_default();
    if !(s.kinetic_energy_over_mgd.is_finite() && s.kinetic_energy_over_mgd > 0.0) {
        p.push(format!(
            "settle.kinetic_energy_over_mgd = {}: expected a finite value > 0",
            s.kinetic_energy_over_mgd
        ));
    }
    let last = scene
        .insertion
        .as_ref()
        .map_or(0, |i| i.last_batch_step(scene.particles.count));
    if s.max_steps <= last {
        p.push(format!(
            "settle.max_steps = {} ends the run before the last batch is inserted (step {last})",
            s.max_steps
        ));
    }
    p
}

/// Growth keys set away from their defaults in a pour scene, which does not grow.
fn growth_keys_given(scene: &Scene) -> Vec<String> {
    let (g, d) = (&scene.growth, Growth::default());
    let mut p = Vec::new();
    let differs = [
        ("growth.alpha_start", g.alpha_start != d.alpha_start),
        ("growth.alpha_target", g.alpha_target != d.alpha_target),
        ("growth.grow_steps", g.grow_steps != d.grow_steps),
        ("growth.grow_every", g.grow_every != d.grow_every),
        ("growth.relax_steps", g.relax_steps != d.relax_steps),
        (
            "output.milestones",
            scene.output.milestones != Output::default().milestones,
        ),
    ];
    for (key, set) in differs {
        if set {
            p.push(format!(
                "{key} does not apply to a pour scene: it writes the settled bed (settled.dump), and with output.relax_snapshot_every a frame every so many steps; its timestep is growth.timestep_s and its end is [settle]"
            ));
        }
    }
    p
}

fn wall_problems(walls: &[WallSpec]) -> Vec<String> {
    let mut p = Vec::new();
    for (k, w) in walls.iter().enumerate() {
        match w {
            WallSpec::Plane { point_m, normal } => {
                if !point_m.iter().chain(normal).all(|x| x.is_finite())
                    || normal.iter().all(|&x| x == 0.0)
                {
                    p.push(format!(
                        "walls[{k}]: a plane needs a finite point_m and a non-zero normal"
                    ));
                }
            }
            WallSpec::Cylinder {
                centre_m, radius_m, ..
            } => {
                if !(radius_m.is_finite() && *radius_m > 0.0)
                    || !centre_m.iter().all(|x| x.is_finite())
                {
                    p.push(format!(
                        "walls[{k}]: a cylinder needs a finite centre_m and radius_m > 0"
                    ));
                }
            }
        }
    }
    p
}

fn insertion_problems(
    scene: &Scene,
    ins: &Insertion,
    b: &BoxSettings,
    (container, largest_m): (&Container, f64),
) -> Vec<String> {
    let mut p = Vec::new();
    let (lo, hi) = (ins.region_lo_m, ins.region_hi_m);
    let inside = (0..3).all(|a| b.lo_m[a] <= lo[a] && lo[a] < hi[a] && hi[a] <= b.hi_m[a]);
    if !inside {
        p.push(format!(
            "insertion: the region {lo:?}–{hi:?} m must be a non-empty box inside the box {:?}–{:?} m",
            b.lo_m, b.hi_m
        ));
    }
    let batches = scene
        .particles
        .count
        .div_ceil(ins.batch_size(scene.particles.count).max(1));
    if batches > 1 && ins.every_steps == 0 {
        p.push("insertion.every_steps = 0 with several batches: expected at least 1".into());
    }
    if let Some(g) = scene.gravity.as_ref().filter(|_| ins.fallen_from_top) {
        let along = g.direction.iter().filter(|&&c| c != 0.0).count();
        if along > 1 {
            p.push(format!(
                "insertion.fallen_from_top places and launches a batch as fix pour does, along a coordinate axis; gravity.direction = {:?} is not along one",
                g.direction
            ));
        }
    }
    let v = ins.velocity_m_s;
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if !speed.is_finite() {
        p.push(format!(
            "insertion.velocity_m_s = {v:?}: expected finite numbers"
        ));
    }
    if inside && !scene.walls.is_empty() {
        let walls: Vec<Wall> = scene
            .walls
            .iter()
            .map(|w| Wall::new(w, container))
            .collect();
        let centre = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
        let middle = container.to_internal(centre);
        if walls.iter().any(|w| w.gap(&middle).0 <= 0.0) {
            p.push(format!(
                "insertion: the middle of the region {lo:?}–{hi:?} m lies beyond a wall"
            ));
        }
        p.extend(fall_faces_problem(
            scene,
            ins,
            (centre, &walls),
            (container, largest_m),
        ));
    }
    p
}

/// A fix pour batch retries a clash at the same height, so a height within a radius of a wall
/// (the region's top or bottom face too close to a lid or a floor) would spend the batch's
/// tries and send it in short every time: the two faces the batch falls between must lie at
/// least the largest radius inside every wall.
fn fall_faces_problem(
    scene: &Scene,
    ins: &Insertion,
    (centre, walls): ([f64; 3], &[Wall]),
    (container, largest_m): (&Container, f64),
) -> Option<String> {
    let g = scene.gravity.as_ref()?.direction;
    let fall = ins.fall_axis(g)?;
    let (lo, hi) = (ins.region_lo_m, ins.region_hi_m);
    let too_close = [lo, hi].iter().any(|face| {
        let mut p = centre;
        p[fall.axis] = face[fall.axis];
        let p = container.to_internal(p);
        walls.iter().any(|w| w.gap(&p).0 < largest_m)
    });
    too_close.then(|| format!(
        "insertion.fallen_from_top places spheres on the region's faces across gravity too, and the region {lo:?}–{hi:?} m has one closer to a wall than the largest radius ({largest_m} m), where no sphere fits: move that face at least a radius inside the walls"
    ))
}
