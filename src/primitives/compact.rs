//! Stream compaction (`shaders/compact.wgsl`).

use super::{
    check_capacity, check_items, count_buffer, quad_view, words_buffer, PrimitiveConfig, Scan,
    STRIPE, WORKGROUP_SIZE,
};
use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::Kernel;

/// Consecutive blocks whose scatter invocations loop the same number of times a row
/// (`TRIP_GROUP` in `shaders/compact.wgsl`): one SIMD row of llvmpipe's (8 lanes of 32 bits).
const TRIP_GROUP: u32 = 8;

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
    count_chunks: Kernel,
    count_row_trips: Kernel,
    scatter: Kernel,
    chunk_scan: Scan,
    params: wgpu::Buffer,
    sizes: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    overflow: wgpu::Buffer,
    chunk_counts: wgpu::Buffer,
    chunk_offsets: wgpu::Buffer,
    masks: wgpu::Buffer,
    row_trips_words: wgpu::Buffer,
    small_input: wgpu::Buffer,
}

impl Compaction {
    /// A compaction of up to `capacity` predicates, shaped for the adapter
    /// ([`PrimitiveConfig::for_gpu`]).
    pub fn new(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        let config = PrimitiveConfig::for_gpu(gpu);
        Self::with_shape(gpu, capacity, config.chunk_items, config.workgroup_size)
    }

    /// A compaction whose invocations each handle `items` (1..=1024) consecutive predicates.
    pub fn with_items_per_thread(gpu: &Gpu, capacity: u32, items: u32) -> GpuResult<Self> {
        Self::with_shape(gpu, capacity, items, WORKGROUP_SIZE)
    }

    /// A compaction with `items` (1..=1024) predicates per invocation and `workgroup_size`
    /// (1..=256) invocations per workgroup.
    pub fn with_shape(
        gpu: &Gpu,
        capacity: u32,
        items: u32,
        workgroup_size: u32,
    ) -> GpuResult<Self> {
        check_capacity(gpu, "compaction input", u64::from(capacity))?;
        check_items(items, 1, 1024)?;
        check_items(workgroup_size, 1, WORKGROUP_SIZE)?;
        // The shader's lanes a block: striped rows of 8 nibbles, a mask word each, need ITEMS
        // a multiple of 32.
        let stripe = if items % 32 == 0 { STRIPE } else { 1 };
        let lanes = capacity.div_ceil(stripe * items).max(1) * stripe;
        // The shader's MASK_WORDS words (one bit a predicate) a lane.
        let mask_words = lanes * items.div_ceil(32);
        // The shader's `row_trips`: two words a group of TRIP_GROUP blocks and mask word.
        let row_trip_words = 2 * (lanes / stripe).div_ceil(TRIP_GROUP) * items.div_ceil(32);
        let shader = "compact.wgsl";
        let constants = [
            ("ITEMS", f64::from(items)),
            ("WORKGROUP_SIZE", f64::from(workgroup_size)),
            ("STRIPE", f64::from(stripe)),
            ("TRIP_GROUP", f64::from(TRIP_GROUP)),
        ];
        Ok(Compaction {
            capacity,
            prepare: Kernel::new(gpu, shader, "prepare", &constants)?,
            count_chunks: Kernel::new(gpu, shader, "count_chunks", &constants)?,
            count_row_trips: Kernel::new(gpu, shader, "count_row_trips", &constants)?,
            scatter: Kernel::new(gpu, shader, "scatter", &constants)?,
            chunk_scan: Scan::exclusive(gpu, lanes)?,
            params: gpu.uniform(
                "compaction params",
                &CompactParams {
                    capacity,
                    ..Default::default()
                },
            ),
            sizes: count_buffer(gpu, "compaction sizes", 2)?,
            dispatch_args: count_buffer(gpu, "compaction dispatch", 9)?,
            overflow: count_buffer(gpu, "compaction overflow", 1)?,
            chunk_counts: words_buffer(gpu, "compaction lane counts", lanes)?,
            chunk_offsets: words_buffer(gpu, "compaction lane offsets", lanes)?,
            masks: words_buffer(gpu, "compaction lane bit masks", mask_words)?,
            row_trips_words: words_buffer(gpu, "compaction row trips", row_trip_words)?,
            small_input: words_buffer(gpu, "compaction vec4 view of a small input", 4)?,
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
        let predicate_quads = quad_view(predicate, &self.small_input);
        let count = self.count_chunks.bind(
            gpu,
            &[
                ("sizes", &self.sizes),
                ("predicate", predicate),
                ("predicate_quads", predicate_quads),
                ("chunk_counts", &self.chunk_counts),
                ("masks_out", &self.masks),
            ],
        )?;
        self.count_chunks
            .dispatch_indirect(pass, &count, &self.dispatch_args, 0);
        // Word 0 of `sizes` is the lane count: the scan's length.
        self.chunk_scan.record(
            gpu,
            pass,
            &self.chunk_counts,
            None,
            &self.chunk_offsets,
            &self.sizes,
        )?;
        let count_row_trips = self.count_row_trips.bind(
            gpu,
            &[
                ("sizes", &self.sizes),
                ("masks", &self.masks),
                ("row_trips_out", &self.row_trips_words),
            ],
        )?;
        self.count_row_trips
            .dispatch_indirect(pass, &count_row_trips, &self.dispatch_args, 24);
        let scatter = self.scatter.bind(
            gpu,
            &[
                ("sizes", &self.sizes),
                ("masks", &self.masks),
                ("row_trips", &self.row_trips_words),
                ("chunk_offsets", &self.chunk_offsets),
                ("indices_out", indices_out),
                ("count_out", count_out),
            ],
        )?;
        self.scatter
            .dispatch_indirect(pass, &scatter, &self.dispatch_args, 12);
        Ok(())
    }
}
