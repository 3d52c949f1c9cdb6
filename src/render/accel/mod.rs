//! Primary and shadow rays through an object-space accelerator instead of the camera and
//! light grids (`--accel uniform|bvh`, [`super::Accel`]): the paper's Table 1 baseline (the
//! per-frame uniform grid, walked by IVW) and the LBVH of Fig. 10. The rays are the grids':
//! each pixel's camera-grid ray ([`primary_rays`]) closest-hit into the frame's hits, and
//! each light's shadow rays from [`Shadows::record_rays`] ([`shadow_rays`]) any-hit into the
//! shadow mask, so the frame's AOVs and image agree with the grids' frame.
//!
//! Nothing is read back inside a frame: the walks run a fixed number of rounds (first
//! [`FIRST_WALK_ROUNDS`]) and the rays they leave unfinished, like the builds'
//! overflow words, come back in the frame's status words ([`STATUS_BYTES`]); the renderer's
//! `finish` then grows what overflowed or raises the rounds ([`ObjectSpace::grow_for`]) and
//! redoes the frame. The heat AOV (triangles tested) stays 0: the walks do not count tests.

mod primary_rays;
mod shadow_rays;

use super::Accel;
use crate::camera_grid::gpu::{GpuCameraGrid, GridInputs};
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::lbvh::{LbvhBuild, LbvhTracer};
use crate::reference::CullMode;
use crate::shadow::Shadows;
use crate::uniform_grid::ivw::{TraceQuery, DEFAULT_STEP_BUDGET};
use crate::uniform_grid::{IvwTracer, RayBatch, UniformGrid};
use primary_rays::PrimaryRays;
use shadow_rays::{Occlusion, ShadowRays};

/// IVW rounds a frame records per trace to start with: enough for the walks of typical
/// scenes (a round is [`DEFAULT_STEP_BUDGET`] steps per ray).
const FIRST_WALK_ROUNDS: u32 = 4;
/// Each redo for unfinished walks multiplies the rounds by this.
const WALK_ROUNDS_GROWTH: u32 = 4;
/// The most rounds a trace records: far beyond any walk of a grid within
/// [`crate::uniform_grid::MAX_CELLS`] cells and the triangle capacities.
const MAX_WALK_ROUNDS: u32 = 1 << 16;

/// Status words a frame reads back (`u32` each), in this order.
const STATUS_WORDS: usize = 6;
/// Bytes of the status words.
pub(crate) const STATUS_BYTES: u64 = 4 * STATUS_WORDS as u64;
/// Primary rays the walk left unfinished.
const PRIMARY_WALKS_LEFT: usize = 0;
/// The most shadow rays one light's walk left unfinished (`shadow_rays.wgsl`).
const SHADOW_WALKS_LEFT: usize = 1;
/// The uniform grid's overflow word (candidates needed).
const UNIFORM_GRID_OVERFLOW: usize = 2;
/// The LBVH build's overflow word (triangles needed).
const LBVH_OVERFLOW: usize = 3;
/// The uniform grid's (cell, triangle) pairs.
const UNIFORM_GRID_PAIRS: usize = 4;
/// The uniform grid's cells.
const UNIFORM_GRID_CELLS: usize = 5;
/// Byte offset of `cell_count` in `UniformGridInfo`.
const INFO_CELL_COUNT: u64 = 12;

/// What a frame's status words say, for its statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct AccelCounts {
    /// (cell, triangle) pairs of the uniform grid.
    pub uniform_grid_pairs: u32,
    /// Cells of the uniform grid.
    pub uniform_grid_cells: u32,
}

/// The tracers of one accelerator.
enum Tracers {
    /// IVW over the renderer's uniform grid; one tracer per ray kind, since a tracer's
    /// parameters are written when it is recorded.
    Uniform {
        primary: Box<IvwTracer>,
        shadow: Box<IvwTracer>,
        /// The shadow walk's any hits, per ray.
        shadow_hits: wgpu::Buffer,
    },
    /// The LBVH, rebuilt every frame, and its traversal.
    Bvh {
        build: Box<LbvhBuild>,
        tracer: Box<LbvhTracer>,
    },
}

/// The object-space passes of a renderer for `--accel uniform` or `bvh`.
pub(crate) struct ObjectSpace {
    pixels: u32,
    primary_rays: PrimaryRays,
    shadow_rays: ShadowRays,
    /// The batch being traced: the primary rays, then each light's shadow rays.
    rays: wgpu::Buffer,
    /// Word 0: the pixels (the primary batch's count).
    pixel_count: wgpu::Buffer,
    tracers: Tracers,
    walk_rounds: u32,
    /// [`STATUS_WORDS`] words, cleared at the start of each frame.
    status: wgpu::Buffer,
}

impl ObjectSpace {
    /// The passes of `accel` for `pixels` primary rays, `None` for the grids.
    pub(crate) fn new(gpu: &Gpu, accel: Accel, pixels: u32) -> GpuResult<Option<Self>> {
        let none = wgpu::BufferUsages::empty();
        let n = u64::from(pixels);
        let tracers = match accel {
            Accel::Grids => return Ok(None),
            Accel::Uniform => Tracers::Uniform {
                primary: Box::new(IvwTracer::new(gpu, pixels, DEFAULT_STEP_BUDGET)?),
                shadow: Box::new(IvwTracer::new(gpu, pixels, DEFAULT_STEP_BUDGET)?),
                shadow_hits: gpu.storage_buffer("shadow walk hits", 16 * n, none)?,
            },
            Accel::Bvh => Tracers::Bvh {
                build: Box::new(LbvhBuild::new(gpu, 1 << 12)?),
                tracer: Box::new(LbvhTracer::new(gpu, pixels)?),
            },
        };
        Ok(Some(ObjectSpace {
            pixels,
            primary_rays: PrimaryRays::new(gpu)?,
            shadow_rays: ShadowRays::new(gpu)?,
            rays: gpu.storage_buffer("accel rays", 32 * n, none)?,
            pixel_count: gpu.upload("primary ray count", &[pixels], none)?,
            tracers,
            walk_rounds: FIRST_WALK_ROUNDS,
            status: gpu.storage_buffer("accel status", STATUS_BYTES, none)?,
        }))
    }

    /// Sizes the LBVH for a scene of `triangles` triangles (on upload).
    pub(crate) fn reserve(&mut self, gpu: &Gpu, triangles: u32) -> GpuResult<()> {
        if let Tracers::Bvh { build, .. } = &mut self.tracers {
            build.grow_for(gpu, triangles)?;
        }
        Ok(())
    }

    /// Clears the status words (before the frame's first pass).
    pub(crate) fn begin_frame(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.status, 0, None);
    }

    /// Records the LBVH build (`--accel bvh`).
    pub(crate) fn record_build(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        triangles: GridInputs<'_>,
    ) -> GpuResult<()> {
        match &self.tracers {
            Tracers::Bvh { build, .. } => build.record(gpu, pass, triangles),
            Tracers::Uniform { .. } => Err(mismatch("an LBVH build")),
        }
    }

    /// Records the primary rays of `camera_grid`'s camera and their closest hits (single-sided
    /// triangles culled from behind, as the camera grid does) into its hits buffer.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn record_primary(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        camera_grid: &GpuCameraGrid,
        uniform_grid: &UniformGrid,
        setup: &FrameSetup,
        triangles: GridInputs<'_>,
    ) -> GpuResult<()> {
        let pixels = self.pixels;
        self.primary_rays
            .record_generate(gpu, pass, camera_grid, &self.rays, pixels)?;
        let batch = RayBatch {
            rays: &self.rays,
            ray_count: &self.pixel_count,
        };
        match &mut self.tracers {
            Tracers::Uniform { primary, .. } => {
                let query = TraceQuery {
                    any_hit: false,
                    cull_back_faces: true,
                    cull_front_faces: false,
                };
                primary.record_batch(
                    gpu,
                    pass,
                    uniform_grid,
                    setup,
                    batch,
                    camera_grid.hits(),
                    query,
                    self.walk_rounds,
                )
            }
            Tracers::Bvh { build, tracer } => {
                let cull = CullMode::SingleSidedBackFaces;
                tracer.record_closest_hit(gpu, pass, build, triangles, batch, cull)?;
                self.primary_rays
                    .record_store_hits(gpu, pass, camera_grid, tracer.hits(), pixels)
            }
        }
    }

    /// Records the current light's shadow rays (after [`Shadows::record_rays`]) any-hit,
    /// single-sided triangles seen only from the side facing the light
    /// (`reference::shadow::light_visible`), into the shadow mask.
    pub(crate) fn record_shadow(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        shadows: &Shadows,
        uniform_grid: &UniformGrid,
        setup: &FrameSetup,
        triangles: GridInputs<'_>,
    ) -> GpuResult<()> {
        let pixels = self.pixels;
        self.shadow_rays
            .record_make(gpu, pass, shadows, &self.rays, pixels)?;
        let batch = RayBatch {
            rays: &self.rays,
            ray_count: shadows.ray_count(),
        };
        let occlusion = match &mut self.tracers {
            Tracers::Uniform {
                shadow,
                shadow_hits,
                ..
            } => {
                let query = TraceQuery {
                    any_hit: true,
                    cull_back_faces: false,
                    cull_front_faces: true,
                };
                let rounds = self.walk_rounds;
                shadow.record_batch(
                    gpu,
                    pass,
                    uniform_grid,
                    setup,
                    batch,
                    shadow_hits,
                    query,
                    rounds,
                )?;
                Occlusion::Hits {
                    hits: shadow_hits,
                    walks_left: shadow.remaining(rounds),
                }
            }
            Tracers::Bvh { build, tracer } => {
                let cull = CullMode::SingleSidedFrontFaces;
                tracer.record_any_hit_culled(gpu, pass, build, triangles, batch, cull)?;
                Occlusion::Flags(tracer.occluded())
            }
        };
        self.shadow_rays
            .record_apply(gpu, pass, shadows, occlusion, &self.status, pixels)
    }

    /// Records the copies of the frame's overflow words, unfinished walks and counters into
    /// the status words (after the last pass) and the status into `readback` at `offset`.
    pub(crate) fn record_status(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        uniform_grid: &UniformGrid,
        readback: &wgpu::Buffer,
        offset: u64,
    ) {
        let word = |index: usize| 4 * index as u64;
        let mut copy = |source: &wgpu::Buffer, from: u64, index: usize| {
            encoder.copy_buffer_to_buffer(source, from, &self.status, word(index), 4);
        };
        match &self.tracers {
            Tracers::Uniform { primary, .. } => {
                copy(primary.remaining(self.walk_rounds), 0, PRIMARY_WALKS_LEFT);
                copy(uniform_grid.overflow_buffer(), 0, UNIFORM_GRID_OVERFLOW);
                copy(uniform_grid.pairs_buffer(), 0, UNIFORM_GRID_PAIRS);
                copy(uniform_grid.info(), INFO_CELL_COUNT, UNIFORM_GRID_CELLS);
            }
            Tracers::Bvh { build, .. } => copy(build.overflow_buffer(), 0, LBVH_OVERFLOW),
        }
        encoder.copy_buffer_to_buffer(&self.status, 0, readback, offset, STATUS_BYTES);
    }

    /// The counters of a frame's status words.
    pub(crate) fn counts(status: &[u32]) -> AccelCounts {
        let word = |index: usize| status.get(index).copied().unwrap_or(0);
        AccelCounts {
            uniform_grid_pairs: word(UNIFORM_GRID_PAIRS),
            uniform_grid_cells: word(UNIFORM_GRID_CELLS),
        }
    }

    /// After a frame with these status words: grows what overflowed and raises the walks'
    /// rounds if rays were left unfinished; `true` when the frame must be redone.
    pub(crate) fn grow_for(
        &mut self,
        gpu: &Gpu,
        status: &[u32],
        uniform_grid: &mut UniformGrid,
    ) -> GpuResult<bool> {
        let word = |index: usize| status.get(index).copied().unwrap_or(0);
        let mut redo = false;
        let grid_needed = word(UNIFORM_GRID_OVERFLOW);
        if grid_needed != 0 {
            // The bounces may have grown the shared grid for this frame already.
            if grid_needed > uniform_grid.pair_capacity() {
                uniform_grid.grow_for(gpu, grid_needed)?;
            }
            redo = true;
        }
        let lbvh_needed = word(LBVH_OVERFLOW);
        if let (Tracers::Bvh { build, .. }, true) = (&mut self.tracers, lbvh_needed != 0) {
            // A tile submitted before an earlier tile grew the LBVH overflowed with the old
            // capacity: it is redone even when the capacity now suffices.
            build.grow_for(gpu, lbvh_needed)?;
            redo = true;
        }
        let left = word(PRIMARY_WALKS_LEFT).max(word(SHADOW_WALKS_LEFT));
        // An overflowed grid is empty, so its walks say nothing about the rounds needed.
        if left != 0 && !redo {
            if self.walk_rounds >= MAX_WALK_ROUNDS {
                return Err(GpuError::InvalidArgument(format!(
                    "{left} rays still walk the uniform grid after {} rounds",
                    self.walk_rounds
                )));
            }
            self.walk_rounds = (self.walk_rounds * WALK_ROUNDS_GROWTH).min(MAX_WALK_ROUNDS);
            redo = true;
        }
        Ok(redo)
    }
}

fn mismatch(what: &str) -> GpuError {
    GpuError::InvalidArgument(format!(
        "the frame graph asked for {what}, which this renderer's accelerator does not have"
    ))
}
