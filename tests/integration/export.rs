//! `grains export lammps` end to end: a small disk scene compacted and written (the
//! data file holds every disk once, the script the scene's parameters, `--compare`
//! prints grains' side of the comparison); a non-disk family and bad output folders
//! refused with one line and exit code 2 before any step runs. LAMMPS itself is not
//! needed (CI has none): running the script is `benches/lammps.sh`'s business.

use crate::common::{grains, text};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grains-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_small_disk_scene_is_compacted_and_exported() {
    let dir = scratch("ok");
    let out = grains(&[
        "export",
        "lammps",
        "compaction",
        "-n",
        "50",
        "--method",
        "md",
        "--steps",
        "200",
        "--compare",
        "--threads",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    let data = std::fs::read_to_string(dir.join("data.grains")).unwrap();
    assert!(data.contains("\n50 atoms\n"), "{data}");
    let ids: Vec<usize> = data
        .lines()
        .skip_while(|l| !l.starts_with("Atoms"))
        .skip(2)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(ids, (1..=50).collect::<Vec<_>>());
    let script = std::fs::read_to_string(dir.join("in.grains")).unwrap();
    for needle in [
        "pair_style      gran/hooke/history",
        "read_data       data.grains",
        "wall/gran hooke/history",
        "fix             move all nve/sphere disc",
        "variable        kn equal 1e5",
        "variable        steps equal 200",
        "mpirun -np K lmp -in in.grains",
    ] {
        assert!(script.contains(needle), "missing `{needle}`");
    }
    assert!(dir.join("README.txt").is_file());
    assert!(stdout.contains("exported 50 disks"), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("grains relaxed: steps 200 "))
        .unwrap_or_else(|| panic!("no comparison line in {stdout}"));
    let field = |k: &str| -> f64 {
        let mut it = line.split_whitespace();
        it.find(|w| *w == k).unwrap();
        it.next().unwrap().parse().unwrap()
    };
    assert!(field("rho") > 0.7 && field("rho") < 0.95, "{line}");
    assert!(field("p") > 0.5 && field("p") < 1.5, "{line}");
    // Nothing is overwritten without --force, and the refusal comes first.
    let again = grains(&[
        "export",
        "lammps",
        "-n",
        "50",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again.stderr).contains("--force"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_non_disk_family_is_refused_in_one_line() {
    let dir = scratch("family");
    let out = grains(&[
        "export",
        "lammps",
        "biaxial",
        "--family",
        "A",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("disk") && err.contains("trimer"), "{err}");
    assert!(!dir.exists(), "refused before the folder is made");
    // A scene file of another family too.
    let out = grains(&["export", "lammps", "demo", "--out", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("disk scenes only"));
}

#[test]
fn a_bad_output_folder_is_refused_before_the_compaction() {
    let file = scratch("file");
    std::fs::write(&file, "not a folder").unwrap();
    let start = std::time::Instant::now();
    // The default scene has 1 000 disks: a compaction would take far longer.
    let out = grains(&["export", "lammps", "--out", file.to_str().unwrap()]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("is a file, not a folder"), "{err}");
    assert!(start.elapsed().as_secs() < 20);
    let _ = std::fs::remove_file(&file);
    let inside = PathBuf::from("/proc/grains-export-cannot-be-here");
    let out = grains(&["export", "lammps", "--out", inside.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--out"));
}
