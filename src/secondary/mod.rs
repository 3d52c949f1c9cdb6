//! Secondary rays in the renderer (the paper's section 5 in a frame): per bounce, on the GPU
//! and with no readback, the children of the live hits (reflection, then refraction;
//! `shaders/bounce_spawn.wgsl`) are counted, scanned and written in parent order, so each
//! pixel's rays stay contiguous; their closest hits are traced through the frame's uniform
//! grid by IVW or EC ([`crate::trace::Secondary`]); their shadow rays, one per light, go
//! through the same grid any-hit (`shaders/bounce_shadow_rays.wgsl`); they are shaded by the
//! same function as the primary hits and each pixel's run of rays is summed in list order into
//! its radiance (`shaders/bounce_shade.wgsl`).
//!
//! Every kernel of a bounce is dispatched indirectly over its list, sized on the GPU from the
//! count the spawning wrote (the first bounce's parents are the pixels), and IVW and EC take
//! that count as their batch's. A list that would exceed the capacity, or IVW walks still running after the rounds
//! recorded, show in [`BounceStats`]; the renderer grows ([`Bounces::grow_for`]) and redoes
//! the frame. [`cpu`] mirrors the spawning of children.
//!
//! Whitted weighting (`Material`'s formula): a hit that spawns children (its ray's bounce is
//! below `bounces`) weights its local term by `1 - max(mirror) - transmission`; the mirror ray
//! carries `mirror + transmission * F` (Fresnel F for dielectrics, 1 under total internal
//! reflection), the refracted ray `transmission * (1 - F)`. Hits of the last bounce are shaded
//! with their whole local term, so `bounces = 0` gives the image of a renderer without
//! secondary rays. Secondary rays hit triangles from both sides (rays inside glass meet its
//! back faces).

pub mod cpu;

use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::kernel::Kernel;
use crate::primitives::Scan;
use crate::render::Shading;
use crate::uniform_grid::ivw::{TraceQuery, DEFAULT_STEP_BUDGET};
use crate::uniform_grid::{EcTracer, IvwTracer, RayBatch, UniformGrid};

/// The most bounces a frame may trace (each may double a pixel's rays).
pub const MAX_BOUNCES: u32 = 8;
/// IVW rounds recorded per trace at first; a frame that leaves walks running quadruples them.
pub const DEFAULT_IVW_ROUNDS: u32 = 4;
/// The most IVW rounds a trace may record (each takes `DEFAULT_STEP_BUDGET` steps a ray).
pub const MAX_IVW_ROUNDS: u32 = 1 << 12;
/// Invocations of the bounce kernels (`BOUNCE_GROUP_SIZE`).
const GROUP_SIZE: u32 = 256;
/// Words of the statistics buffer: needed capacity, walks left, rays per bounce.
const STAT_WORDS: usize = 2 + MAX_BOUNCES as usize;

crate::gpu_struct! {
    /// Parameters of one bounce's kernels (`shaders/shared/bounce.wgsl`).
    pub struct BounceParams {
        pub pixel_count: u32,
        pub capacity: u32,
        pub light_count: u32,
        pub depth: u32,
        pub contraction_guard: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

crate::gpu_struct! {
    /// The path a secondary ray continues: its radiance weight and its pixel.
    pub struct PathInfo {
        pub weight: [f32; 3],
        pub pixel: u32,
    }
}

/// Which tracer finds the secondary rays' closest hits (shadow rays always walk, IVW).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SecondaryTracer {
    /// Independent Voxel Walk.
    Ivw,
    /// Enforced Coherence.
    Ec,
}

/// What a frame's bounces counted, read back with the frame.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct BounceStats {
    /// Rays a bounce's list needed beyond its capacity (0: none overflowed).
    pub needed: u32,
    /// Most IVW walks a trace left running after its rounds (0: all finished).
    pub walks_left: u32,
    /// Secondary rays per bounce.
    pub rays: Vec<u32>,
    /// (cell, ray) pairs EC needed beyond its capacity (0: none overflowed).
    pub ec_pairs_needed: u32,
}

/// One bounce's rays as read back by [`Bounces::read_list`] (for tests and tools).
#[derive(Clone, Debug, PartialEq)]
pub struct BounceList {
    /// The rays, each pixel's contiguous, in parent order.
    pub rays: Vec<crate::uniform_grid::Ray>,
    /// Their weights and pixels.
    pub paths: Vec<PathInfo>,
    /// Their closest hits.
    pub hits: Vec<crate::reference::RayHit>,
}

/// The things a bounce reads from the rest of the frame.
#[derive(Clone, Copy)]
pub struct BounceInputs<'a> {
    /// Materials, lights, camera, shading parameters and the radiance and image buffers.
    pub shading: &'a Shading,
    /// The frame's triangles.
    pub setup: &'a FrameSetup,
    /// The primary hits, one `RayHit` per pixel.
    pub primary_hits: &'a wgpu::Buffer,
    /// The frame's uniform grid.
    pub grid: &'a UniformGrid,
}

/// The bounce stages' kernels and buffers.
pub struct Bounces {
    bounces: u32,
    pixels: u32,
    capacity: u32,
    lights: u32,
    rounds: u32,
    tracer: SecondaryTracer,
    begin_frame: Kernel,
    begin_bounce: Kernel,
    count_children: Kernel,
    emit_children: Kernel,
    spawn_shadow_rays: Kernel,
    count_shadow_rays: Kernel,
    note_walks_left: Kernel,
    shade_rays: Kernel,
    accumulate: Kernel,
    resolve_image: Kernel,
    scan: Scan,
    closest: IvwTracer,
    any_hit: IvwTracer,
    ec: Option<EcTracer>,
    params: Vec<wgpu::Buffer>,
    rays: [wgpu::Buffer; 2],
    paths: [wgpu::Buffer; 2],
    hits: [wgpu::Buffer; 2],
    counts: [wgpu::Buffer; 2],
    pixel_count: wgpu::Buffer,
    child_counts: wgpu::Buffer,
    child_offsets: wgpu::Buffer,
    shadow_rays: wgpu::Buffer,
    shadow_count: wgpu::Buffer,
    shadow_hits: wgpu::Buffer,
    ray_radiance: wgpu::Buffer,
    stats: wgpu::Buffer,
    bounce1: wgpu::Buffer,
}

impl Bounces {
    /// Stages for `bounces` (0..=[`MAX_BOUNCES`]) bounces of `pixels` pixels, lists of
    /// `capacity` rays and shadow rays for `lights` lights (a list's shadow rays must fit one
    /// storage binding: [`Bounces::max_capacity`]).
    pub fn new(
        gpu: &Gpu,
        pixels: u32,
        bounces: u32,
        tracer: SecondaryTracer,
        capacity: u32,
        lights: u32,
    ) -> GpuResult<Self> {
        check_bounces(bounces)?;
        let capacity = capacity.max(1);
        let lights = lights.max(1);
        // The first bounce's parents are the pixels.
        let parents = u64::from(capacity.max(pixels));
        let shadow_rays = u64::from(capacity) * u64::from(lights);
        let limit = gpu.max_storage_binding();
        if 32 * shadow_rays > limit || shadow_rays > u64::from(u32::MAX) {
            return Err(GpuError::CapacityTooLarge {
                what: "secondary shadow rays",
                requested: 32 * shadow_rays,
                limit,
            });
        }
        let k = |shader: &str, entry: &str| Kernel::new(gpu, shader, entry, &[]);
        let none = wgpu::BufferUsages::empty();
        let per_ray =
            |label: &str, bytes: u64| gpu.storage_buffer(label, bytes * u64::from(capacity), none);
        let per_parent = |label: &str| gpu.storage_buffer(label, 4 * parents, none);
        let pair = |label: &str, bytes: u64| -> GpuResult<[wgpu::Buffer; 2]> {
            Ok([per_ray(label, bytes)?, per_ray(label, bytes)?])
        };
        let params = (0..MAX_BOUNCES)
            .map(|_| gpu.uniform("bounce params", &BounceParams::default()))
            .collect();
        Ok(Bounces {
            bounces,
            pixels,
            capacity,
            lights,
            rounds: DEFAULT_IVW_ROUNDS,
            tracer,
            begin_frame: k("bounce_spawn.wgsl", "begin_frame")?,
            begin_bounce: k("bounce_spawn.wgsl", "begin_bounce")?,
            count_children: k("bounce_spawn.wgsl", "count_children")?,
            emit_children: k("bounce_spawn.wgsl", "emit_children")?,
            spawn_shadow_rays: k("bounce_shadow_rays.wgsl", "spawn_shadow_rays")?,
            count_shadow_rays: k("bounce_shadow_rays.wgsl", "count_shadow_rays")?,
            note_walks_left: k("bounce_shadow_rays.wgsl", "note_walks_left")?,
            shade_rays: k("bounce_shade.wgsl", "shade_rays")?,
            accumulate: k("bounce_shade.wgsl", "accumulate")?,
            resolve_image: k("bounce_shade.wgsl", "resolve_image")?,
            scan: Scan::exclusive(gpu, parents as u32)?,
            closest: IvwTracer::new(gpu, capacity, DEFAULT_STEP_BUDGET)?,
            any_hit: IvwTracer::new(gpu, shadow_rays as u32, DEFAULT_STEP_BUDGET)?,
            ec: None,
            params,
            rays: pair("bounce rays", 32)?,
            paths: pair("bounce paths", 16)?,
            hits: pair("bounce hits", 16)?,
            counts: [
                gpu.storage_buffer("bounce ray count", 16, wgpu::BufferUsages::INDIRECT)?,
                gpu.storage_buffer("bounce ray count", 16, wgpu::BufferUsages::INDIRECT)?,
            ],
            pixel_count: gpu.upload("bounce pixel count", &[pixels, 0, 0, 0], none)?,
            child_counts: per_parent("bounce child counts")?,
            child_offsets: per_parent("bounce child offsets")?,
            shadow_rays: gpu.storage_buffer("bounce shadow rays", 32 * shadow_rays, none)?,
            shadow_count: gpu.storage_buffer("bounce shadow ray count", 4, none)?,
            shadow_hits: gpu.storage_buffer("bounce shadow hits", 16 * shadow_rays, none)?,
            ray_radiance: per_ray("bounce ray radiance", 16)?,
            stats: gpu.storage_buffer("bounce stats", 4 * STAT_WORDS as u64, none)?,
            bounce1: gpu.storage_buffer("bounce1 aov", 8 * u64::from(pixels.max(1)), none)?,
        })
    }

    /// The most rays a list may hold with `lights` lights: its shadow rays (32 bytes each,
    /// one per light) fill one storage binding.
    pub fn max_capacity(gpu: &Gpu, lights: u32) -> u32 {
        (gpu.max_storage_binding() / (32 * u64::from(lights.max(1)))).min(u64::from(u32::MAX))
            as u32
    }

    /// Bounces traced per frame.
    pub fn bounces(&self) -> u32 {
        self.bounces
    }

    /// Rays one bounce's list holds.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// IVW rounds recorded per trace.
    pub fn rounds(&self) -> u32 {
        self.rounds
    }

    /// The closest-hit tracer of secondary rays.
    pub fn tracer(&self) -> SecondaryTracer {
        self.tracer
    }

    /// Makes room for shadow rays of `lights` lights (reallocates when more than before).
    pub fn reserve_lights(&mut self, gpu: &Gpu, lights: u32) -> GpuResult<()> {
        if lights > self.lights {
            let capacity = self.capacity.min(Self::max_capacity(gpu, lights));
            *self = self.resized(gpu, capacity, lights)?;
        }
        Ok(())
    }

    /// Rebuilds the EC tracer when the uniform grid's cell budget changed (after the grid
    /// was reserved or grown).
    pub fn fit_grid(&mut self, gpu: &Gpu, grid: &UniformGrid) -> GpuResult<()> {
        if self.tracer != SecondaryTracer::Ec || self.bounces == 0 {
            return Ok(());
        }
        let fits = self
            .ec
            .as_ref()
            .is_some_and(|ec| ec.fits(grid, self.capacity));
        if !fits {
            let pairs = self
                .ec
                .as_ref()
                .map_or(self.capacity.saturating_mul(16), EcTracer::pair_capacity);
            self.ec = Some(EcTracer::new(gpu, grid, self.capacity, pairs)?);
        }
        Ok(())
    }

    fn resized(&self, gpu: &Gpu, capacity: u32, lights: u32) -> GpuResult<Self> {
        let mut grown = Bounces::new(
            gpu,
            self.pixels,
            self.bounces,
            self.tracer,
            capacity,
            lights,
        )?;
        grown.rounds = self.rounds;
        Ok(grown)
    }

    /// After a frame whose statistics read `stats`: grows what overflowed (list capacity,
    /// IVW rounds, EC pairs); returns whether the frame must be redone (anything overflowed,
    /// grown now or by an earlier frame).
    pub fn grow_for(
        &mut self,
        gpu: &Gpu,
        grid: &UniformGrid,
        stats: &BounceStats,
    ) -> GpuResult<bool> {
        let mut grew = false;
        if stats.walks_left > 0 {
            if self.rounds >= MAX_IVW_ROUNDS {
                return Err(GpuError::InvalidArgument(format!(
                    "secondary rays still walking after {MAX_IVW_ROUNDS} IVW rounds"
                )));
            }
            // Four times as many: a frame is redone at most a few times.
            self.rounds = (self.rounds * 4).min(MAX_IVW_ROUNDS);
            grew = true;
        }
        if stats.needed > 0 {
            // A frame submitted before an earlier one grew the lists (the next tile of a
            // tiled frame) may need what the capacity now holds: it has no rays all the same.
            if stats.needed > self.capacity {
                let most = Self::max_capacity(gpu, self.lights).max(stats.needed);
                let capacity = stats.needed.max(self.capacity.saturating_mul(2)).min(most);
                *self = self.resized(gpu, capacity, self.lights)?;
                self.ec = None;
            }
            grew = true;
        }
        if stats.ec_pairs_needed > 0 {
            if let Some(ec) = &self.ec {
                self.ec = Some(ec.grow_for(gpu, grid, stats.ec_pairs_needed)?);
                grew = true;
            }
        }
        self.fit_grid(gpu, grid)?;
        Ok(grew)
    }

    /// Writes the parameters of every bounce for `lights` lights (before recording).
    pub fn upload_frame(&self, gpu: &Gpu, lights: u32) {
        for (depth, buffer) in (1..).zip(&self.params) {
            let params = BounceParams {
                pixel_count: self.pixels,
                capacity: self.capacity,
                light_count: lights,
                depth,
                ..Default::default()
            };
            gpu.queue
                .write_buffer(buffer, 0, bytemuck::bytes_of(&params));
        }
    }

    fn all_buffers<'a>(
        &'a self,
        depth: u32,
        inputs: BounceInputs<'a>,
    ) -> Vec<(&'a str, &'a wgpu::Buffer)> {
        let (child, parent) = ((depth % 2) as usize, ((depth + 1) % 2) as usize);
        let (textures, texels) = inputs.shading.textures();
        let parent_hits = if depth == 1 {
            inputs.primary_hits
        } else {
            &self.hits[parent]
        };
        vec![
            ("params", inputs.shading.params()),
            ("camera", inputs.shading.camera()),
            ("bounce", &self.params[(depth - 1) as usize]),
            ("triangles", inputs.setup.triangles()),
            ("uvs", inputs.setup.uvs()),
            ("normals", inputs.setup.normals()),
            ("positions", inputs.setup.positions()),
            ("materials", inputs.shading.materials()),
            ("textures", textures),
            ("texels", texels),
            ("lights", inputs.shading.lights()),
            ("parent_rays", &self.rays[parent]),
            ("parent_paths", &self.paths[parent]),
            ("parent_hits", parent_hits),
            (
                "parent_count",
                if depth == 1 {
                    &self.pixel_count
                } else {
                    &self.counts[parent]
                },
            ),
            ("child_counts", &self.child_counts),
            ("child_offsets", &self.child_offsets),
            ("child_rays", &self.rays[child]),
            ("child_paths", &self.paths[child]),
            ("child_count", &self.counts[child]),
            ("rays", &self.rays[child]),
            ("paths", &self.paths[child]),
            ("hits", &self.hits[child]),
            ("ray_count", &self.counts[child]),
            ("shadow_rays", &self.shadow_rays),
            ("shadow_count", &self.shadow_count),
            ("shadow_hits", &self.shadow_hits),
            ("ray_radiance", &self.ray_radiance),
            ("radiance_out", inputs.shading.radiance()),
            ("rgba8_out", inputs.shading.rgba8()),
            ("bounce1_out", &self.bounce1),
            ("stats", &self.stats),
        ]
    }

    fn run(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        kernel: &Kernel,
        all: &[(&str, &wgpu::Buffer)],
        elements: u32,
    ) -> GpuResult<()> {
        let group = kernel.bind_used(gpu, all)?;
        kernel.dispatch(pass, &group, elements.div_ceil(GROUP_SIZE).max(1));
        Ok(())
    }

    /// Dispatches `kernel` over the rays of list `list`, sized on the GPU by its count.
    fn run_over_list(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        kernel: &Kernel,
        all: &[(&str, &wgpu::Buffer)],
        list: usize,
    ) -> GpuResult<()> {
        let group = kernel.bind_used(gpu, all)?;
        kernel.dispatch_indirect(pass, &group, &self.counts[list], 4);
        Ok(())
    }

    /// Dispatches `kernel` over the parents of bounce `depth`: the pixels for the first.
    fn run_over_parents(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        kernel: &Kernel,
        all: &[(&str, &wgpu::Buffer)],
        depth: u32,
    ) -> GpuResult<()> {
        if depth == 1 {
            self.run(gpu, pass, kernel, all, self.pixels)
        } else {
            self.run_over_list(gpu, pass, kernel, all, ((depth + 1) % 2) as usize)
        }
    }

    /// Records the spawning of bounce `depth`'s rays (1-based) from the previous list (the
    /// primary hits for the first).
    pub fn record_spawn(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        depth: u32,
        inputs: BounceInputs<'_>,
    ) -> GpuResult<()> {
        let all = self.all_buffers(depth, inputs);
        if depth == 1 {
            self.run(gpu, pass, &self.begin_frame, &all, self.pixels)?;
        }
        let parent_count = if depth == 1 {
            &self.pixel_count
        } else {
            &self.counts[((depth + 1) % 2) as usize]
        };
        self.run(gpu, pass, &self.begin_bounce, &all, 1)?;
        self.run_over_parents(gpu, pass, &self.count_children, &all, depth)?;
        self.scan.record(
            gpu,
            pass,
            &self.child_counts,
            None,
            &self.child_offsets,
            parent_count,
        )?;
        self.run_over_parents(gpu, pass, &self.emit_children, &all, depth)
    }

    /// Records the outputs of a frame that traces no secondary ray (its scene spawns none):
    /// the counters and the bounce1 AOV as bounces without rays leave them.
    pub fn record_no_rays(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: BounceInputs<'_>,
    ) -> GpuResult<()> {
        let all = self.all_buffers(1, inputs);
        self.run(gpu, pass, &self.begin_frame, &all, self.pixels)
    }

    /// Records the closest hits of bounce `depth`'s rays through the uniform grid.
    pub fn record_trace(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        depth: u32,
        inputs: BounceInputs<'_>,
    ) -> GpuResult<()> {
        let child = (depth % 2) as usize;
        let query = TraceQuery {
            any_hit: false,
            cull_back_faces: false,
            cull_front_faces: false,
        };
        let batch = RayBatch {
            rays: &self.rays[child],
            ray_count: &self.counts[child],
        };
        match (self.tracer, &self.ec) {
            (SecondaryTracer::Ec, Some(ec)) => ec.record_batch(
                gpu,
                pass,
                inputs.grid,
                inputs.setup,
                batch,
                &self.hits[child],
                query,
            ),
            _ => {
                self.closest.record_batch(
                    gpu,
                    pass,
                    inputs.grid,
                    inputs.setup,
                    batch,
                    &self.hits[child],
                    query,
                    self.rounds,
                )?;
                self.note_walks(gpu, pass, &self.closest)
            }
        }
    }

    fn note_walks(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        tracer: &IvwTracer,
    ) -> GpuResult<()> {
        let all = [
            ("walks_left", tracer.remaining(self.rounds)),
            ("stats", &self.stats),
        ];
        self.run(gpu, pass, &self.note_walks_left, &all, 1)
    }

    /// Records the shadow rays of bounce `depth`'s hits towards the frame's lights and
    /// their any-hit trace through the uniform grid.
    pub fn record_shadows(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        depth: u32,
        inputs: BounceInputs<'_>,
    ) -> GpuResult<()> {
        let all = self.all_buffers(depth, inputs);
        let child = (depth % 2) as usize;
        self.run(gpu, pass, &self.count_shadow_rays, &all, 1)?;
        self.run_over_list(gpu, pass, &self.spawn_shadow_rays, &all, child)?;
        let query = TraceQuery {
            any_hit: true,
            cull_back_faces: true,
            cull_front_faces: false,
        };
        let batch = RayBatch {
            rays: &self.shadow_rays,
            ray_count: &self.shadow_count,
        };
        self.any_hit.record_batch(
            gpu,
            pass,
            inputs.grid,
            inputs.setup,
            batch,
            &self.shadow_hits,
            query,
            self.rounds,
        )?;
        self.note_walks(gpu, pass, &self.any_hit)
    }

    /// Records the shading of bounce `depth`'s hits and their accumulation into the
    /// radiance, then, after the last bounce, the image.
    pub fn record_shade(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        depth: u32,
        inputs: BounceInputs<'_>,
    ) -> GpuResult<()> {
        let all = self.all_buffers(depth, inputs);
        let child = (depth % 2) as usize;
        self.run_over_list(gpu, pass, &self.shade_rays, &all, child)?;
        self.run_over_list(gpu, pass, &self.accumulate, &all, child)?;
        if depth == self.bounces {
            self.run(gpu, pass, &self.resolve_image, &all, self.pixels)?;
        }
        Ok(())
    }

    /// Reads back the list of bounce `depth` (1-based) of the last frame: its rays, paths
    /// and hits, in list order. Lists alternate, so only the last two bounces' are kept.
    pub fn read_list(&self, gpu: &Gpu, depth: u32) -> GpuResult<BounceList> {
        let list = (depth % 2) as usize;
        let count = gpu.read_buffer::<u32>(&self.counts[list], 1)?[0] as usize;
        Ok(BounceList {
            rays: gpu.read_buffer(&self.rays[list], count)?,
            paths: gpu.read_buffer(&self.paths[list], count)?,
            hits: gpu.read_buffer(&self.hits[list], count)?,
        })
    }

    /// The statistics words (`STAT_WORDS` u32).
    pub fn stats_buffer(&self) -> &wgpu::Buffer {
        &self.stats
    }

    /// Bytes of the statistics words.
    pub fn stats_bytes(&self) -> u64 {
        4 * STAT_WORDS as u64
    }

    /// The EC tracer's overflow word, when EC traces.
    pub fn ec_overflow_buffer(&self) -> Option<&wgpu::Buffer> {
        self.ec.as_ref().map(EcTracer::overflow_buffer)
    }

    /// Per pixel `[triangle, depth bits]` of its first secondary ray.
    pub fn bounce1_buffer(&self) -> &wgpu::Buffer {
        &self.bounce1
    }

    /// The statistics of a frame from its words (and EC's overflow word, 0 without EC).
    pub fn parse_stats(&self, words: &[u32], ec_overflow: u32) -> BounceStats {
        let word = |i: usize| words.get(i).copied().unwrap_or(0);
        BounceStats {
            needed: word(0),
            walks_left: word(1),
            rays: (0..self.bounces as usize).map(|b| word(2 + b)).collect(),
            ec_pairs_needed: ec_overflow,
        }
    }
}

/// Fails with a clear message for a bounce count beyond [`MAX_BOUNCES`].
pub fn check_bounces(bounces: u32) -> GpuResult<()> {
    if bounces > MAX_BOUNCES {
        return Err(GpuError::InvalidArgument(format!(
            "bounces must be at most {MAX_BOUNCES} (each bounce may double a pixel's rays), got {bounces}"
        )));
    }
    Ok(())
}
