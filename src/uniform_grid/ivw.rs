//! Independent Voxel Walk (Algorithm 2, `shaders/ivw_trace.wgsl`): one 3D-DDA per ray over
//! the uniform grid. Each invocation takes at most `budget` steps and then hands its ray to
//! the next round (an indirect dispatch over the rays still walking), so no invocation comes
//! near lavapipe's 65535 loop iterations, however crowded the cells. `start_walks` and each
//! round are recorded with no readback, and the batch's ray count may live on the GPU
//! ([`IvwTracer::record_batch`]); the caller checks [`IvwTracer::remaining`] after the rounds
//! it recorded and records more while rays are left.

use super::{RayBatch, UniformGrid};
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

/// Steps (triangle tests or cell steps) one invocation takes before it pauses its walk.
pub const DEFAULT_STEP_BUDGET: u32 = 4096;
/// The largest budget: with the few loop iterations each step's helpers add, it keeps an
/// invocation well below lavapipe's 65535.
pub const MAX_STEP_BUDGET: u32 = 8192;

crate::gpu_struct! {
    /// Parameters of `shaders/ivw_trace.wgsl`.
    pub struct IvwParams {
        pub any_hit: u32,
        /// The face of single-sided triangles the test ignores ([`TraceQuery::culled_face`]).
        pub culled_face: u32,
        pub contraction_guard: u32,
        pub _pad0: u32,
    }
}

/// Which hits a trace asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct TraceQuery {
    /// Stop at the first hit found (its `RayHit` is some hit, not the closest).
    pub any_hit: bool,
    /// Single-sided triangles (`triangle_flags` without `TRIANGLE_DOUBLE_SIDED`) are not
    /// hit from behind.
    pub cull_back_faces: bool,
    /// Single-sided triangles are not hit from the front: shadow rays towards a light
    /// (`CullMode::SingleSidedFrontFaces`, as `reference::shadow::light_visible`). Takes
    /// precedence over `cull_back_faces`.
    pub cull_front_faces: bool,
}

impl TraceQuery {
    /// The face of single-sided triangles the test ignores, as `CULL_*` of
    /// `shaders/shared/intersect.wgsl`: 0 neither, 1 back, 2 front.
    pub fn culled_face(self) -> u32 {
        if self.cull_front_faces {
            2
        } else {
            u32::from(self.cull_back_faces)
        }
    }
}

/// The IVW tracer's kernels and per-ray buffers, for up to `ray_capacity` rays a batch.
pub struct IvwTracer {
    budget: u32,
    ray_capacity: u32,
    begin: Kernel,
    start: Kernel,
    prepare_round: Kernel,
    walk: Kernel,
    params: wgpu::Buffer,
    /// The count of batches whose count the CPU gives ([`IvwTracer::record`]).
    given_count: wgpu::Buffer,
    states: wgpu::Buffer,
    lists: [wgpu::Buffer; 2],
    counts: [wgpu::Buffer; 2],
    round_args: wgpu::Buffer,
    bind_groups: BindGroupCache,
}

impl IvwTracer {
    /// Kernels and buffers for batches of up to `ray_capacity` rays, each invocation taking
    /// at most `budget` (1..=[`MAX_STEP_BUDGET`]) steps a round.
    pub fn new(gpu: &Gpu, ray_capacity: u32, budget: u32) -> GpuResult<Self> {
        if budget == 0 || budget > MAX_STEP_BUDGET {
            return Err(GpuError::InvalidArgument(format!(
                "IVW step budget must be in 1..={MAX_STEP_BUDGET}, got {budget}"
            )));
        }
        let ray_capacity = ray_capacity.max(1);
        let shader = "ivw_trace.wgsl";
        let none = wgpu::BufferUsages::empty();
        let list_bytes = 4 * u64::from(ray_capacity);
        Ok(IvwTracer {
            budget,
            ray_capacity,
            begin: Kernel::new(gpu, shader, "begin_walks", &[])?,
            start: Kernel::new(gpu, shader, "start_walks", &[])?,
            prepare_round: Kernel::new(gpu, shader, "prepare_round", &[])?,
            // The budget is compiled in: a loop bound read from a uniform would have lavapipe
            // compile the walk again at every dispatch (`tests/common/uniform_branches.rs`).
            walk: Kernel::new(gpu, shader, "walk", &[("STEP_BUDGET", f64::from(budget))])?,
            params: gpu.uniform("ivw params", &IvwParams::default()),
            given_count: gpu.storage_buffer("ivw given ray count", 4, none)?,
            states: gpu.storage_buffer("ivw walk states", 32 * u64::from(ray_capacity), none)?,
            lists: [
                gpu.storage_buffer("ivw rays a", list_bytes, none)?,
                gpu.storage_buffer("ivw rays b", list_bytes, none)?,
            ],
            counts: [
                gpu.storage_buffer("ivw ray count a", 4, none)?,
                gpu.storage_buffer("ivw ray count b", 4, none)?,
            ],
            round_args: gpu.storage_buffer(
                "ivw round dispatch",
                12,
                wgpu::BufferUsages::INDIRECT,
            )?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// The most rays one batch may hold.
    pub fn ray_capacity(&self) -> u32 {
        self.ray_capacity
    }

    /// Steps one invocation takes per round.
    pub fn budget(&self) -> u32 {
        self.budget
    }

    /// Records the start of a batch of `ray_count` rays (`Ray` records in `rays`; results
    /// as `RayHit` in `hits`), then `rounds` rounds.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &UniformGrid,
        setup: &FrameSetup,
        rays: &wgpu::Buffer,
        hits: &wgpu::Buffer,
        ray_count: u32,
        query: TraceQuery,
        rounds: u32,
    ) -> GpuResult<()> {
        if ray_count > self.ray_capacity {
            return Err(GpuError::InvalidArgument(format!(
                "{ray_count} rays given to an IVW tracer for {}",
                self.ray_capacity
            )));
        }
        gpu.queue
            .write_buffer(&self.given_count, 0, bytemuck::bytes_of(&ray_count));
        let batch = RayBatch {
            rays,
            ray_count: &self.given_count,
        };
        self.record_start(gpu, pass, grid, setup, batch, hits, query, rounds)
    }

    /// Records the start of a batch whose ray count lives on the GPU (word 0 of
    /// `batch.ray_count`, written by an earlier pass), then `rounds` rounds, with no
    /// readback. The ray buffer may hold at most [`IvwTracer::ray_capacity`] rays, so no
    /// count it can hold is cut short.
    #[allow(clippy::too_many_arguments)]
    pub fn record_batch(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &UniformGrid,
        setup: &FrameSetup,
        batch: RayBatch<'_>,
        hits: &wgpu::Buffer,
        query: TraceQuery,
        rounds: u32,
    ) -> GpuResult<()> {
        let buffer_rays = batch.rays_held();
        if buffer_rays > u64::from(self.ray_capacity) {
            return Err(GpuError::InvalidArgument(format!(
                "a ray buffer of {buffer_rays} rays given to an IVW tracer for {}",
                self.ray_capacity
            )));
        }
        self.record_start(gpu, pass, grid, setup, batch, hits, query, rounds)
    }

    #[allow(clippy::too_many_arguments)]
    fn record_start(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &UniformGrid,
        setup: &FrameSetup,
        batch: RayBatch<'_>,
        hits: &wgpu::Buffer,
        query: TraceQuery,
        rounds: u32,
    ) -> GpuResult<()> {
        let params = IvwParams {
            any_hit: u32::from(query.any_hit),
            culled_face: query.culled_face(),
            ..Default::default()
        };
        gpu.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        self.with_groups(gpu, grid, setup, batch, hits, |groups| {
            // groups[k] reads list k and fills list 1 - k; the start fills list 0.
            self.begin.dispatch(pass, &groups[1][0], 1);
            self.start
                .dispatch_indirect(pass, &groups[1][1], &self.round_args, 0);
            self.record_rounds_with(pass, groups, 0, rounds);
            Ok(())
        })
    }

    /// Records `rounds` more rounds after the `done` rounds already recorded for this batch
    /// (the same `batch` and `hits` as its start).
    #[allow(clippy::too_many_arguments)]
    pub fn record_more(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &UniformGrid,
        setup: &FrameSetup,
        batch: RayBatch<'_>,
        hits: &wgpu::Buffer,
        done: u32,
        rounds: u32,
    ) -> GpuResult<()> {
        self.with_groups(gpu, grid, setup, batch, hits, |groups| {
            self.record_rounds_with(pass, groups, done, rounds);
            Ok(())
        })
    }

    /// The count buffer [`IvwTracer::record`] writes: with its `rays`, the batch to hand to
    /// [`IvwTracer::record_more`].
    pub fn given_count(&self) -> &wgpu::Buffer {
        &self.given_count
    }

    /// One u32: the rays still walking after `done` rounds.
    pub fn remaining(&self, done: u32) -> &wgpu::Buffer {
        &self.counts[(done % 2) as usize]
    }

    fn record_rounds_with(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        groups: &[Vec<wgpu::BindGroup>],
        done: u32,
        rounds: u32,
    ) {
        for round in done..done + rounds {
            let group = &groups[(round % 2) as usize];
            self.prepare_round.dispatch(pass, &group[2], 1);
            self.walk
                .dispatch_indirect(pass, &group[3], &self.round_args, 0);
        }
    }

    fn with_groups(
        &self,
        gpu: &Gpu,
        grid: &UniformGrid,
        setup: &FrameSetup,
        batch: RayBatch<'_>,
        hits: &wgpu::Buffer,
        record: impl FnOnce(&[Vec<wgpu::BindGroup>]) -> GpuResult<()>,
    ) -> GpuResult<()> {
        let key = [
            batch.rays,
            batch.ray_count,
            hits,
            grid.info(),
            grid.cell_ranges(),
            grid.pair_triangles(),
            setup.triangle_vertices(),
            setup.triangle_flags(),
        ];
        self.bind_groups.with_groups(
            &key,
            || {
                let mut all = Vec::new();
                for k in 0..2 {
                    let buffers: [(&str, &wgpu::Buffer); 14] = [
                        ("params", &self.params),
                        ("grid_info", grid.info()),
                        ("cell_ranges", grid.cell_ranges()),
                        ("pair_triangles", grid.pair_triangles()),
                        ("triangle_vertices", setup.triangle_vertices()),
                        ("triangle_flags", setup.triangle_flags()),
                        ("rays", batch.rays),
                        ("ray_count", batch.ray_count),
                        ("states", &self.states),
                        ("hits", hits),
                        ("active_in", &self.lists[k]),
                        ("count_in", &self.counts[k]),
                        ("active_out", &self.lists[1 - k]),
                        ("count_out", &self.counts[1 - k]),
                    ];
                    let mut with_args = buffers.to_vec();
                    with_args.push(("round_args", &self.round_args));
                    let groups = [&self.begin, &self.start, &self.prepare_round, &self.walk]
                        .into_iter()
                        .map(|kernel| kernel.bind_used(gpu, &with_args))
                        .collect::<GpuResult<Vec<_>>>()?;
                    all.push(groups);
                }
                // Flattened per list: [begin, start, prepare, walk] x 2.
                Ok(all.into_iter().flatten().collect())
            },
            |flat| {
                let groups: Vec<Vec<wgpu::BindGroup>> =
                    flat.chunks(4).map(<[wgpu::BindGroup]>::to_vec).collect();
                record(&groups)
            },
        )
    }
}
