//! A metric's name is spelled once, in src/results/schema.rs: code elsewhere holds its
//! `schema::metric` handle. This looks for the metrics.csv column names written out as string
//! literals in the library, the command line and the Python binding.

use granpack::results::schema::GROUPS;
use std::path::Path;

/// Column names that are also ordinary words of other files or options, with why.
const ALSO_OTHER_WORDS: &[(&str, &str)] = &[
    (
        "frame",
        "the first column of particles.csv and of the frame statistics",
    ),
    (
        "file",
        "a frame's source, also an attribute of Python's DumpError",
    ),
    (
        "frame_in_file",
        "a frame's identity in the frame statistics",
    ),
    ("timestep", "a word of the dump and XYZ formats"),
    (
        "n",
        "a frame's particle count in the study table and charts' notes",
    ),
    ("volume", "the box's"),
    ("boundary", "the box's"),
    (
        "region",
        "also the option's name in summary.json's settings and in Python",
    ),
    (
        "contact_tolerance",
        "also the option's name in summary.json's settings and in Python",
    ),
];

/// Files that name metrics below the schema's layer, with why.
const BELOW_THE_SCHEMA: &[(&str, &str)] = &[(
    "src/analysis/fast.rs",
    "--fast names the metrics it bounds in its record and warnings, one layer below the schema",
)];

fn schema_names() -> Vec<String> {
    let mut names = Vec::new();
    for g in GROUPS {
        for c in g.fields.iter().filter_map(|f| f.column) {
            if g.per_order {
                names.extend((0..=12).map(|l| format!("q{l}_{c}")));
            } else {
                names.push(c.to_string());
            }
        }
    }
    names.retain(|n| !ALSO_OTHER_WORDS.iter().any(|(w, _)| w == n));
    names
}

/// String literals of `code`, with their line numbers (comments and test modules left out).
pub(crate) fn literals(code: &str) -> Vec<(usize, String)> {
    let code = code.split("#[cfg(test)]").next().unwrap_or(code);
    let mut out = Vec::new();
    for (k, line) in code.lines().enumerate() {
        if line.trim_start().starts_with("//") {
            continue;
        }
        let mut parts = line.split('"');
        parts.next();
        while let (Some(lit), Some(_)) = (parts.next(), parts.next()) {
            out.push((k + 1, lit.to_string()));
        }
    }
    out
}

#[test]
fn no_metric_name_is_written_out_outside_the_schema() {
    let root = Path::new(crate::ROOT);
    let names = schema_names();
    assert!(
        names.iter().any(|n| n == "peak_g") && names.len() > 100,
        "{}",
        names.len()
    );
    let files: Vec<_> = ["src", "cli/src", "python/src"]
        .iter()
        .flat_map(|dir| crate::rust_files(&root.join(dir)))
        .collect();
    let mut found = Vec::new();
    for f in files {
        let rel = f
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if rel == "src/results/schema.rs" || BELOW_THE_SCHEMA.iter().any(|(p, _)| *p == rel) {
            continue;
        }
        for (line, lit) in literals(&std::fs::read_to_string(&f).unwrap()) {
            if names.contains(&lit) {
                found.push(format!(
                    "{rel}:{line}: \"{lit}\" (use its schema::metric handle)"
                ));
            }
        }
    }
    assert!(
        found.is_empty(),
        "metric names outside the schema:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_literal_scan_finds_a_name() {
    // The control: the scan sees a name in code and not in a comment.
    let found = literals("let a = \"peak_g\";\n// \"z_mean\" in a comment\nf(\"x\", \"q6_mean\");");
    let lits: Vec<&str> = found.iter().map(|(_, l)| l.as_str()).collect();
    assert_eq!(lits, ["peak_g", "x", "q6_mean"]);
}
