//! The scene file as written: plain serde structures, before any validation.
//!
//! Every table refuses unknown keys. Defaults are OpenGL's where OpenGL has one.
//! `super::validate` turns this into a [`super::Scene`].

use std::fmt;

use serde::de::{Deserializer, Error, IgnoredAny, SeqAccess, Visitor};
use serde::Deserialize;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub image: ImageFile,
    #[serde(default)]
    pub output: OutputFile,
    pub camera: CameraFile,
    #[serde(default)]
    pub shading: ShadingFile,
    #[serde(default, rename = "light")]
    pub lights: Vec<LightFile>,
    #[serde(default, rename = "material")]
    pub materials: Vec<MaterialFile>,
    #[serde(default, rename = "mesh")]
    pub meshes: Vec<MeshFile>,
    #[serde(default, rename = "sphere")]
    pub spheres: Vec<SphereFile>,
    pub depth_cue: Option<DepthCueFile>,
    #[serde(default)]
    pub depth_shading: DepthShadingFile,
}

/// `[image]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImageFile {
    pub width: i64,
    pub height: i64,
    pub samples: i64,
    pub background: Vec<f64>,
}

impl Default for ImageFile {
    fn default() -> Self {
        ImageFile {
            width: 800,
            height: 600,
            samples: 1,
            background: vec![0.0, 0.0, 0.0, 0.0],
        }
    }
}

/// `[output]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputFile {
    pub png: Option<String>,
    pub exr: Option<String>,
    pub tonemap: crate::output::Tonemap,
    pub exposure: f64,
}

impl Default for OutputFile {
    fn default() -> Self {
        OutputFile {
            png: None,
            exr: None,
            tonemap: crate::output::Tonemap::Clamp,
            exposure: 0.0,
        }
    }
}

/// `[camera]`: look-at keys, or `K`, `pose` and `convention` (checked by
/// [`crate::views::pinhole`], as a views line's).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    #[serde(rename = "type")]
    pub projection: Option<crate::camera::Projection>,
    pub position: Option<Numbers<3>>,
    pub look_at: Option<Numbers<3>>,
    pub up: Option<Numbers<3>>,
    pub fov: Option<f64>,
    pub height: Option<f64>,
    #[serde(rename = "K")]
    pub k: Option<serde_json::Value>,
    pub pose: Option<serde_json::Value>,
    pub convention: Option<serde_json::Value>,
}

/// `[shading]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShadingFile {
    pub mode: crate::Mode,
    pub model: crate::shade::SpecularModel,
    pub ambient: Vec<f64>,
    pub local_viewer: bool,
    pub two_sided: bool,
    pub separate_specular: bool,
}

impl Default for ShadingFile {
    fn default() -> Self {
        ShadingFile {
            mode: crate::Mode::Lit,
            model: crate::shade::SpecularModel::Phong,
            ambient: vec![0.2, 0.2, 0.2, 1.0],
            local_viewer: true,
            two_sided: false,
            separate_specular: false,
        }
    }
}

/// The light types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightType {
    /// Parallel light from infinitely far away.
    Directional,
    /// Light from a point, in all directions.
    Point,
    /// Light from a point, within a cone.
    Spot,
}

/// One `[[light]]`. Keys that do not apply to its type are refused by validation.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    #[serde(rename = "type")]
    pub kind: LightType,
    #[serde(default = "yes")]
    pub enabled: bool,
    pub position: Option<Numbers<3>>,
    pub direction: Option<Numbers<3>>,
    pub ambient: Option<Vec<f64>>,
    pub diffuse: Option<Vec<f64>>,
    pub specular: Option<Vec<f64>>,
    pub attenuation: Option<Numbers<3>>,
    pub cutoff: Option<f64>,
    pub exponent: Option<f64>,
}

fn yes() -> bool {
    true
}

/// The keys of a material's `back` table (unset keys inherit the front's).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialKeys {
    pub ambient: Option<Vec<f64>>,
    pub diffuse: Option<Vec<f64>>,
    pub specular: Option<Vec<f64>>,
    pub emission: Option<Vec<f64>>,
    pub shininess: Option<f64>,
}

/// One `[[material]]`: the front material's keys, and optionally the back material's.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    pub name: String,
    pub ambient: Option<Vec<f64>>,
    pub diffuse: Option<Vec<f64>>,
    pub specular: Option<Vec<f64>>,
    pub emission: Option<Vec<f64>>,
    pub shininess: Option<f64>,
    /// A diffuse texture (PNG or JPEG), like MTL's `map_Kd`.
    pub texture: Option<String>,
    pub back: Option<MaterialKeys>,
}

/// `normals = ...` of a mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Normals {
    /// The file's normals where it has them, else smooth.
    #[default]
    Auto,
    /// Area-weighted vertex normals, recomputed.
    Smooth,
    /// The face normal.
    Flat,
}

/// A scale: one factor or one per axis.
#[derive(Clone, Copy, Debug)]
pub enum Scale {
    Uniform(f64),
    Axes(Numbers<3>),
}

impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ScaleVisitor)
    }
}

struct ScaleVisitor;

impl<'de> Visitor<'de> for ScaleVisitor {
    type Value = Scale;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or an array of 3 numbers")
    }

    fn visit_f64<E: Error>(self, x: f64) -> Result<Scale, E> {
        Ok(Scale::Uniform(x))
    }

    fn visit_i64<E: Error>(self, x: i64) -> Result<Scale, E> {
        Ok(Scale::Uniform(x as f64))
    }

    fn visit_u64<E: Error>(self, x: u64) -> Result<Scale, E> {
        Ok(Scale::Uniform(x as f64))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Scale, A::Error> {
        NumbersVisitor.visit_seq(seq).map(Scale::Axes)
    }
}

/// Exactly `N` numbers (serde's `[f64; N]` lets TOML drop any elements after the `N`th).
#[derive(Clone, Copy, Debug)]
pub struct Numbers<const N: usize>(pub [f64; N]);

impl<const N: usize> Default for Numbers<N> {
    fn default() -> Self {
        Numbers([0.0; N])
    }
}

impl<'de, const N: usize> Deserialize<'de> for Numbers<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_seq(NumbersVisitor)
    }
}

struct NumbersVisitor<const N: usize>;

impl<'de, const N: usize> Visitor<'de> for NumbersVisitor<N> {
    type Value = Numbers<N>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "an array of {N} numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Numbers<N>, A::Error> {
        let mut numbers = [0.0; N];
        for (i, x) in numbers.iter_mut().enumerate() {
            *x = seq
                .next_element()?
                .ok_or_else(|| A::Error::invalid_length(i, &self))?;
        }
        let mut len = N;
        while seq.next_element::<IgnoredAny>()?.is_some() {
            len += 1;
        }
        if len > N {
            return Err(A::Error::invalid_length(len, &self));
        }
        Ok(Numbers(numbers))
    }
}

/// One `[[mesh]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshFile {
    pub file: String,
    pub material: Option<String>,
    #[serde(default)]
    pub normals: Normals,
    #[serde(default)]
    pub translate: Numbers<3>,
    #[serde(default)]
    pub rotate: Numbers<3>,
    #[serde(default = "unit_scale")]
    pub scale: Scale,
    /// Whether the file's lights (glTF `KHR_lights_punctual`) are added.
    #[serde(default = "yes")]
    pub lights: bool,
}

fn unit_scale() -> Scale {
    Scale::Uniform(1.0)
}

/// One `[[sphere]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereFile {
    pub center: Numbers<3>,
    pub radius: f64,
    pub material: Option<String>,
}

/// `[depth_cue]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthCueFile {
    #[serde(default)]
    pub mode: crate::modes::FogMode,
    pub start: Option<f64>,
    pub end: Option<f64>,
    pub density: Option<f64>,
    pub color: Option<Vec<f64>>,
    #[serde(default)]
    pub distance: crate::modes::FogDistance,
}

/// `[depth_shading]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthShadingFile {
    pub quantity: crate::modes::DepthQuantity,
    pub axis: Numbers<3>,
    pub range: Option<Numbers<2>>,
    pub colormap: crate::modes::Colormap,
}

impl Default for DepthShadingFile {
    fn default() -> Self {
        DepthShadingFile {
            quantity: crate::modes::DepthQuantity::Depth,
            axis: Numbers([0.0, 1.0, 0.0]),
            range: None,
            colormap: crate::modes::Colormap::Gray,
        }
    }
}
