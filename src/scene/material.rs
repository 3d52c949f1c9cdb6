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

    /// The image shrunk `2^level` times in each direction (at least 1 x 1), each texel the
    /// mean of the block it covers.
    fn reduced(&self, level: u32) -> Texture {
        let (width, height) = (self.width.max(1), self.height.max(1));
        let (w, h) = ((width >> level).max(1), (height >> level).max(1));
        let mut rgba8 = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let rows = (y * height / h)..((y + 1) * height / h);
                let columns = (x * width / w)..((x + 1) * width / w);
                let mut sum = [0u64; 4];
                for row in rows.clone() {
                    for column in columns.clone() {
                        let at = ((row * width + column) * 4) as usize;
                        for (c, s) in sum.iter_mut().enumerate() {
                            *s += u64::from(*self.rgba8.get(at + c).unwrap_or(&255));
                        }
                    }
                }
                let count = (rows.len() * columns.len()) as u64;
                rgba8.extend(sum.map(|s| ((s + count / 2) / count) as u8));
            }
        }
        Texture {
            path: self.path.clone(),
            width: w,
            height: h,
            rgba8,
        }
    }
}

/// The texels all of a scene's textures may hold together: the shading kernels read them
/// from one storage binding, and 128 MiB (WebGPU's default limit, which every device gridrt
/// runs on offers) holds 2^25 RGBA8 texels.
pub(crate) const MAX_SCENE_TEXELS: usize = 1 << 25;

/// Shrinks the largest of the materials' textures by halves until all of them together hold
/// at most `max_texels`, and says which were shrunk (`"name WxH to wxh"`).
pub(crate) fn fit_textures(materials: &mut [Material], max_texels: usize) -> Vec<String> {
    let (_, textures) = gpu_materials(materials);
    let texels = |t: &Texture, level: u32| {
        ((t.width.max(1) >> level).max(1) as usize) * ((t.height.max(1) >> level).max(1) as usize)
    };
    let mut levels = vec![0u32; textures.len()];
    loop {
        let sizes: Vec<usize> = textures
            .iter()
            .zip(&levels)
            .map(|(t, &l)| texels(t, l))
            .collect();
        if sizes.iter().sum::<usize>() <= max_texels {
            break;
        }
        // The largest one that can still shrink, the first of equals.
        let largest = (0..sizes.len())
            .filter(|&i| sizes[i] > 1)
            .max_by_key(|&i| (sizes[i], std::cmp::Reverse(i)));
        match largest {
            Some(i) => levels[i] += 1,
            None => break,
        }
    }
    let mut shrunk = Vec::new();
    for (texture, &level) in textures.iter().zip(&levels) {
        if level == 0 {
            continue;
        }
        let reduced = Arc::new(texture.reduced(level));
        shrunk.push(format!(
            "{} {}x{} to {}x{}",
            texture
                .path
                .as_ref()
                .map_or_else(|| "embedded texture".into(), |p| p.display().to_string()),
            texture.width,
            texture.height,
            reduced.width,
            reduced.height
        ));
        for material in materials.iter_mut() {
            if material
                .texture
                .as_ref()
                .is_some_and(|t| Arc::ptr_eq(t, texture))
            {
                material.texture = Some(reduced.clone());
            }
        }
    }
    shrunk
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

    /// Why the material cannot be shaded, if it cannot: a NaN or infinite value, a negative
    /// colour, reflectance or exponent, a transmission outside 0..1, or a transmissive
    /// material whose index of refraction is not positive.
    pub fn problem(&self) -> Option<&'static str> {
        let colours = [self.base_color, self.specular, self.mirror, self.emission];
        let scalars = [self.shininess, self.transmission, self.ior];
        if colours
            .iter()
            .flatten()
            .chain(&scalars)
            .any(|v| !v.is_finite())
        {
            return Some("values must be finite");
        }
        if colours.iter().flatten().any(|&c| c < 0.0) || self.shininess < 0.0 {
            return Some("colours, mirror, emission and shininess must be >= 0");
        }
        if !(0.0..=1.0).contains(&self.transmission) {
            return Some("transmission must lie in 0..1");
        }
        if self.transmission > 0.0 && self.ior <= 0.0 {
            return Some("ior must be > 0 for a transmissive material");
        }
        None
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
    fn textures_beyond_the_budget_shrink_largest_first_by_block_means() {
        let texture = |name: &str, width: u32, height: u32| {
            let rgba8 = (0..width * height)
                .flat_map(|i| [(i * 10) as u8, 0, 0, 255])
                .collect();
            Arc::new(Texture {
                path: Some(PathBuf::from(name)),
                width,
                height,
                rgba8,
            })
        };
        let (big, small) = (texture("big.png", 4, 2), texture("small.png", 2, 2));
        let mut materials = vec![
            Material::fallback(),
            Material::fallback(),
            Material::fallback(),
        ];
        materials[0].texture = Some(big.clone());
        materials[1].texture = Some(small.clone());
        materials[2].texture = Some(big);
        // 8 + 4 texels fit 12.
        assert!(fit_textures(&mut materials.clone(), 12).is_empty());
        // In 7: the 4x2 one halves to 2x1, and both its materials get it.
        let shrunk = fit_textures(&mut materials, 7);
        assert_eq!(shrunk, ["big.png 4x2 to 2x1"]);
        let reduced = materials[0].texture.clone().unwrap();
        assert!(Arc::ptr_eq(
            &reduced,
            materials[2].texture.as_ref().unwrap()
        ));
        assert!(Arc::ptr_eq(&small, materials[1].texture.as_ref().unwrap()));
        // Texels 0, 1, 4, 5 (red 0, 10, 40, 50) average to 25; 2, 3, 6, 7 to 45.
        assert_eq!(reduced.rgba8, [25, 0, 0, 255, 45, 0, 0, 255]);
    }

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
