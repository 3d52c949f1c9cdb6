//! Shadow rays through per-light spherical perspective grids (the paper's section 4).
//!
//! Per light, every frame, on the GPU with no readback, in four passes of the frame graph:
//!
//! 1. [`light_grid_fit`] (`shaders/light_grid_fit.wgsl`): each primary hit's shadow ray from
//!    a robustly offset origin (`reference::shadow`), the compaction of the pixels that cast
//!    one, and the light grid's spherical projection fitted to them: forward along their mean
//!    direction, the angular window of the rays, a depth limit just past the farthest;
//! 2. the light grid build: the camera grid's build kernels ([`GpuCameraGrid`]) under that
//!    projection (copied into the grid's camera uniform on the GPU), culling back faces as
//!    seen from the light for single-sided triangles only;
//! 3. [`shadow_reorder`] (`shaders/shadow_reorder.wgsl`): Algorithm 1, rays sorted by light
//!    tile (a counting sort) and split into chunks of at most r;
//! 4. [`shadow_trace`] (`shaders/shadow_trace.wgsl`): one workgroup per chunk (and triangle
//!    range), any-hit against the tile's triangles staged in workgroup memory.
//!
//! The result is the shadow mask: per light and pixel, one bit that is set when the light
//! reaches the point (its side, range and cone) and nothing occludes it. Lights run one
//! after the other through the same buffers; what differs per light (its parameters, its
//! fitted projection) is copied into place on the GPU between passes.

pub mod light_grid_fit;
pub mod shadow_reorder;
pub mod shadow_trace;

use crate::camera_grid::gpu::{
    CellOrder, GpuCamera, GpuCameraGrid, GpuGridConfig, GridInputs, GridOverflow, ProjectionKind,
    Sidedness, TileLists, TraceVariant,
};
use crate::camera_grid::{GridParams, SliceSpacing};
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::primitives::{Compaction, Scan};
use crate::scene::GpuLight;

crate::gpu_struct! {
    /// The light the shadow kernels work on (`shaders/shared/shadow_ray.wgsl`).
    pub struct ShadowParams {
        pub light_position: [f32; 3],
        pub light_kind: u32,
        pub light_direction: [f32; 3],
        pub light_range: f32,
        pub cos_outer: f32,
        pub light_index: u32,
        pub mask_bit: u32,
        pub mask_offset: u32,
        pub light_grid_width: u32,
        pub light_grid_height: u32,
        pub direction_scale: f32,
        pub contraction_guard: u32,
    }
}

/// The smallest camera-grid tile side [`Shadows::set_tiles`] generates rays over the tiles
/// for. An invocation takes a tile column and adds its direction sums with one set of
/// atomics, so tiles of side s spend 16 / s times the whole-image kernel's atomics per pixel
/// visited; the cut at 4, the shading's smallest listed tile, is not measured.
pub const MIN_LISTED_TILE_SIZE: u32 = 4;

/// Default rays per chunk (the paper's r).
pub const DEFAULT_CHUNK_RAYS: u32 = 64;

/// How light grids are built and shadow rays balanced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowOptions {
    /// Rays per chunk, r (1..=256; one workgroup invocation per ray).
    pub chunk_rays: u32,
    /// Light grid image size `[width, height]`; `[0, 0]` takes the frame's size.
    pub light_grid_size: [u32; 2],
    /// Light-grid tile size in pixels.
    pub tile_size: u32,
    /// Light-grid depth slices.
    pub slice_count: u32,
    /// Where the light grid's slices start. Adaptive by default: a shadow ray tests its
    /// tile's cells up to its origin's slice, and slices placed where the triangles crowd end
    /// nearer the origins (Sibenik's headlight at 1024x1024: shadow trace 1.1-1.3x faster
    /// than uniform slices, the light grid build no slower; BENCHMARKS.md "Shadows").
    pub slice_spacing: SliceSpacing,
    /// How the shadow trace reads the light grid's triangles; `None`: the adapter's choice
    /// ([`TraceVariant::for_adapter`]).
    pub trace_variant: Option<TraceVariant>,
}

impl Default for ShadowOptions {
    fn default() -> Self {
        ShadowOptions {
            chunk_rays: DEFAULT_CHUNK_RAYS,
            light_grid_size: [0, 0],
            tile_size: 8,
            slice_count: 8,
            slice_spacing: SliceSpacing::Adaptive,
            trace_variant: None,
        }
    }
}

/// What one light's shadow passes counted in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LightStats {
    /// Shadow rays cast (points the light reaches).
    pub shadow_rays: u32,
    /// (cell, triangle) pairs of the light grid.
    pub light_grid_pairs: u32,
    /// Non-empty light-grid cells.
    pub non_empty_light_cells: u32,
    /// Chunks of at most r rays launched.
    pub chunks: u32,
}

/// Words of the light stats buffer: two overflow words, then [`LightStats`] rows.
const STATS_ROW_START: usize = 2;
const STATS_ROW: usize = 4;

/// What the shadow passes read from the rest of the frame.
#[derive(Clone, Copy, Debug)]
pub struct ShadowInputs<'a> {
    /// The primary camera's [`GpuCamera`] uniform (pinhole).
    pub camera: &'a wgpu::Buffer,
    /// Per pixel, the primary hit (`array<RayHit>`).
    pub hits: &'a wgpu::Buffer,
    /// The frame's triangles.
    pub triangles: GridInputs<'a>,
    /// The tile lists of the camera grid that traced `hits`, where [`Shadows::set_tiles`]
    /// asked for them.
    pub tiles: Option<TileLists<'a>>,
}

/// Buffers shared by the shadow stages, sized for one frame's pixels.
pub(crate) struct ShadowBuffers {
    pub params_all: wgpu::Buffer,
    pub params: wgpu::Buffer,
    pub rays: wgpu::Buffer,
    pub wanted: wgpu::Buffer,
    pub ray_pixels: wgpu::Buffer,
    pub ray_count: wgpu::Buffer,
    pub pixel_count: wgpu::Buffer,
    pub fit_atomics: wgpu::Buffer,
    pub light_camera: wgpu::Buffer,
    pub dispatch_args: wgpu::Buffer,
    /// Per ray: its azimuth and elevation from the light (`bound_rays`, read by `map_rays`).
    pub ray_angles: wgpu::Buffer,
    pub ray_tiles: wgpu::Buffer,
    pub ray_ranks: wgpu::Buffer,
    pub tile_counts: wgpu::Buffer,
    pub tile_chunks: wgpu::Buffer,
    pub tile_starts: wgpu::Buffer,
    pub tile_chunk_starts: wgpu::Buffer,
    /// The light grid's tile count: the element count of the two scans over the tiles.
    pub tile_count: wgpu::Buffer,
    pub tile_keys: wgpu::Buffer,
    pub tile_rays: wgpu::Buffer,
    pub chunk_starts: wgpu::Buffer,
    pub trace_info: wgpu::Buffer,
    pub shadow_mask: wgpu::Buffer,
    pub light_stats: wgpu::Buffer,
    pub ray_compaction: Compaction,
    pub tile_scan: Scan,
    pub chunk_scan: Scan,
}

/// The shadow passes of a renderer: one light grid reused light after light, the stage
/// kernels and their buffers.
pub struct Shadows {
    width: u32,
    height: u32,
    options: ShadowOptions,
    light_grid: GpuCameraGrid,
    fit: light_grid_fit::LightGridFit,
    reorder: shadow_reorder::ShadowReorder,
    trace: shadow_trace::ShadowTrace,
    buffers: ShadowBuffers,
    light_capacity: u32,
    light_count: u32,
}

impl Shadows {
    /// The stages for `width x height` primary rays, with light grids for up to
    /// `triangle_capacity` triangles to start with.
    pub fn new(
        gpu: &Gpu,
        width: u32,
        height: u32,
        options: ShadowOptions,
        triangle_capacity: u32,
    ) -> GpuResult<Self> {
        if !(1..=256).contains(&options.chunk_rays) {
            return Err(GpuError::InvalidArgument(format!(
                "chunk rays (r) must be in 1..=256, got {}",
                options.chunk_rays
            )));
        }
        let [grid_width, grid_height] = match options.light_grid_size {
            [0, 0] => [width, height],
            size => size,
        };
        let mut light_grid = GpuCameraGrid::new(
            gpu,
            GpuGridConfig {
                width: grid_width,
                height: grid_height,
                params: GridParams {
                    tile_size: options.tile_size,
                    slice_count: options.slice_count,
                    spacing: options.slice_spacing,
                    // Occluders may lie arbitrarily close to the light.
                    near_clip: f32::MIN_POSITIVE,
                },
                tiles_per_group: 1,
                triangle_capacity,
                pair_capacity: triangle_capacity.saturating_mul(4),
            },
        )?;
        // Shadow rays are any-hit: no order within a cell shows, so the light grid never
        // needs the stable sort.
        light_grid.set_cell_order(gpu, CellOrder::Any);
        // `prepare_build` copies a spherical projection into the grid's camera.
        light_grid.set_projection_kind(Some(ProjectionKind::Spherical));
        let dims = light_grid.dims();
        let tiles = dims.tiles_x * dims.tiles_y;
        let pixels = width * height;
        let n = u64::from(pixels);
        let t = u64::from(tiles);
        let none = wgpu::BufferUsages::empty();
        let indirect = wgpu::BufferUsages::INDIRECT;
        let buffers = ShadowBuffers {
            params_all: gpu.upload("shadow params", &[ShadowParams::default()], none)?,
            params: gpu.uniform("shadow light", &ShadowParams::default()),
            rays: gpu.storage_buffer("shadow rays", 16 * n, none)?,
            wanted: gpu.storage_buffer("shadow ray wanted", 4 * n, none)?,
            ray_pixels: gpu.storage_buffer("shadow ray pixels", 4 * n, none)?,
            ray_count: gpu.storage_buffer("shadow ray count", 4, none)?,
            pixel_count: gpu.upload("shadow pixel count", &[pixels], none)?,
            fit_atomics: gpu.storage_buffer("light fit atomics", 32, none)?,
            light_camera: gpu.upload("light camera", &[GpuCamera::default()], none)?,
            dispatch_args: gpu.storage_buffer(
                "shadow dispatch",
                light_grid_fit::DISPATCH_BYTES,
                indirect,
            )?,
            ray_angles: gpu.storage_buffer("shadow ray angles", 8 * n, none)?,
            ray_tiles: gpu.storage_buffer("shadow ray tiles", 4 * n, none)?,
            ray_ranks: gpu.storage_buffer("shadow ray ranks", 4 * n, none)?,
            tile_counts: gpu.storage_buffer("shadow tile counts", 4 * t, none)?,
            tile_chunks: gpu.storage_buffer("shadow tile chunks", 4 * t, none)?,
            tile_starts: gpu.storage_buffer("shadow tile starts", 4 * t, none)?,
            tile_chunk_starts: gpu.storage_buffer("shadow tile chunk starts", 4 * t, none)?,
            tile_count: gpu.upload("shadow tile count", &[tiles], none)?,
            tile_keys: gpu.storage_buffer("shadow tile keys", 4 * n, none)?,
            tile_rays: gpu.storage_buffer("shadow tile rays", 4 * n, none)?,
            chunk_starts: gpu.storage_buffer("shadow chunk starts", 4 * n, none)?,
            trace_info: gpu.storage_buffer("shadow trace info", 16, none)?,
            shadow_mask: gpu.storage_buffer("shadow mask", 4 * n, none)?,
            light_stats: gpu.storage_buffer("light stats", 4 * STATS_ROW_START as u64, none)?,
            ray_compaction: Compaction::new(gpu, pixels)?,
            tile_scan: Scan::exclusive(gpu, tiles)?,
            chunk_scan: Scan::exclusive(gpu, tiles)?,
        };
        Ok(Shadows {
            width,
            height,
            options,
            light_grid,
            fit: light_grid_fit::LightGridFit::new(gpu)?,
            reorder: shadow_reorder::ShadowReorder::new(gpu, options.chunk_rays)?,
            trace: shadow_trace::ShadowTrace::new(
                gpu,
                options.chunk_rays,
                trace_variant(gpu, options),
                Sidedness::Mixed,
                options.slice_spacing,
            )?,
            buffers,
            light_capacity: 0,
            light_count: 0,
        })
    }

    /// The options the stages were made with.
    pub fn options(&self) -> ShadowOptions {
        self.options
    }

    /// The light grid (its buffers hold the last light's grid after a frame).
    pub fn light_grid(&self) -> &GpuCameraGrid {
        &self.light_grid
    }

    /// Grows the light grid for `triangles` triangles (four pairs each to start with).
    pub fn reserve(&mut self, gpu: &Gpu, triangles: u32) -> GpuResult<()> {
        let config = self.light_grid.config();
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
        self.light_grid.grow_for(gpu, wanted)?;
        Ok(())
    }

    /// Uploads the frame's lights (intensities already scaled), growing the mask and the
    /// stats for more lights.
    pub fn upload_lights(&mut self, gpu: &Gpu, lights: &[GpuLight]) -> GpuResult<()> {
        let count = u32::try_from(lights.len())
            .ok()
            .filter(|&c| c <= 1 << 16)
            .ok_or_else(|| {
                GpuError::InvalidArgument(format!("{} lights; at most 65536", lights.len()))
            })?;
        let pixels = self.width * self.height;
        let none = wgpu::BufferUsages::empty();
        if count > self.light_capacity {
            let b = &mut self.buffers;
            let words = u64::from(count.div_ceil(32)) * u64::from(pixels);
            b.shadow_mask = gpu.storage_buffer("shadow mask", 4 * words, none)?;
            b.light_stats = gpu.storage_buffer(
                "light stats",
                4 * (STATS_ROW_START + STATS_ROW * count as usize) as u64,
                none,
            )?;
            b.params_all = gpu.storage_buffer("shadow params", 64 * u64::from(count), none)?;
            self.light_capacity = count;
        }
        let [grid_width, grid_height] = [
            self.light_grid.config().width,
            self.light_grid.config().height,
        ];
        // pixels * scale < 2^30 keeps the fixed-point direction sums inside i32.
        let direction_scale = ((1u32 << 30) / pixels.max(1)).max(1) as f32;
        let params: Vec<ShadowParams> = lights
            .iter()
            .enumerate()
            .map(|(i, light)| ShadowParams {
                light_position: light.position,
                light_kind: light.kind,
                light_direction: light.direction,
                light_range: light.range,
                cos_outer: light.cos_outer,
                light_index: i as u32,
                mask_bit: 1 << (i % 32),
                mask_offset: (i as u32 / 32) * pixels,
                light_grid_width: grid_width,
                light_grid_height: grid_height,
                direction_scale,
                contraction_guard: 0,
            })
            .collect();
        if !params.is_empty() {
            gpu.queue
                .write_buffer(&self.buffers.params_all, 0, bytemuck::cast_slice(&params));
        }
        self.light_count = count;
        Ok(())
    }

    /// Generates the shadow rays, from the next frame on, over the occupied tiles of the
    /// camera grid that traced the primary hits (`Some(tile_size)`, the tiles' side, for
    /// tiles of at least [`MIN_LISTED_TILE_SIZE`] pixels a side; the fit and ray passes then
    /// need [`ShadowInputs::tiles`]), or over every pixel (`None`, or smaller tiles). The
    /// same rays and mask either way; over tiles the empty tiles' pixels cost nothing
    /// (`shaders/light_grid_fit.wgsl`).
    pub fn set_tiles(&mut self, gpu: &Gpu, tile_size: Option<u32>) -> GpuResult<()> {
        self.fit
            .set_tile_size(gpu, tile_size.filter(|&size| size >= MIN_LISTED_TILE_SIZE))
    }

    /// Lights uploaded for the next frame.
    pub fn light_count(&self) -> u32 {
        self.light_count
    }

    /// Copies light `light`'s parameters into place (before its fit pass).
    pub fn prepare_fit(&self, encoder: &mut wgpu::CommandEncoder, light: u32) {
        if light == 0 {
            let pixels = u64::from(self.width * self.height);
            // Each light's fit rewrites only its own bit: the bits of lights a previous
            // frame had and this one lacks must not survive in the words still read. (Over
            // tiles, the empty tiles' bits stay so cleared.)
            let bytes = 4 * u64::from(self.mask_words()) * pixels;
            encoder.clear_buffer(&self.buffers.shadow_mask, 0, Some(bytes));
            if self.fit.over_tiles() {
                // Every light's fit writes the flags of the same occupied tiles' pixels, and
                // only those.
                encoder.clear_buffer(&self.buffers.wanted, 0, Some(4 * pixels));
            }
        }
        encoder.copy_buffer_to_buffer(
            &self.buffers.params_all,
            64 * u64::from(light),
            &self.buffers.params,
            0,
            64,
        );
    }

    /// Records light grid fitting: shadow rays, their compaction, the fitted projection.
    pub fn record_fit(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: ShadowInputs<'_>,
    ) -> GpuResult<()> {
        let pixels = self.width * self.height;
        self.fit
            .record(gpu, pass, &self.buffers, inputs, pixels, true)
    }

    /// Records the light's shadow rays alone, for tracers other than the light grid: the
    /// light's mask bit set where it reaches the point, the origins
    /// ([`Shadows::ray_origins`]) and the compacted pixels and count
    /// ([`Shadows::ray_pixels`], [`Shadows::ray_count`]).
    pub fn record_rays(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: ShadowInputs<'_>,
    ) -> GpuResult<()> {
        let pixels = self.width * self.height;
        self.fit
            .record(gpu, pass, &self.buffers, inputs, pixels, false)
    }

    /// The light's parameters (`ShadowParams` uniform), copied in by
    /// [`Shadows::prepare_fit`].
    pub fn light_params(&self) -> &wgpu::Buffer {
        &self.buffers.params
    }

    /// Per pixel, the light's shadow-ray origin (`vec4<f32>`, valid for the pixels listed in
    /// [`Shadows::ray_pixels`]).
    pub fn ray_origins(&self) -> &wgpu::Buffer {
        &self.buffers.rays
    }

    /// The pixels that cast a shadow ray for the light, in increasing order.
    pub fn ray_pixels(&self) -> &wgpu::Buffer {
        &self.buffers.ray_pixels
    }

    /// Word 0: the light's shadow rays.
    pub fn ray_count(&self) -> &wgpu::Buffer {
        &self.buffers.ray_count
    }

    /// Copies the fitted projection into the light grid's camera (before its build).
    pub fn prepare_build(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.copy_buffer_to_buffer(
            &self.buffers.light_camera,
            0,
            self.light_grid.camera_buffer(),
            0,
            std::mem::size_of::<GpuCamera>() as u64,
        );
    }

    /// Records the light grid build.
    pub fn record_build(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: ShadowInputs<'_>,
    ) -> GpuResult<()> {
        self.light_grid.record_build(gpu, pass, inputs.triangles)
    }

    /// Records Algorithm 1: tiles, sort, chunks.
    pub fn record_reorder(&self, gpu: &Gpu, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        self.reorder
            .record(gpu, pass, &self.buffers, &self.light_grid)
    }

    /// Compiles the light grids' binning and the shadow trace for triangles of `sidedness`
    /// (a no-op if they already are): the caller vouches that every valid triangle of the
    /// frames from now on is as it says, as for [`GpuCameraGrid::set_sidedness`].
    pub fn set_sidedness(&mut self, gpu: &Gpu, sidedness: Sidedness) -> GpuResult<()> {
        self.light_grid.set_sidedness(sidedness);
        if self.trace.sidedness() != sidedness {
            self.trace = shadow_trace::ShadowTrace::new(
                gpu,
                self.options.chunk_rays,
                trace_variant(gpu, self.options),
                sidedness,
                self.options.slice_spacing,
            )?;
        }
        Ok(())
    }

    /// What the light grids' binning and the shadow trace are compiled to assume of the
    /// triangles' faces ([`Shadows::set_sidedness`]).
    pub fn sidedness(&self) -> Sidedness {
        self.trace.sidedness()
    }

    /// Records the shadow trace and the light's counters.
    pub fn record_trace(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: ShadowInputs<'_>,
    ) -> GpuResult<()> {
        self.trace
            .record(gpu, pass, &self.buffers, &self.light_grid, inputs)
    }

    /// Per light word and pixel (`array<u32>`, word `w` of pixel `p` at `w * pixels + p`):
    /// bit `light % 32` of word `light / 32` is set when the light reaches the pixel's
    /// point unoccluded.
    pub fn shadow_mask(&self) -> &wgpu::Buffer {
        &self.buffers.shadow_mask
    }

    /// Words of the shadow mask per pixel.
    pub fn mask_words(&self) -> u32 {
        self.light_count.div_ceil(32)
    }

    /// The stats buffer: two light-grid overflow words (`[pairs, triangles]`, the largest
    /// over the frame's lights), then four words per light ([`LightStats`]).
    pub fn stats_buffer(&self) -> &wgpu::Buffer {
        &self.buffers.light_stats
    }

    /// Bytes of the stats buffer the uploaded lights use.
    pub fn stats_bytes(&self) -> u64 {
        4 * (STATS_ROW_START + STATS_ROW * self.light_count as usize) as u64
    }

    /// Splits stats words read back from [`Shadows::stats_buffer`] into the overflow and
    /// the per-light counters.
    pub fn parse_stats(words: &[u32]) -> (GridOverflow, Vec<LightStats>) {
        // Two words: light grids (`CellOrder::Any`) never flag an unsorted frame.
        let overflow = GridOverflow::from_words(words.get(..2).unwrap_or(words));
        let lights = words
            .get(STATS_ROW_START..)
            .unwrap_or(&[])
            .chunks_exact(STATS_ROW)
            .map(|row| LightStats {
                shadow_rays: row[0],
                light_grid_pairs: row[1],
                non_empty_light_cells: row[2],
                chunks: row[3],
            })
            .collect();
        (overflow, lights)
    }

    /// After a frame whose light grids overflowed: grows the light grid; `true` when the
    /// caller must redo the frame.
    pub fn grow_for(&mut self, gpu: &Gpu, overflow: GridOverflow) -> GpuResult<bool> {
        self.light_grid.grow_for(gpu, overflow)
    }

    /// The last light's ray count, its rays' pixels and tiles in ray order, the sorted tile
    /// keys and pixels and the chunk starts (as many as its [`LightStats::chunks`]), for tests
    /// of Algorithm 1 against a CPU sort and [`shadow_reorder::chunk_starts`].
    pub fn reorder_buffers(&self) -> [&wgpu::Buffer; 6] {
        let b = &self.buffers;
        [
            &b.ray_count,
            &b.ray_pixels,
            &b.ray_tiles,
            &b.tile_keys,
            &b.tile_rays,
            &b.chunk_starts,
        ]
    }
}

/// The shadow trace's variant: the options', else the adapter's.
fn trace_variant(gpu: &Gpu, options: ShadowOptions) -> TraceVariant {
    options
        .trace_variant
        .unwrap_or_else(|| TraceVariant::for_adapter(&gpu.adapter_info))
}
