//! The renderer: per-frame geometry, the camera grid, primary rays, per-light shadow rays
//! through light grids ([`crate::shadow`]) and shading, recorded as the frame graph's passes
//! ([`graph`]), returning frames with images, AOVs and statistics.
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
use crate::scene::{Camera, GeometryKey, GpuLight, Scene};
use crate::shadow::{LightStats, ShadowInputs, ShadowOptions, Shadows};
use crate::timing::PassTimer;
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
            shadows: ShadowOptions::default(),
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
    /// Per light: shadow rays, light-grid pairs, non-empty light cells, chunks launched.
    pub lights: Vec<LightStats>,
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
    shadows: Shadows,
    shading: Shading,
    passes: Vec<graph::Pass>,
    timer: PassTimer,
    timer_passes: usize,
    readback: wgpu::Buffer,
    uploaded: Option<(u64, GeometryKey)>,
}

/// What a frame hands back to the CPU. Each is copied into the renderer's one readback
/// buffer at the end of the frame's commands ([`Renderer::outputs`] is the one list of
/// sources and sizes) and the buffer is mapped once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Output {
    Rgba8,
    Radiance,
    Hits,
    Heat,
    Normals,
    GridCounters,
    GridOverflow,
    ShadowMask,
    LightStats,
}

/// The outputs' bytes after the readback, by output.
struct Readback(Vec<(Output, Vec<u8>)>);

impl Readback {
    fn take<T: bytemuck::Pod>(&mut self, output: Output) -> Vec<T> {
        let index = self
            .0
            .iter()
            .position(|(o, _)| *o == output)
            .expect("every output is read back");
        bytemuck::pod_collect_to_vec(&std::mem::take(&mut self.0[index].1))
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
        let passes = graph::frame_passes(0);
        Ok(Renderer {
            gpu,
            readback: readback_buffer(gpu, 4),
            setup: FrameSetup::new(gpu)?,
            shadows: Shadows::new(gpu, options.width, options.height, options.shadows, 1 << 12)?,
            shading: Shading::new(gpu, options.width, options.height)?,
            timer: PassTimer::new(gpu, passes.len() as u32),
            timer_passes: passes.len(),
            passes,
            grid,
            options,
            uploaded: None,
        })
    }

    /// The options the renderer was made with.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// The passes of the last frame, in order.
    pub fn passes(&self) -> &[graph::Pass] {
        &self.passes
    }

    /// The shadow stages (their buffers hold the last light's state after a frame).
    pub fn shadows(&self) -> &Shadows {
        &self.shadows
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
            // Size the grids for the new geometry up front (as an overflow would, four pairs
            // a triangle to start), so a big scene's first frame is not redone.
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
            self.shadows.reserve(gpu, triangles)?;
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
        let lights: Vec<GpuLight> = inputs
            .lights
            .iter()
            .map(|light| GpuLight {
                intensity: light.intensity * self.options.shading.light_scale,
                ..light.to_gpu()
            })
            .collect();
        self.shadows.upload_lights(gpu, &lights)?;
        self.passes = graph::frame_passes(self.shadows.light_count());
        if self.passes.len() > self.timer_passes {
            self.timer = PassTimer::new(gpu, self.passes.len() as u32);
            self.timer_passes = self.passes.len();
        }
        let mut redone = 0;
        loop {
            let pass_ms = self.record_and_submit()?;
            // The overflow words come back with the frame; an overflowed frame is dropped,
            // the capacities grow and the frame is redone.
            let (frame, overflow, light_overflow) =
                self.read_frame(time, pass_ms, redone, start)?;
            let grew_camera_grid = self.grid.grow_for(gpu, overflow)?;
            let grew_light_grid = self.shadows.grow_for(gpu, light_overflow)?;
            if !(grew_camera_grid || grew_light_grid) {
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

    /// What the frame hands back: each output's source buffer and bytes.
    fn outputs(&self) -> Vec<(Output, &wgpu::Buffer, u64)> {
        let pixels = u64::from(self.options.width) * u64::from(self.options.height);
        let mask_words = u64::from(self.shadows.mask_words());
        vec![
            (Output::Rgba8, self.shading.rgba8(), 4 * pixels),
            (Output::Radiance, self.shading.radiance(), 16 * pixels),
            (Output::Hits, self.grid.hits(), 16 * pixels),
            (Output::Heat, self.grid.triangles_tested(), 4 * pixels),
            (Output::Normals, self.shading.normals(), 16 * pixels),
            (Output::GridCounters, self.grid.counters(), 16),
            (Output::GridOverflow, self.grid.overflow_buffer(), 8),
            (
                Output::ShadowMask,
                self.shadows.shadow_mask(),
                4 * mask_words * pixels,
            ),
            (
                Output::LightStats,
                self.shadows.stats_buffer(),
                self.shadows.stats_bytes(),
            ),
        ]
    }

    fn record_and_submit(&mut self) -> GpuResult<Vec<(String, f64)>> {
        let gpu = self.gpu;
        let mut encoder = gpu.encoder("frame");
        // A frame that failed while recording may have left passes in the timer.
        self.timer.reset();
        let start = Instant::now();
        let passes = std::mem::take(&mut self.passes);
        let recorded = passes.iter().try_for_each(|pass| {
            self.prepare_pass(pass.kind, &mut encoder);
            let mut compute = self.timer.begin_pass(&mut encoder, &pass.name)?;
            self.record_pass(pass.kind, &mut compute)
        });
        self.passes = passes;
        recorded?;
        self.timer.resolve(&mut encoder);
        let total: u64 = self.outputs().iter().map(|(_, _, bytes)| bytes).sum();
        if self.readback.size() < total {
            self.readback = readback_buffer(gpu, total);
        }
        let mut offset = 0;
        for (_, source, bytes) in self.outputs() {
            if bytes > 0 {
                encoder.copy_buffer_to_buffer(source, 0, &self.readback, offset, bytes);
            }
            offset += bytes;
        }
        gpu.submit_and_wait(encoder)?;
        let cpu_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(self
            .timer
            .read(gpu)?
            .unwrap_or_else(|| vec![("frame".to_string(), cpu_ms)]))
    }

    /// Copies a pass needs in place before it starts (per-light state lives in shared
    /// buffers, filled on the GPU).
    fn prepare_pass(&self, kind: PassKind, encoder: &mut wgpu::CommandEncoder) {
        match kind {
            PassKind::LightGridFit(light) => self.shadows.prepare_fit(encoder, light),
            PassKind::LightGridBuild(_) => self.shadows.prepare_build(encoder),
            _ => {}
        }
    }

    /// Records one pass of the frame graph.
    fn record_pass(&mut self, kind: PassKind, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        let gpu = self.gpu;
        let triangles = GridInputs {
            vertices: self.setup.triangle_vertices(),
            transforms: self.setup.transforms(),
            triangle_flags: self.setup.triangle_flags(),
            triangle_count: self.setup.triangle_count_buffer(),
        };
        let shadow_inputs = ShadowInputs {
            camera: self.grid.camera_buffer(),
            hits: self.grid.hits(),
            triangles,
        };
        match kind {
            PassKind::TriangleSetup => self.setup.record(gpu, pass),
            PassKind::CameraGridBuild => self.grid.record_build(gpu, pass, triangles),
            PassKind::PrimaryTrace => self.grid.record_trace(gpu, pass, triangles),
            PassKind::LightGridFit(_) => self.shadows.record_fit(gpu, pass, shadow_inputs),
            PassKind::LightGridBuild(_) => self.shadows.record_build(gpu, pass, shadow_inputs),
            PassKind::ShadowReorder(_) => self.shadows.record_reorder(gpu, pass),
            PassKind::ShadowTrace(_) => self.shadows.record_trace(gpu, pass, shadow_inputs),
            PassKind::Shading => self.shading.record(
                gpu,
                pass,
                self.grid.hits(),
                self.shadows.shadow_mask(),
                &self.setup,
            ),
        }
    }

    fn read_frame(
        &self,
        time: f32,
        pass_ms: Vec<(String, f64)>,
        redone: u32,
        start: Instant,
    ) -> GpuResult<(Frame, GridOverflow, GridOverflow)> {
        let outputs = self.outputs();
        let mut readback =
            self.gpu
                .read_mapped(&self.readback, "reading the frame back", |view| {
                    let mut offset = 0;
                    Readback(
                        outputs
                            .iter()
                            .map(|&(output, _, bytes)| {
                                let range = offset as usize..(offset + bytes) as usize;
                                offset += bytes;
                                (output, view[range].to_vec())
                            })
                            .collect(),
                    )
                })?;
        let rgba8: Vec<u8> = readback.take(Output::Rgba8);
        let linear: Vec<[f32; 4]> = readback.take(Output::Radiance);
        let hits: Vec<crate::reference::RayHit> = readback.take(Output::Hits);
        let heat: Vec<u32> = readback.take(Output::Heat);
        let normals: Vec<[f32; 4]> = readback.take(Output::Normals);
        let counters: Vec<u32> = readback.take(Output::GridCounters);
        let overflow: Vec<u32> = readback.take(Output::GridOverflow);
        let light_mask: Vec<u32> = readback.take(Output::ShadowMask);
        let light_words: Vec<u32> = readback.take(Output::LightStats);
        let (light_overflow, light_stats) = Shadows::parse_stats(&light_words);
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
            lights: light_stats,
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
                barycentric: hits.iter().map(|h| [h.u, h.v]).collect(),
                shadow,
                light_mask,
            },
            stats,
        };
        Ok((frame, overflow, light_overflow))
    }
}

fn readback_buffer(gpu: &Gpu, size: u64) -> wgpu::Buffer {
    gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("frame readback"),
        size: size.max(4),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}
