//! Geometry: world-space triangles and spheres, the BVH over both, and the surface
//! attributes at a hit (interpolated normal, UV and colour).

mod bvh;
mod bvh4;
mod intersect;
mod leaves;

pub use bvh::{Accel, BvhPreset, Hit};
pub use bvh4::PACKET;

use glam::{DVec3, Vec2, Vec3};

use crate::real::{Lanes, Real};

/// Marks a missing per-corner attribute index.
pub const NONE: u32 = u32::MAX;

/// All triangles of a scene, in world space (f64, so both precisions can use them).
#[derive(Clone, Debug, Default)]
pub struct Triangles {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Unit vertex normals (the file's, transformed, or recomputed smooth ones).
    pub normals: Vec<DVec3>,
    /// Texture coordinates (OBJ convention: v = 0 at the image's bottom).
    pub uvs: Vec<Vec2>,
    /// Linear RGB vertex colours, indexed like `positions`.
    pub colors: Vec<Vec3>,
    /// The triangles.
    pub faces: Vec<Face>,
}

/// One triangle: per-corner indices into [`Triangles`]' arrays ([`NONE`] where absent).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Face {
    /// Into `positions` (and `colors`). Counter-clockwise seen from the front.
    pub p: [u32; 3],
    /// Into `normals`, or all [`NONE`] for flat shading.
    pub n: [u32; 3],
    /// Into `uvs`, or all [`NONE`].
    pub uv: [u32; 3],
    /// Whether `colors` holds this triangle's vertex colours.
    pub colored: bool,
    /// Into the scene's materials.
    pub material: u32,
}

impl Triangles {
    /// The corners of face `f` in world space.
    #[inline]
    #[must_use]
    pub fn corners(&self, f: &Face) -> [DVec3; 3] {
        f.p.map(|i| self.positions[i as usize])
    }
}

/// An analytic sphere in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: DVec3,
    /// Radius, > 0.
    pub radius: f64,
    /// Into the scene's materials.
    pub material: u32,
}

/// What the shading needs to know about a hit, in the frame the rays were traced in, in
/// the precision they were traced in.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint<R: Real> {
    /// The hit point.
    pub p: R::V3,
    /// Unit shading normal, as the geometry gives it (not yet reversed for back faces).
    pub n: R::V3,
    /// Unit geometric normal (front side: counter-clockwise, or outward for spheres).
    pub ng: R::V3,
    /// Texture coordinates, if the triangle has them.
    pub uv: Option<Vec2>,
    /// Vertex colour, if the triangle has one.
    pub color: Option<Vec3>,
    /// Into the scene's materials.
    pub material: u32,
    /// The ray met the side `ng` points away from.
    pub back_facing: bool,
    /// Stable id of the primitive: triangle index, or `faces.len() + sphere index`.
    pub prim_id: u32,
}

/// What the lighting reads of eight [`SurfacePoint`]s, point `i` in lane `i`
/// ([`Accel::lit_points`] computes only these), in the same frame and precision.
pub struct LitPoints<R: Real> {
    /// The hit points, `[x, y, z]`.
    pub p: [R::V8; 3],
    /// Unit shading normals, `[x, y, z]`, as the geometry gives them (not yet reversed for
    /// back faces).
    pub n: [R::V8; 3],
    /// The lanes whose ray met the side the geometric normal points away from.
    pub back_facing: <R::V8 as Lanes<R>>::Mask,
    /// Vertex colours, where the triangle has them.
    pub color: [Option<Vec3>; 8],
    /// Into the scene's materials.
    pub material: [u32; 8],
}
