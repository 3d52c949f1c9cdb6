//! The renderer: per-frame geometry, the camera grid, primary rays and shading, recorded as
//! the frame graph's passes ([`graph`]), returning frames with images, AOVs and statistics.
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

pub mod graph;
mod shading;

use std::time::Instant;

pub use shading::{ShadeParams, Shading, ShadingOptions, TextureInfo};

use crate::camera_grid::gpu::{
    GpuCameraGrid, GpuGridConfig, GpuProjection, GridInputs, GridOverflow, DEFAULT_SLICE_COUNT,
    DEFAULT_TILES_PER_GROUP, DEFAULT_TILE_SIZE,
};
use crate::camera_grid::{GridParams, SliceSpacing};
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::scene::{Camera, GeometryKey, Scene};
use crate::timing::PassTimer;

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
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 256,
            height: 256,
            // The camera grid's measured defaults (BENCHMARKS.md, primary rays).
            grid: GridParams {
                tile_size: DEFAULT_TILE_SIZE,
                slice_count: DEFAULT_SLICE_COUNT,
                spacing: SliceSpacing::Uniform,
                near_clip: 1e-3,
            },
            tiles_per_group: DEFAULT_TILES_PER_GROUP,
            shading: ShadingOptions::default(),
            camera: None,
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
}

/// What one frame cost and what its stages counted.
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

/// Renders frames of scenes on one GPU, reusing its buffers from frame to frame.
pub struct Renderer<'g> {
    gpu: &'g Gpu,
    options: RenderOptions,
    setup: FrameSetup,
    grid: GpuCameraGrid,
    shading: Shading,
    timer: PassTimer,
    readback: wgpu::Buffer,
    uploaded: Option<(u64, GeometryKey)>,
}

/// Where each output lies in the renderer's one readback buffer: every output is copied
/// there at the end of the frame's commands and mapped once.
#[derive(Clone, Copy)]
struct ReadbackLayout {
    rgba8: u64,
    radiance: u64,
    hits: u64,
    heat: u64,
    normals: u64,
    counters: u64,
    overflow: u64,
    total: u64,
}

impl ReadbackLayout {
    fn new(pixels: u64) -> Self {
        let rgba8 = 0;
        let radiance = rgba8 + 4 * pixels;
        let hits = radiance + 16 * pixels;
        let heat = hits + 16 * pixels;
        let normals = heat + 4 * pixels;
        let counters = normals + 16 * pixels;
        let overflow = counters + 16;
        ReadbackLayout {
            rgba8,
            radiance,
            hits,
            heat,
            normals,
            counters,
            overflow,
            total: overflow + 8,
        }
    }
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
        let grid = GpuCameraGrid::new(
            gpu,
            GpuGridConfig {
                width: options.width,
                height: options.height,
                params: options.grid,
                tiles_per_group: options.tiles_per_group,
                triangle_capacity: 1 << 12,
                pair_capacity: 1 << 16,
            },
        )?;
        let layout = ReadbackLayout::new(u64::from(options.width) * u64::from(options.height));
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame readback"),
            size: layout.total,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Renderer {
            gpu,
            readback,
            setup: FrameSetup::new(gpu)?,
            shading: Shading::new(gpu, options.width, options.height)?,
            timer: PassTimer::new(gpu, graph::FRAME_PASSES.len() as u32),
            grid,
            options,
            uploaded: None,
        })
    }

    /// The options the renderer was made with.
    pub fn options(&self) -> &RenderOptions {
        &self.options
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

    /// Renders `scene` at `time` seconds.
    pub fn render(&mut self, scene: &Scene, time: f32) -> GpuResult<Frame> {
        let start = Instant::now();
        let gpu = self.gpu;
        let key = (scene.identity(), scene.geometry_key(time));
        if self.uploaded.as_ref() != Some(&key) {
            let geometry = scene.geometry_at(time);
            self.setup
                .upload_geometry(gpu, &geometry, &scene.materials)?;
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
            };
            self.grid.grow_for(gpu, wanted)?;
            self.uploaded = Some(key);
        }
        let inputs = scene.frame_inputs(time);
        self.setup.upload_frame(gpu, &inputs)?;
        let camera = self
            .options
            .camera
            .unwrap_or(inputs.camera)
            .with_resolution(self.options.width, self.options.height);
        if let Some(problem) = camera.problem() {
            return Err(GpuError::InvalidArgument(format!("camera: {problem}")));
        }
        let projection = camera
            .projection()
            .map_err(|e| GpuError::InvalidArgument(format!("camera: {e}")))?;
        let projection = GpuProjection::Pinhole(projection);
        self.grid.set_projection(gpu, &projection)?;
        self.shading.upload_frame(
            gpu,
            &projection.uniform(),
            &inputs.lights,
            &self.options.shading,
            &self.setup,
        )?;
        let mut redone = 0;
        loop {
            let pass_ms = self.record_and_submit()?;
            // The overflow words come back with the frame; an overflowed frame is dropped,
            // the capacities grow and the frame is redone.
            let (frame, overflow) = self.read_frame(time, pass_ms, redone, start)?;
            if !self.grid.grow_for(gpu, overflow)? {
                return Ok(frame);
            }
            redone += 1;
            // Each growth at least covers what the frame asked for, so a frame needs one
            // redo per stage at most; more means a stage keeps misreporting.
            if redone > MAX_FRAME_REDOS {
                return Err(GpuError::InvalidArgument(format!(
                    "frame at t = {time}: buffers still overflow after {MAX_FRAME_REDOS} regrowths"
                )));
            }
        }
    }

    fn record_and_submit(&mut self) -> GpuResult<Vec<(String, f64)>> {
        let gpu = self.gpu;
        let mut encoder = gpu.encoder("frame");
        // A frame that failed while recording may have left passes in the timer.
        self.timer.reset();
        let start = Instant::now();
        for pass in graph::FRAME_PASSES {
            let mut compute = self.timer.begin_pass(&mut encoder, pass.name)?;
            self.record_pass(pass.name, &mut compute)?;
        }
        self.timer.resolve(&mut encoder);
        let layout = self.readback_layout();
        let pixels = layout.radiance / 4;
        let copies = [
            (self.shading.rgba8(), layout.rgba8, 4 * pixels),
            (self.shading.radiance(), layout.radiance, 16 * pixels),
            (self.grid.hits(), layout.hits, 16 * pixels),
            (self.grid.triangles_tested(), layout.heat, 4 * pixels),
            (self.shading.normals(), layout.normals, 16 * pixels),
            (self.grid.counters(), layout.counters, 16),
            (self.grid.overflow_buffer(), layout.overflow, 8),
        ];
        for (source, offset, bytes) in copies {
            encoder.copy_buffer_to_buffer(source, 0, &self.readback, offset, bytes);
        }
        gpu.submit_and_wait(encoder)?;
        let cpu_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(self
            .timer
            .read(gpu)?
            .unwrap_or_else(|| vec![("frame".to_string(), cpu_ms)]))
    }

    /// Records one pass of [`graph::FRAME_PASSES`].
    fn record_pass(&mut self, name: &str, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        let gpu = self.gpu;
        let inputs = GridInputs {
            vertices: self.setup.triangle_vertices(),
            triangle_flags: self.setup.triangle_flags(),
            triangle_count: self.setup.triangle_count_buffer(),
        };
        match name {
            "triangle setup" => self.setup.record(gpu, pass),
            "camera grid build" => self.grid.record_build(gpu, pass, inputs),
            "primary trace" => self.grid.record_trace(gpu, pass, inputs),
            "shading" => self
                .shading
                .record(gpu, pass, self.grid.hits(), &self.setup),
            other => Err(GpuError::InvalidArgument(format!(
                "the frame graph names a pass {other:?} that the renderer cannot record"
            ))),
        }
    }

    fn readback_layout(&self) -> ReadbackLayout {
        ReadbackLayout::new(u64::from(self.options.width) * u64::from(self.options.height))
    }

    fn read_frame(
        &self,
        time: f32,
        pass_ms: Vec<(String, f64)>,
        redone: u32,
        start: Instant,
    ) -> GpuResult<(Frame, GridOverflow)> {
        let layout = self.readback_layout();
        let (rgba8, linear, hits, heat, normals, counters, overflow) =
            self.gpu
                .read_mapped(&self.readback, "reading the frame back", |view| {
                    let bytes = |from: u64, to: u64| &view[from as usize..to as usize];
                    (
                        bytes(layout.rgba8, layout.radiance).to_vec(),
                        bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(bytes(
                            layout.radiance,
                            layout.hits,
                        )),
                        bytemuck::pod_collect_to_vec::<u8, crate::reference::RayHit>(bytes(
                            layout.hits,
                            layout.heat,
                        )),
                        bytemuck::pod_collect_to_vec::<u8, u32>(bytes(layout.heat, layout.normals)),
                        bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(bytes(
                            layout.normals,
                            layout.counters,
                        )),
                        bytemuck::pod_collect_to_vec::<u8, u32>(bytes(
                            layout.counters,
                            layout.overflow,
                        )),
                        bytemuck::pod_collect_to_vec::<u8, u32>(bytes(
                            layout.overflow,
                            layout.total,
                        )),
                    )
                })?;
        let stats = FrameStats {
            time,
            pass_ms,
            wall_ms: start.elapsed().as_secs_f64() * 1e3,
            triangles: self.setup.triangle_count(),
            binned_triangles: counters[0],
            pairs: counters[1],
            non_empty_cells: counters[2],
            largest_cell: counters[3],
            triangles_tested: heat.iter().map(|&h| u64::from(h)).sum(),
            redone,
        };
        let overflow = GridOverflow {
            pairs: overflow[0],
            triangles: overflow[1],
        };
        let frame = Frame {
            width: self.options.width,
            height: self.options.height,
            rgba8,
            linear,
            aovs: Aovs {
                depth: hits.iter().map(|h| h.t).collect(),
                prim: hits.iter().map(|h| h.triangle).collect(),
                normal: normals.iter().map(|n| [n[0], n[1], n[2]]).collect(),
                heat,
            },
            stats,
        };
        Ok((frame, overflow))
    }
}
