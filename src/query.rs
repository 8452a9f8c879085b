//! The shading query: the scene's lights, light model, camera and materials evaluated at
//! given surface points, without any ray. JSON lines in, JSON lines out.

use std::io::{BufRead, Read};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::real::{Real, Vector};
use crate::render::shading::Shading;
use crate::scene::{bytes_text, Scene};
use crate::shade::{Components, Viewer};

/// Longest input line read, in bytes without its `\n` or `\r\n`: the OBJ reader's bound.
/// A query is a few hundred bytes; holding a line of any length would be unbounded.
pub const MAX_LINE: usize = 1 << 20;

/// Reads the next line of `reader` into `line`: its text without the `\n` or `\r\n`, or the
/// message for a line that cannot be a query (then its rest is skipped, `MAX_LINE` bytes at a
/// time); `None` at the end of the input.
pub fn next_line<'l>(
    reader: &mut impl BufRead,
    line: &'l mut Vec<u8>,
) -> std::io::Result<Option<Result<&'l str, String>>> {
    line.clear();
    // Room for the bound and a `\r\n`: a line that fills it without its `\n` goes on.
    let room = MAX_LINE + 2;
    if reader.take(room as u64).read_until(b'\n', line)? == 0 {
        return Ok(None);
    }
    let long = || format!("the line is longer than {}", bytes_text(MAX_LINE as u64));
    if !line.ends_with(b"\n") && line.len() == room {
        while line.last() != Some(&b'\n') {
            line.clear();
            if reader.take(MAX_LINE as u64).read_until(b'\n', line)? == 0 {
                break;
            }
        }
        return Ok(Some(Err(long())));
    }
    let text = line.strip_suffix(b"\n").unwrap_or(line);
    let text = text.strip_suffix(b"\r").unwrap_or(text);
    if text.len() > MAX_LINE {
        return Ok(Some(Err(long())));
    }
    Ok(Some(std::str::from_utf8(text).map_err(|e| {
        format!(
            "not UTF-8 text (byte {} of the line): expected a JSON object",
            e.valid_up_to() + 1
        )
    })))
}

/// The output line for a line that is not answered: `{"error": message}`.
#[must_use]
pub fn error_line(message: &str) -> String {
    serde_json::json!({ "error": message }).to_string()
}

/// One input line.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct QueryIn {
    position: [f64; 3],
    /// Normalised by the query, unless of unit length to within a few roundings already.
    normal: [f64; 3],
    material: String,
    #[serde(default)]
    back: bool,
}

/// One output line.
#[derive(Debug, Serialize)]
struct QueryOut<R> {
    color: [R; 4],
    emission: [R; 3],
    ambient: [R; 3],
    diffuse: [R; 3],
    specular: [R; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    depth_cued: Option<[R; 4]>,
}

/// A scene prepared for shading queries in precision `R`, in coordinates relative to the
/// eye (as the renderer shades).
pub struct Shader<'a, R: Real> {
    scene: &'a Scene,
    camera: Camera,
    shading: Shading<R>,
}

impl<'a, R: Real + Serialize> Shader<'a, R> {
    /// Prepares `scene`'s enabled lights, light model and materials.
    #[must_use]
    pub fn new(scene: &'a Scene) -> Self {
        let camera = Camera::new(&scene.camera, scene.image.width, scene.image.height);
        Shader {
            scene,
            camera,
            shading: Shading::new(scene, &camera, &[]),
        }
    }

    /// Answers one JSON line: the result object, or `{"error": "..."}`.
    #[must_use]
    pub fn answer(&self, line: &str) -> String {
        match self.evaluate(line) {
            Ok(out) => serde_json::to_string(&out).expect("finite floats serialize"),
            Err(message) => error_line(&message),
        }
    }

    fn evaluate(&self, line: &str) -> Result<QueryOut<R>, String> {
        if line.trim().is_empty() {
            return Err("a blank line: expected a JSON object".into());
        }
        let q: QueryIn = serde_json::from_str(line).map_err(|e| format!("bad query: {e}"))?;
        let finite = |v: [f64; 3]| v.iter().all(|x| x.is_finite());
        if !finite(q.position) || !finite(q.normal) {
            return Err("position and normal must be finite".into());
        }
        let index = self
            .scene
            .material_index(&q.material)
            .ok_or_else(|| format!("no [[material]] is named \"{}\"", q.material))?;
        // Scaled by its largest component first, so that no length under- or overflows.
        let n = DVec3::from(q.normal);
        let scale = n.abs().max_element();
        if scale == 0.0 {
            return Err("the normal is zero".into());
        }
        // A normal of unit length to within a few roundings of `R` (the renderer's, as
        // `render --pixel` prints them) is taken as it is: normalised again it may move by a
        // unit in the last place, which a high shininess magnifies beyond 1e-6.
        let given = R::V3::of(q.normal);
        let unit = (given.length().wide() - 1.0).abs() <= 4.0 * R::epsilon().wide();
        let n = if unit {
            given
        } else {
            R::V3::of((n / scale).normalize().to_array())
        };
        let p = DVec3::from(q.position) - self.camera.eye;
        if p.length() == 0.0 && matches!(self.shading.model.viewer, Viewer::Local(_)) {
            return Err("the point is at the eye: V is undefined for a local viewer".into());
        }
        let p = R::V3::of(p.to_array());
        let (n, material) = self.shading.side(n, index as u32, q.back, None);
        let c: Components<R> = self.shading.light(p, n, &material);
        let alpha = material.alpha;
        let [r, g, b] = c.total().to_array();
        let depth_cued = self.scene.depth_cue.is_some().then(|| {
            let [r, g, b] = (self.shading)
                .fog::<R>(c.total(), p, self.shading.depth(p))
                .to_array();
            [r, g, b, alpha]
        });
        Ok(QueryOut {
            color: [r, g, b, alpha],
            emission: c.emission.to_array(),
            ambient: c.ambient.to_array(),
            diffuse: c.diffuse.to_array(),
            specular: c.specular.to_array(),
            depth_cued,
        })
    }
}
