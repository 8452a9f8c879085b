//! `raylit shade` at the hit point, normal and material that `raylit render --pixel`
//! prints gives that pixel's colour in a one-sample render: the renderer and the shading
//! query share the steps around the lighting sum (the side seen, colour material, fog) and
//! sum the lights in one order. On every bundled scene that lights its hits.

mod common;

use common::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Image size the scenes are rendered at (small, the same for the render and the probes).
const SIZE: [u32; 2] = [96, 72];

/// The bundled scenes in `lit` mode whose materials have no texture: the query takes no
/// texture coordinates, so a textured hit's colour is not its lighting sum alone.
fn lit_scenes() -> Vec<(PathBuf, toml::Table)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut scenes: Vec<(PathBuf, toml::Table)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let table: toml::Table = text.parse().unwrap();
            (p, table)
        })
        .filter(|(_, t)| {
            let mode = t
                .get("shading")
                .and_then(|s| s.get("mode"))
                .and_then(|m| m.as_str());
            mode.unwrap_or("lit") == "lit"
        })
        // The query takes no texture coordinates and no vertex colours: scenes whose
        // meshes bring either (a texture, `COLOR_0`, PLY colours) are left out.
        .filter(|(p, _)| {
            let scene = raylit::Scene::load(p).unwrap();
            scene.textures.is_empty() && scene.triangles.colors.is_empty()
        })
        .collect();
    scenes.sort_by(|a, b| a.0.cmp(&b.0));
    scenes
}

/// The `[...]` numbers after `label` on the line of `--pixel`'s output that starts with it.
fn numbers_after<T: std::str::FromStr>(stdout: &str, label: &str) -> Vec<T>
where
    T::Err: std::fmt::Debug,
{
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with(label) || l.contains(label))
        .unwrap_or_else(|| panic!("no {label:?} in:\n{stdout}"));
    let rest = &line[line.find(label).unwrap() + label.len()..];
    let inner = &rest[rest.find('[').unwrap() + 1..rest.find(']').unwrap()];
    inner
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect()
}

/// What `--pixel X,Y` prints of a hit, as a `raylit shade` query; `None` for a miss.
fn probe_query(scene: &Path, size: &[String], [x, y]: [u32; 2], two_sided: bool) -> Option<Value> {
    let out = run(raylit().arg("render").arg(scene).args(size).args([
        "--samples",
        "1",
        "--quiet",
        "--pixel",
        &format!("{x},{y}"),
    ]));
    assert_success(&out);
    let stdout = String::from_utf8(out.stdout).unwrap();
    if stdout.contains("no hit") {
        return None;
    }
    let position: Vec<f64> = numbers_after(&stdout, " at ");
    // The normal printed is the side seen's (reversed on a back face under two-sided
    // lighting); the query takes the surface's and reverses it itself.
    let normal: Vec<f32> = numbers_after(&stdout, "normal");
    let back = stdout.contains(", back face");
    let sign = if back && two_sided { -1.0 } else { 1.0 };
    let normal: Vec<f64> = normal.iter().map(|&c| sign * f64::from(c)).collect();
    let material_line = stdout.lines().find(|l| l.contains("material")).unwrap();
    let material = material_line.split('"').nth(1).unwrap();
    Some(json!({
        "position": position,
        "normal": normal,
        "material": material,
        "back": back,
    }))
}

#[test]
fn shade_at_a_pixels_hit_gives_the_pixels_colour() {
    let scenes = lit_scenes();
    assert!(
        scenes.len() >= 5,
        "the bundled lit scenes: {:?}",
        scenes.iter().map(|s| &s.0).collect::<Vec<_>>()
    );
    let dir = tempfile::tempdir().unwrap();
    let size: Vec<String> = [
        "--width",
        &SIZE[0].to_string(),
        "--height",
        &SIZE[1].to_string(),
    ]
    .map(String::from)
    .to_vec();
    for (scene, table) in &scenes {
        let two_sided = table
            .get("shading")
            .and_then(|s| s.get("two_sided"))
            .and_then(|b| b.as_bool())
            .unwrap_or(false);
        let exr_path = dir.path().join("one.exr");
        assert_success(&run(raylit()
            .arg("render")
            .arg(scene)
            .args(&size)
            .args(["--samples", "1", "--quiet", "-o"])
            .arg(&exr_path)));
        let exr = Exr::read(&exr_path);
        // A grid of pixels over the image; those that hit are checked.
        let mut checked = 0;
        for j in 1..6 {
            for i in 1..6 {
                let pixel = [i * SIZE[0] / 6, j * SIZE[1] / 6];
                let Some(query) = probe_query(scene, &size, pixel, two_sided) else {
                    continue;
                };
                let answer = &shade_lines(scene, "f32", &format!("{query}\n"))[0];
                let answer: Value = serde_json::from_str(answer).unwrap();
                let key = if answer.get("depth_cued").is_some() {
                    "depth_cued"
                } else {
                    "color"
                };
                let shaded: Vec<f64> = (answer[key].as_array())
                    .unwrap_or_else(|| panic!("{}: no {key} in {answer}", scene.display()))
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                let [x, y] = pixel.map(|c| c as usize);
                for (k, channel) in ["R", "G", "B", "A"].into_iter().enumerate() {
                    let rendered = f64::from(exr.at(channel, x, y));
                    assert!(
                        (shaded[k] - rendered).abs() <= 1e-6,
                        "{} pixel ({x}, {y}) {channel}: shade {} against render {rendered}\n\
                         query {query}\nanswer {answer}",
                        scene.display(),
                        shaded[k]
                    );
                }
                checked += 1;
            }
        }
        assert!(
            checked >= 5,
            "{}: only {checked} pixels of the grid hit",
            scene.display()
        );
    }
}
