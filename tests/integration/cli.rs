//! The `grains` binary as a user runs it: exit codes, error messages, JSON, PNG.

use super::common::{grains, text};
use std::path::PathBuf;

/// A bad-input run: exit code 2, nothing on stdout, one non-empty error line on stderr
/// containing every word of `names`, and no panic.
fn assert_input_error(args: &[&str], names: &[&str]) {
    let out = grains(args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "grains {args:?}: {stderr}");
    assert!(
        !stderr.contains("panicked"),
        "grains {args:?} panicked: {stderr}"
    );
    assert!(
        stdout.trim().is_empty(),
        "grains {args:?} printed: {stdout}"
    );
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(
        lines.len(),
        1,
        "grains {args:?}: expected one message, got {stderr:?}"
    );
    assert!(lines[0].starts_with("error:"), "grains {args:?}: {stderr}");
    for n in names {
        assert!(
            stderr.contains(n),
            "grains {args:?}: '{stderr}' lacks '{n}'"
        );
    }
}

#[test]
fn bad_input_exits_2_with_one_clear_message() {
    // A CD step beyond the alert distance per t0, refused before the run (it used to
    // run and report ρ_iso = 1.49 with exit 0), whichever way it is given.
    assert_input_error(
        &["run", "demo", "-n", "50", "--dt", "1", "--max-steps", "5"],
        &["--dt 1", "(0, 0.02] t0"],
    );
    assert_input_error(
        &["snapshot", "demo", "--dt", "0.05", "--png", "x.png"],
        &["--dt 0.05"],
    );
    assert_input_error(
        &["run", "demo", "--tolerance", "1.5"],
        &["--tolerance 1.5", "(0, 1)"],
    );
    // η below C's range: the family and its range.
    assert_input_error(
        &["shape", "C", "--eta", "0.05"],
        &["0.05", "truncated-triangle", "0.13397", "0.5"],
    );
    // η not a number: the value and what to write instead.
    assert_input_error(
        &["shape", "C", "--eta", "abc"],
        &["abc", "--eta", "0.3", "eta0"],
    );
    // No particles: the value and the allowed counts.
    assert_input_error(&["pack", "-n", "0"], &["'0'", "1 to 200000"]);
    // Unknown family: the value and the allowed families.
    assert_input_error(
        &["shape", "E"],
        &["'E'", "disk", "A|trimer", "B|", "C|", "D|elongated-hexagon"],
    );
    // η above D's range.
    assert_input_error(
        &["pack", "--family", "D", "--eta", "1.2"],
        &["1.2", "elongated-hexagon", "0.13397", "< 1"],
    );
    // Other bad values, same contract.
    assert_input_error(&["shape", "B", "--eta", "1"], &["rounded-rectangle", "< 1"]);
    assert_input_error(&["shape", "A", "--eta", "NaN"], &["NaN"]);
    assert_input_error(&["pack", "--rmin", "-1"], &["-1", "positive"]);
    assert_input_error(&["pack", "-n", "ten"], &["ten", "1 to 200000"]);
    assert_input_error(&["shape", "A", "--radius", "-1"], &["-1", "positive"]);
    assert_input_error(&["pack", "--seed", "-3"], &["-3", "--seed"]);
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = grains(args);
    assert!(
        out.status.success(),
        "grains {args:?}: {}",
        text(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("grains {args:?}: not JSON ({e}): {}", text(&out.stdout)))
}

#[test]
fn shape_json_has_the_exact_numbers() {
    let v = json(&["shape", "A", "--eta", "0.3", "--json"]);
    for field in ["family", "eta", "nu", "area", "inertia"] {
        assert!(v.get(field).is_some(), "field {field} missing: {v}");
    }
    assert_eq!(v["family"], "trimer");
    assert_eq!(v["eta"].as_f64(), Some(0.3));
    // ν of the trimer, PROTOCOL.md §1, written out here.
    let s: f64 = 0.7;
    let a = (1.0 - s + s * s) / (2.0 - s);
    let d = 1.0 - a;
    let tv = (s * 3f64.sqrt() / 2.0).atan2(s / 2.0 - d);
    let nu = (3.0 / std::f64::consts::PI) * (a * a * tv + a * d * tv.sin());
    let got = v["nu"].as_f64().unwrap();
    assert!(
        ((got - nu) / nu).abs() < 1e-12,
        "ν = {got}, closed form {nu}"
    );
    let area = v["area"].as_f64().unwrap();
    assert!(
        (area - nu * std::f64::consts::PI).abs() < 1e-12,
        "area {area}"
    );
    assert!(v["inertia"].as_f64().unwrap() > 0.0);
    // eta0 is accepted by name.
    let h = json(&["shape", "D", "--eta", "eta0", "--json"]);
    let hex = 3.0 * 3f64.sqrt() / (2.0 * std::f64::consts::PI);
    assert!((h["nu"].as_f64().unwrap() - hex).abs() < 1e-12);
}

#[test]
fn pack_json_and_png() {
    let v = json(&[
        "pack", "--family", "B", "--eta", "0.3", "-n", "200", "--json",
    ]);
    assert_eq!(v["n"].as_u64(), Some(200), "{v}");
    let rho = v["deposit_packing_fraction"]
        .as_f64()
        .expect("a packing fraction");
    assert!(rho > 0.6 && rho < 0.9, "ρ = {rho}");
    let rho_b = v["shape_packing_fraction"]
        .as_f64()
        .expect("the shapes' fraction");
    assert!(rho_b > 0.0 && rho_b < rho, "{rho_b} vs {rho}");

    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let png = dir.join(format!("cli-pack-{}.png", std::process::id()));
    let _ = std::fs::remove_file(&png);
    let path = png.to_str().unwrap();
    let w = json(&[
        "pack", "--family", "B", "--eta", "0.3", "-n", "200", "--json", "--png", path,
    ]);
    assert_eq!(w["n"].as_u64(), Some(200));
    let bytes = std::fs::read(&png).expect("the PNG was written");
    assert!(bytes.len() > 100, "{} bytes", bytes.len());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG signature");
    // The first chunk is IHDR.
    assert_eq!(&bytes[12..16], b"IHDR");
    let _ = std::fs::remove_file(&png);
}

#[test]
fn help_works_everywhere() {
    for args in [
        &["--help"][..],
        &["-h"],
        &["shape", "--help"],
        &["pack", "--help"],
        &["help", "shape"],
        &["help", "pack"],
        &["--version"],
    ] {
        let out = grains(args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "grains {args:?}: {}",
            text(&out.stderr)
        );
        let stdout = text(&out.stdout);
        assert!(!stdout.trim().is_empty(), "grains {args:?}: empty help");
        assert!(!text(&out.stderr).contains("panicked"));
    }
    let shape_help = text(&grains(&["shape", "--help"]).stdout);
    assert!(shape_help.contains("--eta") && shape_help.contains("--json"));
    let pack_help = text(&grains(&["pack", "--help"]).stdout);
    assert!(pack_help.contains("--particles") && pack_help.contains("--png"));
}

/// `grains run compaction` (frictionless disks, CD at tolerance 1e-5, to rest) reports
/// the isostatic count of PROTOCOL.md §5: force-bearing contact points (walls included)
/// against the degrees of freedom they block (2 per non-rattler disk, 1 per
/// pressure-driven wall) — equal within 2 % and never above (a frictionless rigid
/// packing is not hyperstatic). With friction there is no such limit, and no count.
#[test]
fn run_compaction_reports_the_isostatic_count() {
    let out = grains(&["run", "compaction", "-n", "150", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = &s["isostatic"];
    let (contacts, dof) = (c["contacts"].as_f64().unwrap(), c["dof"].as_f64().unwrap());
    assert_eq!(c["flush_cycles"], 0, "disks touch at single points: {c}");
    assert!(c["sliders"].as_u64().is_some(), "{c}");
    assert_eq!(c["independent"].as_f64(), Some(contacts));
    assert!(dof > 2.0 * 100.0, "most of the 150 disks bear force: {c}");
    assert!((contacts - dof).abs() <= 0.02 * dof, "isostatic: {c}");
    assert!(contacts <= dof, "not hyperstatic: {c}");
    assert!((c["ratio"].as_f64().unwrap() - contacts / dof).abs() < 1e-12);
    assert!(s["capped_phases"].as_array().unwrap().is_empty(), "{s}");
    // One phase, whose cost accounts for every step.
    let phases = s["phases"].as_array().unwrap();
    assert_eq!(phases.len(), 1, "{s}");
    let p = &phases[0];
    assert_eq!(p["phase"], "compaction");
    assert_eq!(p["steps"], s["steps"]);
    let (median, mean) = (
        p["median_iterations"].as_f64().unwrap(),
        p["mean_iterations"].as_f64().unwrap(),
    );
    assert!(median >= 1.0 && mean >= 1.0, "{p}");
    let unconverged = p["unconverged_fraction"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&unconverged), "{p}");
    let overlap = p["max_overlap"].as_f64().unwrap();
    assert!(
        overlap > 0.0 && overlap < 1e-2,
        "rigid disks barely overlap: {p}"
    );
    assert!(p["seconds"].as_f64().unwrap() <= s["wall_seconds"].as_f64().unwrap());

    let scene = std::env::temp_dir().join(format!("grains-rough-{}.toml", std::process::id()));
    let text_of = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/compaction.toml"
    ))
    .unwrap()
    .replace(
        "[phase.effects]\n",
        "[phase.effects]\nfriction = { particle = 0.5, wall = 0.0 }\n",
    );
    std::fs::write(&scene, text_of).unwrap();
    let out = grains(&[
        "run",
        "--scene",
        scene.to_str().unwrap(),
        "-n",
        "40",
        "--max-steps",
        "50",
        "--json",
    ]);
    let _ = std::fs::remove_file(&scene);
    // Cut at 50 steps: finished, but capped (exit 3), the summary printed all the same.
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(s["isostatic"].is_null(), "no count with friction: {s}");
}

/// A run whose solves stop at the sweep cap says so: its share of such steps, the
/// largest norm they ended with and a warning naming the knob, in the JSON and in the
/// printed summary; a phase cut at its step cap is warned about too.
#[test]
fn a_run_with_steps_at_the_sweep_cap_says_so_in_its_summary_and_json() {
    let scene = std::env::temp_dir().join(format!("grains-capped-{}.toml", std::process::id()));
    std::fs::write(
        &scene,
        "name = \"capped\"\n[packing]\nfamily = \"disk\"\nn = 30\n[method]\nkind = \"cd\"\n\
         [method.cd]\ntolerance = 1e-9\nmax_iterations = 3\n[[phase]]\nkind = \"compaction\"\n\
         [phase.end]\nmax_steps = 150\n",
    )
    .unwrap();
    let path = scene.to_str().unwrap();
    let out = grains(&["run", "--scene", path, "--json"]);
    let printed = grains(&["run", "--scene", path]);
    let _ = std::fs::remove_file(&scene);
    assert!(out.status.code().is_some(), "{}", text(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let share = s["unconverged_fraction"].as_f64().unwrap();
    assert!(share > 0.5, "three sweeps cannot reach 1e-9: {s}");
    assert!(s["max_residual"].as_f64().unwrap() > 1e-9, "{s}");
    assert!(
        s["phases"][0]["max_residual"].as_f64().unwrap() > 1e-9,
        "{s}"
    );
    let warnings: Vec<&str> = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("sweep cap (3)") && w.contains("max_iterations")),
        "{warnings:?}"
    );
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("its cap (150 steps)") && w.contains("max_steps")),
        "{warnings:?}"
    );
    let printed = text(&printed.stdout);
    assert!(
        printed.contains("warning:") && printed.contains("sweep cap (3)"),
        "{printed}"
    );
}

/// `grains run --max-steps K` cuts each phase at K steps and says so in the summary,
/// its JSON and its exit code (3: finished, but a phase stopped at its step cap);
/// `--family` alone on a disk scene takes the family's usual η, not the disk's 0.
#[test]
fn run_max_steps_cuts_phases_and_family_alone_takes_its_usual_eta() {
    let out = grains(&[
        "run",
        "compaction",
        "--family",
        "B",
        "-n",
        "40",
        "--max-steps",
        "120",
        "--json",
    ]);
    let why = text(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{why}");
    assert!(
        why.contains("compaction")
            && why.contains("stopped at their cap")
            && why.lines().count() == 1,
        "one line naming the phase: {why}"
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["steps"], 120, "{s}");
    assert_eq!(s["capped_phases"], serde_json::json!(["compaction"]), "{s}");
    assert_eq!(s["family"], "rounded-rectangle");
    assert_eq!(s["eta"], 0.3);
    assert_input_error(&["run", "--max-steps", "0"], &["--max-steps", "0"]);
}

/// A phase's cap is a duration: `--max-time` stops CD and MD after the same simulated
/// time, whatever their time steps (a step cap meant 400 t0 for CD but a small part of
/// what MD needs), and the run says it was cut (exit code 3, `capped_phases`).
#[test]
fn max_time_caps_cd_and_md_at_the_same_simulated_time_and_says_so() {
    for method in ["cd", "md"] {
        let out = grains(&[
            "run",
            "compaction",
            "-n",
            "60",
            "--method",
            method,
            "--max-time",
            "3",
            "--json",
        ]);
        assert_eq!(
            out.status.code(),
            Some(3),
            "{method}: {}",
            text(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            v["capped_phases"],
            serde_json::json!(["compaction"]),
            "{method}: {v}"
        );
        let p = &v["phases"][0];
        let t = p["simulated_time"].as_f64().unwrap();
        let steps = p["steps"].as_f64().unwrap();
        // Stopped at the first step reaching 3 t0: within one step (≤ 1e-2 t0) of it.
        assert!(
            (3.0..3.0 + 1.01e-2).contains(&t),
            "{method}: {t} t0 in {steps} steps"
        );
        assert!(
            v["warnings"].to_string().contains("3 t0"),
            "{method}: the warning names the cap: {}",
            v["warnings"]
        );
    }
}
