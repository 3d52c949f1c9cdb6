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

    /// Whether a hit on it may spawn secondary rays: some mirror channel or the
    /// transmission is above zero (or NaN, which the GPU's clamp may not zero), as
    /// `may_spawn_children` in `shaders/shared/bounce.wgsl` decides per hit.
    pub fn spawns_secondary_rays(&self) -> bool {
        self.mirror
            .iter()
            .chain([&self.transmission])
            .any(|c| *c > 0.0 || c.is_nan())
    }
}

/// A material as the GPU reads it: 80 bytes, laid out like the WGSL struct
/// `{ base_color: vec3<f32>, texture: u32, specular: vec3<f32>, shininess: f32,
/// mirror: vec3<f32>, transmission: f32, emission: vec3<f32>, ior: f32, double_sided: u32,
/// _padding0: u32, _padding1: u32, _padding2: u32 }`.
#[repr(C)]
#[derive(Debug, Default, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuMaterial {
    /// Diffuse / base colour.
    pub base_color: [f32; 3],
    /// Index into the texture list returned with it, or [`GpuMaterial::NO_TEXTURE`].
    pub texture: u32,
    /// Phong highlight colour.
    pub specular: [f32; 3],
    /// Phong exponent.
    pub shininess: f32,
    /// Mirror reflectance.
    pub mirror: [f32; 3],
    /// Refracted fraction.
    pub transmission: f32,
    /// Emitted radiance.
    pub emission: [f32; 3],
    /// Index of refraction.
    pub ior: f32,
    /// 1 when back faces are shaded like front faces.
    pub double_sided: u32,
    /// Rounds the struct to WGSL's 16-byte alignment; always zero.
    pub _padding: [u32; 3],
}

impl GpuMaterial {
    /// `texture` value of an untextured material.
    pub const NO_TEXTURE: u32 = u32::MAX;
}

/// The GPU forms of `materials` and the distinct textures they use (shared textures appear
/// once; `GpuMaterial::texture` indexes this list).
pub fn gpu_materials(materials: &[Material]) -> (Vec<GpuMaterial>, Vec<Arc<Texture>>) {
    let mut textures: Vec<Arc<Texture>> = Vec::new();
    let gpu = materials
        .iter()
        .map(|material| {
            let texture = material
                .texture
                .as_ref()
                .map_or(GpuMaterial::NO_TEXTURE, |texture| {
                    let index = textures
                        .iter()
                        .position(|known| Arc::ptr_eq(known, texture))
                        .unwrap_or_else(|| {
                            textures.push(texture.clone());
                            textures.len() - 1
                        });
                    index as u32
                });
            GpuMaterial {
                base_color: material.base_color,
                texture,
                specular: material.specular,
                shininess: material.shininess,
                mirror: material.mirror,
                transmission: material.transmission,
                emission: material.emission,
                ior: material.ior,
                double_sided: material.double_sided as u32,
                _padding: [0; 3],
            }
        })
        .collect();
    (gpu, textures)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_materials_share_textures_and_have_the_documented_size() {
        assert_eq!(std::mem::size_of::<GpuMaterial>(), 80);
        assert_eq!(std::mem::offset_of!(GpuMaterial, double_sided), 64);
        let texture = Arc::new(Texture {
            path: None,
            width: 1,
            height: 1,
            rgba8: vec![1, 2, 3, 4],
        });
        let textured = |name: &str| Material {
            texture: Some(texture.clone()),
            ..Material::diffuse(name, [1.0; 3])
        };
        let materials = [textured("a"), Material::fallback(), textured("b")];
        let (gpu, textures) = gpu_materials(&materials);
        assert_eq!(textures.len(), 1);
        assert_eq!(
            [gpu[0].texture, gpu[1].texture, gpu[2].texture],
            [0, GpuMaterial::NO_TEXTURE, 0]
        );
        assert_eq!(gpu[1].double_sided, 1);
    }
}
