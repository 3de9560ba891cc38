//! Reading a scene: the TOML file with its `--set` overrides, checked key by key against the
//! reference scene's types (the key, its file:line or `--set`, and the expected type in
//! words), then as a whole, including what its growth schedule implies. Kept apart from the
//! scene's data (`scene.rs`) because those last checks need the schedule, which is built from
//! a scene.

use super::scene::{
    Contact, ContactModel, Scene, SceneError, HOOKE_KEYS, MAX_ALPHA_START, MAX_ALPHA_TARGET,
};
use crate::setting::Setting;
use std::path::Path;

impl Scene {
    /// Reads a scene file, applies `--set key=value` overrides, and validates.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Scene, SceneError> {
        let (source, text) = match path {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| SceneError {
                    source: p.display().to_string(),
                    problems: vec![format!("cannot read: {e}")],
                })?;
                (p.display().to_string(), text)
            }
            None => ("reference scene".to_string(), String::new()),
        };
        Scene::from_toml(&source, &text, overrides)
    }

    /// Parses TOML text (an empty text is the reference scene) with overrides, then validates.
    pub fn from_toml(source: &str, text: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        let err = |problems: Vec<String>| SceneError {
            source: source.to_string(),
            problems,
        };
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| err(vec![e.to_string()]))?;
        let mut set_keys = Vec::new();
        for o in overrides {
            let key = apply_override(&mut table, o).map_err(|p| err(vec![p]))?;
            set_keys.push((key, o.clone()));
        }
        // Where a key's value came from: the last override of it, or its line in the file.
        let origin = |path: &str| match set_keys.iter().rev().find(|(k, _)| k == path) {
            Some((_, assignment)) => crate::setting::Setting::Set.with(assignment),
            None => match key_line(text, path) {
                Some(line) => format!("{source}:{line}: {path}"),
                None => path.to_string(),
            },
        };
        let schema = match toml::Value::try_from(Scene::schema()) {
            Ok(toml::Value::Table(t)) => t,
            _ => unreachable!("a scene serialises to a table"),
        };
        let problems = conform(&mut table, &schema, "", &origin);
        if !problems.is_empty() {
            return Err(err(problems));
        }
        if let Some(problem) = friction_without_tangential(&table) {
            return Err(err(vec![problem]));
        }
        let scene: Scene = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| err(vec![e.message().to_string()]))?;
        let problems = scene.problems();
        if problems.is_empty() {
            Ok(scene)
        } else {
            Err(err(problems))
        }
    }

    /// Every reason this scene cannot be run (empty when it can).
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        let positive = |p: &mut Vec<String>, key: &str, v: f64| {
            if !(v.is_finite() && v > 0.0) {
                p.push(format!("{key} = {v}: expected a finite value > 0"));
            }
        };
        let pt = &self.particles;
        if pt.count == 0 {
            p.push("particles.count = 0: expected at least 1 particle".into());
        }
        if pt.count > u32::MAX as usize / 2 {
            p.push(format!(
                "particles.count = {}: at most {} supported",
                pt.count,
                u32::MAX / 2
            ));
        }
        positive(&mut p, "particles.radius_m", pt.radius_m);
        positive(&mut p, "particles.density_kg_m3", pt.density_kg_m3);
        if !(pt.initial_speed_m_s.is_finite() && pt.initial_speed_m_s >= 0.0) {
            p.push(format!(
                "particles.initial_speed_m_s = {}: expected a finite value ≥ 0",
                pt.initial_speed_m_s
            ));
        }
        p.extend(self.contact_law_problems());
        let m = &self.material;
        positive(&mut p, "material.youngs_modulus_pa", m.youngs_modulus_pa);
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            p.push(format!(
                "material.poisson_ratio = {}: expected a value in (-1, 0.5)",
                m.poisson_ratio
            ));
        }
        if !(0.0..=1.0).contains(&m.restitution) {
            p.push(format!(
                "material.restitution = {}: expected a value in [0, 1] (1 = elastic)",
                m.restitution
            ));
        }
        let c = &self.contact;
        if matches!(c.model, ContactModel::HertzSjkr | ContactModel::HertzSjkr2)
            && !(c.cohesion_energy_density_j_m3.is_finite()
                && c.cohesion_energy_density_j_m3 >= 0.0)
        {
            p.push(format!(
                "contact.cohesion_energy_density_j_m3 = {}: expected a finite value ≥ 0",
                c.cohesion_energy_density_j_m3
            ));
        }
        if !(c.friction_coefficient.is_finite() && c.friction_coefficient >= 0.0) {
            p.push(format!(
                "contact.friction_coefficient = {}: expected a finite value ≥ 0",
                c.friction_coefficient
            ));
        }
        p.extend(pt.radius_distribution.problems());
        let g = &self.growth;
        positive(&mut p, "growth.alpha_start", g.alpha_start);
        positive(&mut p, "growth.alpha_target", g.alpha_target);
        positive(&mut p, "growth.timestep_s", g.timestep_s);
        if g.alpha_start > MAX_ALPHA_START {
            p.push(format!(
                "growth.alpha_start = {}: random non-overlapping placement needs alpha_start ≤ {MAX_ALPHA_START}",
                g.alpha_start
            ));
        }
        if g.alpha_target > MAX_ALPHA_TARGET {
            p.push(format!(
                "growth.alpha_target = {}: above {MAX_ALPHA_TARGET} the spheres would overlap by more than a quarter diameter on average",
                g.alpha_target
            ));
        }
        if g.alpha_target < g.alpha_start {
            p.push(format!(
                "growth.alpha_target = {} is below growth.alpha_start = {}: the simulator only grows particles",
                g.alpha_target, g.alpha_start
            ));
        }
        if g.grow_every == 0 {
            p.push("growth.grow_every = 0: expected at least 1 step between growth events".into());
        } else if g.grow_steps == 0 || g.grow_steps % g.grow_every != 0 {
            p.push(format!(
                "growth.grow_steps = {} must be a positive multiple of growth.grow_every = {}",
                g.grow_steps, g.grow_every
            ));
        }
        if !(self.neighbours.skin_diameters.is_finite() && self.neighbours.skin_diameters > 0.0)
            || self.neighbours.skin_diameters > 1.0
        {
            p.push(format!(
                "neighbours.skin_diameters = {}: expected a value in (0, 1]",
                self.neighbours.skin_diameters
            ));
        }
        for &ms in &self.output.milestones {
            if !(ms.is_finite() && ms > 0.0) || ms > g.alpha_target * (1.0 + 1e-12) {
                p.push(format!(
                    "output.milestones: {ms} is not in (0, alpha_target = {}]",
                    g.alpha_target
                ));
            }
        }
        if self.output.relax_snapshot_every > 0 && g.relax_steps == 0 {
            p.push("output.relax_snapshot_every > 0 needs growth.relax_steps > 0".into());
        }
        if !self.is_pour() {
            p.extend(super::pour_checks::pour_sections_without_insertion(self));
        }
        if !p.is_empty() {
            return p;
        }
        // Checks that need the derived quantities.
        let radii = match pt.initial_radii(self.seed) {
            Ok(r) => r,
            Err(e) => return vec![e],
        };
        let smallest = radii.iter().copied().fold(f64::INFINITY, f64::min);
        if self.is_pour() {
            let largest = radii.iter().copied().fold(0.0f64, f64::max);
            p.extend(super::pour_checks::problems(self, largest));
            p.extend(self.timestep_problems(smallest));
            return p;
        }
        let sched = super::schedule::GrowthSchedule::with_radii(self, &radii);
        let d_final = 2.0 * sched.radius_target_m;
        let cutoff = d_final * (1.0 + self.neighbours.skin_diameters);
        if pt.count >= 2 && sched.box_edge_m < 2.0 * cutoff {
            p.push(format!(
                "particles.count = {} is too few for alpha_target = {}: the box edge ({:.3} final diameters) must exceed {:.3} diameters so that each pair has one nearest periodic image",
                pt.count,
                g.alpha_target,
                sched.box_edge_m / d_final,
                2.0 * cutoff / d_final
            ));
        }
        if pt.count == 1 && sched.box_edge_m < d_final {
            p.push(format!(
                "particles.count = 1 with alpha_target = {}: the sphere would overlap its own periodic image",
                g.alpha_target
            ));
        }
        p.extend(self.timestep_problems(smallest));
        p
    }

    /// The Hooke law's keys: all of them with `model = "hooke"` (which needs k_n and γ_n,
    /// and takes nothing from the material), none without it.
    fn contact_law_problems(&self) -> Vec<String> {
        let c = &self.contact;
        let mut p = Vec::new();
        let values = c.hooke_values();
        if c.model != ContactModel::Hooke {
            for (key, v) in HOOKE_KEYS.iter().zip(values) {
                if v.is_some() {
                    p.push(format!("{key} is a parameter of contact.model = \"hooke\" and has no effect with \"{}\": leave it out, or set the model", c.model.name()));
                }
            }
            return p;
        }
        for (k, (key, v)) in HOOKE_KEYS.iter().zip(values).enumerate() {
            match v {
                None if k < 2 => p.push(format!(
                    "{key} is missing: contact.model = \"hooke\" takes its stiffness (N/m) and damping rate (1/s) from contact.normal_stiffness_n_m and contact.normal_damping_per_s"
                )),
                Some(x) if !(x.is_finite() && x >= 0.0 && (k != 0 || x > 0.0)) => p.push(format!(
                    "{key} = {x}: expected a finite value {}",
                    if k == 0 { "> 0" } else { "≥ 0" }
                )),
                _ => {}
            }
        }
        let (m, reference) = (&self.material, super::scene::Material::default());
        for (key, given, default) in [
            (
                "youngs_modulus_pa",
                m.youngs_modulus_pa,
                reference.youngs_modulus_pa,
            ),
            ("poisson_ratio", m.poisson_ratio, reference.poisson_ratio),
            ("restitution", m.restitution, reference.restitution),
        ] {
            if given != default {
                p.push(format!(
                    "material.{key} = {given} has no effect with contact.model = \"hooke\", whose stiffness and damping are contact.normal_stiffness_n_m and contact.normal_damping_per_s: leave it out"
                ));
            }
        }
        if c.cohesion_energy_density_j_m3 != Contact::default().cohesion_energy_density_j_m3 {
            p.push("contact.cohesion_energy_density_j_m3 has no effect with contact.model = \"hooke\" (no cohesion): leave it out".into());
        }
        p
    }

    /// The contact time of two spheres of radius `radius_m` under a Hooke law, the damped half
    /// period π/√(k_n/m* − γ_n²/4), s; `None` for a Hertz scene.
    pub fn hooke_contact_time_s(&self, radius_m: f64) -> Option<f64> {
        use super::normal::NormalLaw;
        let mass = self.particles.density_kg_m3 * super::schedule::sphere_volume(radius_m);
        let hooke = self.contact.hooke()?;
        Some(hooke.collision_time_s(mass / 2.0, radius_m / 2.0, 0.0))
    }

    /// The timestep against the contact time of the smallest spheres (the Rayleigh time of a
    /// Hertz material, the half period of a Hooke spring), and the initial speed against
    /// their radius.
    fn timestep_problems(&self, smallest: f64) -> Vec<String> {
        let (pt, m, g) = (&self.particles, &self.material, &self.growth);
        let mut p = Vec::new();
        if let Some(t_c) = self.hooke_contact_time_s(smallest) {
            if g.timestep_s > t_c / 10.0 {
                p.push(format!(
                    "growth.timestep_s = {:e} is more than a tenth of the Hooke contact time of the smallest spheres ({:e} s, π/√(k_n/m* − γ_n²/4)): a collision would take fewer than 10 steps (LAMMPS advises about 50)",
                    g.timestep_s, t_c
                ));
            }
        } else {
            let t_r = super::contact::rayleigh_time_s(
                smallest,
                pt.density_kg_m3,
                m.youngs_modulus_pa,
                m.poisson_ratio,
            );
            if g.timestep_s > t_r {
                p.push(format!(
                "growth.timestep_s = {:e} exceeds the Rayleigh time of the smallest initial spheres ({:e} s): the contact stiffness cannot be integrated (the reference uses dt/T_Rayleigh = 0.4)",
                g.timestep_s, t_r
            ));
            }
        }
        if pt.initial_speed_m_s * g.timestep_s > smallest {
            p.push(format!(
                "particles.initial_speed_m_s = {}: a sphere would move more than its radius per step",
                pt.initial_speed_m_s
            ));
        }
        p
    }
}

/// A friction coefficient given without a tangential model: the default model, `none`, is
/// frictionless and would ignore it. (A scene written out by granpack names both keys, so it
/// reads back as it was.)
fn friction_without_tangential(table: &toml::Table) -> Option<String> {
    let contact = table.get("contact")?.as_table()?;
    let mu = contact.get("friction_coefficient")?;
    let frictionless =
        matches!(mu, toml::Value::Integer(0)) || matches!(mu, toml::Value::Float(x) if *x == 0.0);
    if contact.contains_key("tangential") || frictionless {
        return None;
    }
    Some(format!(
        "contact.friction_coefficient = {mu} has no effect without a tangential model: the default contact.tangential = \"none\" is frictionless; set contact.tangential = \"history\" for Coulomb friction, or leave the coefficient out"
    ))
}

/// Sets `a.b.c = value` in a TOML table. The value is read as TOML (numbers, booleans,
/// quoted strings, arrays) and taken as a bare string otherwise, so `contact.model=hertz+sjkr`
/// works without quotes.
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<String, String> {
    let (key, value) = assignment.split_once('=').ok_or_else(|| {
        format!(
            "{}: expected key=value, e.g. material.restitution=1",
            Setting::Set.with(assignment)
        )
    })?;
    let key = key.trim();
    let value = value.trim();
    if key.is_empty() {
        return Err(format!("{}: empty key", Setting::Set.with(assignment)));
    }
    let parsed = match format!("v = {value}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("key v"),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for part in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| {
            format!(
                "{}: `{part}` is a value, not a section",
                Setting::Set.with(assignment)
            )
        })?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), parsed);
    Ok(parts.join("."))
}

/// The 1-based line of the file that sets `path` (`a.b.c`): `c = …` under `[a.b]`, or a dotted
/// key at a shallower section. A scan of the text, enough to point at a value; TOML's own
/// syntax errors carry their lines already.
fn key_line(text: &str, path: &str) -> Option<usize> {
    let mut section = String::new();
    for (k, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if let Some(header) = line.strip_prefix('[') {
            let name = header
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("");
            section = name
                .split('.')
                .map(|p| p.trim().trim_matches('"'))
                .collect::<Vec<_>>()
                .join(".");
            continue;
        }
        let Some((key, _)) = line.split_once('=') else {
            continue;
        };
        let key: Vec<&str> = key.split('.').map(|p| p.trim().trim_matches('"')).collect();
        let full = if section.is_empty() {
            key.join(".")
        } else {
            format!("{section}.{}", key.join("."))
        };
        if full == path {
            return Some(k + 1);
        }
    }
    None
}

/// What a value of the reference scene's type is, in words.
fn kind_of(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Integer(_) => "a whole number ≥ 0",
        toml::Value::Float(_) => "a number",
        toml::Value::String(_) => "text",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::Array(_) => "a list [ … ]",
        toml::Value::Table(_) => "a section of keys",
        toml::Value::Datetime(_) => "a date",
    }
}

/// Checks every value of `table` against the reference scene's (`schema`) and names the key,
/// its origin and what was expected for each that cannot be read; a whole number written as a
/// float (`1e3`, `300.0`) is taken for an integer key. Unknown keys are named with the keys
/// their section has. Size distributions are left to their own parser (their keys depend on
/// `kind`).
fn conform(
    table: &mut toml::Table,
    schema: &toml::Table,
    prefix: &str,
    origin: &dyn Fn(&str) -> String,
) -> Vec<String> {
    let mut problems = Vec::new();
    for (key, value) in table.iter_mut() {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let Some(expected) = schema.get(key) else {
            let known: Vec<&str> = schema.keys().map(String::as_str).collect();
            problems.push(format!(
                "{}: unknown key; {} has the keys {}",
                origin(&path),
                if prefix.is_empty() {
                    "a scene".to_string()
                } else {
                    format!("[{prefix}]")
                },
                known.join(", ")
            ));
            continue;
        };
        // Their keys depend on `kind`: serde's own messages name them.
        if path == "particles.radius_distribution" || path == "walls" {
            continue;
        }
        let bad = |v: &toml::Value| {
            let shown = match v {
                toml::Value::String(t) => format!("the text \"{t}\""),
                other => other.to_string(),
            };
            format!(
                "{}: expected {}, not {shown}",
                origin(&path),
                kind_of(expected)
            )
        };
        match (expected, &mut *value) {
            (toml::Value::Table(inner), toml::Value::Table(given)) => {
                problems.extend(conform(given, inner, &path, origin));
            }
            (toml::Value::Integer(_), toml::Value::Integer(i)) if *i < 0 => {
                problems.push(bad(value))
            }
            (toml::Value::Integer(_), toml::Value::Float(f)) => {
                if f.fract() == 0.0 && *f >= 0.0 && *f <= 9.007_199_254_740_992e15 {
                    *value = toml::Value::Integer(*f as i64);
                } else {
                    problems.push(bad(value));
                }
            }
            (toml::Value::Float(_), toml::Value::Integer(_)) => {}
            (toml::Value::Array(e), toml::Value::Array(items)) => {
                let words = matches!(e.first(), Some(toml::Value::String(_)));
                if let Some(item) = items.iter().find(|i| match i {
                    toml::Value::String(_) => !words,
                    toml::Value::Float(_) | toml::Value::Integer(_) => words,
                    _ => true,
                }) {
                    problems.push(format!(
                        "{}: expected a list of {}, not {item} in it",
                        origin(&path),
                        if words { "words" } else { "numbers" }
                    ));
                }
            }
            (e, v) if std::mem::discriminant(e) == std::mem::discriminant(v) => {}
            _ => problems.push(bad(value)),
        }
    }
    problems
}
