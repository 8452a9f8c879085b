//! OBJ (and MTL) bytes through `raylit::Scene::load`. The input is the OBJ file; if it holds
//! a line `%%MTL%%`, what follows is written as `fuzz.mtl` beside it (an OBJ line
//! `mtllib fuzz.mtl` loads it) and a 2x2 PNG `tex.png` is there for `map_Kd tex.png`. The
//! scene's `normals` mode is picked by the input's length. A scene that loads is rendered
//! tiny, with the camera framing the mesh (see `common.rs`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

#[path = "common.rs"]
mod common;

const MARKER: &[u8] = b"\n%%MTL%%\n";

/// The folder the files are written to, made once per process.
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("raylit-fuzz-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A 2x2 RGB PNG.
        let png: &[u8] = &[
            0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
            0x44, 0x52, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x02, 0x08, 0x02, 0x00, 0x00,
            0x00, 0xfd, 0xd4, 0x9a, 0x73, 0x00, 0x00, 0x00, 0x12, 0x49, 0x44, 0x41, 0x54, 0x78,
            0x9c, 0x63, 0xf8, 0xcf, 0xc0, 0xc0, 0x00, 0xc2, 0x0c, 0xff, 0x41, 0x00, 0x00, 0x26,
            0xe8, 0x06, 0xfa, 0x12, 0x40, 0x5f, 0xcc, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e,
            0x44, 0xae, 0x42, 0x60, 0x82,
        ];
        std::fs::write(dir.join("tex.png"), png).unwrap();
        for (name, normals) in [("auto", "auto"), ("smooth", "smooth"), ("flat", "flat")] {
            let scene = format!(
                "[image]\nwidth = 8\nheight = 6\n\n[camera]\nposition = [0, 0, 5]\n\
                 look_at = [0, 0, 0]\n\n[[light]]\ntype = \"point\"\nposition = [1, 2, 3]\n\n\
                 [[mesh]]\nfile = \"fuzz.obj\"\nnormals = \"{normals}\"\n"
            );
            std::fs::write(dir.join(format!("{name}.toml")), scene).unwrap();
        }
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = dir();
    let (obj, mtl) = match data.windows(MARKER.len()).position(|w| w == MARKER) {
        Some(i) => (&data[..i + 1], Some(&data[i + MARKER.len()..])),
        None => (data, None),
    };
    std::fs::write(dir.join("fuzz.obj"), obj).unwrap();
    match mtl {
        Some(m) => std::fs::write(dir.join("fuzz.mtl"), m).unwrap(),
        None => {
            let _ = std::fs::remove_file(dir.join("fuzz.mtl"));
        }
    }
    let scene = ["auto", "smooth", "flat"][data.len() % 3];
    if let Ok(mut scene) = raylit::Scene::load(dir.join(format!("{scene}.toml"))) {
        common::frame(&mut scene);
        common::render_checked(&mut scene);
    }
});
