//! The layer order of the library, as a test: every `crate::…` path in `src/` may only
//! name a module its own module may import. The order is written here once (and shown in
//! the README); a source file that reaches upward — `solver` importing `scene`, `world`
//! importing `packing`, `draw` importing `sim` — fails the test with the file, the line
//! and the rule.
//!
//! Unit tests at the end of a file (from its `#[cfg(test)]`) may build their inputs with
//! any layer and are not read; `lib.rs` only declares the modules.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Each module and the modules it imports directly; what those import is allowed too.
const LAYERS: &[(&str, &[&str])] = &[
    ("math", &[]),
    ("limits", &["math"]),
    ("parry", &["math"]),
    ("shape", &["math", "parry"]),
    ("packing", &["shape"]),
    ("world", &["shape"]),
    ("contact", &["world"]),
    ("law", &["contact"]),
    ("effect", &["law"]),
    ("solver", &["effect", "limits"]),
    ("measure", &["contact"]),
    ("sim", &["solver", "measure", "packing"]),
    ("scene", &["sim"]),
    ("session", &["scene"]),
    ("draw", &["measure"]),
    ("render", &["draw"]),
    ("study", &["session", "render"]),
    ("app", &["study"]),
    ("ui", &["app"]),
    ("export", &["sim"]),
    ("bench", &["sim"]),
    ("peers", &["session"]),
    ("cli", &["ui", "export", "bench", "peers"]),
];

/// The modules `module` may name: itself and everything below it.
fn allowed(module: &str) -> BTreeSet<&'static str> {
    let table: BTreeMap<&str, &[&str]> = LAYERS.iter().copied().collect();
    let mut out = BTreeSet::new();
    let mut todo: Vec<&'static str> = LAYERS
        .iter()
        .filter(|(m, _)| *m == module)
        .map(|(m, _)| *m)
        .collect();
    while let Some(m) = todo.pop() {
        if out.insert(m) {
            todo.extend(table[m].iter().copied());
        }
    }
    out
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module a source file belongs to: the first component under `src/`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// The modules named by `crate::<module>` paths in a line of code (comments skipped).
fn named(line: &str) -> Vec<String> {
    let code = line.split("//").next().unwrap_or("");
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.push(name);
        }
    }
    // `use crate::{a::…, b::…}`
    if let Some(i) = code.find("use crate::{") {
        for part in code[i + "use crate::{".len()..].split(',') {
            let name: String = part
                .trim()
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.push(name);
            }
        }
    }
    out
}

/// The imports in `src` that go against the layer order, one line each.
fn violations(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    sources(src, &mut files);
    files.sort();
    let known: BTreeSet<&str> = LAYERS.iter().map(|(m, _)| *m).collect();
    let mut bad = Vec::new();
    for file in files {
        let module = module_of(src, &file);
        if module == "lib" || module == "main" {
            continue;
        }
        assert!(
            known.contains(module.as_str()),
            "{}: module `{module}` is not in the layer table of tests/integration/layering.rs",
            file.display()
        );
        let ok = allowed(&module);
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("#[cfg(test)]") {
                break;
            }
            for target in named(line) {
                if known.contains(target.as_str()) && !ok.contains(target.as_str()) {
                    bad.push(format!(
                        "{}:{}: `{module}` imports `{target}`, which sits above it (`{module}` may import only: {})",
                        file.display(),
                        i + 1,
                        ok.iter().copied().collect::<Vec<_>>().join(", ")
                    ));
                }
            }
        }
    }
    bad
}

#[test]
fn no_module_imports_a_layer_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = violations(&src);
    assert!(
        bad.is_empty(),
        "imports against the layer order:\n{}",
        bad.join("\n")
    );
}

#[test]
fn an_upward_import_is_caught() {
    let dir = std::env::temp_dir().join(format!("grains-layering-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("solver")).unwrap();
    std::fs::write(dir.join("math.rs"), "pub type Real = f64;\n").unwrap();
    std::fs::write(
        dir.join("solver/mod.rs"),
        "use crate::math::Real;\nuse crate::{effect::Effects, scene::Scene};\n#[cfg(test)]\nmod tests { use crate::cli::X; }\n",
    )
    .unwrap();
    let bad = violations(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert!(bad[0].contains("`solver` imports `scene`"), "{}", bad[0]);
}

/// parry2d-f64 (and the glam types it is built on) is named in one adapter only,
/// `src/parry.rs`, which converts its types to ours: no other source file of the
/// library may name the crate.
#[test]
fn only_the_adapter_names_parry() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let adapter = src.join("parry.rs");
    let mut bad = Vec::new();
    for file in files.iter().filter(|f| **f != adapter) {
        let text = std::fs::read_to_string(file).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if code.contains("parry2d_f64") || code.contains("glam") {
                bad.push(format!("{}:{}: {}", file.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "parry named outside src/parry.rs:\n{}",
        bad.join("\n")
    );
    let text = std::fs::read_to_string(&adapter).unwrap();
    assert!(text.contains("use parry2d_f64::"), "the adapter uses parry");
}
