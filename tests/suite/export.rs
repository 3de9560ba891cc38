//! `granpack export`: the decks follow `granpack schedule` step for step.

fn granpack(args: &[&str]) -> std::process::Output {
    crate::granpack_process()
        .args(args)
        .output()
        .expect("granpack runs")
}

/// (milestone φ, step) of `granpack schedule`, and its Rgrowrate.
fn schedule(set: &[&str]) -> (Vec<(String, u64)>, f64) {
    let mut a = vec!["schedule"];
    a.extend(set);
    let text = String::from_utf8(granpack(&a).stdout).unwrap();
    let rate: f64 = text
        .split("Rgrowrate ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let rows = text
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("milestone"))
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f[0].to_string(), f[2].parse().unwrap())
        })
        .collect();
    (rows, rate)
}

/// (dump name, step at which it is written) in deck order, the total of the runs, and the
/// growth factor per event the diameter variable implies.
fn read_deck(deck: &str) -> (Vec<(String, u64)>, u64, f64) {
    let mut step = 0;
    let mut dumps = Vec::new();
    let mut factor = f64::NAN;
    for line in deck.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["run", n] => step += n.parse::<u64>().unwrap(),
            ["write_dump", ..] | ["dump", ..] => {
                let name = w.iter().find(|x| x.ends_with(".dump")).unwrap();
                dumps.push((name.to_string(), step));
            }
            ["variable", "d", "equal", f] => {
                // d0*RATIO^(ternary(step<G,floor(step/N),K)/K)
                let ratio: f64 = f.split(['*', '^']).nth(1).unwrap().parse().unwrap();
                let k: f64 = f
                    .rsplit('/')
                    .next()
                    .unwrap()
                    .trim_end_matches(')')
                    .parse()
                    .unwrap();
                factor = ratio.powf(1.0 / k);
            }
            _ => {}
        }
    }
    (dumps, step, factor)
}

#[test]
fn decks_dump_at_every_milestone_step_with_the_schedules_growth() {
    let tmp = tempfile::tempdir().unwrap();
    for set in [
        vec![],
        vec![
            "--set",
            "growth.grow_every=20",
            "--set",
            "growth.relax_steps=1000",
        ],
        vec![
            "--set",
            "growth.grow_steps=30000",
            "--set",
            "output.milestones=[0.05, 0.64]",
        ],
    ] {
        let (milestones, rate) = schedule(&set);
        assert!(!milestones.is_empty());
        for (engine, deck_name) in [("lammps", "in.granpack"), ("liggghts", "in.liggghts")] {
            let out = tmp.path().join(format!("{engine}_{}", set.len()));
            let out_s = out.display().to_string();
            let mut a = vec!["export", engine, "-q", "--out", &out_s];
            a.extend(&set);
            let o = granpack(&a);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let deck = std::fs::read_to_string(out.join(deck_name)).unwrap();
            let (dumps, total, factor) = read_deck(&deck);
            let expect: Vec<(String, u64)> = milestones
                .iter()
                .map(|(phi, step)| (format!("phi_{phi}.dump"), *step))
                .collect();
            assert_eq!(dumps, expect, "{engine} {set:?}");
            let steps = if set.len() == 4 && set[3].starts_with("growth.relax") {
                50_000 + 1000
            } else if set.len() == 4 && set[1].starts_with("growth.grow_steps") {
                30_000
            } else {
                50_000
            };
            assert_eq!(total, steps, "{engine} {set:?}: steps run");
            assert!(
                (factor - rate).abs() < 1e-11 * rate,
                "{engine}: {factor} vs {rate}"
            );
            assert!(out.join("data.granpack").is_file() && out.join("scene.toml").is_file());
        }
    }
}

#[test]
fn lammps_refuses_cohesion_and_says_why() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x").display().to_string();
    let o = granpack(&[
        "export",
        "lammps",
        "--set",
        "contact.model=hertz+sjkr2",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no simplified JKR") && e.contains("export liggghts"),
        "{e}"
    );
    assert!(!std::path::Path::new(&out).join("in.granpack").exists());
    let o = granpack(&["export", "gromacs", "--out", &out]);
    assert_eq!(o.status.code(), Some(2));
}
