//! Unix manners: a closed standard output, `--version`, errors on standard error alone, and
//! `NO_COLOR`.

use std::process::{Command, Output, Stdio};

fn granpack(args: &[&str]) -> Command {
    let mut c = crate::granpack_process();
    c.args(args);
    c
}

/// The command with a standard output whose reader is gone before the first write, so that
/// every write fails with EPIPE whatever the timing (what `granpack … | true` does).
fn into_closed_pipe(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    granpack(args)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

#[test]
fn a_closed_standard_output_ends_the_command_quietly_with_its_outputs_written() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("a");
    let dir = dir.to_str().unwrap();
    for args in [
        vec!["analyse", "fixtures/sc_4.dump", "--out", dir],
        vec!["analyse", "fixtures/sc_4.dump", "--json", "--out", dir],
        vec!["metrics"],
        vec!["schedule"],
    ] {
        let o = into_closed_pipe(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {:?}\n{err}", o.status);
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
    }
    assert!(
        out.path().join("a/summary.json").is_file(),
        "the outputs are written"
    );
}

#[test]
fn version_is_printed_and_errors_go_to_standard_error_alone() {
    let o = granpack(&["--version"]).output().unwrap();
    assert!(o.status.success());
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        format!("granpack {}", env!("CARGO_PKG_VERSION"))
    );
    for args in [
        &["analyse", "no-such-file.dump"][..],
        &["analyse", "fixtures/sc_4.dump", "--rmax", "abc"],
        &["generate", "--set", "particles.count=abc"],
    ] {
        let o = granpack(args).output().unwrap();
        assert!(!o.status.success(), "{args:?}");
        assert!(
            o.stdout.is_empty(),
            "{args:?} wrote to stdout: {:?}",
            o.stdout
        );
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("error"),
            "{args:?}"
        );
    }
}

#[test]
fn no_color_turns_colour_off_even_where_it_is_forced() {
    let usage_error = |no_color: bool| {
        let mut c = granpack(&["analyse", "--no-such-flag"]);
        c.env("CLICOLOR_FORCE", "1").env_remove("NO_COLOR");
        if no_color {
            c.env("NO_COLOR", "1");
        }
        String::from_utf8_lossy(&c.output().unwrap().stderr).into_owned()
    };
    // The control: forced colour is coloured, so the check below can fail.
    assert!(
        usage_error(false).contains('\u{1b}'),
        "{}",
        usage_error(false)
    );
    assert!(
        !usage_error(true).contains('\u{1b}'),
        "{}",
        usage_error(true)
    );
}
