//! raylit: a CPU ray caster for local illumination.
//!
//! A scene file (TOML or JSON) of OBJ meshes and analytic spheres is loaded
//! ([`Scene::load`]), a BVH is built over it and one primary ray per sample finds the
//! nearest hit ([`Renderer`]), which is shaded with OpenGL's fixed-function lighting
//! ([`shade()`]); samples land in a [`Film`] with its layers, written as EXR or PNG
//! ([`output::write_all`]).
//!
//! ```
//! let scene = raylit::Scene::load("scenes/components.toml").unwrap();
//! let film = raylit::render(&scene);
//! assert_eq!(film.color.len(), (scene.image.width * scene.image.height) as usize);
//!
//! // Frame after frame: the BVH built once, one film reused.
//! let renderer = raylit::Renderer::new(&scene, None, raylit::Precision::F32);
//! let mut frame = renderer.render(&|_| {});
//! renderer.render_into(&mut frame, &|_| {});
//! assert_eq!(frame.color, film.color);
//! ```
//!
//! The shading function needs no scene, BVH or camera:
//!
//! ```
//! use glam::Vec3;
//! use raylit::shade::{shade, Emitter, Light, LightModel, Material, SpecularModel, Viewer};
//! let material = Material::<f32> {
//!     emission: Vec3::ZERO,
//!     ambient: Vec3::splat(0.2),
//!     diffuse: Vec3::new(0.8, 0.1, 0.1),
//!     alpha: 1.0,
//!     specular: Vec3::ONE,
//!     shininess: 32.0,
//! };
//! let light = Light {
//!     emitter: Emitter::Directional { to_light: Vec3::Z },
//!     ambient: Vec3::ZERO,
//!     diffuse: Vec3::ONE,
//!     specular: Vec3::ONE,
//!     attenuation: [1.0, 0.0, 0.0],
//! };
//! let model = LightModel {
//!     ambient: Vec3::splat(0.2),
//!     viewer: Viewer::Infinite(Vec3::Z),
//!     specular_model: SpecularModel::Blinn,
//! };
//! // Light, normal and viewer aligned: full diffuse, N.H = 1.
//! let c = shade(Vec3::ZERO, Vec3::Z, &material, &[light], &model);
//! assert_eq!(c.diffuse, Vec3::new(0.8, 0.1, 0.1));
//! assert_eq!(c.specular, Vec3::ONE);
//! assert!((c.ambient - Vec3::splat(0.04)).length() < 1e-7);
//!
//! // Many points under the same lights: make them ready once (grouped four at a time).
//! let lights = raylit::shade::Lights::new(&[light], &model);
//! assert_eq!(lights.shade(Vec3::ZERO, Vec3::Z, &material, &model), c);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod accuracy;
pub mod camera;
pub mod compare;
pub mod dataset;
pub mod error;
pub mod film;
pub mod geometry;
pub mod ids;
pub mod modes;
pub mod output;
pub mod query;
pub mod real;
pub mod render;
pub mod scene;
pub mod shade;
mod simd;
pub mod texture;
pub mod views;

pub use error::{Error, Result};
pub use film::Film;
pub use render::{Mode, Precision, Renderer};
pub use scene::{MeshFormat, Scene};
pub use shade::shade;

/// Renders `scene` with the automatic BVH preset on the current rayon pool.
#[must_use]
pub fn render(scene: &Scene) -> Film {
    Renderer::new(scene, None, Precision::F32).render(&|_| {})
}
