//! Stream compaction (`shaders/compact.wgsl`).

use super::{
    check_capacity, check_items, count_buffer, Scan, DEFAULT_ITEMS_PER_THREAD, WORKGROUP_SIZE,
};
use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::Kernel;

crate::gpu_struct! {
    /// Parameters of `shaders/compact.wgsl`.
    pub struct CompactParams {
        pub capacity: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

/// Compacts a predicate buffer: writes the indices `i < len[0]` with `predicate[i] != 0` in
/// increasing order and their count, both to GPU buffers.
pub struct Compaction {
    capacity: u32,
    prepare: Kernel,
    count_blocks: Kernel,
    scatter: Kernel,
    block_scan: Scan,
    params: wgpu::Buffer,
    sizes: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    overflow: wgpu::Buffer,
    block_counts: wgpu::Buffer,
    block_offsets: wgpu::Buffer,
}

impl Compaction {
    /// A compaction of up to `capacity` predicates.
    pub fn new(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        Self::with_items_per_thread(gpu, capacity, DEFAULT_ITEMS_PER_THREAD)
    }

    /// A compaction whose invocations each handle `items` (1..=16) consecutive predicates.
    pub fn with_items_per_thread(gpu: &Gpu, capacity: u32, items: u32) -> GpuResult<Self> {
        check_capacity(gpu, "compaction input", u64::from(capacity))?;
        check_items(items, 16)?;
        let blocks = capacity.div_ceil(WORKGROUP_SIZE * items).max(1);
        let shader = "compact.wgsl";
        let constants = [("ITEMS", f64::from(items))];
        Ok(Compaction {
            capacity,
            prepare: Kernel::new(gpu, shader, "prepare", &constants)?,
            count_blocks: Kernel::new(gpu, shader, "count_blocks", &constants)?,
            scatter: Kernel::new(gpu, shader, "scatter", &constants)?,
            block_scan: Scan::with_items_per_thread(gpu, blocks, false, items)?,
            params: gpu.uniform(
                "compaction params",
                &CompactParams {
                    capacity,
                    ..Default::default()
                },
            ),
            sizes: count_buffer(gpu, "compaction sizes", 2)?,
            dispatch_args: count_buffer(gpu, "compaction dispatch", 3)?,
            overflow: count_buffer(gpu, "compaction overflow", 1)?,
            block_counts: gpu.storage_buffer(
                "compaction block counts",
                4 * u64::from(blocks),
                wgpu::BufferUsages::empty(),
            )?,
            block_offsets: gpu.storage_buffer(
                "compaction block offsets",
                4 * u64::from(blocks),
                wgpu::BufferUsages::empty(),
            )?,
        })
    }

    /// The most predicates one call can compact.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// One u32: 0, or the count of a call that exceeded the capacity (sticky).
    pub fn overflow(&self) -> &wgpu::Buffer {
        &self.overflow
    }

    /// Records the compaction of `predicate[..len[0]]` into `indices_out`, with the number of
    /// indices written to `count_out[0]`. `indices_out` must hold `capacity` u32.
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        predicate: &wgpu::Buffer,
        len: &wgpu::Buffer,
        indices_out: &wgpu::Buffer,
        count_out: &wgpu::Buffer,
    ) -> GpuResult<()> {
        let prepare = self.prepare.bind(
            gpu,
            &[
                ("params", &self.params),
                ("len", len),
                ("sizes_out", &self.sizes),
                ("dispatch_args", &self.dispatch_args),
                ("overflow", &self.overflow),
                ("count_out", count_out),
            ],
        )?;
        self.prepare.dispatch(pass, &prepare, 1);
        let count = self.count_blocks.bind(
            gpu,
            &[
                ("sizes", &self.sizes),
                ("predicate", predicate),
                ("block_counts", &self.block_counts),
            ],
        )?;
        self.count_blocks
            .dispatch_indirect(pass, &count, &self.dispatch_args, 0);
        // Word 0 of `sizes` is the block count: the scan's length.
        self.block_scan.record(
            gpu,
            pass,
            &self.block_counts,
            None,
            &self.block_offsets,
            &self.sizes,
        )?;
        let scatter = self.scatter.bind(
            gpu,
            &[
                ("sizes", &self.sizes),
                ("predicate", predicate),
                ("block_offsets", &self.block_offsets),
                ("indices_out", indices_out),
                ("count_out", count_out),
            ],
        )?;
        self.scatter
            .dispatch_indirect(pass, &scatter, &self.dispatch_args, 0);
        Ok(())
    }
}
