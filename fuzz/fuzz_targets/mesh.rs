//! glTF, GLB, PLY and STL bytes through `raylit::Scene::load`. The input's first byte picks
//! the file name the rest is written to (`fuzz.glb`, `fuzz.gltf`, `fuzz.ply`, `fuzz.stl`,
//! by its value mod 4), so both the content sniffing and each reader are reached; the
//! scene's `normals` mode is picked by the input's length. A scene that loads is rendered
//! tiny, with the camera framing the mesh (see `common.rs`).
//!
//! `RAYLIT_FUZZ_FORMAT=glb|gltf|ply|stl` fixes the file name instead, so that one run
//! spends its time on one reader (the first byte is still taken off, so the seeds of
//! `corpus/mesh` keep their meaning).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

#[path = "common.rs"]
mod common;

const NAMES: [&str; 4] = ["fuzz.glb", "fuzz.gltf", "fuzz.ply", "fuzz.stl"];

/// The folder the files are written to, made once per process, with one scene per file
/// name and normals mode.
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("raylit-fuzz-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in NAMES {
            for normals in ["auto", "smooth", "flat"] {
                let scene = format!(
                    "[image]\nwidth = 8\nheight = 6\n\n[camera]\nposition = [0, 0, 5]\n\
                     look_at = [0, 0, 0]\n\n[[light]]\ntype = \"point\"\nposition = [1, 2, 3]\n\n\
                     [[mesh]]\nfile = \"{name}\"\nnormals = \"{normals}\"\n"
                );
                std::fs::write(dir.join(format!("{name}-{normals}.toml")), scene).unwrap();
            }
        }
        dir
    })
}

/// The file name `RAYLIT_FUZZ_FORMAT` fixes, if set.
fn fixed_name() -> Option<&'static str> {
    static NAME: OnceLock<Option<&'static str>> = OnceLock::new();
    *NAME.get_or_init(|| {
        let format = std::env::var("RAYLIT_FUZZ_FORMAT").ok()?;
        let name = NAMES.into_iter().find(|n| n.ends_with(&format!(".{format}")));
        assert!(name.is_some(), "RAYLIT_FUZZ_FORMAT={format}: not one of glb, gltf, ply, stl");
        name
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&first, body)) = data.split_first() else {
        return;
    };
    let dir = dir();
    let name = fixed_name().unwrap_or(NAMES[first as usize % 4]);
    std::fs::write(dir.join(name), body).unwrap();
    let normals = ["auto", "smooth", "flat"][data.len() % 3];
    if let Ok(mut scene) = raylit::Scene::load(dir.join(format!("{name}-{normals}.toml"))) {
        common::frame(&mut scene);
        common::render_checked(&mut scene);
    }
});
