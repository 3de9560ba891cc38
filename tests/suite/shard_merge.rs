//! A sharded analysis merges to exactly what one run writes.

use std::path::{Path, PathBuf};

fn granpack(args: &[&str]) -> std::process::Output {
    crate::granpack_process()
        .args(args)
        .output()
        .expect("granpack runs")
}

fn fixture(name: &str) -> String {
    Path::new(crate::ROOT)
        .join("fixtures")
        .join(name)
        .display()
        .to_string()
}

fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn merged_parts_equal_the_single_run_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    // Five frames from three files, with every per-frame output and the combined g(r).
    let inputs = [
        fixture("three_frames.dump"),
        fixture("gas_1000.dump"),
        fixture("dense_2000.dump"),
    ];
    let opts = ["--voronoi", "--w", "--rdf-variable", "xi", "-q"];
    let single = tmp.path().join("single");
    let mut args: Vec<&str> = vec!["analyse"];
    args.extend(inputs.iter().map(String::as_str));
    args.extend(opts);
    let single_s = single.display().to_string();
    args.extend(["--out", &single_s]);
    let o = granpack(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let expect = files_of(&single);
    assert!(expect.iter().any(|(n, _)| n == "rdf_xi.csv"));
    // The frame statistics: the mean over the five frames, here and in the merges below.
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(single.join("summary.json")).unwrap()).unwrap();
    let z: Vec<f64> = summary["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["contacts"]["z_mean"].as_f64().unwrap())
        .collect();
    let stats = &summary["frame_statistics"];
    assert_eq!(stats["frames"], 5);
    let mean = stats["columns"]["z_mean"]["mean"].as_f64().unwrap();
    assert!((mean - z.iter().sum::<f64>() / 5.0).abs() < 1e-12);
    assert!(
        stats["columns"]["z_mean"]["standard_error"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    for n in [1usize, 2, 3, 7] {
        let mut parts: Vec<PathBuf> = Vec::new();
        // Run the parts in reverse: the merge orders them itself.
        for k in (0..n).rev() {
            let dir = tmp.path().join(format!("n{n}_part{k}"));
            let shard = format!("{k}/{n}");
            let dir_s = dir.display().to_string();
            let mut a = args[..args.len() - 2].to_vec();
            a.extend(["--shard", &shard, "--out", &dir_s]);
            let o = granpack(&a);
            assert!(
                o.status.success(),
                "{shard}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            parts.push(dir);
        }
        let merged = tmp.path().join(format!("merged_{n}"));
        let mut m = vec!["merge".to_string(), "-q".into()];
        m.extend(parts.iter().map(|p| p.display().to_string()));
        m.extend(["--out".into(), merged.display().to_string()]);
        let m: Vec<&str> = m.iter().map(String::as_str).collect();
        let o = granpack(&m);
        assert!(
            o.status.success(),
            "N = {n}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let got = files_of(&merged);
        assert_eq!(
            got.iter().map(|f| &f.0).collect::<Vec<_>>(),
            expect.iter().map(|f| &f.0).collect::<Vec<_>>(),
            "N = {n}: files"
        );
        for ((name, a), (_, b)) in got.iter().zip(&expect) {
            assert!(a == b, "N = {n}: {name} differs from the single run");
        }
    }
}

#[test]
fn merge_refuses_incomplete_or_foreign_parts() {
    let tmp = tempfile::tempdir().unwrap();
    let input = fixture("three_frames.dump");
    let part = |k: usize, n: usize, extra: &[&str]| {
        let dir = tmp.path().join(format!("p{k}_{n}_{}", extra.len()));
        let shard = format!("{k}/{n}");
        let dir_s = dir.display().to_string();
        let mut a = vec![
            "analyse",
            input.as_str(),
            "-q",
            "--shard",
            &shard,
            "--out",
            &dir_s,
        ];
        a.extend(extra);
        assert!(granpack(&a).status.success());
        dir.display().to_string()
    };
    let out = tmp.path().join("m").display().to_string();
    let (p0, p1) = (part(0, 3, &[]), part(1, 3, &[]));
    let o = granpack(&["merge", &p0, &p1, "--out", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing part(s) 2/3"));
    assert!(
        !Path::new(&out).join("summary.json").exists(),
        "no half merge"
    );
    let p2 = part(2, 3, &["--rmax", "2d"]);
    let o = granpack(&["merge", &p0, &p1, &p2, "--out", &out]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("differ in their settings"));
    let o = granpack(&["merge", &p0, &p0, &p1, "--out", &out]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"));
    let plain = tmp.path().join("plain").display().to_string();
    assert!(granpack(&["analyse", &input, "-q", "--out", &plain])
        .status
        .success());
    let o = granpack(&["merge", &plain, "--out", &out]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no shard.json"));
    let o = granpack(&["analyse", &input, "--shard", "3/3"]);
    assert_eq!(o.status.code(), Some(2), "K must be below N");
    let o = granpack(&["analyse", &input, "--shard", "0/3"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard needs --out"));
}
