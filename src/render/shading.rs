//! The shading pass (`shaders/shade.wgsl`), checked against closed forms in
//! `tests/shading.rs`.

use std::collections::hash_map::{Entry, HashMap};
use std::sync::Arc;

use crate::camera_grid::gpu::{GpuCamera, GpuCameraGrid, PixelDispatch, PROJECTION_PINHOLE};
use crate::camera_grid::GridDims;
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};
use crate::scene::{gpu_materials, GpuLight, GpuMaterial, Light, Material, Texture};

crate::gpu_struct! {
    /// Per-frame parameters of `shaders/shade.wgsl`.
    pub struct ShadeParams {
        pub background: [f32; 3],
        pub light_count: u32,
        pub ambient: [f32; 3],
        pub exposure: f32,
        pub triangle_count: u32,
        pub material_count: u32,
        pub texture_count: u32,
        pub vertex_count: u32,
        pub bounces: u32,
        /// The camera grid's tiles, where its occupied and empty tiles are shaded apart
        /// ([`Shading::set_tiles`]).
        pub tile_count: u32,
        pub _pad0: u32,
        pub _pad1: u32,
    }
}

/// Lights a frame may have for the shading pass to read them from its uniform table
/// (`light_table` in `shaders/shade.wgsl`) rather than from the storage buffer.
pub const LIGHT_TABLE_CAPACITY: usize = 4;

/// What `shaders/shade.wgsl` is compiled for: its `override` constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct ShadeCase {
    write_radiance: bool,
    write_normals: bool,
    spawns: bool,
    textured: bool,
    /// Whether any vertex has a nonzero normal (else the kernel skips the vertex normals).
    smooth_normals: bool,
    /// The light count when the uniform table holds every light, else 0.
    table_lights: u32,
    /// The camera grid's tile side where its occupied and empty tiles are shaded apart
    /// ([`Shading::set_tiles`]), else 0 (every pixel alike).
    tile_size: u32,
}

impl ShadeCase {
    fn constants(&self) -> [(&'static str, f64); 7] {
        [
            ("TILE_SIZE", f64::from(self.tile_size.max(1))),
            ("WRITE_RADIANCE", f64::from(u8::from(self.write_radiance))),
            ("WRITE_NORMALS", f64::from(u8::from(self.write_normals))),
            ("SPAWNS", f64::from(u8::from(self.spawns))),
            ("TEXTURED", f64::from(u8::from(self.textured))),
            ("SMOOTH_NORMALS", f64::from(u8::from(self.smooth_normals))),
            ("TABLE_LIGHTS", f64::from(self.table_lights)),
        ]
    }
}

crate::gpu_struct! {
    /// Where one texture's texels start in the packed texel buffer.
    pub struct TextureInfo {
        pub offset: u32,
        pub width: u32,
        pub height: u32,
        pub _pad: u32,
    }
}

/// Lighting constants of the shading pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadingOptions {
    /// Linear radiance of rays that hit nothing.
    pub background: [f32; 3],
    /// Ambient irradiance term, multiplied by the albedo.
    pub ambient: [f32; 3],
    /// Scale applied to radiance before tonemapping.
    pub exposure: f32,
    /// Scale applied to every light's intensity.
    pub light_scale: f32,
}

impl ShadingOptions {
    /// Why these constants cannot shade a frame, if they cannot: a NaN, infinite or negative
    /// colour or scale would turn every pixel into garbage without a word.
    pub fn problem(&self) -> Option<&'static str> {
        let colours = self.background.iter().chain(&self.ambient);
        colours
            .chain([&self.exposure, &self.light_scale])
            .any(|v| !(v.is_finite() && *v >= 0.0))
            .then_some("background, ambient, exposure and light_scale must be finite and >= 0")
    }
}

impl Default for ShadingOptions {
    fn default() -> Self {
        ShadingOptions {
            background: [0.02, 0.02, 0.03],
            ambient: [0.03, 0.03, 0.03],
            exposure: 1.0,
            light_scale: 1.0,
        }
    }
}

/// The smallest camera-grid tile whose occupied tiles [`Shading::set_tiles`] shades alone:
/// smaller tiles would give workgroups of fewer invocations than a SIMD step has lanes.
pub const MIN_SHADED_TILE_SIZE: u32 = 4;

/// The pipelines of one case: `shade` over every pixel, and with the camera grid's tiles
/// `shade_misses` over its empty tiles and `shade_tiles` over its occupied ones (the grid
/// dispatches either the first or the other two); with their bind groups.
struct ShadeKernels {
    kernels: Vec<Kernel>,
    bind_groups: BindGroupCache,
}

/// Buffers and kernels of the shading pass.
pub struct Shading {
    /// The pipelines of each case met so far.
    kernels: HashMap<ShadeCase, ShadeKernels>,
    /// The case the last upload compiled, which `record` runs (none before the first).
    case: Option<ShadeCase>,
    params: wgpu::Buffer,
    camera: wgpu::Buffer,
    materials: wgpu::Buffer,
    lights: wgpu::Buffer,
    light_capacity: usize,
    light_table: wgpu::Buffer,
    textures: wgpu::Buffer,
    texels: wgpu::Buffer,
    radiance: wgpu::Buffer,
    rgba8: wgpu::Buffer,
    normals: wgpu::Buffer,
    counts: ShadeParams,
    write_radiance: bool,
    write_normals: bool,
    textured: bool,
    /// The camera grid's tile side and tiles, when its occupied and empty tiles are shaded
    /// apart.
    tiles: Option<(u32, GridDims)>,
    width: u32,
    height: u32,
}

impl Shading {
    /// Output buffers for `width x height` pixels.
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> GpuResult<Self> {
        let pixels = u64::from(width) * u64::from(height);
        let none = wgpu::BufferUsages::empty();
        Ok(Shading {
            kernels: HashMap::new(),
            case: None,
            params: gpu.uniform("shade params", &ShadeParams::default()),
            camera: gpu.uniform("camera", &GpuCamera::default()),
            materials: gpu.upload("materials", &[GpuMaterial::default()], none)?,
            lights: gpu.upload("lights", &[GpuLight::default()], none)?,
            light_capacity: 1,
            light_table: gpu.uniform("light table", &[GpuLight::default(); LIGHT_TABLE_CAPACITY]),
            textures: gpu.upload("textures", &[TextureInfo::default()], none)?,
            texels: gpu.storage_buffer("texels", 4, none)?,
            radiance: gpu.storage_buffer("radiance", 16 * pixels, none)?,
            rgba8: gpu.storage_buffer("rgba8", 4 * pixels, none)?,
            normals: gpu.storage_buffer("normal aov", 16 * pixels, none)?,
            counts: ShadeParams::default(),
            // Every output until the renderer says which its frames read.
            write_radiance: true,
            write_normals: true,
            textured: false,
            tiles: None,
            width,
            height,
        })
    }

    /// Uploads materials and their textures; call when the scene changes.
    pub fn upload_materials(&mut self, gpu: &Gpu, materials: &[Material]) -> GpuResult<()> {
        let (gpu_list, textures) = gpu_materials(materials);
        let none = wgpu::BufferUsages::empty();
        if !gpu_list.is_empty() {
            self.materials = gpu.upload("materials", &gpu_list, none)?;
        }
        let (infos, texels) = pack_textures(&textures);
        if !infos.is_empty() {
            self.textures = gpu.upload("textures", &infos, none)?;
            self.texels = gpu.upload("texels", &texels, none)?;
        }
        self.counts.material_count = gpu_list.len() as u32;
        self.counts.texture_count = infos.len() as u32;
        self.textured = !infos.is_empty();
        Ok(())
    }

    /// Sets how many bounces later frames trace: hits shallower than that are shaded with
    /// their local term weighted by what their mirror and transmission leave
    /// (`shaders/shared/surface.wgsl`).
    pub fn set_bounces(&mut self, bounces: u32) {
        self.counts.bounces = bounces;
    }

    /// Sets whether later frames write the linear radiance and the shading normals besides
    /// the RGBA8 image (the renderer asks for the radiance when it is read back or the frame
    /// bounces, for the normals when the AOVs are read back): skipping both saves 32 bytes a
    /// pixel, about a quarter of the pass's time at 1024x1024 on lavapipe.
    pub fn set_outputs(&mut self, radiance: bool, normals: bool) {
        self.write_radiance = radiance;
        self.write_normals = normals;
    }

    /// Shades, from the next upload on, as the camera grid chooses each frame
    /// (`Some((tile_size, dims))`, for tiles of at least `MIN_SHADED_TILE_SIZE` (4) pixels a
    /// side; smaller ones shade every pixel): where a quarter of its tiles or more hold no
    /// pairs, its tiles with pairs through the whole kernel and the others, all misses, as
    /// misses, else every pixel alike (`GpuCameraGrid::pixel_dispatch`); or every pixel alike
    /// (`None`). The same outputs, fewer pixels through the whole kernel
    /// (`shaders/shade.wgsl`). With tiles, [`Shading::record`] takes the grid that traced the
    /// frame.
    pub fn set_tiles(&mut self, tiles: Option<(u32, GridDims)>) {
        self.tiles = tiles.filter(|&(size, _)| size >= MIN_SHADED_TILE_SIZE);
    }

    /// The parameter uniform (`ShadeParams`) of the last upload.
    pub fn params(&self) -> &wgpu::Buffer {
        &self.params
    }

    /// The frame's camera uniform.
    pub fn camera(&self) -> &wgpu::Buffer {
        &self.camera
    }

    /// The materials (`GpuMaterial` per material).
    pub fn materials(&self) -> &wgpu::Buffer {
        &self.materials
    }

    /// The frame's lights (`GpuLight`, scaled).
    pub fn lights(&self) -> &wgpu::Buffer {
        &self.lights
    }

    /// The textures' `TextureInfo` and their packed texels.
    pub fn textures(&self) -> (&wgpu::Buffer, &wgpu::Buffer) {
        (&self.textures, &self.texels)
    }

    /// Uploads the frame's camera (the primary grid's, a pinhole) and lights, and compiles the
    /// shading kernel for what is now known of the frames (first use of a case only).
    pub fn upload_frame(
        &mut self,
        gpu: &Gpu,
        camera: &GpuCamera,
        lights: &[Light],
        options: &ShadingOptions,
        geometry: &FrameSetup,
    ) -> GpuResult<()> {
        if (camera.width, camera.height) != (self.width, self.height) {
            return Err(GpuError::InvalidArgument(format!(
                "camera is {}x{} but the shading pass was made for {}x{}",
                camera.width, camera.height, self.width, self.height
            )));
        }
        if camera.projection_kind != PROJECTION_PINHOLE {
            return Err(GpuError::InvalidArgument(
                "the shading pass shades a pinhole camera's pixels".into(),
            ));
        }
        let gpu_lights: Vec<GpuLight> = lights
            .iter()
            .map(|light| GpuLight {
                intensity: light.intensity * options.light_scale,
                ..light.to_gpu()
            })
            .collect();
        if gpu_lights.len() > self.light_capacity {
            self.lights = gpu.upload("lights", &gpu_lights, wgpu::BufferUsages::empty())?;
            self.light_capacity = gpu_lights.len();
        } else if !gpu_lights.is_empty() {
            gpu.queue
                .write_buffer(&self.lights, 0, bytemuck::cast_slice(&gpu_lights));
        }
        let table_lights = if gpu_lights.len() <= LIGHT_TABLE_CAPACITY {
            let mut table = [GpuLight::default(); LIGHT_TABLE_CAPACITY];
            table[..gpu_lights.len()].copy_from_slice(&gpu_lights);
            gpu.queue
                .write_buffer(&self.light_table, 0, bytemuck::cast_slice(&table));
            gpu_lights.len() as u32
        } else {
            0
        };
        let case = ShadeCase {
            write_radiance: self.write_radiance,
            write_normals: self.write_normals,
            spawns: self.counts.bounces > 0,
            textured: self.textured,
            smooth_normals: geometry.has_vertex_normals(),
            table_lights,
            tile_size: self.tiles.map_or(0, |(size, _)| size),
        };
        if let Entry::Vacant(entry) = self.kernels.entry(case) {
            let entries: &[&str] = if case.tile_size == 0 {
                &["shade"]
            } else {
                &["shade", "shade_misses", "shade_tiles"]
            };
            let kernels = entries
                .iter()
                .map(|e| Kernel::new(gpu, "shade.wgsl", e, &case.constants()))
                .collect::<GpuResult<Vec<_>>>()?;
            entry.insert(ShadeKernels {
                kernels,
                bind_groups: BindGroupCache::new(),
            });
        }
        self.case = Some(case);
        self.counts = ShadeParams {
            background: options.background,
            light_count: gpu_lights.len() as u32,
            ambient: options.ambient,
            exposure: options.exposure,
            triangle_count: geometry.triangle_count(),
            vertex_count: geometry.vertex_count(),
            tile_count: self
                .tiles
                .map_or(0, |(_, dims)| dims.tiles_x * dims.tiles_y),
            ..self.counts
        };
        gpu.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&self.counts));
        gpu.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(camera));
        Ok(())
    }

    /// Records the shading of `hits` (one `RayHit` per pixel) under the lights whose bits
    /// `shadow_mask` sets (`crate::shadow::Shadows::shadow_mask`); with tiles
    /// ([`Shading::set_tiles`]), `grid` is the camera grid that traced `hits` this frame.
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        hits: &wgpu::Buffer,
        shadow_mask: &wgpu::Buffer,
        geometry: &FrameSetup,
        grid: Option<&GpuCameraGrid>,
    ) -> GpuResult<()> {
        let (case, kernels) = self
            .case
            .and_then(|case| Some((case, self.kernels.get(&case)?)))
            .ok_or_else(|| {
                GpuError::InvalidArgument("shading recorded before its first upload_frame".into())
            })?;
        let occupied = match (case.tile_size, grid) {
            (0, _) => None,
            (_, Some(grid)) => Some(grid),
            (_, None) => {
                return Err(GpuError::InvalidArgument(
                    "shading by tiles recorded without the camera grid".into(),
                ))
            }
        };
        let mut buffers = vec![
            ("params", &self.params),
            ("camera", &self.camera),
            ("hits", hits),
            ("triangles", geometry.triangles()),
            ("uvs", geometry.uvs()),
            ("normals", geometry.normals()),
            ("positions", geometry.positions()),
            ("materials", &self.materials),
            ("lights", &self.lights),
            ("textures", &self.textures),
            ("texels", &self.texels),
            ("radiance_out", &self.radiance),
            ("rgba8_out", &self.rgba8),
            ("normal_out", &self.normals),
            ("shadow_mask", shadow_mask),
            ("light_table", &self.light_table),
        ];
        if let Some(grid) = occupied {
            buffers.push(("tile_lists", grid.tile_lists()));
            // Not bound: the dispatch arguments, in the key in case they are reallocated.
            buffers.push((
                "pixel_dispatch",
                grid.pixel_dispatch(PixelDispatch::WholeImage).0,
            ));
        }
        // Rebound only when a buffer was reallocated (scene change, growth).
        let key: Vec<&wgpu::Buffer> = buffers.iter().map(|(_, b)| *b).collect();
        let bind = |kernel: &Kernel| kernel.bind_used(gpu, &buffers);
        let pixel_groups = [self.width.div_ceil(8), self.height.div_ceil(8), 1];
        kernels.bind_groups.with_groups(
            &key,
            || kernels.kernels.iter().map(bind).collect(),
            |groups| {
                match occupied {
                    None => kernels.kernels[0].dispatch_grid(pass, &groups[0], pixel_groups),
                    // The grid chose per frame: the whole image, or its empty tiles as
                    // misses first (`shade_tiles` overwrites what they reach past theirs)
                    // and then its occupied tiles; the other parts are empty dispatches.
                    Some(grid) => {
                        for (i, part) in [
                            PixelDispatch::WholeImage,
                            PixelDispatch::EmptyTiles,
                            PixelDispatch::OccupiedTiles,
                        ]
                        .into_iter()
                        .enumerate()
                        {
                            let (args, offset) = grid.pixel_dispatch(part);
                            kernels.kernels[i].dispatch_indirect(pass, &groups[i], args, offset);
                        }
                    }
                }
                Ok(())
            },
        )
    }

    /// `vec4<f32>` linear radiance per pixel (written when [`Shading::set_outputs`] asks).
    pub fn radiance(&self) -> &wgpu::Buffer {
        &self.radiance
    }

    /// `vec4<f32>` shading normal per pixel, zero for a miss (written when
    /// [`Shading::set_outputs`] asks).
    pub fn normals(&self) -> &wgpu::Buffer {
        &self.normals
    }

    /// Packed RGBA8 sRGB per pixel.
    pub fn rgba8(&self) -> &wgpu::Buffer {
        &self.rgba8
    }
}

/// Every texture's RGBA8 texels in one u32 array, with where each starts.
fn pack_textures(textures: &[Arc<Texture>]) -> (Vec<TextureInfo>, Vec<u32>) {
    let mut infos = Vec::with_capacity(textures.len());
    let mut texels = Vec::new();
    for texture in textures {
        infos.push(TextureInfo {
            offset: texels.len() as u32,
            width: texture.width.max(1),
            height: texture.height.max(1),
            _pad: 0,
        });
        // Exactly width * height texels, so sampling never reads a neighbour's (short data is
        // padded with white).
        let count = (texture.width.max(1) * texture.height.max(1)) as usize;
        let start = texels.len();
        texels.extend(
            texture
                .rgba8
                .chunks_exact(4)
                .take(count)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
        );
        texels.resize(start + count, u32::MAX);
    }
    (infos, texels)
}
