//! Lists every scenario and sweep file under `scenarios/` for `scenario::bundled`, so the
//! binary carries them all (a new file is bundled by being there).

use std::path::{Path, PathBuf};

fn ron_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            ron_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "ron") {
            out.push(path);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    println!("cargo:rerun-if-changed=scenarios");
    let mut files = Vec::new();
    ron_files(&root.join("scenarios"), &mut files);
    let mut names: Vec<String> = files.iter().map(|p| p.strip_prefix(&root).expect("under the crate").to_string_lossy().replace('\\', "/")).collect();
    names.sort();
    let mut list = String::from("&[\n");
    for name in &names {
        list.push_str(&format!("    ({name:?}, include_str!(concat!(env!(\"CARGO_MANIFEST_DIR\"), \"/{name}\"))),\n"));
    }
    list.push(']');
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("bundled_scenarios.rs");
    std::fs::write(out, list).expect("OUT_DIR is writable");
}
