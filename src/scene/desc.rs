//! The validated scene: settings, materials and world-space geometry, every value checked
//! and every default filled in.

use std::path::PathBuf;

use super::LightDesc;
use crate::camera::CameraDesc;
use crate::geometry::{Sphere, Triangles};
use crate::modes::{DepthCue, DepthShading};
use crate::output::Tonemap;
use crate::real::{Real, Vector};
use crate::shade::{self, SpecularModel};
use crate::texture::Texture;
use crate::Mode;

/// A loaded, validated scene: settings plus world-space geometry.
#[derive(Debug)]
pub struct Scene {
    /// The scene file, as given.
    pub path: PathBuf,
    /// `[image]`.
    pub image: ImageDesc,
    /// `[output]`.
    pub output: OutputDesc,
    /// `[camera]`.
    pub camera: CameraDesc,
    /// `[shading]`.
    pub shading: ShadingDesc,
    /// Every `[[light]]`, enabled or not, in file order.
    pub lights: Vec<LightDesc>,
    /// The scene's `[[material]]`s in file order, then the MTL materials of each mesh.
    pub materials: Vec<MaterialDesc>,
    /// Diffuse textures, indexed by [`MaterialDesc::texture`].
    pub textures: Vec<Texture>,
    /// All mesh triangles, in world space.
    pub triangles: Triangles,
    /// All analytic spheres, in world space.
    pub spheres: Vec<Sphere>,
    /// `[depth_cue]`, if present.
    pub depth_cue: Option<DepthCue>,
    /// `[depth_shading]`.
    pub depth_shading: DepthShading,
    /// Things that were odd but not fatal (missing MTL, skipped degenerate faces, ...).
    pub warnings: Vec<String>,
}

/// `[image]`: size in pixels, samples per pixel, background RGBA (linear).
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc {
    /// Width in pixels, 1..=32768.
    pub width: u32,
    /// Height in pixels, 1..=32768.
    pub height: u32,
    /// Samples per pixel, 1..=4096.
    pub samples: u32,
    /// RGBA where no surface is hit.
    pub background: [f32; 4],
}

/// `[output]`.
#[derive(Clone, Debug)]
pub struct OutputDesc {
    /// PNG path, resolved against the scene file's folder.
    pub png: Option<PathBuf>,
    /// EXR path, resolved against the scene file's folder.
    pub exr: Option<PathBuf>,
    /// The PNG tone map.
    pub tonemap: Tonemap,
    /// Exposure in stops, applied before tone mapping.
    pub exposure: f64,
}

/// `[shading]`.
#[derive(Clone, Copy, Debug)]
pub struct ShadingDesc {
    /// The render mode.
    pub mode: Mode,
    /// Phong or Blinn.
    pub model: SpecularModel,
    /// Global ambient `a_cs`, RGBA.
    pub ambient: [f64; 4],
    /// `V = normalize(E - P)` when true, else the reverse view direction.
    pub local_viewer: bool,
    /// Back faces get the back material and the reversed normal.
    pub two_sided: bool,
    /// Specular is added after texturing.
    pub separate_specular: bool,
}

/// The values of one side of a material; linear RGB, OpenGL's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialValues {
    /// `e_cm`.
    pub emission: [f64; 3],
    /// `a_cm`.
    pub ambient: [f64; 3],
    /// `d_cm` and alpha.
    pub diffuse: [f64; 4],
    /// `s_cm`.
    pub specular: [f64; 3],
    /// `n`, >= 0.
    pub shininess: f64,
}

impl Default for MaterialValues {
    fn default() -> Self {
        MaterialValues {
            emission: [0.0; 3],
            ambient: [0.2, 0.2, 0.2],
            diffuse: [0.8, 0.8, 0.8, 1.0],
            specular: [0.0; 3],
            shininess: 0.0,
        }
    }
}

impl MaterialValues {
    /// The material as the shading kernel takes it, in precision `R`.
    #[must_use]
    pub fn to_material<R: Real>(&self) -> shade::Material<R> {
        let [r, g, b, a] = self.diffuse;
        shade::Material {
            emission: R::V3::of(self.emission),
            ambient: R::V3::of(self.ambient),
            diffuse: R::V3::of([r, g, b]),
            alpha: R::of(a),
            specular: R::V3::of(self.specular),
            shininess: R::of(self.shininess),
        }
    }
}

/// A named material with its front and back sides.
#[derive(Clone, Debug)]
pub struct MaterialDesc {
    /// The name (unique among the scene's `[[material]]`s; MTL names may repeat).
    pub name: String,
    /// The front side.
    pub front: MaterialValues,
    /// The back side (two-sided lighting); the front's values where not given.
    pub back: MaterialValues,
    /// Index into [`Scene::textures`] of the diffuse texture (`map_Kd`).
    pub texture: Option<usize>,
    /// `map_Kd`'s `-s` and `-o`: the texture is read at `uv * scale + offset`; `None`: at
    /// `uv`.
    pub uv_transform: Option<[glam::Vec2; 2]>,
}

impl Scene {
    /// The enabled lights, in precision `R`.
    #[must_use]
    pub fn enabled_lights<R: Real>(&self) -> Vec<shade::Light<R>> {
        self.lights
            .iter()
            .filter(|l| l.enabled)
            .map(LightDesc::to_light)
            .collect()
    }

    /// Index of the scene material called `name` (MTL materials are not searched).
    #[must_use]
    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }
}

/// Index of the OpenGL default material, appended on first use.
pub(crate) fn default_material(materials: &mut Vec<MaterialDesc>) -> u32 {
    const NAME: &str = "(default)";
    if let Some(i) = materials.iter().position(|m| m.name == NAME) {
        return i as u32;
    }
    materials.push(MaterialDesc {
        name: NAME.to_string(),
        front: MaterialValues::default(),
        back: MaterialValues::default(),
        texture: None,
        uv_transform: None,
    });
    (materials.len() - 1) as u32
}
