//! `grains accuracy` as a user runs it: a tiny study that writes its table, CSV and
//! figure, grows by a seed and resumes without rerunning what is done, flags the cases
//! whose phases were cut at `--max-time`, and refuses bad input before any case starts.

use super::common::{grains, text};
use std::path::{Path, PathBuf};

fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grains-accuracy-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A tiny study of 20 disks on the CD tolerance ladder, on `seeds`, a short shear.
fn tiny<'a>(out: &'a Path, seeds: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "accuracy",
        "biaxial",
        "-n",
        "20",
        "--shapes",
        "disk",
        "--seeds",
        seeds,
        "--ladders",
        "cd-tolerance",
        "--strain",
        "0.004",
        "--jobs",
        "2",
        "--out",
        out.to_str().expect("a UTF-8 temporary path"),
    ];
    a.extend_from_slice(extra);
    a
}

/// The CSV's rows as maps from column name to text.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let t = std::fs::read_to_string(path).expect("accuracy.csv is written");
    let mut lines = t.lines();
    let head: Vec<String> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn a_tiny_study_writes_its_table_and_figure_grows_by_a_seed_and_resumes_without_rerunning() {
    let out = fresh("tiny");
    // One seed first, then the second added in the same folder: only its cases run.
    let first = grains(&tiny(&out, "1", &[]));
    let se1 = text(&first.stderr);
    assert_eq!(first.status.code(), Some(0), "{se1}");
    assert!(se1.contains("8 cases"), "{se1}");
    let o = grains(&tiny(&out, "1,2", &[]));
    let (so, se) = (text(&o.stdout), text(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{so}\n{se}");
    // Six tolerances and the two candidate references with the raised cap (1e-6 and
    // 1e-5), for each of two seeds.
    assert!(se.contains("16 cases"), "{se}");
    assert!(se.contains("ran 8, 8 already done"), "{se}");
    assert!(
        so.contains("CD tolerance") && so.contains("1e-6 ref"),
        "{so}"
    );
    let rows = csv_rows(&out.join("accuracy.csv"));
    assert_eq!(rows.len(), 8, "one row per setting");
    let role = |name: &str| {
        rows.iter()
            .filter(|r| r["role"] == name)
            .collect::<Vec<_>>()
    };
    assert_eq!(role("reference").len(), 1, "one reference is used");
    assert_eq!(role("unused reference").len(), 1, "the other candidate");
    let reference = role("reference")[0];
    // The reference against itself: no bias, on every seed.
    assert_eq!(reference["sin_phi_star_bias"].parse::<f64>().unwrap(), 0.0);
    assert_eq!(reference["seeds"], "2");
    for r in &rows {
        assert_eq!(
            r["cut_seeds"], "0",
            "nothing is cut at the default --max-time"
        );
        let cost: f64 = r["shear_seconds_per_strain_per_1000"].parse().unwrap();
        assert!(cost > 0.0 && cost.is_finite(), "{r:?}");
    }
    let png = std::fs::read(out.join("pareto.png")).expect("pareto.png is written");
    assert_eq!(&png[1..4], b"PNG");
    assert!(std::fs::read_to_string(out.join("accuracy.txt")).is_ok());
    // Run again: everything is done, nothing reruns, the same table comes out.
    let again = grains(&tiny(&out, "1,2", &[]));
    let se2 = text(&again.stderr);
    assert_eq!(again.status.code(), Some(0), "{se2}");
    assert!(se2.contains("ran 0, 16 already done"), "{se2}");
    assert_eq!(csv_rows(&out.join("accuracy.csv")).len(), 8);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn cases_cut_at_max_time_are_flagged_with_exit_code_3() {
    let out = fresh("cut");
    // A compaction of 20 disks takes far more than 2 t0 to settle.
    let o = grains(&tiny(&out, "1", &["--max-time", "2"]));
    let (so, se) = (text(&o.stdout), text(&o.stderr));
    assert_eq!(o.status.code(), Some(3), "{so}\n{se}");
    assert!(se.contains("stopped a phase at its step cap"), "{se}");
    assert!(so.contains("cut short"), "{so}");
    for r in csv_rows(&out.join("accuracy.csv")) {
        assert_eq!(r["cut_seeds"], "1", "{r:?}");
    }
    // Nothing cut is recommended.
    assert!(!so.contains("is the cheapest value"), "{so}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_accuracy_input_exits_2_with_one_line_before_any_case() {
    let out = fresh("bad");
    for (args, says) in [
        (vec!["--ladders", "cd-speed"], "not a ladder"),
        (vec!["--max-time", "0"], "max-time"),
        (vec!["--jobs", "0"], "jobs"),
        (vec!["--shapes", "Q:0.3"], "Q"),
    ] {
        let o = grains(&tiny(&out, "1,2", &args));
        let se = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {se}");
        assert!(se.contains(says), "{args:?}: {se}");
        assert!(
            !out.join("cases").exists(),
            "{args:?}: no case may start on bad input"
        );
    }
    // A scene without a shear has no sin φ* to compare.
    let o = grains(&[
        "accuracy",
        "compaction",
        "--out",
        out.to_str().unwrap_or("x"),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("no shear phase"));
    let _ = std::fs::remove_dir_all(&out);
}

/// More seeds join a study in its folder only when its cases keep their ids: with two
/// shapes the second shape's ids would move, so the larger study is refused, naming
/// the seeds the folder holds, and nothing runs.
#[test]
fn a_study_of_two_shapes_refuses_more_seeds_in_its_folder() {
    let out = fresh("grow");
    let args = |seeds: &'static str| {
        let mut a = tiny(&out, seeds, &["--case", "0"]);
        let at = a.iter().position(|&x| x == "disk").expect("tiny's shapes");
        a[at] = "disk,A:0.3";
        a
    };
    let first = grains(&args("1"));
    assert_eq!(first.status.code(), Some(0), "{}", text(&first.stderr));
    let o = grains(&args("1,2"));
    let se = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{se}");
    assert!(
        se.contains("the seeds [1]") && se.contains("more seeds join"),
        "{se}"
    );
    let cases = std::fs::read_dir(out.join("cases")).unwrap().count();
    assert_eq!(cases, 1, "only the first run's case");
    let _ = std::fs::remove_dir_all(&out);
}
