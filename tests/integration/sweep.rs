//! `grains sweep` as a user runs it: a tiny sweep that resumes after a kill, shards that
//! merge into the unsharded table, foreign case folders reported by name, bad input
//! refused before any case starts.

use super::common::{grains, text};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A tiny sweep: disks (η = 0 only: 0.4 is skipped with a note) and trimers at η = 0
/// and 0.4, two seeds, a short shear: six cases (the particle count is added).
const TINY: [&str; 10] = [
    "sweep",
    "--families",
    "disk,A",
    "--eta",
    "0,0.4",
    "--seeds",
    "1,2",
    "--strain",
    "0.004",
    "--sample-every",
];

fn tiny(out: &Path, extra: &[&str]) -> Vec<String> {
    tiny_of(12, out, extra)
}

/// The tiny sweep with `n` particles per case.
fn tiny_of(n: usize, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = TINY.iter().map(|s| s.to_string()).collect();
    a.push("20".into());
    a.push("-n".into());
    a.push(n.to_string());
    a.push("--out".into());
    a.push(out.display().to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grains-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The finished case folders under `out/cases`, sorted.
fn finished(out: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out.join("cases"))
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| !n.starts_with(".tmp-"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `sweep.csv` without its `wall_seconds` column.
fn rows_without_wall_time(out: &Path) -> Vec<String> {
    let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_seconds").unwrap();
    csv.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, f)| f)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

#[test]
fn a_killed_sweep_recomputes_only_the_cases_in_flight() {
    let out = fresh("kill");
    // 60 particles: a trimer case takes a second or more, time enough to kill it.
    let mut child = Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(tiny_of(60, &out, &["--jobs", "1"]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once two cases are finished (one at a time: at most one in flight).
    let t0 = Instant::now();
    while finished(&out).len() < 2 {
        assert!(t0.elapsed() < Duration::from_secs(300), "no case finished");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before the kill"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = finished(&out);
    assert!((2..6).contains(&before.len()), "{before:?}");
    let marker = |c: &str| std::fs::read_to_string(out.join("cases").join(c).join("done.json"));
    let markers: Vec<String> = before.iter().map(|c| marker(c).unwrap()).collect();
    let again = grains(&tiny_of(60, &out, &["--jobs", "1"]));
    let err = text(&again.stderr);
    assert_eq!(again.status.code(), Some(0), "{err}");
    // Only the cases not finished before the kill ran again.
    let ran = format!("ran {}, {} already done", 6 - before.len(), before.len());
    assert!(err.contains(&ran), "expected '{ran}' in: {err}");
    for (c, m) in before.iter().zip(&markers) {
        assert_eq!(&marker(c).unwrap(), m, "{c} was rewritten");
    }
    assert_eq!(finished(&out).len(), 6);
    assert_eq!(rows_without_wall_time(&out).len(), 7, "header and six rows");
    // A third run finds everything done and runs nothing.
    let third = grains(&tiny_of(60, &out, &[]));
    assert!(text(&third.stderr).contains("ran 0, 6 already done"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn shards_merged_give_the_unsharded_table_and_foreign_folders_are_named() {
    let whole = fresh("whole");
    let sharded = fresh("sharded");
    let a = grains(&tiny(&whole, &[]));
    assert_eq!(a.status.code(), Some(0), "{}", text(&a.stderr));
    assert!(text(&a.stderr).contains("note: η = 0.4 skipped for disk"));
    for k in ["1/2", "2/2"] {
        let s = grains(&tiny(&sharded, &["--shard", k]));
        assert_eq!(s.status.code(), Some(0), "{}", text(&s.stderr));
        assert!(
            !sharded.join("sweep.csv").exists(),
            "a shard writes no table"
        );
    }
    let merge = grains(&[
        "sweep".into(),
        "--merge".into(),
        sharded.display().to_string(),
    ]);
    assert_eq!(merge.status.code(), Some(0), "{}", text(&merge.stderr));
    assert_eq!(
        rows_without_wall_time(&whole),
        rows_without_wall_time(&sharded)
    );
    for png in [
        "sin_phi_star",
        "mobilisation",
        "packing_fraction",
        "coordination",
        "packing_fit",
    ] {
        let p = sharded.join(format!("{png}.png"));
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 10_000)
                .unwrap_or(false),
            "{p:?}"
        );
    }

    // The explorer's η map of the sweep: one point per (family, η), the mean of the
    // seeds' sin φ*.
    let map = grains::app::EtaMap::load(&sharded).unwrap();
    assert_eq!(map.points.len(), 3, "{:?}", map.points);
    assert_eq!(map.final_strain, 0.004);
    let csv = std::fs::read_to_string(sharded.join("sweep.csv")).unwrap();
    let star: Vec<f64> = csv
        .lines()
        .skip(1)
        .filter(|l| l.contains(",disk,"))
        .map(|l| l.split(',').nth(10).unwrap().parse().unwrap())
        .collect();
    let disk = map
        .points
        .iter()
        .find(|p| p.eta == 0.0 && p.family == grains::shape::Family::Disk);
    assert!((disk.unwrap().sin_phi_star - (star[0] + star[1]) / 2.0).abs() < 1e-12);

    // A case's summary names its files where they are, not in the temporary folder
    // the case ran in.
    let case = finished(&sharded)[1].clone();
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(sharded.join("cases").join(&case).join("summary.json")).unwrap(),
    )
    .unwrap();
    for key in ["metrics_csv", "curves_png"] {
        let p = summary[key].as_str().unwrap_or_default();
        assert!(std::path::Path::new(p).is_file(), "{key}: {p}");
    }

    // A case folder of another setting (its hash edited) is named and not used, by a
    // run and by a merge.
    let done = sharded.join("cases").join(&case).join("done.json");
    let text_done = std::fs::read_to_string(&done).unwrap();
    let hash = text_done.split('"').nth(3).unwrap().to_string();
    std::fs::write(&done, text_done.replace(&hash, "0123456789abcdef")).unwrap();
    for args in [
        tiny(&sharded, &[]),
        vec![
            "sweep".into(),
            "--merge".into(),
            sharded.display().to_string(),
        ],
    ] {
        let r = grains(&args);
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&case) && err.contains("0123456789abcdef"),
            "{err}"
        );
    }
    // A damaged summary is named too.
    std::fs::write(&done, &text_done).unwrap();
    std::fs::write(
        sharded.join("cases").join(&case).join("summary.json"),
        "{ half",
    )
    .unwrap();
    let r = grains(&[
        "sweep".into(),
        "--merge".into(),
        sharded.display().to_string(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(text(&r.stderr).contains(&format!("{case}: summary.json")));
    // A missing case is named by a merge (exit 1: the study is not finished).
    std::fs::remove_dir_all(sharded.join("cases").join(&case)).unwrap();
    let r = grains(&[
        "sweep".into(),
        "--merge".into(),
        sharded.display().to_string(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(text(&r.stderr).contains(&format!("1 of 6 cases are not done: {case}")));
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&sharded);
}

#[test]
fn bad_sweep_input_exits_2_with_one_line_before_any_case() {
    let out = fresh("bad");
    let check = |extra: &[&str], names: &[&str]| {
        let mut a = vec!["sweep".to_string()];
        a.extend(extra.iter().map(|s| s.to_string()));
        if !extra.contains(&"--out") {
            a.push("--out".into());
            a.push(out.display().to_string());
        }
        let r = grains(&a);
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {err}");
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{extra:?}: {err}");
        assert!(!err.contains("panicked"));
        for n in names {
            assert!(err.contains(n), "{extra:?}: '{err}' lacks '{n}'");
        }
        assert!(!out.join("cases").exists(), "{extra:?} started a case");
    };
    check(
        &["--eta", "0.6:0.1:0.1"],
        &["0.6:0.1:0.1", "start is above stop"],
    );
    check(&["--shard", "3/2"], &["3/2", "1 ≤ k ≤ n"]);
    check(&["--jobs", "0"], &["'0'", "1 to 1024"]);
    check(&["--families", "X"], &["X"]);
    check(
        &["--families", "C", "--eta", "0.1"],
        &["truncated", "no point"],
    );
    check(&["--eta", "0:0.5:0"], &["step must be positive"]);
    check(
        &["--merge", "/nonexistent/sweep"],
        &["/nonexistent/sweep", "no manifest.json"],
    );
    // An --out folder that holds something else, or another study.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    check(
        &["--families", "disk", "-n", "8"],
        &["notes.txt", "another folder"],
    );
    let _ = std::fs::remove_dir_all(&out);
    let other = fresh("other");
    let first = grains(&tiny(&other, &["--case", "0"]));
    assert_eq!(first.status.code(), Some(0), "{}", text(&first.stderr));
    let r = grains(&tiny(&other, &["--seeds", "3"]));
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("other arguments"), "{err}");
    let _ = std::fs::remove_dir_all(&other);
}

/// A sweep written by another program version (a committed study read by a newer
/// grains) merges and loads into the explorer's η map from its own records, and a run
/// refuses to add cases of this version to it.
#[test]
fn a_sweep_of_another_version_reads_back_but_takes_no_new_cases() {
    use grains::study::runner;
    let out = fresh("old");
    let a = grains(&tiny(&out, &[]));
    assert_eq!(a.status.code(), Some(0), "{}", text(&a.stderr));
    let old = "0.0.1";
    let mut manifest = runner::read_manifest(&out).unwrap();
    let cases = manifest.study_cases(&runner::manifest_path(&out)).unwrap();
    manifest.version = old.into();
    for (m, c) in manifest.cases.iter_mut().zip(&cases) {
        m.hash = c.hash_for(old);
        let done = out.join("cases").join(c.folder()).join("done.json");
        let text_done = std::fs::read_to_string(&done).unwrap();
        std::fs::write(&done, text_done.replace(&c.hash(), &m.hash)).unwrap();
    }
    std::fs::write(
        runner::manifest_path(&out),
        serde_json::to_string_pretty(&manifest).unwrap(),
    )
    .unwrap();
    let before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let merge = grains(&["sweep".into(), "--merge".into(), out.display().to_string()]);
    assert_eq!(merge.status.code(), Some(0), "{}", text(&merge.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        before
    );
    assert_eq!(grains::app::EtaMap::load(&out).unwrap().points.len(), 3);
    let r = grains(&tiny(&out, &[]));
    assert_eq!(r.status.code(), Some(2), "{}", text(&r.stderr));
    assert!(text(&r.stderr).contains(old), "{}", text(&r.stderr));
    let _ = std::fs::remove_dir_all(&out);
}
