//! Stable key-value LSD radix sort (`shaders/radix_sort.wgsl`).

use super::{
    check_capacity, check_items, count_buffer, quad_view, words_buffer, PrimitiveConfig, Scan,
};
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::BindGroupCache;
use crate::kernel::Kernel;

/// Most key bits sorted per pass (512 digits); `MAX_RADIX` in the shader is
/// `1 << MAX_BITS_PER_PASS`. 9 rather than 8 sorts 18-bit keys in two passes instead of three
/// (1.3-1.7x faster on lavapipe); 11-bit digits, three passes for 32 bits, were 2x slower at
/// 4M pairs (BENCHMARKS.md, primitives).
pub const MAX_BITS_PER_PASS: u32 = 9;

/// The (first key bit, bits) of each pass sorting the low `key_bits` bits with digits of at
/// most `max_bits` (1..=[`MAX_BITS_PER_PASS`]) bits: the fewest passes, the bits spread evenly
/// (32 bits: four passes of 8; 20 bits: 7, 7 and 6), since a narrower digit is cheaper to
/// count and scatter.
pub fn sort_passes(key_bits: u32, max_bits: u32) -> Vec<(u32, u32)> {
    let passes = key_bits.div_ceil(max_bits.clamp(1, MAX_BITS_PER_PASS));
    if passes == 0 {
        return Vec::new();
    }
    let (bits, wider) = (key_bits / passes, key_bits % passes);
    let mut shift = 0;
    (0..passes)
        .map(|pass| {
            let width = bits + u32::from(pass < wider);
            shift += width;
            (shift - width, width)
        })
        .collect()
}

/// Invocations per workgroup of the sort kernels (`WORKGROUP_SIZE` in the shader): small,
/// because an invocation handles a whole chunk and the cores need several workgroups.
pub const SORT_WORKGROUP_SIZE: u32 = 64;

crate::gpu_struct! {
    /// Per-pass parameters of `shaders/radix_sort.wgsl`.
    pub struct SortPass {
        pub shift: u32,
        pub bits: u32,
        pub capacity: u32,
        pub _pad: u32,
    }
}

/// Sorts up to `capacity` (u32 key, u32 value) pairs by the low `key_bits` bits of the key,
/// stably and in place; higher key bits are carried along but ignored.
pub struct RadixSort {
    capacity: u32,
    key_bits: u32,
    prepare: Kernel,
    copy_pairs: Kernel,
    count_digits: Kernel,
    scatter: Kernel,
    histogram_scan: Scan,
    passes: Vec<wgpu::Buffer>,
    no_pass: wgpu::Buffer,
    sizes: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    overflow: wgpu::Buffer,
    histogram: wgpu::Buffer,
    table_len: wgpu::Buffer,
    offsets: wgpu::Buffer,
    small_input: wgpu::Buffer,
    spare_keys: wgpu::Buffer,
    spare_values: wgpu::Buffer,
    bind_groups: BindGroupCache,
}

impl RadixSort {
    /// A sort of up to `capacity` pairs on the low `key_bits` (0..=32) bits of the keys.
    /// Sorting needs only as many passes as the key bits need: a grid of 2^18 cells names 18.
    /// Pairs per invocation: the adapter's default ([`PrimitiveConfig::for_gpu`]).
    pub fn new(gpu: &Gpu, capacity: u32, key_bits: u32) -> GpuResult<Self> {
        let items = PrimitiveConfig::for_gpu(gpu).sort_items;
        Self::with_items_per_thread(gpu, capacity, key_bits, items)
    }

    /// A sort whose invocations each handle `items` (1..=16384) consecutive pairs (the
    /// shader's `ITEMS`): each invocation keeps its own counter per digit (up to 512), so the
    /// digit table a pass scans has `(1 << bits) * len / items` entries.
    pub fn with_items_per_thread(
        gpu: &Gpu,
        capacity: u32,
        key_bits: u32,
        items: u32,
    ) -> GpuResult<Self> {
        check_items(items, 1, 16384)?;
        if key_bits > 32 {
            return Err(GpuError::InvalidArgument(format!(
                "key_bits must be at most 32, got {key_bits}"
            )));
        }
        check_capacity(gpu, "sort keys", u64::from(capacity))?;
        let chunks = u64::from(capacity.div_ceil(items).max(1));
        // The digit table holds a counter per digit and chunk: where 9-bit digits would not
        // fit one binding (tiny chunks of a huge capacity), passes of 8 bits halve it.
        let max_bits =
            if check_capacity(gpu, "sort digit table", chunks << MAX_BITS_PER_PASS).is_ok() {
                MAX_BITS_PER_PASS
            } else {
                MAX_BITS_PER_PASS - 1
            };
        let histogram_len = chunks << max_bits;
        check_capacity(gpu, "sort digit table", histogram_len)?;
        let histogram_len = histogram_len as u32;
        let shader = "radix_sort.wgsl";
        let constants = [
            ("ITEMS", f64::from(items)),
            ("WORKGROUP_SIZE", f64::from(SORT_WORKGROUP_SIZE)),
        ];
        let passes = sort_passes(key_bits, max_bits)
            .into_iter()
            .map(|(shift, bits)| {
                gpu.uniform(
                    "sort pass",
                    &SortPass {
                        shift,
                        bits,
                        capacity,
                        _pad: 0,
                    },
                )
            })
            .collect();

        Ok(RadixSort {
            capacity,
            key_bits,
            prepare: Kernel::new(gpu, shader, "prepare", &constants)?,
            copy_pairs: Kernel::new(gpu, shader, "copy_pairs", &constants)?,
            count_digits: Kernel::new(gpu, shader, "count_digits", &constants)?,
            scatter: Kernel::new(gpu, shader, "scatter", &constants)?,
            histogram_scan: Scan::exclusive(gpu, histogram_len)?,
            passes,
            no_pass: gpu.uniform(
                "sort without passes",
                &SortPass {
                    shift: 0,
                    bits: 1,
                    capacity,
                    _pad: 0,
                },
            ),
            sizes: count_buffer(gpu, "sort sizes", 2)?,
            dispatch_args: count_buffer(gpu, "sort dispatch", 3)?,
            overflow: count_buffer(gpu, "sort overflow", 1)?,
            histogram: words_buffer(gpu, "sort histogram", histogram_len)?,
            table_len: count_buffer(gpu, "sort table length", 1)?,
            offsets: words_buffer(gpu, "sort offsets", histogram_len)?,
            small_input: words_buffer(gpu, "sort vec4 view of a small input", 4)?,
            spare_keys: words_buffer(gpu, "sort spare keys", capacity)?,
            spare_values: words_buffer(gpu, "sort spare values", capacity)?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// The most pairs one call can sort.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// The key bits sorted on.
    pub fn key_bits(&self) -> u32 {
        self.key_bits
    }

    /// One u32: 0, or the count of a call that exceeded the capacity (sticky).
    pub fn overflow(&self) -> &wgpu::Buffer {
        &self.overflow
    }

    /// Records the sort of the first `len[0]` pairs of `keys` and `values`, in place.
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        keys: &wgpu::Buffer,
        values: &wgpu::Buffer,
        len: &wgpu::Buffer,
    ) -> GpuResult<()> {
        self.bind_groups.with_groups(
            &[keys, values, len],
            || self.make_bind_groups(gpu, keys, values, len),
            |groups| {
                // prepare, the copy for an odd pass count, then count and scatter per pass.
                let mut groups = groups.iter();
                let mut next = || groups.next().expect("one group per dispatch");
                self.prepare.dispatch(pass, next(), 1);
                if self.passes.len() % 2 == 1 {
                    self.copy_pairs
                        .dispatch_indirect(pass, next(), &self.dispatch_args, 0);
                }
                for _ in &self.passes {
                    self.count_digits
                        .dispatch_indirect(pass, next(), &self.dispatch_args, 0);
                    self.histogram_scan.record(
                        gpu,
                        pass,
                        &self.histogram,
                        None,
                        &self.offsets,
                        &self.table_len,
                    )?;
                    self.scatter
                        .dispatch_indirect(pass, next(), &self.dispatch_args, 0);
                }
                Ok(())
            },
        )
    }

    /// The bind groups of one call, in dispatch order.
    fn make_bind_groups(
        &self,
        gpu: &Gpu,
        keys: &wgpu::Buffer,
        values: &wgpu::Buffer,
        len: &wgpu::Buffer,
    ) -> GpuResult<Vec<wgpu::BindGroup>> {
        let mut groups = vec![self.prepare.bind(
            gpu,
            &[
                // With no key bits there is nothing to sort, but `prepare` still checks
                // the length against the capacity.
                ("params", self.passes.first().unwrap_or(&self.no_pass)),
                ("len", len),
                ("sizes_out", &self.sizes),
                ("dispatch_args", &self.dispatch_args),
                ("overflow", &self.overflow),
                ("table_len", &self.table_len),
            ],
        )?];
        let small = &self.small_input;
        let caller = (keys, values);
        let spare = (&self.spare_keys, &self.spare_values);
        // Passes alternate between the two buffer pairs; an odd count starts from a copy in the
        // spare pair so that the last pass writes the caller's buffers.
        let mut from = caller;
        let mut to = spare;
        if self.passes.len() % 2 == 1 {
            groups.push(self.copy_pairs.bind(
                gpu,
                &[
                    ("sizes", &self.sizes),
                    ("keys_in", keys),
                    ("key_quads_in", quad_view(keys, small)),
                    ("values_in", values),
                    ("value_quads_in", quad_view(values, small)),
                    ("keys_out", &self.spare_keys),
                    ("values_out", &self.spare_values),
                ],
            )?);
            std::mem::swap(&mut from, &mut to);
        }
        for params in &self.passes {
            groups.push(self.count_digits.bind(
                gpu,
                &[
                    ("params", params),
                    ("sizes", &self.sizes),
                    ("keys_in", from.0),
                    ("key_quads_in", quad_view(from.0, small)),
                    ("histogram", &self.histogram),
                    ("table_len", &self.table_len),
                ],
            )?);
            groups.push(self.scatter.bind(
                gpu,
                &[
                    ("params", params),
                    ("sizes", &self.sizes),
                    ("keys_in", from.0),
                    ("key_quads_in", quad_view(from.0, small)),
                    ("values_in", from.1),
                    ("value_quads_in", quad_view(from.1, small)),
                    ("offsets", &self.offsets),
                    ("keys_out", to.0),
                    ("values_out", to.1),
                ],
            )?);
            std::mem::swap(&mut from, &mut to);
        }
        Ok(groups)
    }
}
