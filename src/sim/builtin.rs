//! Built-in scenes, by name: `granpack generate pour-box` runs one without a file, and
//! `granpack scenes` lists them. Each is a scene file shipped inside the binary, read by the
//! one scene reader ([`Scene::from_toml`]) like any other.

use super::scene::{Scene, SceneError};

/// A scene shipped with granpack.
pub struct BuiltinScene {
    pub name: &'static str,
    pub summary: &'static str,
    /// The scene file's text (empty: every key at its default, the reference study).
    pub toml: &'static str,
}

pub const BUILTIN_SCENES: &[BuiltinScene] = &[
    BuiltinScene {
        name: "reference",
        summary: "the original study: 1000 Hertz spheres of 2 µm grown in a periodic cube from φ 1e-4 to 0.8 (the default scene)",
        toml: "",
    },
    BuiltinScene {
        name: "pour-box",
        summary: "3000 frictional spheres of 2 mm (μ 0.5) poured in four batches onto a floor, box periodic in x and y (LAMMPS examples/pour's geometry), run until at rest",
        toml: include_str!("scenes/pour-box.toml"),
    },
    BuiltinScene {
        name: "pour-cylinder",
        summary: "2000 frictional spheres of 2 mm (μ 0.5) poured into a cylinder of 12 d diameter with a floor, run until at rest",
        toml: include_str!("scenes/pour-cylinder.toml"),
    },
    BuiltinScene {
        name: "pour-lammps",
        summary: "LAMMPS examples/pour: 3000 spheres of diameter 1 (lj units read as SI) poured onto a floor with gran/hooke/history 2000 NULL 50 NULL 0.5 0, run until at rest",
        toml: include_str!("scenes/pour-lammps.toml"),
    },
];

/// The built-in scene called `name`, if there is one.
pub fn builtin(name: &str) -> Option<&'static BuiltinScene> {
    BUILTIN_SCENES.iter().find(|s| s.name == name)
}

/// The scene a front end was given: a scene file, or the name of a built-in scene when no
/// file of that name exists (a file wins), or the reference scene for `None`; `overrides`
/// (`--set`) applied, validated.
pub fn load_scene(
    path_or_name: Option<&std::path::Path>,
    overrides: &[String],
) -> Result<Scene, SceneError> {
    if let Some(name) = path_or_name.filter(|p| !p.exists()) {
        if let Some(b) = name.to_str().and_then(builtin) {
            return b.load(overrides);
        }
        let names: Vec<&str> = BUILTIN_SCENES.iter().map(|s| s.name).collect();
        return Err(SceneError {
            source: name.display().to_string(),
            problems: vec![format!(
                "no such scene file, and no built-in scene of that name (built-in: {})",
                names.join(", ")
            )],
        });
    }
    Scene::load(path_or_name, overrides)
}

impl BuiltinScene {
    /// The scene with `overrides` applied (`--set`), validated.
    pub fn load(&self, overrides: &[String]) -> Result<Scene, SceneError> {
        Scene::from_toml(
            &format!("built-in scene {}", self.name),
            self.toml,
            overrides,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_scene_is_valid_and_the_reference_is_the_default() {
        for s in BUILTIN_SCENES {
            let scene = s.load(&[]).unwrap_or_else(|e| panic!("{}: {e}", s.name));
            assert_eq!(scene.is_pour(), s.name.starts_with("pour"), "{}", s.name);
            // A scene written out reads back as the same scene.
            assert_eq!(Scene::from_toml("t", &scene.to_toml(), &[]).unwrap(), scene);
        }
        assert_eq!(
            builtin("reference").unwrap().load(&[]).unwrap(),
            Scene::default()
        );
        assert!(builtin("pour").is_none());
    }
}
