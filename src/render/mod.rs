//! The renderer: per-frame geometry, the camera grid, primary rays, per-light shadow rays
//! through light grids ([`crate::shadow`]), shading, and bounces of reflected and refracted
//! rays through the per-frame uniform grid ([`crate::secondary`]), recorded as the frame
//! graph's passes ([`graph`]), returning frames with images, AOVs and statistics.
//! [`RenderOptions::accel`] traces primary and shadow rays through the per-frame uniform
//! grid or LBVH instead of the camera and light grids.
//!
//! ```
//! use gridrt::render::{RenderOptions, Renderer};
//! use gridrt::{scene::Scene, Gpu};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let gpu = Gpu::new()?;
//! let scene = Scene::builtin();
//! let mut renderer = Renderer::new(&gpu, RenderOptions { width: 128, height: 128, ..Default::default() })?;
//! let frame = renderer.render(&scene, 1.0)?;
//! assert_eq!(frame.rgba8.len(), 128 * 128 * 4);
//! println!("{:?}", frame.stats.pass_ms);
//! # Ok(())
//! # }
//! ```

mod accel;
pub mod graph;
mod shading;
mod tiles;

use std::time::Instant;

pub use shading::{ShadeParams, Shading, ShadingOptions, TextureInfo, LIGHT_TABLE_CAPACITY};

use crate::camera_grid::gpu::{
    GpuCameraGrid, GpuGridConfig, GpuProjection, GridInputs, GridOverflow, OVERFLOW_WORDS,
};
/// The camera grid's defaults and bounds, as [`RenderOptions`] takes them.
pub use crate::camera_grid::gpu::{
    DEFAULT_SLICE_COUNT, DEFAULT_SLICE_SPACING, DEFAULT_TILES_PER_GROUP, DEFAULT_TILE_SIZE,
    MAX_TILES_PER_GROUP,
};
/// The camera grid's parameters ([`RenderOptions::grid`], [`RenderOptions::trace_variant`]).
pub use crate::camera_grid::{GridParams, SliceSpacing, TraceVariant};
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::scene::{Camera, GeometryKey, GpuLight, Scene};
/// The most bounces [`RenderOptions::bounces`] takes.
pub use crate::secondary::MAX_BOUNCES;
use crate::secondary::{BounceInputs, Bounces, SecondaryTracer};
/// Light-grid options ([`RenderOptions::shadows`]) and per-light counters ([`FrameStats::lights`]).
pub use crate::shadow::{LightStats, ShadowOptions};
use crate::shadow::{ShadowInputs, Shadows};
use crate::timing::PassTimer;
use crate::trace::Secondary;
use graph::PassKind;

/// Regrow-and-redo rounds allowed per frame.
const MAX_FRAME_REDOS: u32 = 4;

/// How frames are rendered.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Camera-grid tile size, slices, spacing and near clip.
    pub grid: GridParams,
    /// Tiles per tracing workgroup side (k of the paper's indirect mapping; 1 = direct).
    pub tiles_per_group: u32,
    /// Lighting constants.
    pub shading: ShadingOptions,
    /// Replaces the scene's camera (its resolution is taken from `width` x `height`).
    pub camera: Option<Camera>,
    /// Light grids and the shadow-ray chunk size r.
    pub shadows: ShadowOptions,
    /// Bounces of secondary rays (reflection, refraction) through the per-frame uniform
    /// grid, 0..=[`crate::secondary::MAX_BOUNCES`]; 0 traces none.
    pub bounces: u32,
    /// The tracer of the secondary rays' closest hits over the uniform grid.
    pub secondary: Secondary,
    /// How the primary trace reads the camera grid's triangles; `None`: the adapter's choice
    /// ([`TraceVariant::for_adapter`]).
    pub trace_variant: Option<TraceVariant>,
    /// The most pixels traced at once; a larger frame is rendered in tiles of one camera and
    /// stitched (module `tiles`: the pixels equal the untiled frame's; `heat` and the grid
    /// counters come from the tiles' own grids). `None`: as many as one storage binding of
    /// the device holds (16 bytes a pixel).
    pub max_tile_pixels: Option<u64>,
    /// What primary and shadow rays are traced through.
    pub accel: Accel,
}

/// What primary and shadow rays are traced through (`gridrt render --accel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Accel {
    /// The paper's perspective grids: the camera grid and per-light light grids.
    #[default]
    Grids,
    /// The per-frame uniform grid in object space, walked by IVW (the paper's Table 1
    /// baseline).
    Uniform,
    /// The per-frame LBVH.
    Bvh,
}

/// The depth (scene units, along the view axis) where primary rays start and the camera grid
/// clips geometry: what lies nearer the eye is not seen. Scenes in very small units want a
/// smaller one (`GridParams::near_clip`, `gridrt render --near-clip`).
pub const DEFAULT_NEAR_CLIP: f32 = 1e-3;

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 256,
            height: 256,
            // The camera grid's measured defaults (BENCHMARKS.md, primary rays).
            grid: GridParams {
                tile_size: DEFAULT_TILE_SIZE,
                slice_count: DEFAULT_SLICE_COUNT,
                spacing: DEFAULT_SLICE_SPACING,
                near_clip: DEFAULT_NEAR_CLIP,
            },
            tiles_per_group: DEFAULT_TILES_PER_GROUP,
            shading: ShadingOptions::default(),
            camera: None,
            shadows: ShadowOptions::default(),
            accel: Accel::Grids,
            bounces: 1,
            secondary: Secondary::Auto,
            trace_variant: None,
            max_tile_pixels: None,
        }
    }
}

/// Per-pixel outputs besides the image, row-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Aovs {
    /// Hit distance along the normalized ray, `+inf` for a miss.
    pub depth: Vec<f32>,
    /// Triangle id, `u32::MAX` for a miss.
    pub prim: Vec<u32>,
    /// Shading normal facing the camera, zero for a miss.
    pub normal: Vec<[f32; 3]>,
    /// Triangles tested by the pixel's ray (the paper's Fig. 2 heat map).
    pub heat: Vec<u32>,
    /// Barycentrics `(u, v)` of the primary hit (zero for a miss).
    pub barycentric: Vec<[f32; 2]>,
    /// Lights that see the pixel's point: they reach it (side, range, cone) and nothing
    /// occludes their shadow ray.
    pub shadow: Vec<u32>,
    /// The shadow mask the count comes from: `mask_words` words per pixel, word `w` of pixel
    /// `p` at `w * pixels + p`, bit `light % 32` of word `light / 32` set when that light
    /// sees the point.
    pub light_mask: Vec<u32>,
    /// Triangle hit by the pixel's first secondary ray (its reflection, or its refraction
    /// when it has no mirror ray), `u32::MAX` for a miss or no secondary ray; empty with
    /// `bounces = 0` or without `Readback::aovs`.
    pub bounce1_prim: Vec<u32>,
    /// Distance along the (unit) direction of the pixel's first secondary ray to its hit,
    /// `+inf` for a miss or no secondary ray; empty with `bounces = 0` or without
    /// `Readback::aovs`.
    pub bounce1_depth: Vec<f32>,
}

impl Aovs {
    /// Whether light `light` sees the point of pixel `pixel`.
    pub fn light_sees(&self, pixel: usize, light: u32) -> bool {
        let pixels = self.prim.len();
        let word = light as usize / 32 * pixels + pixel;
        self.light_mask
            .get(word)
            .is_some_and(|w| w & (1 << (light % 32)) != 0)
    }
}

/// What one frame cost and what its stages counted. A frame in tiles sums its tiles' pass
/// times and counters (the largest cell is the largest of any tile's grid); pixels past the
/// image in edge tiles count in the grid and light counters, not in `triangles_tested`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct FrameStats {
    /// Scene time of the frame, seconds.
    pub time: f32,
    /// GPU milliseconds per pass (timestamp queries), or one "frame" entry timed on the CPU.
    pub pass_ms: Vec<(String, f64)>,
    /// Wall-clock milliseconds of the whole frame, uploads and readback included.
    pub wall_ms: f64,
    /// Triangles in the scene.
    pub triangles: u32,
    /// Triangles that survived culling and were binned into the camera grid.
    pub binned_triangles: u32,
    /// (cell, triangle) pairs of the camera grid.
    pub pairs: u32,
    /// Non-empty camera-grid cells.
    pub non_empty_cells: u32,
    /// Most triangles in one cell.
    pub largest_cell: u32,
    /// Ray-triangle tests of all primary rays.
    pub triangles_tested: u64,
    /// Times the frame was redone after a buffer grew.
    pub redone: u32,
    /// Per light: shadow rays, light-grid pairs, non-empty light cells, chunks launched.
    pub lights: Vec<LightStats>,
    /// What primary and shadow rays were traced through.
    pub accel: Accel,
    /// (cell, triangle) pairs of the uniform grid (`Accel::Uniform`; else 0).
    pub uniform_grid_pairs: u32,
    /// Cells of the uniform grid (`Accel::Uniform`; else 0).
    pub uniform_grid_cells: u32,
    /// The tracer of the secondary rays (`"ivw"` or `"ec"`; `None` with no bounces).
    pub secondary: Option<String>,
    /// Secondary rays traced per bounce.
    pub bounce_rays: Vec<u32>,
    /// The primary trace's variant ([`TraceVariant::name`]: "staged" or "direct").
    pub trace_variant: &'static str,
}

/// One rendered frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 8-bit sRGB RGBA, row 0 at the top.
    pub rgba8: Vec<u8>,
    /// Linear HDR radiance, RGBA.
    pub linear: Vec<[f32; 4]>,
    /// Depth, triangle id, normal and heat per pixel.
    pub aovs: Aovs,
    /// Timings and counters.
    pub stats: FrameStats,
}

/// Which outputs a frame copies back to the CPU; what is left out comes back as empty vectors
/// in [`Frame`] (the GPU buffers still hold it, [`Renderer::outputs`], except the radiance,
/// written only by frames that read it back or bounce, and the shading normals, written only by
/// frames that read the AOVs back). Counters, overflow words and pass timings always come back
/// (a few bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Readback {
    /// `Frame::rgba8` (4 bytes a pixel).
    pub image: bool,
    /// `Frame::linear` (16 bytes a pixel).
    pub radiance: bool,
    /// `Aovs::depth`, `prim`, `normal`, `barycentric` (32 bytes a pixel), `shadow` and
    /// `light_mask` (4 bytes a pixel per 32 lights).
    pub aovs: bool,
    /// `Aovs::heat` (4 bytes a pixel); without it `FrameStats::triangles_tested` is 0.
    pub heat: bool,
}

impl Readback {
    /// Everything (the default).
    pub const ALL: Readback = Readback {
        image: true,
        radiance: true,
        aovs: true,
        heat: true,
    };
    /// Nothing per pixel: the frame stays on the GPU ([`Renderer::outputs`]), less the
    /// shading normals and, unless the frame bounces, the radiance (see [`Readback`]).
    pub const NONE: Readback = Readback {
        image: false,
        radiance: false,
        aovs: false,
        heat: false,
    };
}

impl Default for Readback {
    fn default() -> Self {
        Readback::ALL
    }
}

/// The GPU buffers holding the last frame's outputs, row-major, one element per pixel, for
/// callers that use the frame on the GPU (all have `STORAGE | COPY_SRC` usage). Valid until
/// the next frame is submitted.
pub struct FrameOutputs<'a> {
    /// 8-bit sRGB RGBA packed in one `u32` per pixel (red in the lowest byte).
    pub rgba8: &'a wgpu::Buffer,
    /// Linear radiance, `vec4<f32>` per pixel; written only by frames that read it back
    /// ([`Readback::radiance`]) or bounce.
    pub radiance: &'a wgpu::Buffer,
    /// Closest hits, `RayHit` (t, triangle, u, v; 16 bytes) per pixel.
    pub hits: &'a wgpu::Buffer,
    /// Shading normals, `vec4<f32>` per pixel; written only by frames that read the AOVs back
    /// ([`Readback::aovs`]).
    pub normals: &'a wgpu::Buffer,
    /// Triangles tested, `u32` per pixel.
    pub heat: &'a wgpu::Buffer,
    /// The shadow mask (`Aovs::light_mask`'s layout).
    pub shadow_mask: &'a wgpu::Buffer,
    /// Per pixel `[triangle, depth bits]` of the first secondary ray (`Aovs::bounce1_prim`,
    /// `bounce1_depth`); `None` with no bounces.
    pub bounce1: Option<&'a wgpu::Buffer>,
}

/// A frame submitted to the GPU and not yet read back ([`Renderer::submit`]); hand it to
/// [`Renderer::finish`]. Several may be in flight at once.
pub struct PendingFrame {
    time: f32,
    /// Which tile of the frame this is (0 when untiled).
    tile: u32,
    camera: Option<Camera>,
    readback: wgpu::Buffer,
    layout: ReadbackLayout,
    submission: wgpu::SubmissionIndex,
    timed_passes: Vec<String>,
    start: Instant,
    redone: u32,
}

impl PendingFrame {
    /// Scene time of the frame, seconds.
    pub fn time(&self) -> f32 {
        self.time
    }
}

/// Renders frames of scenes on one GPU, reusing its buffers from frame to frame.
pub struct Renderer<'g> {
    gpu: &'g Gpu,
    options: RenderOptions,
    setup: FrameSetup,
    grid: GpuCameraGrid,
    shadows: Shadows,
    shading: Shading,
    /// The per-frame uniform grid (secondary rays, and `--accel uniform`).
    uniform_grid: crate::uniform_grid::UniformGrid,
    /// The bounce stages (`None` with `bounces = 0`).
    bounces: Option<Bounces>,
    /// The object-space tracers of `--accel uniform|bvh` (`None` for the grids).
    object_space: Option<accel::ObjectSpace>,
    /// The passes of the last frame submitted, from [`graph::frame_passes`].
    passes: Vec<graph::Pass>,
    timer: PassTimer,
    /// Passes the timer has room for.
    timer_passes: usize,
    /// The frame's tiles (one when it fits a storage binding).
    tiles: tiles::TilePlan,
    readback: Readback,
    /// Readback buffers of finished frames, reused by later ones.
    spare_readbacks: Vec<(ReadbackLayout, wgpu::Buffer)>,
    uploaded: Option<(u64, GeometryKey)>,
    /// The scene's [`Scene::vertex_stamps`] when its vertices were last uploaded.
    vertex_stamps: Vec<u64>,
}

/// Where each output lies in a frame's readback buffer: every output asked for is copied
/// there at the end of the frame's commands and mapped once. Sections not asked for are empty.
#[derive(Clone, Copy, PartialEq, Eq)]
struct ReadbackLayout {
    pixels: u64,
    rgba8: u64,
    radiance: u64,
    hits: u64,
    heat: u64,
    normals: u64,
    shadow_mask: u64,
    counters: u64,
    overflow: u64,
    light_stats: u64,
    bounce1: u64,
    bounce_stats: u64,
    accel_status: u64,
    timestamps: u64,
    total: u64,
}

impl ReadbackLayout {
    /// The layout for `pixels`, the outputs asked for, `mask_words` shadow-mask words a
    /// pixel, `light_stats` bytes of light counters, whether bounces are traced (bounce1 AOV
    /// and `bounce_stats` bytes of their counters), `accel_status` bytes of the object-space
    /// tracers' status and `passes` timed passes.
    fn new(
        pixels: u64,
        readback: Readback,
        mask_words: u64,
        light_stats: u64,
        bounce_stats: Option<u64>,
        accel_status: u64,
        passes: usize,
    ) -> Self {
        let size =
            |wanted: bool, bytes_per_pixel: u64| u64::from(wanted) * bytes_per_pixel * pixels;
        let rgba8 = 0;
        let radiance = rgba8 + size(readback.image, 4);
        let hits = radiance + size(readback.radiance, 16);
        let heat = hits + size(readback.aovs, 16);
        let normals = heat + size(readback.heat, 4);
        let shadow_mask = normals + size(readback.aovs, 16);
        let counters = shadow_mask + size(readback.aovs, 4 * mask_words);
        let overflow = counters + 16;
        let light_stats_at = overflow + 4 * OVERFLOW_WORDS;
        let bounce1 = light_stats_at + light_stats;
        let bounce_stats_at = bounce1 + size(readback.aovs && bounce_stats.is_some(), 8);
        let accel_status_at = bounce_stats_at + bounce_stats.unwrap_or(0);
        let timestamps = accel_status_at + accel_status;
        ReadbackLayout {
            pixels,
            rgba8,
            radiance,
            hits,
            heat,
            normals,
            shadow_mask,
            counters,
            overflow,
            light_stats: light_stats_at,
            bounce1,
            bounce_stats: bounce_stats_at,
            accel_status: accel_status_at,
            timestamps,
            total: timestamps + PassTimer::resolved_bytes(passes),
        }
    }
}

/// The section `from..to` of a mapped readback as `T`s (sections are 4-byte aligned, not
/// necessarily `T`-aligned, hence a copy).
fn section<T: bytemuck::Pod>(view: &[u8], from: u64, to: u64) -> Vec<T> {
    bytemuck::pod_collect_to_vec(&view[from as usize..to as usize])
}

/// Bytes a pixel of the largest per-pixel buffer (hits, radiance and normals: 16 each).
const LARGEST_PIXEL_BYTES: u64 = 16;
/// The `pass_ms` entry of a frame timed on the CPU (no timestamp queries).
const CPU_TIMED_FRAME: &str = "frame";

/// The most pixels a tile may have on `gpu`: its largest per-pixel buffer in one storage
/// binding, and its readback (all outputs, 64 bytes a pixel) in one buffer.
fn device_tile_pixels(gpu: &Gpu) -> u64 {
    const READBACK_PIXEL_BYTES: u64 = 64;
    (gpu.max_storage_binding() / LARGEST_PIXEL_BYTES)
        .min(gpu.limits.max_buffer_size / READBACK_PIXEL_BYTES)
        .max(1)
}

impl<'g> Renderer<'g> {
    /// Compiles the passes and allocates the buffers for `options`.
    pub fn new(gpu: &'g Gpu, options: RenderOptions) -> GpuResult<Self> {
        if options.width == 0 || options.height == 0 {
            return Err(GpuError::InvalidArgument(format!(
                "image size {}x{} has no pixels",
                options.width, options.height
            )));
        }
        if let Some(problem) = options.shading.problem() {
            return Err(GpuError::InvalidArgument(format!("shading: {problem}")));
        }
        let max_tile_pixels = options
            .max_tile_pixels
            .unwrap_or(u64::MAX)
            .min(device_tile_pixels(gpu));
        let tiles = tiles::TilePlan::new(
            options.width,
            options.height,
            max_tile_pixels,
            options
                .grid
                .tile_size
                .saturating_mul(options.tiles_per_group),
        )?;
        let (width, height) = tiles.tile_size();
        crate::secondary::check_bounces(options.bounces)?;
        let pixels = width * height;
        let bounces = match options.bounces {
            0 => None,
            n => {
                let chosen = match options.secondary {
                    Secondary::Auto => Secondary::for_adapter(&gpu.adapter_info),
                    chosen => chosen,
                };
                let tracer = match chosen {
                    Secondary::Ec => SecondaryTracer::Ec,
                    _ => SecondaryTracer::Ivw,
                };
                let capacity = pixels.min(Bounces::max_capacity(gpu, 1));
                Some(Bounces::new(gpu, pixels, n, tracer, capacity, 1)?)
            }
        };
        let mut grid = GpuCameraGrid::new(
            gpu,
            GpuGridConfig {
                width,
                height,
                params: options.grid,
                tiles_per_group: options.tiles_per_group,
                triangle_capacity: 1 << 12,
                pair_capacity: 1 << 16,
            },
        )?;
        if let Some(variant) = options.trace_variant {
            grid.set_trace_variant(gpu, variant)?;
        }
        let passes = graph::frame_passes(&graph::FrameShape {
            accel: options.accel,
            ..Default::default()
        });
        let object_space = accel::ObjectSpace::new(gpu, options.accel, width * height)?;
        Ok(Renderer {
            gpu,
            readback: Readback::ALL,
            spare_readbacks: Vec::new(),
            setup: FrameSetup::new(gpu)?,
            shadows: Shadows::new(gpu, width, height, options.shadows, 1 << 12)?,
            shading: Shading::new(gpu, width, height)?,
            object_space,
            timer: PassTimer::new(gpu, passes.len() as u32),
            timer_passes: passes.len(),
            tiles,
            passes,
            grid,
            uniform_grid: crate::uniform_grid::UniformGrid::new(
                gpu,
                crate::uniform_grid::Resolution::default(),
                1,
                1 << 12,
            )?,
            bounces,
            options,
            uploaded: None,
            vertex_stamps: Vec::new(),
        })
    }

    /// The options the renderer was made with.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// The passes of the last frame submitted, in order.
    pub fn passes(&self) -> &[graph::Pass] {
        &self.passes
    }

    /// The shadow stages (their buffers hold the last light's state after a frame).
    pub fn shadows(&self) -> &Shadows {
        &self.shadows
    }

    /// The bounce stages (`None` with `bounces = 0`); their lists hold the last frame's
    /// rays ([`Bounces::read_list`]).
    pub fn bounces(&self) -> Option<&Bounces> {
        self.bounces.as_ref()
    }

    /// Forgets the uploaded geometry and materials, so the next frame uploads them again
    /// (needed after changing a drawn scene's `geometry` or `materials` in place).
    pub fn invalidate(&mut self) {
        self.uploaded = None;
    }

    /// Replaces the camera override (`None`: the scene's own camera) for later frames.
    pub fn set_camera(&mut self, camera: Option<Camera>) {
        self.options.camera = camera;
    }

    /// Chooses which outputs later frames copy back to the CPU (default: all).
    pub fn set_readback(&mut self, readback: Readback) {
        self.readback = readback;
    }

    /// The outputs later frames copy back.
    pub fn readback(&self) -> Readback {
        self.readback
    }

    /// How many tiles each frame is rendered in (1: the frame fits one storage binding;
    /// see [`RenderOptions::max_tile_pixels`]).
    pub fn tile_count(&self) -> u32 {
        self.tiles.count()
    }

    /// Fails with [`GpuError::TiledFrame`] when frames are rendered in tiles: their outputs
    /// exist whole only on the CPU.
    fn check_untiled(&self, what: &'static str) -> GpuResult<()> {
        if self.tiles.count() == 1 {
            return Ok(());
        }
        let (tile_width, tile_height) = self.tiles.tile_size();
        Err(GpuError::TiledFrame {
            what,
            width: self.options.width,
            height: self.options.height,
            tiles: self.tiles.count(),
            tile_width,
            tile_height,
        })
    }

    /// The GPU buffers holding the outputs of the last frame that ran; frames rendered in
    /// tiles have none ([`GpuError::TiledFrame`]: only the last tile's outputs are left on
    /// the GPU; read tiled frames back instead).
    pub fn outputs(&self) -> GpuResult<FrameOutputs<'_>> {
        self.check_untiled("Renderer::outputs")?;
        Ok(FrameOutputs {
            rgba8: self.shading.rgba8(),
            radiance: self.shading.radiance(),
            hits: self.grid.hits(),
            normals: self.shading.normals(),
            heat: self.grid.triangles_tested(),
            shadow_mask: self.shadows.shadow_mask(),
            bounce1: self.bounces.as_ref().map(Bounces::bounce1_buffer),
        })
    }

    /// Records a copy of the last frame's 8-bit sRGB image into the caller's `texture`
    /// (`Rgba8Unorm` or `Rgba8UnormSrgb`, `COPY_DST` usage, at least the frame's size) at its
    /// origin, for programs that draw with it; no CPU readback. Submit `encoder` after
    /// [`Renderer::finish`] (or `render`) returned the frame. Frames rendered in tiles fail
    /// with [`GpuError::TiledFrame`] (upload their `rgba8` instead).
    pub fn copy_image_to_texture(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> GpuResult<()> {
        self.check_untiled("Renderer::copy_image_to_texture")?;
        let (width, height) = (self.options.width, self.options.height);
        let format_ok = matches!(
            texture.format(),
            wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Rgba8UnormSrgb
        );
        if !format_ok
            || !texture.usage().contains(wgpu::TextureUsages::COPY_DST)
            || texture.width() < width
            || texture.height() < height
        {
            return Err(GpuError::InvalidArgument(format!(
                "the frame's texture must be Rgba8Unorm(Srgb) with COPY_DST usage and at least \
                 {width}x{height}; got {:?}, {:?}, {}x{}",
                texture.format(),
                texture.usage(),
                texture.width(),
                texture.height()
            )));
        }
        let row_bytes = 4 * width;
        let copy = |encoder: &mut wgpu::CommandEncoder, first_row: u32, rows: u32| {
            encoder.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer: self.shading.rgba8(),
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: u64::from(first_row) * u64::from(row_bytes),
                        bytes_per_row: (rows > 1).then_some(row_bytes),
                        rows_per_image: None,
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: first_row,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width,
                    height: rows,
                    depth_or_array_layers: 1,
                },
            )
        };
        // Whole-image copies need rows of a multiple of 256 bytes; other widths go a row at
        // a time (one-row copies have no row pitch to align).
        if row_bytes % wgpu::COPY_BYTES_PER_ROW_ALIGNMENT == 0 {
            copy(encoder, 0, height);
        } else {
            for row in 0..height {
                copy(encoder, row, 1);
            }
        }
        Ok(())
    }

    /// Renders `scene` at `time` seconds and waits for it.
    pub fn render(&mut self, scene: &Scene, time: f32) -> GpuResult<Frame> {
        let pending = self.submit(scene, time)?;
        self.finish(scene, pending)
    }

    /// Uploads and records the frame of `scene` at `time` and submits it without waiting, so
    /// the caller can submit the next frame while this one runs and reads back. The camera
    /// override in force now is the frame's.
    pub fn submit(&mut self, scene: &Scene, time: f32) -> GpuResult<PendingFrame> {
        let start = Instant::now();
        let camera = self.options.camera;
        self.submit_with(scene, time, camera, start, 0, 0)
    }

    /// Waits for a submitted frame and reads back what [`Renderer::set_readback`] asked for.
    /// An overflowed frame grows the buffers and is redone here (uploading its inputs again,
    /// so frames submitted after it are unaffected), hence `scene` must be the one it was
    /// submitted with, unchanged since. A frame in tiles renders its other tiles here: the
    /// second after the first is read back (whose growth then serves the rest), each later
    /// one submitted before the one ahead of it is read back.
    pub fn finish(&mut self, scene: &Scene, pending: PendingFrame) -> GpuResult<Frame> {
        let tiles = self.tiles;
        let (time, camera, start) = (pending.time, pending.camera, pending.start);
        let mut pending = Some(pending);
        let mut frame = None;
        for tile in 0..tiles.count() {
            let current = match pending.take() {
                Some(current) => current,
                None => self.submit_with(scene, time, camera, start, 0, tile)?,
            };
            if tile > 0 && tile + 1 < tiles.count() {
                pending = Some(self.submit_with(scene, time, camera, start, 0, tile + 1)?);
            }
            let part = self.finish_tile(scene, current)?;
            frame = Some(tiles.stitch(frame, tile, part));
        }
        frame.ok_or_else(|| GpuError::InvalidArgument("a frame has no tiles".into()))
    }

    /// Reads one tile of a frame (the whole frame when untiled) back, redoing it after growth.
    fn finish_tile(&mut self, scene: &Scene, pending: PendingFrame) -> GpuResult<Frame> {
        let gpu = self.gpu;
        let mut pending = pending;
        loop {
            let (time, camera, start, redone, tile) = (
                pending.time,
                pending.camera,
                pending.start,
                pending.redone,
                pending.tile,
            );
            // The overflow words come back with the frame; an overflowed frame is dropped,
            // the capacities grow and the frame is redone.
            let (frame, overflow, light_overflow, secondary, accel_status) =
                self.read_frame(pending)?;
            let grew_camera_grid = self.grid.grow_for(gpu, overflow)?;
            let grew_light_grid = self.shadows.grow_for(gpu, light_overflow)?;
            // The bounces grow a uniform grid that overflowed first (and refit to it); the
            // object-space tracers then only grow what is still short.
            let grew_bounces = self.grow_bounces(secondary)?;
            let grew_accel = match &mut self.object_space {
                Some(object_space) => {
                    object_space.grow_for(gpu, &accel_status, &mut self.uniform_grid)?
                }
                None => false,
            };
            if !(grew_camera_grid || grew_light_grid || grew_bounces || grew_accel) {
                return Ok(frame);
            }
            // Each growth at least covers what the frame asked for, so a frame needs one
            // redo per stage at most; more means a stage keeps misreporting.
            if redone >= MAX_FRAME_REDOS {
                return Err(GpuError::InvalidArgument(format!(
                    "frame at t = {time}: buffers still overflow after {MAX_FRAME_REDOS} regrowths"
                )));
            }
            pending = self.submit_with(scene, time, camera, start, redone + 1, tile)?;
        }
    }

    fn submit_with(
        &mut self,
        scene: &Scene,
        time: f32,
        camera: Option<Camera>,
        start: Instant,
        redone: u32,
        tile: u32,
    ) -> GpuResult<PendingFrame> {
        let gpu = self.gpu;
        let key = (scene.identity(), scene.geometry_key(time));
        if self.uploaded.as_ref() != Some(&key) {
            let geometry = scene.geometry_at(time);
            self.setup
                .upload_geometry(gpu, &geometry, &scene.materials)?;
            self.grid.set_sidedness(self.setup.sidedness());
            self.shadows.set_sidedness(gpu, self.setup.sidedness())?;
            self.shading.upload_materials(gpu, &scene.materials)?;
            // Size the grid for the new geometry up front (as an overflow would, four pairs a
            // triangle to start), so a big scene's first frame is not redone.
            let triangles = self.setup.triangle_count();
            let config = self.grid.config();
            let wanted = GridOverflow {
                triangles: if triangles > config.triangle_capacity {
                    triangles
                } else {
                    0
                },
                pairs: if triangles.saturating_mul(4) > config.pair_capacity {
                    triangles.saturating_mul(4)
                } else {
                    0
                },
                unsorted: false,
            };
            self.grid.grow_for(gpu, wanted)?;
            self.shadows.reserve(gpu, triangles)?;
            self.reserve_uniform_grid(triangles)?;
            if let Some(object_space) = &mut self.object_space {
                object_space.reserve(gpu, triangles)?;
            }
            self.uploaded = Some(key);
            self.vertex_stamps = scene.vertex_stamps().to_vec();
        } else if self.vertex_stamps != scene.vertex_stamps() {
            // The caller moved vertices: upload only the meshes that changed.
            let geometry = scene.geometry_at(time);
            for (mesh, &stamp) in scene.vertex_stamps().iter().enumerate() {
                if self.vertex_stamps.get(mesh) == Some(&stamp) {
                    continue;
                }
                let Some(range) = geometry.meshes.get(mesh) else {
                    continue;
                };
                let first = range.first_vertex as usize;
                let vertices = &geometry.vertices[first..first + range.vertex_count as usize];
                self.setup
                    .update_vertices(gpu, range.first_vertex, vertices)?;
            }
            self.vertex_stamps = scene.vertex_stamps().to_vec();
        }
        let inputs = scene.frame_inputs(time);
        self.setup.upload_frame(gpu, &inputs)?;
        let frame_camera = camera
            .unwrap_or(inputs.camera)
            .with_resolution(self.options.width, self.options.height);
        if let Some(problem) = frame_camera.problem() {
            return Err(GpuError::InvalidArgument(format!("camera: {problem}")));
        }
        let projection = frame_camera
            .projection()
            .map_err(|e| GpuError::InvalidArgument(format!("camera: {e}")))?;
        let projection = GpuProjection::Pinhole(self.tiles.projection(&projection, tile)?);
        self.grid.set_projection(gpu, &projection)?;
        self.shading.set_bounces(self.options.bounces);
        // Through the camera grid, only its tiles with pairs can hold hits.
        let tile_size = self.grid.config().params.tile_size;
        let listed = self.options.accel == Accel::Grids;
        self.shading
            .set_tiles(listed.then_some((tile_size, self.grid.dims())));
        self.shadows.set_tiles(gpu, listed.then_some(tile_size))?;
        // The bounces add to the primary radiance; nothing else reads these two on the GPU.
        self.shading.set_outputs(
            self.readback.radiance || self.options.bounces > 0,
            self.readback.aovs,
        );
        self.shading.upload_frame(
            gpu,
            &projection.uniform(),
            &inputs.lights,
            &self.options.shading,
            &self.setup,
        )?;
        let lights: Vec<GpuLight> = inputs
            .lights
            .iter()
            .map(|light| GpuLight {
                intensity: light.intensity * self.options.shading.light_scale,
                ..light.to_gpu()
            })
            .collect();
        self.shadows.upload_lights(gpu, &lights)?;
        let light_count = self.shadows.light_count();
        if let Some(bounces) = &mut self.bounces {
            bounces.reserve_lights(gpu, light_count)?;
            bounces.upload_frame(gpu, light_count);
        }
        self.passes = graph::frame_passes(&graph::FrameShape {
            lights: light_count,
            bounces: self.options.bounces,
            accel: self.options.accel,
            opaque: !scene
                .materials
                .iter()
                .any(crate::scene::Material::spawns_secondary_rays),
        });
        if self.passes.len() > self.timer_passes {
            self.timer = PassTimer::new(gpu, self.passes.len() as u32);
            self.timer_passes = self.passes.len();
        }
        let layout = self.readback_layout();
        let readback = self.take_readback(layout);
        let mut encoder = gpu.encoder("frame");
        // A frame that failed while recording may have left passes in the timer.
        self.timer.reset();
        if let Some(object_space) = &self.object_space {
            object_space.begin_frame(&mut encoder);
        }
        let passes = std::mem::take(&mut self.passes);
        let recorded = passes.iter().try_for_each(|pass| {
            self.prepare_pass(pass.kind, &mut encoder);
            let mut compute = self.timer.begin_pass(&mut encoder, &pass.name)?;
            self.record_pass(pass.kind, &mut compute)
        });
        self.passes = passes;
        recorded?;
        let timed_passes = self
            .timer
            .resolve_to(&mut encoder, &readback, layout.timestamps);
        if let Some(object_space) = &self.object_space {
            object_space.record_status(
                &mut encoder,
                &self.uniform_grid,
                &readback,
                layout.accel_status,
            );
        }
        let pixels = layout.pixels;
        let copies = [
            (self.shading.rgba8(), layout.rgba8, layout.radiance),
            (self.shading.radiance(), layout.radiance, layout.hits),
            (self.grid.hits(), layout.hits, layout.heat),
            (self.grid.triangles_tested(), layout.heat, layout.normals),
            (self.shading.normals(), layout.normals, layout.shadow_mask),
            (
                self.shadows.shadow_mask(),
                layout.shadow_mask,
                layout.counters,
            ),
            (self.grid.counters(), layout.counters, layout.overflow),
            (
                self.grid.overflow_buffer(),
                layout.overflow,
                layout.light_stats,
            ),
            (
                self.shadows.stats_buffer(),
                layout.light_stats,
                layout.bounce1,
            ),
        ];
        debug_assert!(copies[..5]
            .iter()
            .all(|&(_, from, to)| to - from <= 16 * pixels));
        let _ = pixels;
        for (source, from, to) in copies {
            if to > from {
                encoder.copy_buffer_to_buffer(source, 0, &readback, from, to - from);
            }
        }
        if let Some(bounces) = &self.bounces {
            self.copy_bounce_outputs(bounces, &mut encoder, &readback, layout);
        }
        let submission = gpu.submit(encoder)?;
        Ok(PendingFrame {
            time,
            tile,
            camera,
            readback,
            layout,
            submission,
            timed_passes,
            start,
            redone,
        })
    }

    /// A readback buffer for `layout`: a finished frame's, or a new one.
    fn take_readback(&mut self, layout: ReadbackLayout) -> wgpu::Buffer {
        self.spare_readbacks.retain(|(l, _)| *l == layout);
        match self.spare_readbacks.pop() {
            Some((_, buffer)) => buffer,
            None => self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("frame readback"),
                size: layout.total,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        }
    }

    /// Copies a pass needs in place before it starts (per-light state lives in shared
    /// buffers, filled on the GPU).
    fn prepare_pass(&self, kind: PassKind, encoder: &mut wgpu::CommandEncoder) {
        match kind {
            PassKind::LightGridFit(light) | PassKind::ShadowRays(light) => {
                self.shadows.prepare_fit(encoder, light)
            }
            PassKind::LightGridBuild(_) => self.shadows.prepare_build(encoder),
            _ => {}
        }
    }

    /// Records one pass of the frame graph.
    fn record_pass(&mut self, kind: PassKind, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        let gpu = self.gpu;
        let triangles = GridInputs {
            vertices: self.setup.triangle_vertices(),
            triangle_flags: self.setup.triangle_flags(),
            triangle_count: self.setup.triangle_count_buffer(),
        };
        let shadow_inputs = ShadowInputs {
            camera: self.grid.camera_buffer(),
            hits: self.grid.hits(),
            triangles,
            tiles: self.grid.listed_tiles(),
        };
        match kind {
            PassKind::TriangleSetup => self.setup.record(gpu, pass),
            PassKind::CameraGridBuild => self.grid.record_build(gpu, pass, triangles),
            PassKind::PrimaryTrace => self.grid.record_trace(gpu, pass, triangles),
            PassKind::LightGridFit(_) => self.shadows.record_fit(gpu, pass, shadow_inputs),
            PassKind::LightGridBuild(_) => self.shadows.record_build(gpu, pass, shadow_inputs),
            PassKind::ShadowReorder(_) => self.shadows.record_reorder(gpu, pass),
            PassKind::ShadowTrace(_) => self.shadows.record_trace(gpu, pass, shadow_inputs),
            PassKind::LbvhBuild => self.object_space()?.record_build(gpu, pass, triangles),
            PassKind::UniformPrimaryTrace | PassKind::LbvhPrimaryTrace => {
                let object_space = self.object_space.as_mut().ok_or_else(no_object_space)?;
                object_space.record_primary(
                    gpu,
                    pass,
                    &self.grid,
                    &self.uniform_grid,
                    &self.setup,
                    triangles,
                )
            }
            PassKind::ShadowRays(_) => self.shadows.record_rays(gpu, pass, shadow_inputs),
            PassKind::UniformShadowTrace(_) | PassKind::LbvhShadowTrace(_) => {
                let object_space = self.object_space.as_mut().ok_or_else(no_object_space)?;
                object_space.record_shadow(
                    gpu,
                    pass,
                    &self.shadows,
                    &self.uniform_grid,
                    &self.setup,
                    triangles,
                )
            }
            PassKind::Shading => self.shading.record(
                gpu,
                pass,
                self.grid.hits(),
                self.shadows.shadow_mask(),
                &self.setup,
                (self.options.accel == Accel::Grids).then_some(&self.grid),
            ),
            PassKind::UniformGridBuild => self.uniform_grid.record(gpu, pass, &self.setup),
            PassKind::BounceSpawn(_)
            | PassKind::NoBounces
            | PassKind::BounceTrace(_)
            | PassKind::BounceShadows(_)
            | PassKind::BounceShade(_) => self.record_bounce(kind, pass),
        }
    }

    fn readback_layout(&self) -> ReadbackLayout {
        let (width, height) = self.tiles.tile_size();
        ReadbackLayout::new(
            u64::from(width) * u64::from(height),
            self.readback,
            u64::from(self.shadows.mask_words()),
            self.shadows.stats_bytes(),
            self.bounces.as_ref().map(|b| b.stats_bytes() + 8),
            if self.object_space.is_some() {
                accel::STATUS_BYTES
            } else {
                0
            },
            self.passes.len(),
        )
    }

    fn object_space(&self) -> GpuResult<&accel::ObjectSpace> {
        self.object_space.as_ref().ok_or_else(no_object_space)
    }

    fn read_frame(&mut self, pending: PendingFrame) -> GpuResult<FrameReadback> {
        let PendingFrame {
            time,
            readback,
            layout,
            submission,
            timed_passes,
            start,
            redone,
            ..
        } = pending;
        let (
            rgba8,
            linear,
            hits,
            heat,
            normals,
            light_mask,
            counters,
            overflow,
            light_words,
            bounce1,
            bounce_words,
            accel_status,
            ticks,
        ) = self.gpu.read_mapped_after(
            &readback,
            Some(submission),
            "reading the frame back",
            |view| {
                (
                    section::<u8>(view, layout.rgba8, layout.radiance),
                    section::<[f32; 4]>(view, layout.radiance, layout.hits),
                    section::<crate::reference::RayHit>(view, layout.hits, layout.heat),
                    section::<u32>(view, layout.heat, layout.normals),
                    section::<[f32; 4]>(view, layout.normals, layout.shadow_mask),
                    section::<u32>(view, layout.shadow_mask, layout.counters),
                    section::<u32>(view, layout.counters, layout.overflow),
                    section::<u32>(view, layout.overflow, layout.light_stats),
                    section::<u32>(view, layout.light_stats, layout.bounce1),
                    section::<[u32; 2]>(view, layout.bounce1, layout.bounce_stats),
                    section::<u32>(view, layout.bounce_stats, layout.accel_status),
                    section::<u32>(view, layout.accel_status, layout.timestamps),
                    section::<u64>(view, layout.timestamps, layout.total),
                )
            },
        )?;
        self.spare_readbacks.push((layout, readback));
        let (light_overflow, light_stats) = Shadows::parse_stats(&light_words);
        let secondary = self.bounces.as_ref().map(|bounces| {
            let words = bounce_words.len();
            let (stats_words, overflow_words) = bounce_words.split_at(words.saturating_sub(2));
            SecondaryReadback {
                stats: bounces
                    .parse_stats(stats_words, overflow_words.get(1).copied().unwrap_or(0)),
                grid_needed: overflow_words.first().copied().unwrap_or(0),
            }
        });
        let pixels = hits.len();
        let shadow = (0..pixels)
            .map(|p| {
                light_mask
                    .iter()
                    .skip(p)
                    .step_by(pixels.max(1))
                    .map(|w| w.count_ones())
                    .sum()
            })
            .collect();
        let counts = accel::ObjectSpace::counts(&accel_status);
        let wall_ms = start.elapsed().as_secs_f64() * 1e3;
        let pass_ms = if self.timer.is_gpu_timed() {
            PassTimer::milliseconds(self.gpu, timed_passes, &ticks)
        } else {
            vec![(CPU_TIMED_FRAME.to_string(), wall_ms)]
        };
        let stats = FrameStats {
            time,
            pass_ms,
            wall_ms,
            triangles: self.setup.triangle_count(),
            binned_triangles: counters[0],
            pairs: counters[1],
            non_empty_cells: counters[2],
            largest_cell: counters[3],
            triangles_tested: heat.iter().map(|&h| u64::from(h)).sum(),
            redone,
            lights: light_stats,
            accel: self.options.accel,
            uniform_grid_pairs: counts.uniform_grid_pairs,
            uniform_grid_cells: counts.uniform_grid_cells,
            secondary: self.bounces.as_ref().map(|b| {
                match b.tracer() {
                    SecondaryTracer::Ivw => "ivw",
                    SecondaryTracer::Ec => "ec",
                }
                .to_string()
            }),
            bounce_rays: secondary
                .as_ref()
                .map(|s| s.stats.rays.clone())
                .unwrap_or_default(),
            trace_variant: self.grid.trace_variant().name(),
        };
        let overflow = GridOverflow::from_words(&overflow);
        let (width, height) = self.tiles.tile_size();
        let frame = Frame {
            width,
            height,
            rgba8,
            linear,
            aovs: Aovs {
                depth: hits.iter().map(|h| h.t).collect(),
                prim: hits.iter().map(|h| h.triangle).collect(),
                normal: normals.iter().map(|n| [n[0], n[1], n[2]]).collect(),
                heat,
                barycentric: hits.iter().map(|h| [h.u, h.v]).collect(),
                shadow,
                light_mask,
                bounce1_prim: bounce1.iter().map(|b| b[0]).collect(),
                bounce1_depth: bounce1.iter().map(|b| f32::from_bits(b[1])).collect(),
            },
            stats,
        };
        Ok((frame, overflow, light_overflow, secondary, accel_status))
    }

    /// Sizes the uniform grid for `triangles` (eight candidates a triangle to start), as
    /// an overflow would, so a big scene's first frame is not redone.
    fn reserve_uniform_grid(&mut self, triangles: u32) -> GpuResult<()> {
        let gpu = self.gpu;
        let mut changed = self.uniform_grid.reserve_triangles(gpu, triangles)?;
        let wanted = triangles.saturating_mul(8);
        if wanted > self.uniform_grid.pair_capacity() {
            self.uniform_grid.grow_for(gpu, wanted)?;
            changed = true;
        }
        if let (true, Some(bounces)) = (changed, &mut self.bounces) {
            bounces.fit_grid(gpu, &self.uniform_grid)?;
        }
        Ok(())
    }

    /// Grows what a frame's secondary rays overflowed; whether it must be redone.
    fn grow_bounces(&mut self, secondary: Option<SecondaryReadback>) -> GpuResult<bool> {
        let (Some(secondary), Some(bounces)) = (secondary, &mut self.bounces) else {
            return Ok(false);
        };
        let gpu = self.gpu;
        let mut grew = false;
        if secondary.grid_needed > 0 {
            self.uniform_grid.grow_for(gpu, secondary.grid_needed)?;
            grew = true;
        }
        grew |= bounces.grow_for(gpu, &self.uniform_grid, &secondary.stats)?;
        if grew {
            bounces.fit_grid(gpu, &self.uniform_grid)?;
        }
        Ok(grew)
    }

    fn record_bounce(&self, kind: PassKind, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        let gpu = self.gpu;
        let Some(bounces) = &self.bounces else {
            return Err(GpuError::InvalidArgument(format!(
                "{kind:?} recorded by a renderer made with bounces = 0"
            )));
        };
        let inputs = BounceInputs {
            shading: &self.shading,
            setup: &self.setup,
            primary_hits: self.grid.hits(),
            grid: &self.uniform_grid,
        };
        match kind {
            PassKind::BounceSpawn(b) => bounces.record_spawn(gpu, pass, b, inputs),
            PassKind::NoBounces => bounces.record_no_rays(gpu, pass, inputs),
            PassKind::BounceTrace(b) => bounces.record_trace(gpu, pass, b, inputs),
            PassKind::BounceShadows(b) => bounces.record_shadows(gpu, pass, b, inputs),
            PassKind::BounceShade(b) => bounces.record_shade(gpu, pass, b, inputs),
            _ => Ok(()),
        }
    }

    /// Copies the bounce1 AOV and the bounce counters (then the uniform grid's and EC's
    /// overflow words) into the frame's readback.
    fn copy_bounce_outputs(
        &self,
        bounces: &Bounces,
        encoder: &mut wgpu::CommandEncoder,
        readback: &wgpu::Buffer,
        layout: ReadbackLayout,
    ) {
        if layout.bounce_stats > layout.bounce1 {
            encoder.copy_buffer_to_buffer(
                bounces.bounce1_buffer(),
                0,
                readback,
                layout.bounce1,
                layout.bounce_stats - layout.bounce1,
            );
        }
        let stats = bounces.stats_bytes();
        encoder.copy_buffer_to_buffer(
            bounces.stats_buffer(),
            0,
            readback,
            layout.bounce_stats,
            stats,
        );
        let overflow_at = layout.bounce_stats + stats;
        let traced = self
            .passes
            .iter()
            .any(|p| matches!(p.kind, PassKind::BounceTrace(_)));
        if !traced {
            // Without bounces the words are an earlier frame's (or none), not this frame's.
            encoder.clear_buffer(readback, overflow_at, Some(8));
            return;
        }
        encoder.copy_buffer_to_buffer(
            self.uniform_grid.overflow_buffer(),
            0,
            readback,
            overflow_at,
            4,
        );
        if let Some(ec) = bounces.ec_overflow_buffer() {
            encoder.copy_buffer_to_buffer(ec, 0, readback, overflow_at + 4, 4);
        }
    }
}

/// A frame read back, with what decides its growth: the camera grid's and the light grids'
/// overflow, the secondary rays' report and the object-space tracers' status words.
type FrameReadback = (
    Frame,
    GridOverflow,
    GridOverflow,
    Option<SecondaryReadback>,
    Vec<u32>,
);

/// What a frame's secondary rays report for growth: the bounce counters and the candidates
/// the uniform grid needed beyond its capacity.
struct SecondaryReadback {
    stats: crate::secondary::BounceStats,
    grid_needed: u32,
}

fn no_object_space() -> GpuError {
    GpuError::InvalidArgument(
        "the frame graph asked for an object-space pass, but the renderer traces through the \
         perspective grids"
            .into(),
    )
}
