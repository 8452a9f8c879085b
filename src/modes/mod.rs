//! What a pixel shows ([`Mode`]) and the light-independent colouring the modes use: depth
//! cueing (OpenGL fog), depth shading and its colormaps, wireframe coverage and the
//! primitive-id colour. Nothing here traces a ray or knows the scene.

mod depth;
mod fog;
mod primid;
mod wireframe;

use serde::Deserialize;

pub use depth::{Colormap, DepthQuantity, DepthShading, Ramp};
pub use fog::{DepthCue, FogDistance, FogMode};
pub use primid::primid_color;
pub use wireframe::{sphere_coverage, triangle_coverage};

/// What a pixel shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The local illumination sum, then depth cueing.
    #[default]
    Lit,
    /// The material's diffuse colour (times its texture), then depth cueing.
    Unlit,
    /// Depth shading: intensity from depth or elevation; no light is evaluated.
    Depth,
    /// The shading normal mapped from [-1, 1] to [0, 1].
    Normals,
    /// A 2x2 mosaic of ambient, diffuse, specular and all combined.
    Components,
    /// Anti-aliased triangle edges one pixel wide over the background; sphere silhouettes.
    Wireframe,
    /// A stable colour per primitive.
    Primid,
}

impl Mode {
    /// Every mode, in the order of [`Mode::name`]'s documentation.
    pub const ALL: [Mode; 7] = [
        Mode::Lit,
        Mode::Unlit,
        Mode::Depth,
        Mode::Normals,
        Mode::Components,
        Mode::Wireframe,
        Mode::Primid,
    ];

    /// The mode's name in scene files and on the command line: `lit` … `primid`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lit => "lit",
            Mode::Unlit => "unlit",
            Mode::Depth => "depth",
            Mode::Normals => "normals",
            Mode::Components => "components",
            Mode::Wireframe => "wireframe",
            Mode::Primid => "primid",
        }
    }
}
