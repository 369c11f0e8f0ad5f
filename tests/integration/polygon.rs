//! User-defined polygons (a scene's `[packing.polygon]`): the built-in `pentagons`
//! scene compacts to an isostatic packing, records a session that replays bit for bit,
//! and exports its outlines; its shape agrees with the closed forms of a regular
//! pentagon.

use super::common::text;
use grains::measure::{IsostaticCount, NetworkOptions};
use grains::scene::Scene;
use grains::shape::{Family, Geometry, Shape};
use grains::sim::Simulation;
use std::f64::consts::PI;
use std::process::Command;

/// The regular pentagon of the scene: ν = (5/2π) sin 72°, R its circumradius.
#[test]
fn the_pentagon_scene_inscribes_regular_pentagons_of_the_particles_radii() {
    let scene = Scene::builtin("pentagons").unwrap();
    assert_eq!(scene.family, Family::Polygon);
    let def = scene.polygon.as_ref().unwrap();
    let nu = 5.0 / (2.0 * PI) * (2.0 * PI / 5.0).sin();
    assert!((def.nu() - nu).abs() < 1e-12, "{} vs {nu}", def.nu());
    let s = Shape::of(scene.family, scene.eta, Some(def), 0.7).unwrap();
    let Geometry::Rounded(p) = s.geometry() else {
        panic!("a user polygon")
    };
    for v in p.vertices() {
        assert!((v.norm() - 0.7).abs() < 1e-12, "corner at {}", v.norm());
    }
    assert!((s.inradius() - 0.7 * (PI / 5.0).cos()).abs() < 1e-12);
    // The explorer's cycle: the η-set, then the scene's polygon.
    let sim = Simulation::new(&scene_of(20)).unwrap();
    assert_eq!(sim.families().last(), Some(&Family::Polygon));
    assert_eq!(Family::Polygon.next_in(true), Family::Disk);
    assert_eq!(Family::ElongatedHexagon.next_in(true), Family::Polygon);
    assert_eq!(Family::ElongatedHexagon.next_in(false), Family::Disk);
}

fn scene_of(n: usize) -> Scene {
    let mut scene = Scene::builtin("pentagons").unwrap();
    scene.n = n;
    scene
}

/// Frictionless pentagons compacted by CD (N = 150) are isostatic up to their flush
/// cycles, as C is (tests/integration/cd/isostatic.rs): the independent constraints (force-bearing
/// points, walls included, less one per cycle of side-to-side contacts) number at least
/// 0.95 of the degrees of freedom (3 per non-rattler, one per pressure wall), and not
/// more than them beyond the odd self-stress held in the solver's overlap slop.
#[test]
fn frictionless_pentagons_are_isostatic_up_to_flush_cycles() {
    let mut sim = Simulation::new(&scene_of(150)).unwrap();
    sim.start_compaction();
    let mut steps = 0;
    while !sim.phase().map(|p| p.done).unwrap_or(true) && steps < 40_000 {
        let r = sim.step();
        assert!(!r.non_finite, "non-finite state at step {}", r.step);
        steps += 1;
    }
    let phase = *sim.phase().unwrap();
    assert!(
        phase.done && !phase.capped,
        "compaction ended by its criterion"
    );
    let forces = sim.contact_forces().to_vec();
    let c = IsostaticCount::of(
        sim.world(),
        sim.contacts(),
        &forces,
        &NetworkOptions::default(),
    );
    eprintln!("pentagons, {steps} steps: {c:?}");
    assert!(c.ratio >= 0.95, "{c:?}");
    assert!(c.independent <= c.dof + 2, "hyperstatic: {c:?}");
}

/// A pentagon run recorded as a session replays bit for bit (with the thread count of
/// the recording and with another), and its VTK export holds one closed outline per
/// particle with the polygon's family id.
#[test]
fn a_pentagon_session_replays_bit_for_bit_and_exports_outlines() {
    let dir = std::env::temp_dir().join(format!("grains-polygon-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let bin = env!("CARGO_BIN_EXE_grains");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/pentagons.toml");
    let out = Command::new(bin)
        .args(["run", "--scene", scene, "-n", "30", "--record"])
        .arg(dir.join("s"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    for threads in ["1", "2"] {
        let out = Command::new(bin)
            .args(["replay", "--verify", "--threads", threads])
            .arg(dir.join("s"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out.stderr));
        assert!(text(&out.stdout).contains("match bit for bit"));
    }
    let (png, vtk) = (dir.join("p.png"), dir.join("p.vtk"));
    let out = Command::new(bin)
        .args(["snapshot", "--scene", scene, "-n", "30", "--png"])
        .arg(&png)
        .arg("--vtk-outlines")
        .arg(&vtk)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let vtk = std::fs::read_to_string(&vtk).unwrap();
    // Sharp pentagons: five points per outline, family id 5.
    assert!(vtk.contains("POLYGONS 30 180\n"), "{}", &vtk[..300]);
    let family = vtk.split("SCALARS family int").nth(1).unwrap();
    let ids: Vec<&str> = family.lines().skip(2).take(30).collect();
    assert!(ids.iter().all(|l| l.trim() == "5"), "{ids:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
