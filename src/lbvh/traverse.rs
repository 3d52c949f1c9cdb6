//! Closest-hit and any-hit traversal of an [`LbvhBuild`] over a ray buffer
//! (`lbvh_traverse.wgsl`).
//!
//! Rounds: an invocation visits at most `steps_per_round` nodes (lavapipe runs at most 65535
//! loop iterations per invocation, about two per node here; see [`STEPS_PER_ROUND`]); a ray that needs more saves its state and continues in
//! the next round, whose dispatch is sized on the GPU from the rays left pending. A
//! depth-first walk visits each of the `2n - 1` nodes at most once, so
//! `ceil((2 * capacity - 1) / steps_per_round)` rounds, all recorded, finish every ray of a
//! tree within the build's capacity; rounds with nothing pending dispatch no workgroups.

use super::LbvhBuild;
use crate::camera_grid::gpu::GridInputs;
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};
use crate::reference::{CullMode, RayHit};
use crate::uniform_grid::RayBatch;

/// Nodes one invocation visits per round by default (`STEPS_PER_ROUND`). lavapipe charges
/// each trip of the walk's loop about two of its 65535 iterations (measured: 32700 steps a
/// round finish, 32767 do not, and the ray silently misses), so 16384 steps, with the climb
/// that rebuilds a resumed stack (at most 64 steps), stay inside it with a margin.
pub const STEPS_PER_ROUND: u32 = 16384;

crate::gpu_struct! {
    /// Per-round parameters of `shaders/lbvh_traverse.wgsl`.
    pub struct TraceParams {
        /// 0: every ray; `r > 0`: the rays round `r - 1` left pending.
        pub round: u32,
        pub ray_capacity: u32,
        /// The face of single-sided triangles the test ignores: 0 neither, 1 back, 2 front
        /// (`CULL_*` of `shared/intersect.wgsl`).
        pub culled_face: u32,
        /// Always 0: an opaque zero that keeps drivers from fusing multiply-adds.
        pub contraction_guard: u32,
    }
}

/// Which query a call records: closest or any hit, and the faces of single-sided triangles
/// it ignores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Query {
    any_hit: bool,
    cull: CullMode,
}

/// `culled_face` of [`TraceParams`] and the index of the per-round uniform for `cull`.
fn culled_face(cull: CullMode) -> usize {
    match cull {
        CullMode::None => 0,
        CullMode::SingleSidedBackFaces => 1,
        CullMode::SingleSidedFrontFaces => 2,
    }
}

/// Buffers sized by the ray capacity.
struct RayStorage {
    capacity: u32,
    pending: wgpu::Buffer,
    trace_state: wgpu::Buffer,
    hits: wgpu::Buffer,
    occluded: wgpu::Buffer,
}

impl RayStorage {
    fn new(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        let n = u64::from(capacity.max(1));
        let none = wgpu::BufferUsages::empty();
        Ok(RayStorage {
            capacity,
            pending: gpu.storage_buffer("lbvh pending rays", 8 * n, none)?,
            trace_state: gpu.storage_buffer("lbvh trace state", 16 * n, none)?,
            hits: gpu.storage_buffer("lbvh hits", 16 * n, none)?,
            occluded: gpu.storage_buffer("lbvh occluded", 4 * n, none)?,
        })
    }
}

/// Traces ray buffers through an [`LbvhBuild`].
pub struct LbvhTracer {
    steps_per_round: u32,
    prepare_trace: Kernel,
    prepare_round: Kernel,
    /// The first round's kernel and the later rounds' (`RESUMED`).
    closest_hit: [Kernel; 2],
    any_hit: [Kernel; 2],
    /// Per round, the parameters for each [`culled_face`].
    round_params: Vec<[wgpu::Buffer; 3]>,
    dispatch_args: wgpu::Buffer,
    overflow: wgpu::Buffer,
    trace_counts: wgpu::Buffer,
    storage: RayStorage,
    /// Bind groups of closest hit, then any hit, for each [`culled_face`].
    bind_groups: [BindGroupCache; 6],
}

impl LbvhTracer {
    /// A tracer for up to `ray_capacity` rays a call.
    pub fn new(gpu: &Gpu, ray_capacity: u32) -> GpuResult<Self> {
        Self::with_steps_per_round(gpu, ray_capacity, STEPS_PER_ROUND)
    }

    /// A tracer whose invocations visit at most `steps` (1..=[`STEPS_PER_ROUND`]) nodes a
    /// round; small values exercise the continuation rounds.
    pub fn with_steps_per_round(gpu: &Gpu, ray_capacity: u32, steps: u32) -> GpuResult<Self> {
        if steps == 0 || steps > STEPS_PER_ROUND {
            return Err(GpuError::InvalidArgument(format!(
                "steps per round must be in 1..={STEPS_PER_ROUND}, got {steps}"
            )));
        }
        let shader = "lbvh_traverse.wgsl";
        let constants = [("STEPS_PER_ROUND", f64::from(steps))];
        let counts = wgpu::BufferUsages::INDIRECT;
        Ok(LbvhTracer {
            steps_per_round: steps,
            prepare_trace: Kernel::new(gpu, shader, "prepare_trace", &constants)?,
            prepare_round: Kernel::new(gpu, shader, "prepare_round", &constants)?,
            closest_hit: Self::trace_kernels(gpu, "closest_hit", steps)?,
            any_hit: Self::trace_kernels(gpu, "any_hit", steps)?,
            round_params: Vec::new(),
            dispatch_args: gpu.storage_buffer("lbvh trace dispatch", 12, counts)?,
            overflow: gpu.storage_buffer("lbvh trace overflow", 4, counts)?,
            trace_counts: gpu.storage_buffer("lbvh trace counts", 12, counts)?,
            storage: RayStorage::new(gpu, ray_capacity)?,
            bind_groups: std::array::from_fn(|_| BindGroupCache::new()),
        })
    }

    /// `entry` for the first round and for the later ones.
    fn trace_kernels(gpu: &Gpu, entry: &str, steps: u32) -> GpuResult<[Kernel; 2]> {
        let kernel = |resumed: bool| {
            let constants = [
                ("STEPS_PER_ROUND", f64::from(steps)),
                ("RESUMED", f64::from(u8::from(resumed))),
            ];
            Kernel::new(gpu, "lbvh_traverse.wgsl", entry, &constants)
        };
        Ok([kernel(false)?, kernel(true)?])
    }

    /// The most rays one call may trace before it overflows.
    pub fn ray_capacity(&self) -> u32 {
        self.storage.capacity
    }

    /// The rounds a call over `bvh` records (see the module docs).
    pub fn rounds_for(&self, bvh: &LbvhBuild) -> u32 {
        let nodes = (2 * u64::from(bvh.triangle_capacity().max(1)) - 1) as u32;
        nodes.div_ceil(self.steps_per_round)
    }

    /// Records the closest hit of every ray into [`LbvhTracer::hits`], culling the faces of
    /// single-sided triangles `cull` names.
    pub fn record_closest_hit(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        bvh: &LbvhBuild,
        triangles: GridInputs<'_>,
        rays: RayBatch<'_>,
        cull: CullMode,
    ) -> GpuResult<()> {
        let query = Query {
            any_hit: false,
            cull,
        };
        self.record(gpu, pass, bvh, triangles, rays, query)
    }

    /// Records whether each ray hits anything (from either side) into
    /// [`LbvhTracer::occluded`]: shadow rays.
    pub fn record_any_hit(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        bvh: &LbvhBuild,
        triangles: GridInputs<'_>,
        rays: RayBatch<'_>,
    ) -> GpuResult<()> {
        self.record_any_hit_culled(gpu, pass, bvh, triangles, rays, CullMode::None)
    }

    /// Records whether each ray hits anything into [`LbvhTracer::occluded`], ignoring the
    /// faces of single-sided triangles `cull` names (shadow rays towards a light:
    /// [`CullMode::SingleSidedFrontFaces`], as `reference::shadow::light_visible`).
    pub fn record_any_hit_culled(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        bvh: &LbvhBuild,
        triangles: GridInputs<'_>,
        rays: RayBatch<'_>,
        cull: CullMode,
    ) -> GpuResult<()> {
        let query = Query {
            any_hit: true,
            cull,
        };
        self.record(gpu, pass, bvh, triangles, rays, query)
    }

    fn record(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        bvh: &LbvhBuild,
        triangles: GridInputs<'_>,
        rays: RayBatch<'_>,
        query: Query,
    ) -> GpuResult<()> {
        let rounds = self.rounds_for(bvh);
        self.reserve_rounds(gpu, rounds)?;
        let cull = culled_face(query.cull);
        let cache = 3 * usize::from(query.any_hit) + cull;
        let key = [
            rays.rays,
            rays.ray_count,
            triangles.vertices,
            triangles.triangle_flags,
            bvh.leaf_count(),
            bvh.nodes(),
            bvh.parents(),
            &self.dispatch_args,
            &self.storage.hits,
        ];
        let this = &*self;
        this.bind_groups[cache].with_groups(
            &key,
            || this.make_bind_groups(gpu, bvh, triangles, rays, query, cull, rounds),
            |groups| {
                let trace = if query.any_hit {
                    &this.any_hit
                } else {
                    &this.closest_hit
                };
                this.prepare_trace.dispatch(pass, &groups[0], 1);
                trace[0].dispatch_indirect(pass, &groups[1], &this.dispatch_args, 0);
                for round in 1..rounds as usize {
                    this.prepare_round.dispatch(pass, &groups[2 * round], 1);
                    trace[1].dispatch_indirect(
                        pass,
                        &groups[2 * round + 1],
                        &this.dispatch_args,
                        12 * round as u64,
                    );
                }
                Ok(())
            },
        )
    }

    /// Makes the per-round uniforms and the dispatch slots for `rounds` rounds.
    fn reserve_rounds(&mut self, gpu: &Gpu, rounds: u32) -> GpuResult<()> {
        if rounds as usize <= self.round_params.len() {
            return Ok(());
        }
        let capacity = self.storage.capacity;
        for round in self.round_params.len() as u32..rounds {
            let uniform = |culled_face| {
                gpu.uniform(
                    "lbvh trace round",
                    &TraceParams {
                        round,
                        ray_capacity: capacity,
                        culled_face,
                        contraction_guard: 0,
                    },
                )
            };
            self.round_params.push([uniform(0), uniform(1), uniform(2)]);
        }
        self.dispatch_args = gpu.storage_buffer(
            "lbvh trace dispatch",
            12 * u64::from(rounds),
            wgpu::BufferUsages::INDIRECT,
        )?;
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn make_bind_groups(
        &self,
        gpu: &Gpu,
        bvh: &LbvhBuild,
        triangles: GridInputs<'_>,
        rays: RayBatch<'_>,
        query: Query,
        cull: usize,
        rounds: u32,
    ) -> GpuResult<Vec<wgpu::BindGroup>> {
        let s = &self.storage;
        let mut groups = Vec::with_capacity(2 * rounds as usize);
        for round in 0..rounds as usize {
            let params = &self.round_params[round][cull];
            groups.push(if round == 0 {
                self.prepare_trace.bind(
                    gpu,
                    &[
                        ("params", params),
                        ("ray_count", rays.ray_count),
                        ("dispatch_args", &self.dispatch_args),
                        ("overflow", &self.overflow),
                        ("trace_counts", &self.trace_counts),
                    ],
                )?
            } else {
                self.prepare_round.bind(
                    gpu,
                    &[
                        ("params", params),
                        ("dispatch_args", &self.dispatch_args),
                        ("trace_counts", &self.trace_counts),
                    ],
                )?
            });
            let mut buffers = vec![
                ("params", params),
                ("trace_counts", &self.trace_counts),
                ("rays", rays.rays),
                ("leaf_count", bvh.leaf_count()),
                ("nodes", bvh.nodes()),
                ("parents", bvh.parents()),
                ("triangle_vertices", triangles.vertices),
                ("triangle_flags", triangles.triangle_flags),
                ("pending", &s.pending),
                ("trace_state", &s.trace_state),
            ];
            let resumed = usize::from(round > 0);
            groups.push(if query.any_hit {
                buffers.push(("occluded", &s.occluded));
                self.any_hit[resumed].bind(gpu, &buffers)?
            } else {
                buffers.push(("hits", &s.hits));
                self.closest_hit[resumed].bind(gpu, &buffers)?
            });
        }
        Ok(groups)
    }

    /// Per ray, the closest hit of the last closest-hit call: `array<RayHit>`.
    pub fn hits(&self) -> &wgpu::Buffer {
        &self.storage.hits
    }

    /// Per ray, 1 when the last any-hit call found something: `array<u32>`.
    pub fn occluded(&self) -> &wgpu::Buffer {
        &self.storage.occluded
    }

    /// The ray count of the last call if it exceeded the capacity, else 0 (a readback).
    pub fn read_overflow(&self, gpu: &Gpu) -> GpuResult<u32> {
        Ok(gpu.read_buffer::<u32>(&self.overflow, 1)?[0])
    }

    /// After a call: if it overflowed, grows the ray capacity to what it needed (at least
    /// doubling), clears the overflow word and returns `true`; the caller redoes the call.
    pub fn grow_if_overflowed(&mut self, gpu: &Gpu) -> GpuResult<bool> {
        let needed = self.read_overflow(gpu)?;
        if needed == 0 {
            return Ok(false);
        }
        // Trace state and hits: 16 bytes per ray, the largest per-ray buffers.
        let limit = (gpu.max_storage_binding() / 16).min(u64::from(u32::MAX / 2)) as u32;
        if needed > limit {
            return Err(GpuError::CapacityTooLarge {
                what: "lbvh rays",
                requested: 16 * u64::from(needed),
                limit: gpu.max_storage_binding(),
            });
        }
        let capacity = needed.max(self.storage.capacity.saturating_mul(2).min(limit));
        self.storage = RayStorage::new(gpu, capacity)?;
        // The round uniforms hold the capacity: remake them.
        let rounds = self.round_params.len() as u32;
        self.round_params.clear();
        self.reserve_rounds(gpu, rounds)?;
        gpu.queue.write_buffer(&self.overflow, 0, &[0; 4]);
        self.bind_groups = std::array::from_fn(|_| BindGroupCache::new());
        Ok(true)
    }

    /// Reads the last closest-hit call's first `count` hits back (after the frame).
    pub fn read_hits(&self, gpu: &Gpu, count: usize) -> GpuResult<Vec<RayHit>> {
        gpu.read_buffer(&self.storage.hits, count)
    }

    /// Reads the last any-hit call's first `count` results back (after the frame).
    pub fn read_occluded(&self, gpu: &Gpu, count: usize) -> GpuResult<Vec<bool>> {
        Ok(gpu
            .read_buffer::<u32>(&self.storage.occluded, count)?
            .into_iter()
            .map(|o| o != 0)
            .collect())
    }
}
