//! Enforced Coherence (Algorithm 3): rays are enumerated into (cell, ray) pairs by a 3D-DDA
//! (`ec_enumerate.wgsl`: count, [`Scan`], emit), sorted by cell ([`RadixSort`]), given cell
//! ranges (`uniform_grid_cells.wgsl`), split into work items of at most 64 rays x 4096
//! triangles (`ec_schedule.wgsl`, with a [`Scan`] over the cells), and traced one workgroup
//! per item with the triangles staged in workgroup memory (`ec_trace.wgsl`). The closest hit
//! per ray is reduced with atomics on the order-preserving key of t and then on the triangle
//! id, so it does not depend on scheduling and ties go to the lower id. A batch that needs
//! more pairs than the capacity records it in the overflow word and traces nothing; the
//! caller grows ([`EcTracer::grow_for`]) and redoes it. The batch's ray count is read on the
//! GPU (`begin_batch` sizes the dispatches over the rays from it), so a count an earlier pass
//! wrote needs no readback ([`EcTracer::record_batch`]).

use super::ivw::TraceQuery;
use super::{RayBatch, UniformGrid};
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::kernel::Kernel;
use crate::primitives::{RadixSort, Scan};

crate::gpu_struct! {
    /// Parameters of the `ec_*.wgsl` kernels.
    pub struct EcParams {
        /// Rays the tracer holds: a batch's count is clamped to it.
        pub ray_capacity: u32,
        pub mode: u32,
        /// The face of single-sided triangles the test ignores ([`TraceQuery::culled_face`]).
        pub culled_face: u32,
        pub contraction_guard: u32,
        pub pair_capacity: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

const MODE_CLOSEST_T: u32 = 0;
const MODE_LOWEST_ID: u32 = 1;
const MODE_ANY_HIT: u32 = 2;

/// The EC tracer's kernels and buffers for up to `ray_capacity` rays, `pair_capacity`
/// (cell, ray) pairs and a grid of up to `max_cells` cells.
pub struct EcTracer {
    ray_capacity: u32,
    pair_capacity: u32,
    max_cells: u32,
    begin_batch: Kernel,
    count_cells: Kernel,
    prepare_pairs: Kernel,
    emit_cells: Kernel,
    clear_cells: Kernel,
    find_cell_ranges: Kernel,
    count_items: Kernel,
    prepare_items: Kernel,
    trace_items: Kernel,
    resolve_hits: Kernel,
    ray_scan: Scan,
    item_scan: Scan,
    sort: RadixSort,
    params: [wgpu::Buffer; 3],
    buffers: Vec<(&'static str, wgpu::Buffer)>,
}

impl EcTracer {
    /// An EC tracer sized for `grid`'s cells.
    pub fn new(
        gpu: &Gpu,
        grid: &UniformGrid,
        ray_capacity: u32,
        pair_capacity: u32,
    ) -> GpuResult<Self> {
        let ray_capacity = ray_capacity.max(1);
        let pair_capacity = pair_capacity.max(1);
        let max_cells = grid.max_cells();
        let k = |shader: &str, entry: &str| Kernel::new(gpu, shader, entry, &[]);
        let none = wgpu::BufferUsages::empty();
        let indirect = wgpu::BufferUsages::INDIRECT;
        let rays = 4 * u64::from(ray_capacity);
        let pairs = 4 * u64::from(pair_capacity);
        let cells = 4 * u64::from(max_cells);
        let sizes: [(&'static str, u64, wgpu::BufferUsages); 18] = [
            ("ray_cell_counts", rays, none),
            ("ray_cell_offsets", rays, none),
            ("best_keys", rays, none),
            ("best_ids", rays, none),
            ("given_count", 4, none),
            ("ray_len", 4, none),
            ("ray_args", 12, indirect),
            ("pair_len", 4, indirect),
            ("dispatch_args", 12, indirect),
            ("overflow", 4, none),
            ("pair_cells", pairs, none),
            ("pair_rays", pairs, none),
            ("ray_cell_ranges", 2 * cells, none),
            ("valid_pairs", 4, none),
            ("item_counts", cells, none),
            ("item_offsets", cells, none),
            ("item_len", 4, none),
            ("item_args", 16, indirect),
        ];
        let buffers = sizes
            .into_iter()
            .map(|(name, bytes, usage)| Ok((name, gpu.storage_buffer(name, bytes, usage)?)))
            .collect::<GpuResult<Vec<_>>>()?;
        let params = [MODE_CLOSEST_T, MODE_LOWEST_ID, MODE_ANY_HIT].map(|mode| {
            gpu.uniform(
                "ec params",
                &EcParams {
                    mode,
                    ..Default::default()
                },
            )
        });
        Ok(EcTracer {
            ray_capacity,
            pair_capacity,
            max_cells,
            begin_batch: k("ec_enumerate.wgsl", "begin_batch")?,
            count_cells: k("ec_enumerate.wgsl", "count_cells")?,
            prepare_pairs: k("ec_enumerate.wgsl", "prepare_pairs")?,
            emit_cells: k("ec_enumerate.wgsl", "emit_cells")?,
            clear_cells: k("uniform_grid_cells.wgsl", "clear_cells")?,
            find_cell_ranges: k("uniform_grid_cells.wgsl", "find_cell_ranges")?,
            count_items: k("ec_schedule.wgsl", "count_items")?,
            prepare_items: k("ec_schedule.wgsl", "prepare_items")?,
            trace_items: k("ec_trace.wgsl", "trace_items")?,
            resolve_hits: k("ec_trace.wgsl", "resolve_hits")?,
            ray_scan: Scan::exclusive(gpu, ray_capacity)?,
            item_scan: Scan::exclusive(gpu, max_cells)?,
            sort: RadixSort::new(gpu, pair_capacity, 32 - max_cells.leading_zeros())?,
            params,
            buffers,
        })
    }

    fn buffer(&self, name: &str) -> &wgpu::Buffer {
        &self
            .buffers
            .iter()
            .find(|(n, _)| *n == name)
            .expect("allocated in new")
            .1
    }

    /// (cell, ray) pairs a batch may hold.
    pub fn pair_capacity(&self) -> u32 {
        self.pair_capacity
    }

    /// Whether this tracer fits `rays` rays on `grid`.
    pub fn fits(&self, grid: &UniformGrid, rays: u32) -> bool {
        rays <= self.ray_capacity && grid.max_cells() == self.max_cells
    }

    /// One u32: 0, or the pairs a batch needed beyond the capacity (sticky; the caller
    /// clears it).
    pub fn overflow_buffer(&self) -> &wgpu::Buffer {
        self.buffer("overflow")
    }

    /// After a batch whose overflow word read `needed`: a tracer with room for it.
    pub fn grow_for(&self, gpu: &Gpu, grid: &UniformGrid, needed: u32) -> GpuResult<Self> {
        let limit = (gpu.max_storage_binding() / 4).min(1 << 31) as u32;
        if needed > limit {
            return Err(GpuError::CapacityTooLarge {
                what: "enforced-coherence (cell, ray) pairs",
                requested: 4 * u64::from(needed),
                limit: 4 * u64::from(limit),
            });
        }
        let capacity = needed.max(self.pair_capacity.saturating_mul(2).min(limit));
        EcTracer::new(gpu, grid, self.ray_capacity, capacity)
    }

    /// The (cell, ray) pairs of the last batch (a readback, for statistics).
    pub fn read_pair_count(&self, gpu: &Gpu) -> GpuResult<u32> {
        Ok(gpu.read_buffer::<u32>(self.buffer("pair_len"), 1)?[0])
    }

    /// Records the trace of `ray_count` `Ray` records of `rays` into `hits` (`RayHit`).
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
    ) -> GpuResult<()> {
        if !self.fits(grid, ray_count) {
            return Err(GpuError::InvalidArgument(format!(
                "EC tracer for {} rays and {} cells given {ray_count} rays and {} cells",
                self.ray_capacity,
                self.max_cells,
                grid.max_cells()
            )));
        }
        gpu.queue.write_buffer(
            self.buffer("given_count"),
            0,
            bytemuck::bytes_of(&ray_count),
        );
        let batch = RayBatch {
            rays,
            ray_count: self.buffer("given_count"),
        };
        self.record_counted(gpu, pass, grid, setup, batch, hits, query)
    }

    /// Records the trace of a batch whose ray count lives on the GPU (word 0 of
    /// `batch.ray_count`, written by an earlier pass), with no readback. The ray buffer may
    /// hold at most the tracer's ray capacity, so no count it can hold is cut short.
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
    ) -> GpuResult<()> {
        let buffer_rays = batch.rays_held();
        if buffer_rays > u64::from(self.ray_capacity) || grid.max_cells() != self.max_cells {
            return Err(GpuError::InvalidArgument(format!(
                "EC tracer for {} rays and {} cells given a ray buffer of {buffer_rays} rays and {} cells",
                self.ray_capacity,
                self.max_cells,
                grid.max_cells()
            )));
        }
        self.record_counted(gpu, pass, grid, setup, batch, hits, query)
    }

    #[allow(clippy::too_many_arguments)]
    fn record_counted(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &UniformGrid,
        setup: &FrameSetup,
        batch: RayBatch<'_>,
        hits: &wgpu::Buffer,
        query: TraceQuery,
    ) -> GpuResult<()> {
        let rays = batch.rays;
        for (buffer, mode) in self
            .params
            .iter()
            .zip([MODE_CLOSEST_T, MODE_LOWEST_ID, MODE_ANY_HIT])
        {
            let params = EcParams {
                ray_capacity: self.ray_capacity,
                mode,
                culled_face: query.culled_face(),
                contraction_guard: 0,
                pair_capacity: self.pair_capacity,
                ..Default::default()
            };
            gpu.queue
                .write_buffer(buffer, 0, bytemuck::bytes_of(&params));
        }
        let mut all: Vec<(&str, &wgpu::Buffer)> =
            self.buffers.iter().map(|(n, b)| (*n, b)).collect();
        all.extend([
            ("grid_info", grid.info()),
            ("cell_ranges", grid.cell_ranges()),
            ("pair_triangles", grid.pair_triangles()),
            ("triangle_vertices", setup.triangle_vertices()),
            ("triangle_flags", setup.triangle_flags()),
            ("rays", rays),
            ("hits", hits),
            ("ray_count", batch.ray_count),
        ]);
        let with_params = |mode: usize| {
            let mut list = all.clone();
            list.push(("params", &self.params[mode]));
            list
        };
        let first_mode = if query.any_hit { 2 } else { 0 };
        let enumerate = with_params(first_mode);
        // The cell-range kernels see the (cell, ray) pairs under the grid build's names.
        let ranges: Vec<(&str, &wgpu::Buffer)> = vec![
            ("grid_info", grid.info()),
            ("pair_len", self.buffer("pair_len")),
            ("pair_keys", self.buffer("pair_cells")),
            ("cell_ranges", self.buffer("ray_cell_ranges")),
            ("valid_pairs", self.buffer("valid_pairs")),
        ];
        let ray_args = self.buffer("ray_args");
        let b = |kernel: &Kernel, list: &[(&str, &wgpu::Buffer)]| kernel.bind_used(gpu, list);
        self.begin_batch
            .dispatch(pass, &b(&self.begin_batch, &enumerate)?, 1);
        self.count_cells
            .dispatch_indirect(pass, &b(&self.count_cells, &enumerate)?, ray_args, 0);
        self.ray_scan.record(
            gpu,
            pass,
            self.buffer("ray_cell_counts"),
            None,
            self.buffer("ray_cell_offsets"),
            self.buffer("ray_len"),
        )?;
        self.prepare_pairs
            .dispatch(pass, &b(&self.prepare_pairs, &enumerate)?, 1);
        self.emit_cells
            .dispatch_indirect(pass, &b(&self.emit_cells, &enumerate)?, ray_args, 0);
        self.sort.record(
            gpu,
            pass,
            self.buffer("pair_cells"),
            self.buffer("pair_rays"),
            self.buffer("pair_len"),
        )?;
        self.clear_cells.dispatch_indirect(
            pass,
            &b(&self.clear_cells, &ranges)?,
            grid.dispatch_args(),
            12,
        );
        self.find_cell_ranges.dispatch_indirect(
            pass,
            &b(&self.find_cell_ranges, &ranges)?,
            self.buffer("dispatch_args"),
            0,
        );
        self.count_items.dispatch_indirect(
            pass,
            &b(&self.count_items, &enumerate)?,
            grid.dispatch_args(),
            12,
        );
        self.item_scan.record(
            gpu,
            pass,
            self.buffer("item_counts"),
            None,
            self.buffer("item_offsets"),
            self.buffer("item_len"),
        )?;
        self.prepare_items
            .dispatch(pass, &b(&self.prepare_items, &enumerate)?, 1);
        let modes: &[usize] = if query.any_hit { &[2] } else { &[0, 1] };
        for &mode in modes {
            self.trace_items.dispatch_indirect(
                pass,
                &b(&self.trace_items, &with_params(mode))?,
                self.buffer("item_args"),
                0,
            );
        }
        self.resolve_hits
            .dispatch_indirect(pass, &b(&self.resolve_hits, &enumerate)?, ray_args, 0);
        Ok(())
    }
}
