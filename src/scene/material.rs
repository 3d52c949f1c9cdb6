//! Surface materials for a Whitted-style renderer.

use std::path::PathBuf;
use std::sync::Arc;

/// A decoded texture image, 8-bit RGBA, rows top to bottom.
// Eq lets `Arc<Texture>` comparisons short-cut on pointer equality.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Texture {
    /// The file it came from; `None` for embedded or generated images.
    pub path: Option<PathBuf>,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, RGBA.
    pub rgba8: Vec<u8>,
}

impl Texture {
    /// Decodes a PNG or JPEG file.
    pub fn from_file(path: PathBuf) -> Result<Self, String> {
        let decoded = image::open(&path).map_err(|error| error.to_string())?;
        Ok(Self::from_image(decoded, Some(path)))
    }

    /// Converts a decoded image to RGBA8.
    pub fn from_image(decoded: image::DynamicImage, path: Option<PathBuf>) -> Self {
        let rgba = decoded.into_rgba8();
        Self {
            path,
            width: rgba.width(),
            height: rgba.height(),
            rgba8: rgba.into_raw(),
        }
    }
}

/// How a surface reflects, transmits and emits light.
///
/// A Whitted renderer would shade a hit as
/// `emission + (1 - max(mirror) - transmission) · local(base_color · texture, specular, shininess)
/// + mirror · trace(reflected) + transmission · trace(refracted with ior)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name from the source file (or a generated one).
    pub name: String,
    /// Diffuse / base colour, linear RGB.
    pub base_color: [f32; 3],
    /// Optional colour texture, multiplied with `base_color`; shared between materials.
    pub texture: Option<Arc<Texture>>,
    /// Phong highlight colour.
    pub specular: [f32; 3],
    /// Phong exponent.
    pub shininess: f32,
    /// Mirror reflectance per channel; zero for non-mirrors.
    pub mirror: [f32; 3],
    /// Fraction of light refracted through the surface, 0..1.
    pub transmission: f32,
    /// Index of refraction used when `transmission > 0`.
    pub ior: f32,
    /// Emitted radiance, linear RGB.
    pub emission: [f32; 3],
    /// Whether back faces are shaded as front faces (otherwise only the side the geometric
    /// normal points to is lit).
    pub double_sided: bool,
}

impl Material {
    /// A plain diffuse material of the given colour.
    pub fn diffuse(name: impl Into<String>, base_color: [f32; 3]) -> Self {
        Self {
            name: name.into(),
            base_color,
            texture: None,
            specular: [0.0; 3],
            shininess: 1.0,
            mirror: [0.0; 3],
            transmission: 0.0,
            ior: 1.5,
            emission: [0.0; 3],
            double_sided: true,
        }
    }

    /// The material used where a file names none: light grey diffuse.
    pub fn fallback() -> Self {
        Self::diffuse("default", [0.8, 0.8, 0.8])
    }
}
