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

#[test]
fn a_packing_file_is_exported_as_it_is_rescaled_to_unit_mean_diameter() {
    let dir = scratch("packing");
    std::fs::create_dir_all(&dir).unwrap();
    // Two touching disks of radius 1 and 2 side by side in a 6 × 4 box: ⟨d⟩ = 3.
    let file = dir.join("pair.txt");
    let phi = 5.0 * std::f64::consts::PI / 24.0;
    std::fs::write(&file, format!("2 6 {phi} 4\n1 2 1\n4 2 2\n")).unwrap();
    let out_dir = dir.join("out");
    let export = |more: &[&str]| {
        let mut args = vec!["export", "lammps", "--packing", file.to_str().unwrap()];
        args.extend_from_slice(more);
        grains(&args)
    };
    let o = export(&["--method", "md", "--out", out_dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let data = std::fs::read_to_string(out_dir.join("data.grains")).unwrap();
    assert!(data.contains("2 atoms"), "{data}");
    // Diameters 2/3 and 4/3 of the mean, at x = 1/3 and 4/3 of it.
    let atoms: Vec<Vec<f64>> = data
        .split("Atoms")
        .nth(1)
        .unwrap()
        .lines()
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect();
            (v.len() >= 7).then_some(v)
        })
        .take(2)
        .collect();
    assert_eq!(atoms.len(), 2, "{data}");
    // atom_style sphere: id type diameter density x y z.
    for (a, (d, x)) in atoms
        .iter()
        .zip([(2.0 / 3.0, 1.0 / 3.0), (4.0 / 3.0, 4.0 / 3.0)])
    {
        assert!(
            (a[2] - d).abs() < 1e-12 && (a[4] - x).abs() < 1e-12,
            "{a:?}"
        );
    }
    // Friction between grains from --friction, in its range.
    let o = export(&[
        "--method",
        "md",
        "--friction",
        "0.4",
        "--force",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("mu 0.4 (walls 0)"),
        "{}",
        text(&o.stdout)
    );
    let o = export(&["--friction", "3", "--out", dir.join("mu").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("--friction 3 is not allowed"),
        "{}",
        text(&o.stderr)
    );
    // A bad file: one line, exit 2, nothing written.
    std::fs::write(&file, "3 6 0.6 4\n1 2 1\n").unwrap();
    let bad_dir = dir.join("bad");
    let o = export(&["--out", bad_dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("N = 3 but the file holds 1"),
        "{}",
        text(&o.stderr)
    );
    assert!(!bad_dir.join("data.grains").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
