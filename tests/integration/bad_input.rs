//! Bad input, table-driven: every subcommand and the scene file, each case with the
//! exit code it must give (2: bad input) and a fragment its one message must hold.
//! None may panic, print results, run the simulation first or leave files behind.

use super::common::text;
use std::path::Path;
use std::process::Command;

/// (arguments, fragment of the message). Paths are relative to a scratch folder that
/// holds `existing.png`, `outdir/metrics.csv`, `full/x` and the scene files of
/// [`SCENES`]; `DEMO` stands for the recorded demo session.
const CASES: &[(&str, &str)] = &[
    // shape
    ("shape E", "unknown shape family 'E'"),
    ("shape C --eta 0.05", "0.13397"),
    ("shape A --eta NaN", "'NaN' is not a number"),
    ("shape A --radius 1e308", "--radius 1e308 is not allowed"),
    ("shape A --radius 0", "'0' is not a positive number"),
    ("shape B --eta 1", "0 ≤ η < 1"),
    // pack
    ("pack -n 0", "from 1 to 200000"),
    ("pack -n 10000000", "from 1 to 200000"),
    (
        "pack --rmin 1e154",
        "--rmin 1e154 is not allowed: a value in [0.01, 10]",
    ),
    ("pack --rmin 1e-9", "--rmin 1e-9 is not allowed"),
    ("pack --rmin -1", "'-1' is not a positive number"),
    ("pack --png /nonexistent-dir/x.png", "does not exist"),
    ("pack --png existing.png", "give --force"),
    ("pack --png outdir", "is a folder"),
    ("pack --mode pressure", "needs forces"),
    ("pack --family D --eta 1.2", "elongated-hexagon"),
    ("pack --seed -3", "'-3' is not a seed"),
    // run: every physical knob on the command line
    (
        "run demo --dt 1",
        "--dt 1 is not allowed: a value in (0, 0.02] t0",
    ),
    (
        "run demo --tolerance 1.5",
        "--tolerance 1.5 is not allowed: a value in (0, 1)",
    ),
    ("run demo --tolerance 0", "not a positive number"),
    (
        "run demo --relaxation 2",
        "--relaxation 2 is not allowed: a value in [1, 2)",
    ),
    (
        "run demo --method md --relaxation 1.5",
        "--relaxation applies to CD only",
    ),
    (
        "run demo --method md --split-correction",
        "--split-correction applies to CD only",
    ),
    (
        "bench --relaxation 0.5",
        "--relaxation 0.5 is not allowed: a value in [1, 2)",
    ),
    (
        "run demo --friction -1",
        "--friction -1 is not allowed: a value in [0, 2]",
    ),
    ("run demo --friction 3", "--friction 3 is not allowed"),
    ("run demo --friction abc", "'abc' is not a number"),
    (
        "run demo --pressure 0",
        "--pressure 0 is not allowed: a value in [1e-6, 1e6]",
    ),
    ("run demo --pressure 1e9", "--pressure 1e9 is not allowed"),
    (
        "run demo --inertial-number 2",
        "--inertial-number 2 is not allowed: a value in (0, 1]",
    ),
    ("run demo --stiffness 1e4", "--stiffness applies to MD only"),
    ("run demo --damping 0.5", "--damping applies to MD only"),
    (
        "run demo --method md --stiffness 10",
        "--stiffness 10 is not allowed: a value in [100, 1e7]",
    ),
    (
        "run demo --method md --damping 1",
        "--damping 1 is not allowed: a value in [0, 1)",
    ),
    ("run demo --method md --dt 0.5", "stability limit of 0.127"),
    (
        "run demo --method md --tolerance 1e-3",
        "--tolerance applies to CD only",
    ),
    ("run demo --method xx", "'xx' is not a method"),
    ("run nosuchscene", "no built-in scene 'nosuchscene'"),
    ("run --scene /nonexistent.toml", "cannot read scene file"),
    ("run demo --strain 0.95", "--strain 0.95 is not allowed"),
    ("run demo --max-steps 0", "--max-steps"),
    ("run demo --out existing.png", "is a file, not a folder"),
    (
        "run demo --out outdir",
        "already holds metrics.csv: give --force",
    ),
    ("run demo --record full", "already exists and is not empty"),
    ("run demo --family E", "unknown shape family 'E'"),
    (
        "run demo --family polygon",
        "--family polygon needs a scene that defines [packing.polygon]",
    ),
    ("shape polygon", "a polygon is defined by its vertices"),
    (
        "run demo --family A --eta 0.7",
        "--eta 0.7 is not allowed: for family trimer (A)",
    ),
    ("run demo --sample-every 0", "--sample-every"),
    ("run demo -n 0", "from 1 to 200000"),
    ("run demo --seed -1", "'-1' is not a seed"),
    (
        "run demo --threads abc",
        "a whole number of threads from 1 to 1024",
    ),
    ("--threads 0", "a whole number of threads from 1 to 1024"),
    // snapshot
    (
        "snapshot demo --png /nonexistent-dir/x.png",
        "does not exist",
    ),
    ("snapshot demo --png existing.png", "give --force"),
    (
        "snapshot demo --png x.png --vtk /nonexistent-dir/a.vtk",
        "--vtk",
    ),
    ("snapshot demo --png x.png --width-px 5", "16..=16384"),
    (
        "snapshot demo --png x.png --mode bogus",
        "unknown colour mode 'bogus'",
    ),
    (
        "snapshot demo --phase compaction --strain 0.1 --png x.png",
        "needs --phase shear",
    ),
    (
        "snapshot demo --png x.png --friction 9",
        "--friction 9 is not allowed",
    ),
    // replay
    ("replay /nonexistent-session", "does not exist"),
    (
        "replay DEMO --resume-frame 3 --branch nb1 --family A --eta 0.7",
        "the branch's change η → 0.7 was refused",
    ),
    (
        "replay DEMO --resume-frame 3 --branch nb2 --dt 0.5",
        "the branch's change time step → 0.5 was refused",
    ),
    (
        "replay DEMO --resume-frame 999 --branch nb3",
        "holds 18 frames",
    ),
    ("replay DEMO --gif /nonexistent-dir/a.gif", "does not exist"),
    ("replay DEMO --png existing.png", "give --force"),
    ("replay DEMO --gif a.gif --fps 0", "--fps"),
    (
        "replay DEMO --frame 999 --png f.png",
        "--frame 999 is not in the session",
    ),
    // sweep and accuracy
    ("sweep --families X", "unknown shape family 'X'"),
    ("sweep --eta 0:0.5:0", "the step must be positive"),
    ("sweep --jobs 0", "not a job count"),
    ("sweep --seeds 1,x", "'x' is not a seed"),
    ("accuracy --seeds abc", "'abc' is not a seed"),
    ("accuracy --shard 3/2", "'3/2' is not a shard"),
    // scene files
    ("run --scene n.toml", "packing.n = -5 is not allowed"),
    (
        "run --scene mu.toml",
        "phase[1].effects.friction.particle = -1 is not allowed",
    ),
    (
        "run --scene dt.toml",
        "method.cd.time_step = 5 is not allowed",
    ),
    ("run --scene p.toml", "material.pressure = 0 is not allowed"),
    ("run --scene unk.toml", "unknown field `viscosity`"),
    ("run --scene kind.toml", "method.kind = \"xx\""),
    (
        "run --scene grav.toml",
        "phase[0].effects.gravity = -1e9 is not allowed",
    ),
    (
        "run --scene ie.toml",
        "phase[1].inertial_number = 0 is not allowed",
    ),
    (
        "run --scene strain.toml",
        "phase[1].end.vertical_strain = 0.95 is not allowed",
    ),
    ("run --scene eta.toml", "packing.eta = 0.7 is not allowed"),
    (
        "run --scene damp.toml",
        "phase[0].effects.damping.rate = 1e9 is not allowed",
    ),
    ("run --scene syntax.toml", "string values must be quoted"),
    (
        "run --scene stiff.toml",
        "method.md.stiffness = 1 is not allowed",
    ),
    // a user polygon: one line naming the file, the key (the vertex) and the reason
    (
        "run --scene few.toml",
        "scene 'few.toml': packing.polygon.vertices = 2 vertices is not allowed: 2 vertices given: a polygon needs from 3",
    ),
    (
        "run --scene nan.toml",
        "scene 'nan.toml': packing.polygon.vertices[2] = [NaN, 1] is not allowed: vertex 2 has a coordinate that is not a finite number",
    ),
    (
        "run --scene concave.toml",
        "scene 'concave.toml': packing.polygon.vertices[2] = [0.5, 0.2] is not allowed: the polygon is not convex at vertex 2",
    ),
    (
        "run --scene star.toml",
        "scene 'star.toml': packing.polygon.vertices[2] = [0.3, -0.95] is not allowed: the polygon is not convex at vertex 2",
    ),
    (
        "run --scene dup.toml",
        "scene 'dup.toml': packing.polygon.vertices[3] = [1, 0] is not allowed: vertex 3 repeats vertex 1",
    ),
    (
        "run --scene collinear.toml",
        "scene 'collinear.toml': packing.polygon.vertices[1] = [0.5, 0] is not allowed: vertex 1 is collinear",
    ),
    (
        "run --scene flat.toml",
        "scene 'flat.toml': packing.polygon.vertices = 3 vertices is not allowed: the vertices enclose no area",
    ),
    (
        "run --scene round.toml",
        "scene 'round.toml': packing.polygon.rounding = -0.1 is not allowed: rounding radius -0.1 must be a finite number ≥ 0",
    ),
    (
        "run --scene nopoly.toml",
        "scene 'nopoly.toml': packing.polygon = (missing) is not allowed",
    ),
    (
        "run --scene polyeta.toml",
        "scene 'polyeta.toml': packing.eta = 0.3 is not allowed: no η for a polygon",
    ),
    (
        "shape --scene concave.toml",
        "scene 'concave.toml': packing.polygon.vertices[2]",
    ),
    ("explore --scene n.toml", "packing.n = -5"),
    (
        "snapshot --scene mu.toml --png y.png",
        "friction.particle = -1",
    ),
    // bench
    (
        "bench --packing missing.txt",
        "cannot read packing 'missing.txt'",
    ),
    (
        "bench --packing count.txt",
        "the header says N = 3 but the file holds 2 disks",
    ),
    (
        "bench --packing overlap.txt",
        "lines 2 and 3 overlap by 10.00 % of the smaller radius; at most 1 %",
    ),
    (
        "bench --packing radius.txt",
        "line 3: radius -1 is not allowed",
    ),
    (
        "bench --states disk-7",
        "--states disk-7 is not allowed: the standard states are disk-1000, disk-5000",
    ),
    (
        "bench --cache existing.png",
        "--cache 'existing.png' is not allowed: it is a file",
    ),
    ("bench --steps 0", "'0'"),
    ("bench --stiffness 1e9", "--stiffness 1e9 is not allowed"),
    (
        "bench --packing count.txt --states disk-1000",
        "cannot be used with",
    ),
];

/// Packing files for `grains bench --packing`: (name, text). Two unit disks in a 4 × 2
/// box cover φ = π / 4.
const PACKINGS: &[(&str, &str)] = &[
    ("count.txt", "3 4 0.785398 2\n1 1 1\n3 1 1\n"),
    ("overlap.txt", "2 4 0.785398 2\n1 1 1\n2.9 1 1\n"),
    ("radius.txt", "2 4 0.785398 2\n1 1 1\n3 1 -1\n"),
];

/// Scene files: (name, text replaced in the built-in biaxial scene, replacement).
const SCENES: &[(&str, &str, &str)] = &[
    ("n.toml", "n = 1000", "n = -5"),
    (
        "mu.toml",
        "friction = { particle = 0.5",
        "friction = { particle = -1",
    ),
    ("dt.toml", "time_step = 1e-2", "time_step = 5.0"),
    ("p.toml", "pressure = 1.0", "pressure = 0.0"),
    ("unk.toml", "[material]", "[material]\nviscosity = 2.0"),
    ("kind.toml", "kind = \"cd\"", "kind = \"xx\""),
    (
        "grav.toml",
        "damping = { rate = 1.0 }",
        "damping = { rate = 1.0 }\ngravity = { x = 0.0, y = -1e9 }",
    ),
    ("ie.toml", "inertial_number = 1e-3", "inertial_number = 0.0"),
    (
        "strain.toml",
        "vertical_strain = 0.3",
        "vertical_strain = 0.95",
    ),
    ("eta.toml", "family = \"disk\"", "family = \"C\"\neta = 0.7"),
    (
        "few.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [1.0, 0.0]] }",
    ),
    (
        "nan.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [1.0, 0.0], [nan, 1.0]] }",
    ),
    (
        "concave.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.2], [1.0, 1.0], [0.0, 1.0]] }",
    ),
    (
        // A pentagram: every turn to the left, but winding twice.
        "star.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[1.0, 0.0], [-0.8, 0.6], [0.3, -0.95], [0.3, 0.95], [-0.8, -0.6]] }",
    ),
    (
        "dup.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 0.0]] }",
    ),
    (
        "collinear.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0]] }",
    ),
    (
        "flat.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]] }",
    ),
    (
        "round.toml",
        "family = \"disk\"",
        "family = \"polygon\"\npolygon = { vertices = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], rounding = -0.1 }",
    ),
    ("nopoly.toml", "family = \"disk\"", "family = \"polygon\""),
    (
        "polyeta.toml",
        "family = \"disk\"",
        "family = \"polygon\"\neta = 0.3\npolygon = { vertices = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]] }",
    ),
    (
        "damp.toml",
        "damping = { rate = 1.0 }",
        "damping = { rate = 1e9 }",
    ),
    ("syntax.toml", "name = \"biaxial\"", "name = "),
];

#[test]
fn every_bad_input_exits_2_with_one_message_naming_it() {
    assert!(CASES.len() >= 60, "{} cases", CASES.len());
    let dir = std::env::temp_dir().join(format!("grains-bad-input-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("outdir")).unwrap();
    std::fs::create_dir_all(dir.join("full")).unwrap();
    std::fs::write(dir.join("existing.png"), b"kept").unwrap();
    std::fs::write(dir.join("outdir/metrics.csv"), b"kept").unwrap();
    std::fs::write(dir.join("full/x"), b"kept").unwrap();
    let base = grains::scene::BUILTIN
        .iter()
        .find(|(n, _)| *n == "biaxial")
        .unwrap()
        .1;
    for (name, old, new) in SCENES {
        assert!(
            base.contains(old),
            "{name}: the biaxial scene lacks {old:?}"
        );
        std::fs::write(dir.join(name), base.replacen(old, new, 1)).unwrap();
    }
    for (name, text) in PACKINGS {
        std::fs::write(dir.join(name), text).unwrap();
    }
    std::fs::write(
        dir.join("stiff.toml"),
        "name = \"stiff\"\ndescription = \"MD far too soft\"\n[packing]\nfamily = \"disk\"\nn = 10\nseed = 1\n[method]\nkind = \"md\"\n[method.md]\nstiffness = 1.0\n[[phase]]\nkind = \"compaction\"\n",
    )
    .unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo");
    let mut failures = Vec::new();
    for (args, fragment) in CASES {
        let argv: Vec<String> = args
            .split(' ')
            .map(|a| {
                if a == "DEMO" {
                    demo.display().to_string()
                } else {
                    a.to_string()
                }
            })
            .collect();
        let out = Command::new(env!("CARGO_BIN_EXE_grains"))
            .args(&argv)
            .current_dir(&dir)
            .output()
            .expect("the grains binary runs");
        let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let ok = out.status.code() == Some(2)
            && !stderr.contains("panicked")
            && stdout.trim().is_empty()
            && lines.len() == 1
            && lines[0].starts_with("error:")
            && stderr.contains(fragment);
        if !ok {
            failures.push(format!(
                "grains {args}: exit {:?}, stdout {stdout:?}, stderr {stderr:?}, wanted {fragment:?}",
                out.status.code()
            ));
        }
    }
    // Nothing was written: the kept files are as they were, no branch folder, no picture.
    assert_eq!(std::fs::read(dir.join("existing.png")).unwrap(), b"kept");
    assert_eq!(
        std::fs::read(dir.join("outdir/metrics.csv")).unwrap(),
        b"kept"
    );
    for made in ["nb1", "nb2", "nb3", "x.png", "y.png", "f.png", "a.gif"] {
        assert!(!dir.join(made).exists(), "{made} was left behind");
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
