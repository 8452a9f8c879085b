//! Diffuse textures (`map_Kd`): decoded to linear RGBA, sampled bilinearly with repeat.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec4};

use crate::error::{Error, Result};

/// A texture in linear RGBA (sRGB-decoded from 8-bit files), row 0 at the image's top.
#[derive(Clone, Debug)]
pub struct Texture {
    /// The file it was read from.
    pub path: PathBuf,
    width: usize,
    height: usize,
    texels: Vec<Vec4>,
}

impl Texture {
    /// Reads a PNG or JPEG. 8- and 16-bit colour is taken as sRGB and decoded to linear;
    /// alpha stays linear. An image whose decoded texels would not fit in the memory
    /// available is refused before it is decoded.
    pub fn load(path: &Path) -> Result<Texture> {
        let err = |message: String| Error::Asset {
            path: path.to_path_buf(),
            message,
        };
        let meta = std::fs::metadata(path).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        })?;
        if !meta.is_file() {
            return Err(err("not a regular file".into()));
        }
        let reader = || {
            image::ImageReader::open(path)
                .and_then(|r| r.with_guessed_format())
                .map_err(|e| err(format!("cannot read texture: {e}")))
        };
        let (w, h) = reader()?
            .into_dimensions()
            .map_err(|e| err(format!("cannot read texture: {e}")))?;
        if w == 0 || h == 0 {
            return Err(err(format!("the texture is {w}x{h} texels: it has none")));
        }
        // The decoded image (up to 8 bytes a texel), its f32 RGBA copy and the texels.
        let need = w as u64 * h as u64 * (8 + 16 + 16);
        let available = crate::scene::available_memory()?;
        if need > available {
            return Err(err(format!(
                "a {w}x{h} texture needs about {} MiB of memory, but only {} MiB is available",
                need >> 20,
                available >> 20
            )));
        }
        let image = reader()?
            .decode()
            .map_err(|e| err(format!("cannot read texture: {e}")))?;
        let rgba = image.to_rgba32f();
        let (width, height) = (rgba.width() as usize, rgba.height() as usize);
        let texels = rgba
            .pixels()
            .map(|p| {
                let [r, g, b, a] = p.0;
                Vec4::new(srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b), a)
            })
            .collect();
        Ok(Texture {
            path: path.to_path_buf(),
            width,
            height,
            texels,
        })
    }

    /// A texture of `width` x `height` linear RGBA texels, row 0 at the image's top (both
    /// at least 1); `path` names where it came from.
    #[must_use]
    pub fn from_texels(path: PathBuf, width: usize, height: usize, texels: Vec<Vec4>) -> Texture {
        assert!(width > 0 && height > 0 && texels.len() == width * height);
        Texture {
            path,
            width,
            height,
            texels,
        }
    }

    /// Bilinear sample at `uv` (OBJ convention: v = 0 at the bottom), wrapping (repeat);
    /// texel centres at `((i + 0.5) / w, (j + 0.5) / h)`. A `uv` that is not finite samples
    /// `(0, 0)`.
    #[must_use]
    pub fn sample(&self, uv: Vec2) -> Vec4 {
        // Repeat: only the fraction matters, and taking it first keeps huge values finite.
        let uv = if uv.is_finite() {
            uv - uv.floor()
        } else {
            Vec2::ZERO
        };
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |i: f32, n: usize| (i as i64).rem_euclid(n as i64) as usize;
        let (xa, xb) = (wrap(x0, self.width), wrap(x0 + 1.0, self.width));
        let (ya, yb) = (wrap(y0, self.height), wrap(y0 + 1.0, self.height));
        let at = |x: usize, y: usize| self.texels[y * self.width + x];
        let top = at(xa, ya).lerp(at(xb, ya), fx);
        let bottom = at(xa, yb).lerp(at(xb, yb), fx);
        top.lerp(bottom, fy)
    }
}

/// The sRGB EOTF (IEC 61966-2-1): encoded value in 0..=1 to linear.
#[must_use]
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}
