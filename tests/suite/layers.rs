//! The library's layers, as docs/architecture.md draws them: a module may use the modules of
//! its own layer's lower neighbours and below, never one above. The picture and this table
//! are the same list, checked here against every `crate::` path in the library's code.

use std::collections::BTreeSet;
use std::path::Path;

/// Bottom to top; modules on one line share a layer and do not use each other.
const LAYERS: &[&[&str]] = &[
    &[
        "numbers", "simd", "team", "cancel", "buffer", "setting", "named",
    ],
    &["frame"],
    &["io", "synth"],
    &["neighbours", "sim"],
    &["analysis"],
    &["results"],
    &["plot"],
    &["study"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The names that follow `prefix` in the code of `text` (comments and test modules left out).
fn names_after(text: &str, prefix: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or(text);
    let mut out = BTreeSet::new();
    for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
        for (at, _) in line.match_indices(prefix) {
            let name: String = line[at + prefix.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.insert(name);
        }
    }
    out
}

/// The top-level modules a file uses through `crate::…`.
fn uses(text: &str) -> BTreeSet<String> {
    names_after(text, "crate::")
}

#[test]
fn no_module_of_the_library_uses_a_layer_above_its_own() {
    let src = Path::new(crate::ROOT).join("src");
    let all = crate::rust_files(&src);
    let mut wrong = Vec::new();
    for f in &all {
        let rel = f.strip_prefix(&src).unwrap();
        let module = rel
            .iter()
            .next()
            .unwrap()
            .to_str()
            .unwrap()
            .trim_end_matches(".rs");
        if module == "lib" {
            continue;
        }
        let own = layer_of(module).unwrap_or_else(|| panic!("{module} is in no layer"));
        for used in uses(&std::fs::read_to_string(f).unwrap()) {
            if used == module {
                continue;
            }
            match layer_of(&used) {
                Some(l) if l < own => {}
                _ => wrong.push(format!("{} uses crate::{used}", rel.display())),
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "layer order broken:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_architecture_page_draws_these_layers() {
    let page =
        std::fs::read_to_string(Path::new(crate::ROOT).join("docs/architecture.md")).unwrap();
    for layer in LAYERS {
        let line = layer
            .iter()
            .map(|m| format!("`{m}`"))
            .collect::<Vec<_>>()
            .join(" ");
        assert!(
            page.contains(&line),
            "docs/architecture.md lacks the layer line {line}"
        );
    }
}

#[test]
fn the_check_sees_a_use_from_above() {
    // The control: a path into a higher layer is found, one in a comment is not.
    let found = uses("use crate::study::Sweep;\n// crate::plot in a comment\nfn f() { crate::numbers::human(1.0); }");
    assert_eq!(found.into_iter().collect::<Vec<_>>(), ["numbers", "study"]);
}

/// The modules of `folder` (files and sub-folders of src/FOLDER) each uses through `super::`
/// or `crate::FOLDER::`, comments and tests left out.
fn module_uses(folder: &str) -> std::collections::BTreeMap<String, BTreeSet<String>> {
    let dir = Path::new(crate::ROOT).join("src").join(folder);
    let all = crate::rust_files(&dir);
    let module_of = |p: &Path| {
        let rel = p.strip_prefix(&dir).unwrap();
        rel.iter()
            .next()
            .unwrap()
            .to_str()
            .unwrap()
            .trim_end_matches(".rs")
            .to_string()
    };
    let names: BTreeSet<String> = all.iter().map(|p| module_of(p)).collect();
    let mut uses = std::collections::BTreeMap::new();
    for f in &all {
        let m = module_of(f);
        if m == "mod" {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        let used = names_after(&text, "super::")
            .into_iter()
            .chain(names_after(&text, &format!("crate::{folder}::")))
            .filter(|name| names.contains(name) && *name != m);
        uses.entry(m.clone())
            .or_insert_with(BTreeSet::new)
            .extend(used);
    }
    uses
}

/// A circle of uses among the modules, if there is one (as the modules that form it).
fn circle(uses: &std::collections::BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        uses: &std::collections::BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == m) {
            return Some(path[at..].to_vec());
        }
        if done.contains(m) {
            return None;
        }
        path.push(m.to_string());
        for next in uses.get(m).into_iter().flatten() {
            if let Some(c) = visit(next, uses, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    uses.keys()
        .find_map(|m| visit(m, uses, &mut Vec::new(), &mut done))
}

#[test]
fn the_modules_of_the_readers_and_the_simulator_use_each_other_without_a_circle() {
    let io = module_uses("io");
    assert!(
        io["vtk"].contains("error"),
        "the scan sees the readers' uses"
    );
    assert_eq!(circle(&io), None);
    let sim = module_uses("sim");
    assert!(
        sim["load"].contains("schedule"),
        "the scan sees the simulator's uses"
    );
    assert_eq!(circle(&sim), None);
}

#[test]
fn the_modules_of_the_analysis_use_each_other_without_a_circle() {
    let uses = module_uses("analysis");
    assert!(
        uses["pipeline"].contains("gather"),
        "the scan sees the pipeline's uses"
    );
    assert_eq!(circle(&uses), None);
    // The control: a circle is found when there is one.
    let mut with = uses.clone();
    with.get_mut("made").unwrap().insert("pipeline".into());
    assert!(circle(&with).is_some());
}
