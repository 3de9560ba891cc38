//! The library never spells a front end's option: its messages mark the setting
//! (`granpack::setting::Setting`), and the command line and Python each render the mark in
//! their own spelling. This looks for command-line flags written out in the library's string
//! literals, and checks that each front end renders a library message its own way.

use std::path::Path;

/// Library files that may write a flag out, with why.
const FLAGS_ALLOWED: &[(&str, &str)] = &[(
    "src/study/tradeoff.rs",
    "the tradeoff tables label their rows with the command line that gives each setting",
)];

/// The `--name` flags in a literal (a `--` that starts a word, followed by a letter).
fn flags_in(literal: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (at, _) in literal.match_indices("--") {
        let starts_word = literal[..at]
            .chars()
            .next_back()
            .is_none_or(|c| c == ' ' || c == '`' || c == '(' || c == '\'');
        let name: String = literal[at + 2..]
            .chars()
            .take_while(|c| c.is_ascii_lowercase() || *c == '-')
            .collect();
        if starts_word && name.starts_with(|c: char| c.is_ascii_lowercase()) {
            out.push(format!("--{name}"));
        }
    }
    out
}

#[test]
fn no_library_message_spells_a_command_line_flag() {
    let root = Path::new(crate::ROOT);
    let mut found = Vec::new();
    for f in crate::rust_files(&root.join("src")) {
        let rel = f
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if FLAGS_ALLOWED.iter().any(|(p, _)| *p == rel) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for (line, lit) in crate::schema_names::literals(&text) {
            // A command quoted whole (`granpack analyse --shard K/N`) is a command, not advice.
            if lit.contains("`granpack ") {
                continue;
            }
            for flag in flags_in(&lit) {
                found.push(format!("{rel}:{line}: {flag} (mark it with Setting)"));
            }
        }
    }
    assert!(
        found.is_empty(),
        "flags spelled in the library:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_flag_scan_finds_a_flag_and_not_a_dash() {
    assert_eq!(
        flags_in("lower --rmax or (--xi-max)"),
        ["--rmax", "--xi-max"]
    );
    assert!(flags_in("a -- b, x--y, --3").is_empty());
}

/// The command line names a refused setting as its flag.
#[test]
fn each_front_end_names_a_refused_setting_its_own_way() {
    let out = crate::granpack_cli()
        .args(["analyse", "fixtures/fcc_4.dump", "--neighbours", "knn:400"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("--neighbours knn:400 asks for 400 neighbours"),
        "{err}"
    );
    assert!(!err.contains('‹'), "{err}");
    // Python's side: python/tests/test_keywords.py reads the same refusal as `neighbours=knn:400`.
}
