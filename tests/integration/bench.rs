//! `grains bench` on a packing file: every situation measured with the counts a step
//! reports, the headline keys present, and the states cached for the next run.

use super::common::{grains, text};

/// A square lattice of 6 × 6 touching unit disks filling a 12 × 12 box.
fn lattice() -> String {
    let mut t = format!("36 12 {} 12\n", std::f64::consts::PI / 4.0);
    for i in 0..6 {
        for j in 0..6 {
            t.push_str(&format!("{} {} 1\n", 1 + 2 * i, 1 + 2 * j));
        }
    }
    t
}

#[test]
fn bench_on_a_packing_file_reports_every_situation_and_caches_its_states() {
    let dir = std::env::temp_dir().join(format!("grains-bench-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("lattice.txt");
    std::fs::write(&file, lattice()).unwrap();
    let cache = dir.join("cache");
    let args = [
        "bench",
        "--packing",
        file.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
        "--steps",
        "2",
        "--json",
    ];
    let out = grains(&args);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let situations: Vec<&str> = rows
        .iter()
        .map(|r| r["situation"].as_str().unwrap())
        .collect();
    assert_eq!(
        situations,
        ["rest-frictionless", "rest-friction", "shear-friction"]
    );
    for r in rows {
        assert_eq!(r["n"], 36);
        let cd = &r["cd"][0];
        assert_eq!(cd["threads"], 1);
        // A square lattice of touching disks: 60 contacts between disks, 24 with walls.
        let points = cd["contact_points"].as_f64().unwrap();
        assert!(points >= 60.0, "{r}");
        assert!(cd["sweeps_per_step"].as_f64().unwrap() >= 1.0);
        assert!(cd["ms_per_step"].as_f64().unwrap() > 0.0);
        let md = r["md"].as_array().unwrap();
        assert_eq!(md.is_empty(), r["situation"] == "rest-frictionless", "{r}");
    }
    // The headline keys exist; the standard states they describe were not measured.
    for key in [
        "cd_ns_per_contact_sweep",
        "md_ns_per_particle_step",
        "cd_ms_per_shear_step",
    ] {
        assert!(v[key].is_null(), "{key}");
    }
    let cached: Vec<_> = std::fs::read_dir(&cache).unwrap().collect();
    assert_eq!(cached.len(), 1, "one cached file for the packing");
    let again = grains(&args);
    assert_eq!(again.status.code(), Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}
