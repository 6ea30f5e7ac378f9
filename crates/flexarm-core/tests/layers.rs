//! The core's layering (see the table in `src/lib.rs`): every `crate::` or `super::` path
//! in the library's code (not its tests or comments) names a module of the same layer or
//! one below, and inside `integrate/`, `plant/` and `sim/` the rooms are ordered the same way. A path that
//! runs upward fails with the file, the line and the two layers.

use std::path::{Path, PathBuf};

/// Top-level modules, bottom to top; modules of one entry share a layer.
const LAYERS: &[&[&str]] = &[
    &["error", "interrupt"],
    &["num"],
    &["integrate"],
    &["analysis"],
    &["plant"],
    &["control"],
    &["blocks"],
    &["sim"],
    &["optim"],
    &["scenario"],
];

/// Rooms inside a layer's folder, bottom to top (the folder's own `mod.rs` re-exports and
/// is not ranked).
const ROOMS: &[(&str, &[&[&str]])] = &[
    ("plant", &[&["interface", "params", "frames"], &["outputs", "fem"], &["reduced"], &["coupling"], &["exact"], &["kinematics"], &["dispatch"]]),
    ("sim", &[&["batch", "input", "record", "stiffness"], &["open_loop"], &["closed_loop"], &["derived"]]),
    ("integrate", &[&["system", "options", "status"], &["stepper"], &["dopri5"], &["dop853", "radau5"], &["auto"], &["driver"]]),
];

fn rank(table: &[&[&str]], name: &str) -> Option<usize> {
    table.iter().position(|layer| layer.contains(&name))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") && path.file_name().is_some_and(|n| n != "tests.rs") {
            out.push(path);
        }
    }
}

/// The crate-absolute path segments of each `crate::…` (or `$crate::…`) and `super::…`
/// in a line of code of the module at `module` (its path below the crate root).
fn crate_paths<'a>(line: &'a str, module: &[&'a str]) -> Vec<Vec<&'a str>> {
    let mut out = Vec::new();
    for (prefix, relative) in [("crate::", false), ("super::", true)] {
        let mut rest = line;
        while let Some(i) = rest.find(prefix) {
            let (before, after) = (&rest[..i], &rest[i + prefix.len()..]);
            let end = after.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).unwrap_or(after.len());
            let mut segs: Vec<&str> = after[..end].split("::").filter(|s| !s.is_empty()).collect();
            rest = &after[end..];
            if relative {
                if before.ends_with("::") || before.ends_with("super") {
                    continue; // the tail of a `super::super::` chain, counted from its head
                }
                let ups = 1 + segs.iter().take_while(|s| **s == "super").count();
                segs.retain(|s| *s != "super");
                let Some(base) = module.len().checked_sub(ups) else { continue };
                out.push(module[..base].iter().copied().chain(segs).collect());
            } else {
                out.push(segs);
            }
        }
    }
    out
}

#[test]
fn no_module_of_the_core_imports_from_a_layer_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let mut upward = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let parts: Vec<&str> = rel.iter().map(|p| p.to_str().unwrap().trim_end_matches(".rs")).collect();
        // The module's own path: a folder's mod.rs is the folder.
        let module: Vec<&str> = parts.iter().copied().filter(|p| *p != "mod").collect();
        let Some(layer) = rank(LAYERS, parts[0]) else {
            assert_eq!(parts, ["lib"], "{} is in no layer of LAYERS", rel.display());
            continue;
        };
        let room_table = ROOMS.iter().find(|(folder, _)| *folder == parts[0]).map(|r| r.1);
        let room = room_table.and_then(|t| parts.get(1).and_then(|p| rank(t, p)));
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("#[cfg(test)]") {
                break; // the file's own tests follow
            }
            if code.starts_with("//") {
                continue;
            }
            for path in crate_paths(code, &module) {
                let Some(&target) = path.first() else { continue };
                let Some(to) = rank(LAYERS, target) else { continue }; // a root re-export (FlexError, Result) or a macro
                if to > layer {
                    upward.push(format!("{}:{}: `crate::{}` ({} is above {})", rel.display(), n + 1, path.join("::"), target, parts[0]));
                } else if let (Some(table), Some(from), true) = (room_table, room, to == layer) {
                    if let Some(t) = path.get(1).and_then(|p| rank(table, p)) {
                        if t > from {
                            upward.push(format!("{}:{}: `crate::{}` (room {} is above {})", rel.display(), n + 1, path.join("::"), path[1], parts[1]));
                        }
                    }
                }
            }
        }
    }
    assert!(upward.is_empty(), "upward imports in the core:\n{}", upward.join("\n"));
}

/// Every top-level module and room of the tables exists, so a renamed folder cannot
/// silently drop out of the check.
#[test]
fn the_layer_tables_name_the_modules_that_exist() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for name in LAYERS.iter().flat_map(|l| l.iter()) {
        assert!(src.join(format!("{name}.rs")).exists() || src.join(name).join("mod.rs").exists(), "no module {name}");
    }
    for (folder, rooms) in ROOMS {
        for name in rooms.iter().flat_map(|l| l.iter()) {
            let d = src.join(folder);
            assert!(d.join(format!("{name}.rs")).exists() || d.join(name).join("mod.rs").exists(), "no room {folder}/{name}");
        }
    }
}
