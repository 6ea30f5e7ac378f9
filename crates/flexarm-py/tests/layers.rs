//! The binding's files are layers: each file names (`crate::…`, `$crate::…`) only
//! modules declared before it. The order is the order of the `mod` lines, bottom to top:
//! `lib.rs` for the top-level layers, each folder's `mod.rs` for the files inside it; a
//! folder's `mod.rs` may name its own children (it registers them). Comments are not
//! read. A file that names a module declared after it fails this test with both names.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

/// Module path (e.g. ["plant", "reduced"]) → file, for every `.rs` file under `src/`.
fn files(dir: &Path, prefix: &[String], out: &mut Vec<(Vec<String>, PathBuf)>) {
    let mut entries: Vec<_> = fs::read_dir(dir).expect("src is readable").map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            let mut sub = prefix.to_vec();
            sub.push(name);
            files(&p, &sub, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let mut m = prefix.to_vec();
            if name != "mod" && name != "lib" {
                m.push(name);
            }
            out.push((m, p));
        }
    }
}

/// The `mod` lines of a file, in order.
fn declared(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim)
        .filter_map(|l| l.strip_prefix("pub(crate) mod ").or_else(|| l.strip_prefix("pub mod ")).or_else(|| l.strip_prefix("mod ")))
        .filter_map(|l| l.strip_suffix(';'))
        .map(str::to_string)
        .collect()
}

/// Every `crate::a::b…` path named outside comments, as its segments.
fn named(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for line in text.lines().map(str::trim).filter(|l| !l.starts_with("//")) {
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let before = rest[..i].chars().last();
            rest = &rest[i + "crate::".len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue; // e.g. `flexarm_core::` is not ours; `$crate::` is
            }
            let path: Vec<String> = rest
                .split("::")
                .map(|s| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>())
                .take_while(|s| !s.is_empty())
                .collect();
            out.push(path);
        }
    }
    out
}

#[test]
fn no_file_names_a_module_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = Vec::new();
    files(&src, &[], &mut all);
    // folder (module path) → its children in declared order
    let mut order: HashMap<Vec<String>, Vec<String>> = HashMap::new();
    for (m, p) in &all {
        let name = p.file_name().unwrap();
        if name == "mod.rs" || name == "lib.rs" {
            order.insert(m.clone(), declared(&fs::read_to_string(p).unwrap()));
        }
    }
    let mut upward = Vec::new();
    for (me, p) in &all {
        for target in named(&fs::read_to_string(p).unwrap()) {
            // The first segment where the two paths part: both must be children of the
            // same folder, the target's declared before mine.
            let common = me.iter().zip(&target).take_while(|(a, b)| a == b).count();
            if common == me.len() {
                continue; // a file naming its own items, or a folder its children
            }
            let Some(children) = order.get(&me[..common]) else { continue };
            let rank = |s: &String| children.iter().position(|c| c == s);
            match (rank(&me[common]), target.get(common).and_then(rank)) {
                (Some(mine), Some(theirs)) if theirs >= mine => upward.push(format!("{} names crate::{}", p.display(), target.join("::"))),
                (Some(_), None) if target.len() > common && order.contains_key(&target[..=common]) => {
                    upward.push(format!("{} names undeclared crate::{}", p.display(), target.join("::")))
                }
                _ => {}
            }
        }
    }
    assert!(upward.is_empty(), "imports that do not run downward:\n{}", upward.join("\n"));
}
