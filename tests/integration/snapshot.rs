//! Snapshots of a state: the overlay computed from a compacted packing, the VTK export
//! read back by an independent minimal reader, and `grains snapshot` end to end.

use grains::contact::{ContactForce, ContactSet};
use grains::draw::{CHAIN_POINT, CHAIN_SIDE, ColourMode, Rgba};
use grains::math::{Real, Vec2};
use grains::measure::{NetworkOptions, stress_tensor};
use grains::packing::{DEFAULT_RMIN, default_width, deposit, inscribe, sample_radii};
use grains::render::overlay::{StateOverlay, world_view};
use grains::render::{RenderOptions, render_packing, vtk};
use grains::scene::Scene;
use grains::shape::Family;
use grains::sim::Simulation;
use grains::world::World;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::OnceLock;

// ------------------------------------------------------------ a minimal VTK reader
// Written from the format's description, independently of `render::vtk`: it knows the
// legacy ASCII POLYDATA sections POINTS, LINES, POLYGONS, POINT_DATA and CELL_DATA
// with SCALARS (and their LOOKUP_TABLE line) and VECTORS.

#[derive(Debug, Default)]
struct Vtk {
    title: String,
    points: Vec<[f64; 3]>,
    lines: Vec<Vec<usize>>,
    polygons: Vec<Vec<usize>>,
    point_data: BTreeMap<String, Vec<f64>>,
    cell_data: BTreeMap<String, Vec<f64>>,
    /// Declared counts of the POINT_DATA and CELL_DATA blocks.
    point_data_n: Option<usize>,
    cell_data_n: Option<usize>,
}

fn parse_vtk(text: &str) -> Result<Vtk, String> {
    let mut lines = text.lines();
    let first = lines.next().ok_or("empty file")?;
    if !first.starts_with("# vtk DataFile Version") {
        return Err(format!("bad header line '{first}'"));
    }
    let title = lines.next().ok_or("no title")?.to_string();
    if lines.next().map(str::trim) != Some("ASCII") {
        return Err("not ASCII".into());
    }
    if lines.next().map(str::trim) != Some("DATASET POLYDATA") {
        return Err("not POLYDATA".into());
    }
    let rest: Vec<&str> = lines.flat_map(str::split_whitespace).collect();
    let mut t = rest.into_iter().peekable();
    let mut v = Vtk {
        title,
        ..Vtk::default()
    };
    let num = |s: Option<&str>| -> Result<f64, String> {
        let s = s.ok_or("unexpected end of file")?;
        s.parse::<f64>()
            .map_err(|_| format!("'{s}' is not a number"))
    };
    let count = |s: Option<&str>| -> Result<usize, String> {
        let s = s.ok_or("unexpected end of file")?;
        s.parse::<usize>()
            .map_err(|_| format!("'{s}' is not a count"))
    };
    // Which attribute block we are in: true = point data.
    let mut in_points: Option<bool> = None;
    while let Some(kw) = t.next() {
        match kw {
            "POINTS" => {
                let n = count(t.next())?;
                let _ty = t.next();
                for _ in 0..n {
                    v.points
                        .push([num(t.next())?, num(t.next())?, num(t.next())?]);
                }
            }
            "LINES" | "POLYGONS" => {
                let n = count(t.next())?;
                let size = count(t.next())?;
                let mut used = 0;
                let mut cells = Vec::new();
                for _ in 0..n {
                    let k = count(t.next())?;
                    let ids = (0..k).map(|_| count(t.next())).collect::<Result<_, _>>()?;
                    cells.push(ids);
                    used += k + 1;
                }
                if used != size {
                    return Err(format!("{kw}: size {size} but {used} integers"));
                }
                if kw == "LINES" {
                    v.lines = cells;
                } else {
                    v.polygons = cells;
                }
            }
            "POINT_DATA" => {
                v.point_data_n = Some(count(t.next())?);
                in_points = Some(true);
            }
            "CELL_DATA" => {
                v.cell_data_n = Some(count(t.next())?);
                in_points = Some(false);
            }
            "SCALARS" | "VECTORS" => {
                let block = in_points.ok_or("attribute outside a data block")?;
                let name = t.next().ok_or("no name")?.to_string();
                let _ty = t.next();
                let comps = if kw == "VECTORS" {
                    3
                } else {
                    // Optional component count, then LOOKUP_TABLE name.
                    let c = if t.peek() != Some(&"LOOKUP_TABLE") {
                        count(t.next())?
                    } else {
                        1
                    };
                    if t.next() != Some("LOOKUP_TABLE") {
                        return Err(format!("{name}: no LOOKUP_TABLE"));
                    }
                    let _table = t.next();
                    c
                };
                let n = if block { v.point_data_n } else { v.cell_data_n }.unwrap();
                let vals = (0..n * comps)
                    .map(|_| num(t.next()))
                    .collect::<Result<Vec<_>, _>>()?;
                let map = if block {
                    &mut v.point_data
                } else {
                    &mut v.cell_data
                };
                if map.insert(name.clone(), vals).is_some() {
                    return Err(format!("array {name} twice"));
                }
            }
            other => return Err(format!("unknown keyword '{other}'")),
        }
    }
    Ok(v)
}

// ------------------------------------------------------------ a compacted state

/// 100 frictionless disks compacted with the benchmark's compaction phase (CD), once
/// for all tests of this module: world, contacts and contact forces.
fn compacted() -> &'static (World, ContactSet, Vec<ContactForce>) {
    static STATE: OnceLock<(World, ContactSet, Vec<ContactForce>)> = OnceLock::new();
    STATE.get_or_init(|| {
        let mut scene = Scene::builtin("biaxial").unwrap();
        scene.phases.truncate(1);
        scene.n = 100;
        let mut sim = Simulation::new(&scene).unwrap();
        sim.start_compaction();
        while !sim.phase().unwrap().done {
            assert!(!sim.step().non_finite);
        }
        let f = sim.contact_forces().to_vec();
        (sim.world().clone(), sim.contacts().clone(), f)
    })
}

fn state_overlay() -> StateOverlay {
    let (w, c, f) = compacted();
    StateOverlay::compute(w, c, f, &NetworkOptions::default())
}

#[test]
fn the_vtk_export_parses_and_has_one_entry_per_particle_and_contact() {
    let (world, contacts, _) = compacted();
    let data = state_overlay();
    let mut bytes = Vec::new();
    vtk::write_contacts(&mut bytes, world, &data, "test\nstate").unwrap();
    let v = parse_vtk(std::str::from_utf8(&bytes).unwrap()).unwrap();
    assert_eq!(v.title, "test state", "the title stays on one line");
    let n = world.bodies.len();
    let walls = data.wall_pairs();
    assert!(walls > 0, "a compacted packing touches its walls");
    assert_eq!(v.points.len(), n + walls);
    assert_eq!(v.lines.len(), contacts.pairs(world).len());
    assert_eq!(v.point_data_n, Some(n + walls));
    assert_eq!(v.cell_data_n, Some(v.lines.len()));
    for (i, p) in world.bodies.position.iter().enumerate() {
        assert_eq!([v.points[i][0], v.points[i][1]], [p.x, p.y], "centre {i}");
    }
    for name in [
        "radius", "area", "family", "angle", "pressure", "rattler", "contacts",
    ] {
        assert_eq!(v.point_data[name].len(), n + walls, "{name}");
    }
    for name in ["velocity", "director"] {
        assert_eq!(v.point_data[name].len(), 3 * (n + walls), "{name}");
    }
    for name in [
        "normal_force",
        "tangential_force",
        "kind",
        "wall",
        "points",
        "branch_length",
    ] {
        let a = &v.cell_data[name];
        assert_eq!(a.len(), v.lines.len(), "{name}");
        assert!(a.iter().all(|x| x.is_finite()), "{name} not finite");
    }
    assert_eq!(v.cell_data["force"].len(), 3 * v.lines.len());
    // Lines: particle–particle pairs join two centres; wall pairs a centre and one of
    // the extra points, each used once, in order.
    let mut next_wall = n;
    for (k, l) in v.lines.iter().enumerate() {
        assert_eq!(l.len(), 2);
        assert!(l[0] < n, "line {k} starts at a particle");
        let wall = v.cell_data["wall"][k] == 1.0;
        if wall {
            assert_eq!(l[1], next_wall, "line {k}");
            next_wall += 1;
            // The wall point lies on (within a gap of) the frame.
            let p = v.points[l[1]];
            let (lo, hi) = (world_view(world).frame_min, world_view(world).frame_max);
            let d = [p[0] - lo.x, hi.x - p[0], p[1] - lo.y, hi.y - p[1]]
                .into_iter()
                .map(f64::abs)
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-2, "wall point {p:?} is {d} from the frame");
        } else {
            assert!(l[0] < l[1] && l[1] < n, "line {k}: {l:?}");
            let len = v.cell_data["branch_length"][k];
            let (a, b) = (v.points[l[0]], v.points[l[1]]);
            assert!((((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() - len).abs() < 1e-9);
        }
    }
    assert_eq!(next_wall, n + walls);
    // Frictionless disks: point contacts only, normal forces non-negative, no
    // tangential force; radii and families as in the world.
    assert!(v.cell_data["kind"].iter().all(|&k| k == 0.0));
    assert!(v.cell_data["normal_force"].iter().all(|&f| f >= 0.0));
    assert!(v.cell_data["normal_force"].iter().any(|&f| f > 0.0));
    assert!(v.cell_data["tangential_force"].iter().all(|&f| f < 1e-9));
    assert!(v.point_data["family"][..n].iter().all(|&f| f == 0.0));
    assert!(v.point_data["family"][n..].iter().all(|&f| f == -1.0));
    let r0 = world.bodies.shape[0].circumradius();
    assert_eq!(v.point_data["radius"][0], r0);
    // Rattler flags and contact counts as the overlay computed them.
    let rattlers = v.point_data["rattler"][..n].iter().filter(|&&r| r == 1.0);
    assert_eq!(
        rattlers.count(),
        data.rattlers.iter().filter(|&&r| r).count()
    );
}

#[test]
fn particle_pressures_add_up_to_the_packing_stress() {
    // Σ A_i p_i = V tr(σ)/2: the per-particle Love–Weber stresses partition the
    // packing's contact stress (wall contacts included).
    let (world, contacts, forces) = compacted();
    let data = state_overlay();
    let sum: Real = data
        .pressure
        .iter()
        .zip(&world.bodies.shape)
        .map(|(p, s)| p * s.area())
        .sum();
    let s = stress_tensor(world, contacts, forces);
    let want = world.frame_area() * 0.5 * s.trace();
    assert!(
        (sum / want - 1.0).abs() < 1e-9,
        "Σ A p = {sum}, V tr σ / 2 = {want}"
    );
    assert!(want > 0.0);
    // Rattlers carry (almost) no pressure; loaded particles do.
    for (i, &r) in data.rattlers.iter().enumerate() {
        if !r {
            assert!(data.pressure[i] > 0.0, "particle {i}");
        }
    }
}

#[test]
fn outlines_export_one_polygon_per_particle_on_its_boundary() {
    let radii = sample_radii(40, DEFAULT_RMIN, 2).unwrap();
    let reference = deposit(&radii, default_width(&radii)).unwrap();
    for (family, eta) in [(Family::Trimer, 0.3), (Family::RoundedRectangle, 0.4)] {
        let packing = inscribe(&reference, family, eta, 2).unwrap();
        let world = grains::sim::world_of(&packing, 1.0, 2);
        let data = StateOverlay::compute(&world, &ContactSet::default(), &[], &Default::default());
        let mut bytes = Vec::new();
        vtk::write_outlines(&mut bytes, &world, &data, "outlines").unwrap();
        let v = parse_vtk(std::str::from_utf8(&bytes).unwrap()).unwrap();
        let n = world.bodies.len();
        assert_eq!(v.polygons.len(), n);
        assert_eq!(v.cell_data_n, Some(n));
        for name in ["particle", "family", "pressure", "rattler", "contacts"] {
            assert_eq!(v.cell_data[name].len(), n, "{name}");
        }
        assert_eq!(v.cell_data["particle"][7], 7.0);
        for (i, poly) in v.polygons.iter().enumerate() {
            assert!(poly.len() >= 8, "{family:?} {i}: {} vertices", poly.len());
            // Shoelace area within 1.5 % of the exact one (chords cut the arcs).
            let area: f64 = (0..poly.len())
                .map(|k| {
                    let (p, q) = (v.points[poly[k]], v.points[poly[(k + 1) % poly.len()]]);
                    0.5 * (p[0] * q[1] - q[0] * p[1])
                })
                .sum();
            let exact = world.bodies.shape[i].area();
            assert!(
                (area / exact - 1.0).abs() < 0.015,
                "{family:?} {i}: {area} vs {exact}"
            );
            // Every vertex lies within the circumscribed circle.
            let c = world.bodies.position[i];
            let r = world.bodies.shape[i].circumradius();
            for &k in poly {
                let p = Vec2::new(v.points[k][0], v.points[k][1]);
                assert!((p - c).norm() <= r * (1.0 + 1e-9));
            }
        }
    }
}

#[test]
fn force_chain_mode_draws_the_strongest_chain_in_the_chain_colour() {
    // As in render::force_chains_draw_strong_segments_only, on a real state: the
    // midpoint of the strongest particle–particle segment has the chain colour.
    let (world, _, _) = compacted();
    let data = state_overlay();
    let strongest = data
        .pairs
        .iter()
        .filter(|p| !p.is_wall())
        .max_by(|x, y| x.normal_force.total_cmp(&y.normal_force))
        .unwrap();
    let opts = RenderOptions {
        width_px: 800,
        mode: ColourMode::ForceChains,
        legend: false,
        caption: None,
        ..RenderOptions::default()
    };
    let pic = render_packing(&world_view(world), &data.overlay(), &opts).unwrap();
    let (x, y) = pic.camera.to_pixel((strongest.from + strongest.to) * 0.5);
    let c: Rgba = pic.pixel(x.floor() as u32, y.floor() as u32);
    assert!(c == CHAIN_POINT || c == CHAIN_SIDE, "{c:?}");
}

// ------------------------------------------------------------ the command

#[test]
fn snapshot_command_writes_a_png_and_a_vtk_that_agree_on_counts() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let id = std::process::id();
    let png = dir.join(format!("snapshot-{id}.png"));
    let vtkf = dir.join(format!("snapshot-{id}.vtk"));
    let outl = dir.join(format!("snapshot-outlines-{id}.vtk"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(["snapshot", "--phase", "compaction", "--family", "A"])
        .args(["--eta", "0.3"])
        .args(["-n", "100", "--width-px", "500", "--png"])
        .arg(&png)
        .arg("--vtk")
        .arg(&vtkf)
        .arg("--vtk-outlines")
        .arg(&outl)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&bytes[12..16], b"IHDR");
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 500);
    let v = parse_vtk(&std::fs::read_to_string(&vtkf).unwrap()).unwrap();
    let walls = v.cell_data["wall"].iter().filter(|&&w| w == 1.0).count();
    assert_eq!(v.points.len(), 100 + walls);
    assert!(v.point_data["family"][..100].iter().all(|&f| f == 1.0));
    assert!(v.title.contains("A trimer"), "{}", v.title);
    // Trimers touch at one, two or three places: kinds 2..=4 only.
    assert!(
        v.cell_data["kind"]
            .iter()
            .all(|&k| (2.0..=4.0).contains(&k))
    );
    let o = parse_vtk(&std::fs::read_to_string(&outl).unwrap()).unwrap();
    assert_eq!(o.polygons.len(), 100);
    for f in [&png, &vtkf, &outl] {
        let _ = std::fs::remove_file(f);
    }
}

#[test]
fn snapshot_refuses_a_strain_for_compaction() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(["snapshot", "--phase", "compaction", "--strain", "0.1"])
        .args(["--png", "never.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--strain"), "{err}");
}

#[test]
fn a_step_cap_cuts_a_phase_and_says_so() {
    let png = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("snapshot-cap-{}.png", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grains"))
        .args([
            "snapshot",
            "--strain",
            "0.05",
            "-n",
            "50",
            "--max-steps",
            "100",
        ])
        .args(["--mode", "pressure", "--width-px", "300", "--png"])
        .arg(&png)
        .output()
        .unwrap();
    // The picture is written, and the run says it is of unfinished phases: exit 3
    // (it used to exit 0).
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("compaction, shear stopped at"), "{err}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("shear at step 200"), "{text}");
    assert!(std::fs::metadata(&png).unwrap().len() > 100);
    let _ = std::fs::remove_file(&png);
}
