//! Bad scene files: one clear error naming the file and the key, for every `SceneError`
//! variant and every validation branch of `SceneSpec::validate`, and `grains run
//! --scene BAD.toml` exiting 2 with one message.

use super::*;

// ---------------------------------------------------------------- 1. bad scene files

/// A value error: the variant, the file, the key, and a message naming both.
fn assert_value_error(text: &str, key: &str) {
    let file = "scenes/bad.toml";
    match Scene::from_toml(text, file) {
        Err(e @ SceneError::Value { .. }) => {
            let SceneError::Value {
                file: f,
                key: k,
                allowed,
                ..
            } = &e
            else {
                unreachable!()
            };
            assert_eq!(f, file);
            assert_eq!(k, key, "{e}");
            assert!(!allowed.is_empty(), "{e}");
            let msg = e.to_string();
            assert!(msg.contains(file) && msg.contains(key), "{msg}");
            assert!(!msg.contains('\n'), "one line: {msg}");
        }
        other => panic!("expected a value error for {key}, got {other:?}\n{text}"),
    }
}

/// A syntax error (missing key, wrong type, unknown key): the file and every `names`.
fn assert_syntax_error(text: &str, names: &[&str]) {
    let file = "scenes/bad.toml";
    match Scene::from_toml(text, file) {
        Err(e @ SceneError::Syntax { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains(file), "{msg}");
            for n in names {
                assert!(msg.contains(n), "'{msg}' lacks '{n}'");
            }
            assert!(!msg.contains('\n'), "one line: {msg}");
        }
        other => panic!("expected a syntax error naming {names:?}, got {other:?}\n{text}"),
    }
}

#[test]
fn the_test_base_scene_is_valid() {
    Scene::from_toml(&scene_text(PACKING, CD, "", COMPACTION), "ok").unwrap();
    Scene::from_toml(&scene_text(PACKING, MD, "", COMPACTION), "ok").unwrap();
}

#[test]
fn every_syntax_error_names_the_file_and_the_key() {
    // Missing key.
    assert_syntax_error(
        &scene_text("[packing]\nfamily = \"A\"\n", CD, "", COMPACTION),
        &["missing field", "`n`"],
    );
    assert_syntax_error(&scene_text(PACKING, "", "", COMPACTION), &["`method`"]);
    assert_syntax_error(&scene_text(PACKING, CD, "", ""), &["`phase`"]);
    assert_syntax_error(
        &scene_text(PACKING, "[method]\n", "", COMPACTION),
        &["`kind`"],
    );
    // Wrong type: the line and the key are quoted.
    assert_syntax_error(
        &scene_text(
            "[packing]\nfamily = \"A\"\nn = \"ten\"\n",
            CD,
            "",
            COMPACTION,
        ),
        &["n = \"ten\"", "line", "invalid type"],
    );
    assert_syntax_error(
        &scene_text(PACKING, CD, "[material]\npressure = \"high\"\n", COMPACTION),
        &["pressure", "invalid type"],
    );
    // Unknown key, unknown table, unknown effect: named, with what is allowed.
    assert_syntax_error(
        &scene_text(
            "[packing]\nfamily = \"A\"\nn = 10\ncolour = 3\n",
            CD,
            "",
            COMPACTION,
        ),
        &["unknown field", "`colour`", "`family`"],
    );
    assert_syntax_error(
        &scene_text(PACKING, CD, "[walls]\nfriction = 1\n", COMPACTION),
        &["unknown field", "`walls`"],
    );
    assert_syntax_error(
        &scene_text(
            PACKING,
            CD,
            "",
            "[[phase]]\nkind = \"compaction\"\n[phase.effects]\nmagnetism = { b = 1.0 }\n",
        ),
        &["unknown field", "`magnetism`", "`friction`", "`gravity`"],
    );
    assert_syntax_error(
        &scene_text(
            PACKING,
            CD,
            "",
            "[[phase]]\nkind = \"shear\"\n[phase.effects]\nfriction = { particle = 0.5, rolling = 0.1 }\n",
        ),
        &["unknown field", "`rolling`"],
    );
    assert_syntax_error(
        &scene_text(
            PACKING,
            "[method]\nkind = \"cd\"\n[method.cd]\nomega = 1.2\n",
            "",
            COMPACTION,
        ),
        &["unknown field", "`omega`"],
    );
    // Not TOML at all.
    assert_syntax_error("name = \n[packing", &["line"]);
}

#[test]
fn every_validation_branch_names_the_file_and_the_key() {
    let packing = |body: &str| format!("[packing]\n{body}\n");
    let p = |extra: &str| packing(&format!("family = \"A\"\neta = 0.3\nn = 10\n{extra}"));
    let s = |pk: &str, m: &str, x: &str, ph: &str| scene_text(pk, m, x, ph);
    let cd = |body: &str| format!("[method]\nkind = \"cd\"\n[method.cd]\n{body}\n");
    let md = |body: &str| format!("[method]\nkind = \"md\"\n[method.md]\n{body}\n");
    let phase = |body: &str| format!("[[phase]]\n{body}\n");
    let end = |body: &str| format!("[[phase]]\nkind = \"compaction\"\n[phase.end]\n{body}\n");
    let cases: Vec<(String, &str)> = vec![
        // [packing]
        (
            s(&packing("family = \"E\"\nn = 10"), CD, "", COMPACTION),
            "packing.family",
        ),
        (
            s(
                &packing("family = \"A\"\neta = \"big\"\nn = 10"),
                CD,
                "",
                COMPACTION,
            ),
            "packing.eta",
        ),
        (
            s(
                &packing("family = \"A\"\neta = true\nn = 10"),
                CD,
                "",
                COMPACTION,
            ),
            "packing.eta",
        ),
        // η out of the family's range, above and below.
        (
            s(
                &packing("family = \"A\"\neta = 0.7\nn = 10"),
                CD,
                "",
                COMPACTION,
            ),
            "packing.eta",
        ),
        (
            s(
                &packing("family = \"C\"\neta = 0.05\nn = 10"),
                CD,
                "",
                COMPACTION,
            ),
            "packing.eta",
        ),
        (
            s(
                &packing("family = \"disk\"\neta = 1\nn = 10"),
                CD,
                "",
                COMPACTION,
            ),
            "packing.eta",
        ),
        (
            s(&packing("family = \"A\"\nn = 0"), CD, "", COMPACTION),
            "packing.n",
        ),
        (
            s(&packing("family = \"A\"\nn = 10000001"), CD, "", COMPACTION),
            "packing.n",
        ),
        (s(&p("seed = -1"), CD, "", COMPACTION), "packing.seed"),
        (s(&p("rmin = 0.0"), CD, "", COMPACTION), "packing.rmin"),
        (s(&p("rmin = nan"), CD, "", COMPACTION), "packing.rmin"),
        // [material]: negative pressure, zero density, infinite pressure.
        (
            s(PACKING, CD, "[material]\npressure = -1.0\n", COMPACTION),
            "material.pressure",
        ),
        (
            s(PACKING, CD, "[material]\npressure = inf\n", COMPACTION),
            "material.pressure",
        ),
        (
            s(PACKING, CD, "[material]\ndensity = 0.0\n", COMPACTION),
            "material.density",
        ),
        // [method]
        (
            s(PACKING, "[method]\nkind = \"lmgc\"\n", "", COMPACTION),
            "method.kind",
        ),
        (
            s(PACKING, &cd("max_iterations = 0"), "", COMPACTION),
            "method.cd.max_iterations",
        ),
        (
            s(PACKING, &cd("tolerance = 0.0"), "", COMPACTION),
            "method.cd.tolerance",
        ),
        (
            s(PACKING, &cd("tolerance = 1.5"), "", COMPACTION),
            "method.cd.tolerance",
        ),
        (
            s(PACKING, &cd("time_step = -0.01"), "", COMPACTION),
            "method.cd.time_step",
        ),
        (
            // Beyond the alert distance per t0 (it used to run: ρ_iso = −0.0006).
            s(PACKING, &cd("time_step = 5.0"), "", COMPACTION),
            "method.cd.time_step",
        ),
        (
            s(PACKING, &cd("overlap_budget = 0.0"), "", COMPACTION),
            "method.cd.overlap_budget",
        ),
        (
            s(PACKING, &cd("overlap_budget = 0.5"), "", COMPACTION),
            "method.cd.overlap_budget",
        ),
        (
            s(PACKING, &md("stiffness = -5.0"), "", COMPACTION),
            "method.md.stiffness",
        ),
        (
            s(PACKING, &md("stiffness = 10.0"), "", COMPACTION),
            "method.md.stiffness",
        ),
        (
            s(PACKING, &md("damping = 1.0"), "", COMPACTION),
            "method.md.damping",
        ),
        (
            s(PACKING, &md("damping = -0.1"), "", COMPACTION),
            "method.md.damping",
        ),
        (
            s(PACKING, &md("tangential_ratio = 0.0"), "", COMPACTION),
            "method.md.tangential_ratio",
        ),
        (
            s(PACKING, &md("time_step_fraction = -1.0"), "", COMPACTION),
            "method.md.time_step_fraction",
        ),
        // [[phase]]
        (format!("name = \"t\"\nphase = []\n{PACKING}{CD}"), "phase"),
        (
            s(PACKING, CD, "", &phase("kind = \"settle\"")),
            "phase[0].kind",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &format!("{COMPACTION}{}", phase("kind = \"twist\"")),
            ),
            "phase[1].kind",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &phase("kind = \"compaction\"\ninertial_number = 1e-3"),
            ),
            "phase[0].inertial_number",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &phase("kind = \"shear\"\ninertial_number = 0.0"),
            ),
            "phase[0].inertial_number",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &phase("kind = \"shear\"\ninertial_number = 2.0"),
            ),
            "phase[0].inertial_number",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &phase("kind = \"shear\"\n[phase.effects]\nfriction = { particle = -0.5 }"),
            ),
            "phase[0].effects.friction.particle",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &phase(
                    "kind = \"shear\"\n[phase.effects]\nfriction = { particle = 0.5, wall = 11.0 }",
                ),
            ),
            "phase[0].effects.friction.wall",
        ),
        (
            s(
                PACKING,
                CD,
                "",
                &phase("kind = \"compaction\"\n[phase.effects]\ngravity = { y = -inf }"),
            ),
            "phase[0].effects.gravity",
        ),
        // A damping rate must be positive, with CD and with MD.
        (
            s(
                PACKING,
                CD,
                "",
                &phase("kind = \"compaction\"\n[phase.effects]\ndamping = { rate = -1.0 }"),
            ),
            "phase[0].effects.damping.rate",
        ),
        (
            s(
                PACKING,
                MD,
                "",
                &phase("kind = \"compaction\"\n[phase.effects]\ndamping = { rate = 0.0 }"),
            ),
            "phase[0].effects.damping.rate",
        ),
        // [phase.end]
        (
            s(PACKING, CD, "", &end("max_steps = 0")),
            "phase[0].end.max_steps",
        ),
        (
            s(PACKING, CD, "", &end("vertical_strain = 0.95")),
            "phase[0].end.vertical_strain",
        ),
        (
            s(PACKING, CD, "", &end("vertical_strain = -0.1")),
            "phase[0].end.vertical_strain",
        ),
        (
            s(PACKING, CD, "", &end("kinetic_energy = 0.0")),
            "phase[0].end.kinetic_energy",
        ),
        (
            s(PACKING, CD, "", &end("packing_fraction_change = -1e-4")),
            "phase[0].end.packing_fraction_change",
        ),
        (
            s(PACKING, CD, "", &end("window = 0.0")),
            "phase[0].end.window",
        ),
    ];
    for (text, key) in &cases {
        assert_value_error(text, key);
    }
    // The message carries the value and what is allowed.
    let e = Scene::from_toml(
        &s(
            &packing("family = \"A\"\neta = 0.7\nn = 10"),
            CD,
            "",
            COMPACTION,
        ),
        "f.toml",
    )
    .unwrap_err()
    .to_string();
    for w in ["f.toml", "packing.eta", "0.7", "trimer", "0.5"] {
        assert!(e.contains(w), "'{e}' lacks '{w}'");
    }
    let e = Scene::from_toml(
        &s(PACKING, CD, "[material]\npressure = -1.0\n", COMPACTION),
        "f.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("-1") && e.contains("[1e-6, 1e6]"), "{e}");
}

#[test]
fn read_and_builtin_errors_name_what_was_asked() {
    let missing = std::env::temp_dir().join("grains-no-such-dir/none.toml");
    match Scene::from_file(&missing) {
        Err(e @ SceneError::Read { .. }) => {
            assert!(e.to_string().contains("none.toml"), "{e}")
        }
        other => panic!("expected a read error, got {other:?}"),
    }
    match Scene::builtin("nosuch") {
        Err(e @ SceneError::UnknownBuiltin(_)) => {
            let m = e.to_string();
            for w in ["nosuch", "demo", "compaction", "biaxial", "--scene"] {
                assert!(m.contains(w), "'{m}' lacks '{w}'");
            }
        }
        other => panic!("expected an unknown built-in error, got {other:?}"),
    }
    // A file that validates reports its path in errors (from_file passes it on).
    let dir = tmp_dir("read");
    let f = dir.join("neg.toml");
    std::fs::write(
        &f,
        scene_text(PACKING, CD, "[material]\npressure = -2.0\n", COMPACTION),
    )
    .unwrap();
    let e = Scene::from_file(&f).unwrap_err().to_string();
    assert!(e.contains(&f.display().to_string()) && e.contains("material.pressure"));
    std::fs::remove_dir_all(dir).ok();
}

/// `grains run` on bad input: exit 2, nothing on stdout, one `error:` line naming every
/// word of `names`, no panic.
fn assert_run_input_error(args: &[&str], names: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_grains"))
        .args(args)
        .output()
        .expect("the grains binary runs");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(2), "grains {args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stdout.trim().is_empty(), "grains {args:?} printed {stdout}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one message: {stderr:?}");
    assert!(lines[0].starts_with("error:"), "{stderr}");
    for n in names {
        assert!(stderr.contains(n), "'{stderr}' lacks '{n}'");
    }
}

#[test]
fn grains_run_with_a_bad_scene_file_exits_2_with_one_message() {
    let dir = tmp_dir("cli");
    let write = |name: &str, text: &str| {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        f.display().to_string()
    };
    let neg = write(
        "negative.toml",
        &scene_text(PACKING, CD, "[material]\npressure = -1.0\n", COMPACTION),
    );
    assert_run_input_error(
        &["run", "--scene", &neg],
        &[&neg, "material.pressure", "-1"],
    );
    let eta = write(
        "eta.toml",
        &scene_text(
            "[packing]\nfamily = \"A\"\neta = 0.9\nn = 10\n",
            CD,
            "",
            COMPACTION,
        ),
    );
    assert_run_input_error(&["run", "--scene", &eta], &[&eta, "packing.eta", "0.9"]);
    let damp = write(
        "damping.toml",
        &scene_text(
            PACKING,
            CD,
            "",
            "[[phase]]\nkind = \"compaction\"\n[phase.effects]\ndamping = { rate = 0.0 }\n",
        ),
    );
    assert_run_input_error(
        &["run", "--scene", &damp],
        &[
            &damp,
            "phase[0].effects.damping.rate",
            "0",
            "(0, 1000] 1 / t0",
        ],
    );
    let effect = write(
        "effect.toml",
        &scene_text(
            PACKING,
            CD,
            "",
            "[[phase]]\nkind = \"compaction\"\n[phase.effects]\nmagnetism = { b = 1.0 }\n",
        ),
    );
    assert_run_input_error(&["run", "--scene", &effect], &[&effect, "magnetism"]);
    let missing = write(
        "missing.toml",
        &scene_text("[packing]\nfamily = \"A\"\n", CD, "", COMPACTION),
    );
    assert_run_input_error(&["run", "--scene", &missing], &[&missing, "`n`"]);
    let typed = write(
        "typed.toml",
        &scene_text(
            "[packing]\nfamily = \"A\"\nn = \"ten\"\n",
            CD,
            "",
            COMPACTION,
        ),
    );
    assert_run_input_error(&["run", "--scene", &typed], &[&typed, "n = \"ten\""]);
    let nofile = dir.join("absent.toml").display().to_string();
    assert_run_input_error(&["run", "--scene", &nofile], &[&nofile, "cannot read"]);
    assert_run_input_error(&["run", "nosuch"], &["nosuch", "biaxial"]);
    // Overrides are validated too: η beyond the trimer's range.
    assert_run_input_error(&["run", "demo", "--eta", "0.9"], &["0.9", "0.5"]);
    std::fs::remove_dir_all(dir).ok();
}
