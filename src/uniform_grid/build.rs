//! The per-frame uniform grid build on the GPU: count, scan, emit, sort, cell ranges, in one
//! compute pass with no CPU readback. A build that needs more (cell, triangle) candidates than
//! the capacity records the count in the overflow word and builds an empty grid; the caller
//! reads it after the frame, calls [`UniformGrid::grow_for`] and redoes the frame.

use super::{Resolution, UniformGridInfo, UniformGridParams, MAX_AXIS_CELLS};
use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};
use crate::primitives::{RadixSort, Scan};

/// Invocations of the per-element kernels (`GROUP_SIZE` in `shared/uniform_grid.wgsl`).
pub(crate) const GROUP_SIZE: u32 = 256;

/// What one build produced, read back for statistics and tests.
#[derive(Clone, Debug, PartialEq)]
pub struct UniformGridStats {
    /// The resolved grid.
    pub info: UniformGridInfo,
    /// Candidates: cells of the triangles' widened bounding boxes.
    pub candidates: u32,
    /// (cell, triangle) pairs that passed the triangle-box overlap test.
    pub pairs: u32,
}

/// The GPU uniform grid of one scene, rebuilt by [`UniformGrid::record`].
pub struct UniformGrid {
    resolution: Resolution,
    triangle_capacity: u32,
    pair_capacity: u32,
    max_cells: u32,
    resolve: Kernel,
    count: Kernel,
    prepare_emit: Kernel,
    emit: Kernel,
    clear_cells: Kernel,
    find_cell_ranges: Kernel,
    scan: Scan,
    sort: RadixSort,
    params: wgpu::Buffer,
    info: wgpu::Buffer,
    candidate_counts: wgpu::Buffer,
    candidate_offsets: wgpu::Buffer,
    candidate_sum: wgpu::Buffer,
    pair_len: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    overflow: wgpu::Buffer,
    pair_keys: wgpu::Buffer,
    pair_triangles: wgpu::Buffer,
    cell_ranges: wgpu::Buffer,
    valid_pairs: wgpu::Buffer,
    bind_groups: BindGroupCache,
}

impl UniformGrid {
    /// A grid for up to `triangle_capacity` triangles and `pair_capacity` candidates
    /// (both grow on demand).
    pub fn new(
        gpu: &Gpu,
        resolution: Resolution,
        triangle_capacity: u32,
        pair_capacity: u32,
    ) -> GpuResult<Self> {
        let triangle_capacity = triangle_capacity.max(1);
        let pair_capacity = pair_capacity.max(1);
        let (target_cells, max_cells, fixed) = resolution
            .cell_budget(triangle_capacity)
            .map_err(GpuError::InvalidArgument)?;
        let none = wgpu::BufferUsages::empty();
        let indirect = wgpu::BufferUsages::INDIRECT;
        let shader_kernel = |shader: &str, entry: &str| Kernel::new(gpu, shader, entry, &[]);
        let params = UniformGridParams {
            triangle_count: 0,
            target_cells,
            max_cells,
            fixed_resolution: fixed,
            max_axis_cells: MAX_AXIS_CELLS,
            pair_capacity,
            contraction_guard: 0,
            _pad: 0,
        };
        let tri_bytes = 4 * u64::from(triangle_capacity);
        let pair_bytes = 4 * u64::from(pair_capacity);
        Ok(UniformGrid {
            resolution,
            triangle_capacity,
            pair_capacity,
            max_cells,
            resolve: shader_kernel("uniform_grid_count.wgsl", "resolve")?,
            count: shader_kernel("uniform_grid_count.wgsl", "count_candidates")?,
            prepare_emit: shader_kernel("uniform_grid_emit.wgsl", "prepare_emit")?,
            emit: shader_kernel("uniform_grid_emit.wgsl", "emit_pairs")?,
            clear_cells: shader_kernel("uniform_grid_cells.wgsl", "clear_cells")?,
            find_cell_ranges: shader_kernel("uniform_grid_cells.wgsl", "find_cell_ranges")?,
            scan: Scan::exclusive(gpu, triangle_capacity)?,
            sort: RadixSort::new(gpu, pair_capacity, 32 - max_cells.leading_zeros())?,
            params: gpu.uniform("uniform grid params", &params),
            info: gpu.storage_buffer("uniform grid info", 64, none)?,
            candidate_counts: gpu.storage_buffer(
                "uniform grid candidate counts",
                tri_bytes,
                none,
            )?,
            candidate_offsets: gpu.storage_buffer(
                "uniform grid candidate offsets",
                tri_bytes,
                none,
            )?,
            candidate_sum: gpu.storage_buffer("uniform grid candidate sum", 8, none)?,
            pair_len: gpu.storage_buffer("uniform grid pair count", 4, indirect)?,
            dispatch_args: gpu.storage_buffer("uniform grid dispatch", 24, indirect)?,
            overflow: gpu.storage_buffer("uniform grid overflow", 4, none)?,
            pair_keys: gpu.storage_buffer("uniform grid pair cells", pair_bytes, none)?,
            pair_triangles: gpu.storage_buffer("uniform grid pair triangles", pair_bytes, none)?,
            cell_ranges: gpu.storage_buffer(
                "uniform grid cell ranges",
                8 * u64::from(max_cells),
                none,
            )?,
            valid_pairs: gpu.storage_buffer("uniform grid pairs", 4, none)?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// How the resolution is chosen.
    pub fn resolution(&self) -> Resolution {
        self.resolution
    }

    /// Candidates a build may emit before it overflows.
    pub fn pair_capacity(&self) -> u32 {
        self.pair_capacity
    }

    /// Resizes for `triangles` triangles (call when the geometry changes; the cell budget
    /// follows the triangle count). Returns whether anything was reallocated.
    pub fn reserve_triangles(&mut self, gpu: &Gpu, triangles: u32) -> GpuResult<bool> {
        let (_, max_cells, _) = self
            .resolution
            .cell_budget(triangles)
            .map_err(GpuError::InvalidArgument)?;
        if triangles <= self.triangle_capacity && max_cells == self.max_cells {
            return Ok(false);
        }
        *self = UniformGrid::new(
            gpu,
            self.resolution,
            triangles.max(self.triangle_capacity),
            self.pair_capacity,
        )?;
        Ok(true)
    }

    /// One u32: 0, or the candidate count a build needed beyond the capacity (u32::MAX when
    /// past 2^32). Sticky: [`UniformGrid::grow_for`] clears it by reallocating, otherwise
    /// the caller clears it.
    pub fn overflow_buffer(&self) -> &wgpu::Buffer {
        &self.overflow
    }

    /// After a build whose overflow word read `needed` (non-zero): grows the candidate
    /// capacity to cover it.
    pub fn grow_for(&mut self, gpu: &Gpu, needed: u32) -> GpuResult<()> {
        let limit = (gpu.max_storage_binding() / 4).min(1 << 31) as u32;
        if needed == u32::MAX || needed > limit {
            return Err(GpuError::CapacityTooLarge {
                what: "uniform grid (cell, triangle) candidates",
                requested: if needed == u32::MAX {
                    u64::MAX
                } else {
                    4 * u64::from(needed)
                },
                limit: 4 * u64::from(limit),
            });
        }
        let capacity = needed.max(self.pair_capacity.saturating_mul(2).min(limit));
        *self = UniformGrid::new(gpu, self.resolution, self.triangle_capacity, capacity)?;
        Ok(())
    }

    /// Records the build over the triangles `setup` wrote this frame (after its `record`).
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        setup: &FrameSetup,
    ) -> GpuResult<()> {
        let triangles = setup.triangle_count();
        if triangles > self.triangle_capacity {
            return Err(GpuError::InvalidArgument(format!(
                "uniform grid sized for {} triangles, given {triangles}: reserve_triangles first",
                self.triangle_capacity
            )));
        }
        let (target_cells, max_cells, fixed) = self
            .resolution
            .cell_budget(triangles)
            .map_err(GpuError::InvalidArgument)?;
        let params = UniformGridParams {
            triangle_count: triangles,
            target_cells,
            max_cells: max_cells.min(self.max_cells),
            fixed_resolution: fixed,
            max_axis_cells: MAX_AXIS_CELLS,
            pair_capacity: self.pair_capacity,
            contraction_guard: 0,
            _pad: 0,
        };
        gpu.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        let key = [
            setup.scene_bounds(),
            setup.triangle_flags(),
            setup.triangle_bounds(),
            setup.triangle_vertices(),
        ];
        self.bind_groups.with_groups(
            &key,
            || self.make_bind_groups(gpu, setup),
            |groups| {
                self.resolve.dispatch(pass, &groups[0], 1);
                self.count
                    .dispatch(pass, &groups[1], triangles.div_ceil(GROUP_SIZE));
                self.scan.record(
                    gpu,
                    pass,
                    &self.candidate_counts,
                    None,
                    &self.candidate_offsets,
                    setup.triangle_count_buffer(),
                )?;
                self.prepare_emit.dispatch(pass, &groups[2], 1);
                self.emit
                    .dispatch_indirect(pass, &groups[3], &self.dispatch_args, 0);
                self.sort.record(
                    gpu,
                    pass,
                    &self.pair_keys,
                    &self.pair_triangles,
                    &self.pair_len,
                )?;
                self.clear_cells
                    .dispatch_indirect(pass, &groups[4], &self.dispatch_args, 12);
                self.find_cell_ranges
                    .dispatch_indirect(pass, &groups[5], &self.dispatch_args, 0);
                Ok(())
            },
        )
    }

    fn make_bind_groups(&self, gpu: &Gpu, setup: &FrameSetup) -> GpuResult<Vec<wgpu::BindGroup>> {
        let all: [(&str, &wgpu::Buffer); 17] = [
            ("params", &self.params),
            ("scene_bounds", setup.scene_bounds()),
            ("grid_out", &self.info),
            ("grid_info", &self.info),
            ("triangle_flags", setup.triangle_flags()),
            ("triangle_bounds", setup.triangle_bounds()),
            ("triangle_vertices", setup.triangle_vertices()),
            ("candidate_counts", &self.candidate_counts),
            ("candidate_offsets", &self.candidate_offsets),
            ("candidate_sum", &self.candidate_sum),
            ("pair_len", &self.pair_len),
            ("dispatch_args", &self.dispatch_args),
            ("overflow", &self.overflow),
            ("pair_keys", &self.pair_keys),
            ("pair_triangles", &self.pair_triangles),
            ("cell_ranges", &self.cell_ranges),
            ("valid_pairs", &self.valid_pairs),
        ];
        [
            &self.resolve,
            &self.count,
            &self.prepare_emit,
            &self.emit,
            &self.clear_cells,
            &self.find_cell_ranges,
        ]
        .into_iter()
        .map(|kernel| kernel.bind_used(gpu, &all))
        .collect()
    }

    /// The resolved grid (`UniformGridInfo`, 64 bytes), written by each build.
    pub fn info(&self) -> &wgpu::Buffer {
        &self.info
    }

    /// The most cells a build may resolve (buffers per cell hold this many).
    pub fn max_cells(&self) -> u32 {
        self.max_cells
    }

    /// Workgroup counts written by each build: per candidate at 0, per cell at 12 bytes.
    pub fn dispatch_args(&self) -> &wgpu::Buffer {
        &self.dispatch_args
    }

    /// `vec2<u32>` per cell: `[start, end)` into [`UniformGrid::pair_triangles`].
    pub fn cell_ranges(&self) -> &wgpu::Buffer {
        &self.cell_ranges
    }

    /// Triangle ids, sorted by cell (stable: ascending ids within a cell).
    pub fn pair_triangles(&self) -> &wgpu::Buffer {
        &self.pair_triangles
    }

    /// One u32: the (cell, triangle) pairs of the last build (after the overlap test).
    pub fn pairs_buffer(&self) -> &wgpu::Buffer {
        &self.valid_pairs
    }

    /// Reads the last build's grid and counts (a readback: for statistics and tests).
    pub fn read_stats(&self, gpu: &Gpu) -> GpuResult<UniformGridStats> {
        let info: Vec<UniformGridInfo> = gpu.read_buffer(&self.info, 1)?;
        let candidates: Vec<u32> = gpu.read_buffer(&self.pair_len, 1)?;
        let pairs: Vec<u32> = gpu.read_buffer(&self.valid_pairs, 1)?;
        Ok(UniformGridStats {
            info: info[0],
            candidates: candidates[0],
            pairs: pairs[0],
        })
    }

    /// Reads the last build's cells: the sorted triangle ids of each cell (for tests).
    pub fn read_cells(&self, gpu: &Gpu) -> GpuResult<Vec<Vec<u32>>> {
        let stats = self.read_stats(gpu)?;
        let ranges: Vec<[u32; 2]> =
            gpu.read_buffer(&self.cell_ranges, stats.info.cell_count as usize)?;
        let triangles: Vec<u32> = gpu.read_buffer(&self.pair_triangles, stats.pairs as usize)?;
        Ok(ranges
            .iter()
            .map(|&[start, end]| {
                triangles
                    .get(start as usize..end as usize)
                    .map(<[u32]>::to_vec)
                    .unwrap_or_default()
            })
            .collect())
    }
}
