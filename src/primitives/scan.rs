//! Exclusive and segmented exclusive scan of u32 (`shaders/scan.wgsl`).

use super::{
    check_capacity, check_items, count_buffer, quad_view, words_buffer, PrimitiveConfig,
    ScanKernels, STRIPE, WORKGROUP_SIZE,
};
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

crate::gpu_struct! {
    /// Per-dispatch parameters of `shaders/scan.wgsl` and `shaders/scan_subgroup.wgsl`.
    pub struct ScanLevel {
        pub level: u32,
        pub level_count: u32,
        pub capacity: u32,
        pub _pad: u32,
    }
}

/// Buffers of one level above the caller's data.
struct UpperLevel {
    sums: wgpu::Buffer,
    flags: wgpu::Buffer,
    carries: wgpu::Buffer,
}

/// An exclusive scan (plain or segmented by head flags) of up to `capacity` u32.
///
/// Plain: `out[i] = in[0] + ... + in[i-1]` (wrapping). Segmented: the sum restarts at every
/// element whose head flag is non-zero, so `out[i]` sums `in[s..i)` with `s` the last head at
/// or before `i`. The output buffer must not be the input buffer.
pub struct Scan {
    segmented: bool,
    kernels: ScanKernels,
    capacity: u32,
    prepare: Kernel,
    /// Segmented scans only: each lane's last head, which `reduce` needs first.
    last_heads: Option<Kernel>,
    reduce: Kernel,
    rescan: Kernel,
    params: Vec<wgpu::Buffer>,
    upper: Vec<UpperLevel>,
    /// Segmented (chunked) scans: one word a lane of level 0, reused by every level.
    lane_last_heads: wgpu::Buffer,
    level_counts: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    /// Byte offset in `dispatch_args` of level 0's `rescan` arguments: the chunked `rescan`
    /// has an invocation per block, not per chunk, so its arguments follow `reduce`'s.
    rescan_args: u64,
    overflow: wgpu::Buffer,
    unused_read: wgpu::Buffer,
    unused_write: wgpu::Buffer,
    small_input: wgpu::Buffer,
    small_output: wgpu::Buffer,
    bind_groups: BindGroupCache,
}

impl Scan {
    /// A plain exclusive scan with the adapter's kernels ([`PrimitiveConfig::for_gpu`]).
    pub fn exclusive(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        Self::with_config(gpu, capacity, false, &PrimitiveConfig::for_gpu(gpu))
    }

    /// A segmented exclusive scan (head flags, the paper's "soft boundaries") with the
    /// adapter's kernels.
    pub fn segmented(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        Self::with_config(gpu, capacity, true, &PrimitiveConfig::for_gpu(gpu))
    }

    /// A scan with the kernels and shape of `config`; [`ScanKernels::Subgroup`] needs a
    /// device with subgroups.
    pub fn with_config(
        gpu: &Gpu,
        capacity: u32,
        segmented: bool,
        config: &PrimitiveConfig,
    ) -> GpuResult<Self> {
        match config.scan_kernels {
            ScanKernels::Chunked => Self::with_shape(
                gpu,
                capacity,
                segmented,
                config.chunk_items,
                config.workgroup_size,
            ),
            ScanKernels::Subgroup => Self::subgroup(
                gpu,
                capacity,
                segmented,
                config.subgroup_items,
                config.workgroup_size,
            ),
        }
    }

    /// A scan by `shaders/scan_subgroup.wgsl`: `items` (a multiple of 4, 4..=64) elements per
    /// invocation, `workgroup_size` (a power of two, 1..=256) invocations, one tile of
    /// `items * workgroup_size` elements per workgroup. Needs a device with subgroups.
    pub fn subgroup(
        gpu: &Gpu,
        capacity: u32,
        segmented: bool,
        items: u32,
        workgroup_size: u32,
    ) -> GpuResult<Self> {
        if !gpu.supports_subgroups() {
            return Err(GpuError::InvalidArgument(format!(
                "the subgroup scan needs a device with subgroups, and {} has none",
                gpu.adapter_info.name
            )));
        }
        check_items(items, 4, 64)?;
        check_items(workgroup_size, 1, WORKGROUP_SIZE)?;
        if items % 4 != 0 || !workgroup_size.is_power_of_two() {
            return Err(GpuError::InvalidArgument(format!(
                "the subgroup scan needs items a multiple of 4 and a power-of-two workgroup, \
                 got {items} and {workgroup_size}"
            )));
        }
        Self::build(
            gpu,
            capacity,
            segmented,
            ScanKernels::Subgroup,
            items,
            workgroup_size,
        )
    }

    /// A chunked scan (`shaders/scan.wgsl`) whose invocations each handle `items` (2..=1024) consecutive elements, in
    /// workgroups of `WORKGROUP_SIZE`.
    pub fn with_items_per_thread(
        gpu: &Gpu,
        capacity: u32,
        segmented: bool,
        items: u32,
    ) -> GpuResult<Self> {
        Self::with_shape(gpu, capacity, segmented, items, WORKGROUP_SIZE)
    }

    /// A chunked scan with `items` (2..=1024) elements per invocation and `workgroup_size` (1..=256)
    /// invocations per workgroup; small shapes give the most workgroups (to test 2D
    /// dispatch folding).
    pub fn with_shape(
        gpu: &Gpu,
        capacity: u32,
        segmented: bool,
        items: u32,
        workgroup_size: u32,
    ) -> GpuResult<Self> {
        // Each level is `items` times shorter than the one below, so one element per
        // invocation would never reach a single chunk.
        check_items(items, 2, 1024)?;
        check_items(workgroup_size, 1, WORKGROUP_SIZE)?;
        Self::build(
            gpu,
            capacity,
            segmented,
            ScanKernels::Chunked,
            items,
            workgroup_size,
        )
    }

    /// The scan's buffers and kernels; a level is one chunk (chunked) or one tile (subgroup)
    /// shorter per element of the level above, and the top level fits one block (chunked:
    /// `STRIPE * items` elements, `shaders/scan.wgsl`) or one tile.
    fn build(
        gpu: &Gpu,
        capacity: u32,
        segmented: bool,
        kernels: ScanKernels,
        items: u32,
        workgroup_size: u32,
    ) -> GpuResult<Self> {
        check_capacity(gpu, "scan input", u64::from(capacity))?;
        let mut constants = vec![
            ("SEGMENTED", if segmented { 1.0 } else { 0.0 }),
            ("ITEMS", f64::from(items)),
            ("WORKGROUP_SIZE", f64::from(workgroup_size)),
        ];
        let (shader, shrink, top) = match kernels {
            ScanKernels::Chunked => {
                constants.push(("STRIPE", f64::from(STRIPE)));
                ("scan.wgsl", items, STRIPE * items)
            }
            ScanKernels::Subgroup => {
                let tile = items * workgroup_size;
                ("scan_subgroup.wgsl", tile, tile)
            }
        };
        // Level sizes at capacity.
        let mut sizes = vec![capacity.max(1)];
        while *sizes.last().expect("non-empty") > top {
            let next = sizes.last().expect("non-empty").div_ceil(shrink);
            sizes.push(next);
        }
        let level_count = sizes.len() as u32;
        let segmented_chunks = segmented && kernels == ScanKernels::Chunked;
        // Every lane of level 0's blocks; the upper levels have fewer.
        let lanes = if segmented_chunks {
            sizes[0].div_ceil(STRIPE * items) * STRIPE
        } else {
            1
        };
        let mut upper = Vec::new();
        for (level, &size) in sizes.iter().enumerate().skip(1) {
            let label = |what: &str| format!("scan level {level} {what}");
            upper.push(UpperLevel {
                sums: words_buffer(gpu, &label("sums"), size)?,
                flags: words_buffer(gpu, &label("flags"), if segmented { size } else { 1 })?,
                carries: words_buffer(gpu, &label("carries"), size)?,
            });
        }
        let params = (0..level_count)
            .map(|level| {
                gpu.uniform(
                    "scan level",
                    &ScanLevel {
                        level,
                        level_count,
                        capacity,
                        _pad: 0,
                    },
                )
            })
            .collect();
        Ok(Scan {
            segmented,
            kernels,
            capacity,
            prepare: Kernel::new(gpu, shader, "prepare", &constants)?,
            last_heads: if segmented_chunks {
                Some(Kernel::new(gpu, shader, "last_heads", &constants)?)
            } else {
                None
            },
            reduce: Kernel::new(gpu, shader, "reduce", &constants)?,
            rescan: Kernel::new(gpu, shader, "rescan", &constants)?,
            params,
            upper,
            lane_last_heads: words_buffer(gpu, "scan lane last heads", lanes)?,
            level_counts: count_buffer(gpu, "scan level counts", u64::from(level_count))?,
            dispatch_args: count_buffer(gpu, "scan dispatch", 6 * u64::from(level_count))?,
            rescan_args: match kernels {
                ScanKernels::Chunked => 12 * u64::from(level_count),
                ScanKernels::Subgroup => 0,
            },
            overflow: count_buffer(gpu, "scan overflow", 1)?,
            unused_read: count_buffer(gpu, "scan unused (read)", 1)?,
            unused_write: count_buffer(gpu, "scan unused (write)", 1)?,
            small_input: words_buffer(gpu, "scan vec4 view of a small input", 4)?,
            small_output: words_buffer(gpu, "scan vec4 view of a small output", 4)?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// The head flags of upper level `level` (>= 1), or `unused` for a plain scan.
    fn level_flags<'a>(&'a self, level: usize, unused: &'a wgpu::Buffer) -> &'a wgpu::Buffer {
        if self.segmented {
            &self.upper[level - 1].flags
        } else {
            unused
        }
    }

    /// The most elements one call can scan.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// One u32: 0, or the element count of a call that exceeded the capacity (sticky; clear
    /// it with `encoder.clear_buffer`).
    pub fn overflow(&self) -> &wgpu::Buffer {
        &self.overflow
    }

    /// Records the scan of the first `len[0]` elements of `input` into `output`.
    /// `head_flags` must be given exactly when the scan is segmented.
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        input: &wgpu::Buffer,
        head_flags: Option<&wgpu::Buffer>,
        output: &wgpu::Buffer,
        len: &wgpu::Buffer,
    ) -> GpuResult<()> {
        if head_flags.is_some() != self.segmented {
            return Err(GpuError::InvalidArgument(format!(
                "a {} scan {} head flags",
                if self.segmented { "segmented" } else { "plain" },
                if self.segmented { "needs" } else { "takes no" }
            )));
        }
        let flags = head_flags.unwrap_or(&self.unused_read);
        self.bind_groups.with_groups(
            &[input, flags, output, len],
            || self.make_bind_groups(gpu, input, head_flags, output, len),
            |groups| {
                // prepare, then (last_heads and) reduce per level upwards, then rescan per
                // level downwards.
                let top = self.upper.len();
                self.prepare.dispatch(pass, &groups[0], 1);
                let mut group = groups[1..].iter();
                for level in 0..top {
                    let args = 12 * level as u64;
                    if let Some(last_heads) = &self.last_heads {
                        let lanes = group.next().expect("a group per dispatch");
                        last_heads.dispatch_indirect(pass, lanes, &self.dispatch_args, args);
                    }
                    let reduce = group.next().expect("a group per dispatch");
                    self.reduce
                        .dispatch_indirect(pass, reduce, &self.dispatch_args, args);
                }
                for level in (0..=top).rev() {
                    self.rescan.dispatch_indirect(
                        pass,
                        group.next().expect("a group per dispatch"),
                        &self.dispatch_args,
                        self.rescan_args + 12 * level as u64,
                    );
                }
                Ok(())
            },
        )
    }

    /// The bind groups of one call, in dispatch order.
    fn make_bind_groups(
        &self,
        gpu: &Gpu,
        input: &wgpu::Buffer,
        head_flags: Option<&wgpu::Buffer>,
        output: &wgpu::Buffer,
        len: &wgpu::Buffer,
    ) -> GpuResult<Vec<wgpu::BindGroup>> {
        let mut groups = vec![self.prepare.bind(
            gpu,
            &[
                ("params", &self.params[0]),
                ("len", len),
                ("level_counts_out", &self.level_counts),
                ("dispatch_args", &self.dispatch_args),
                ("overflow", &self.overflow),
            ],
        )?];
        let top = self.upper.len();
        // Level k's input: the caller's data at 0, else the sums of the level below.
        let input_of = |level: usize| -> (&wgpu::Buffer, &wgpu::Buffer) {
            if level == 0 {
                (input, head_flags.unwrap_or(&self.unused_read))
            } else {
                (
                    &self.upper[level - 1].sums,
                    self.level_flags(level, &self.unused_read),
                )
            }
        };
        let small = &self.small_input;
        for level in 0..top {
            let (values_in, flags_in) = input_of(level);
            let next = &self.upper[level];
            if let Some(last_heads) = &self.last_heads {
                groups.push(last_heads.bind(
                    gpu,
                    &[
                        ("params", &self.params[level]),
                        ("level_counts", &self.level_counts),
                        ("flags_in", flags_in),
                        ("flag_quads_in", quad_view(flags_in, small)),
                        ("last_heads_out", &self.lane_last_heads),
                    ],
                )?);
            }
            let mut reduce = vec![
                ("params", &self.params[level]),
                ("level_counts", &self.level_counts),
                ("values_in", values_in),
                ("value_quads_in", quad_view(values_in, small)),
                ("sums_out", &next.sums),
                ("flags_out", self.level_flags(level + 1, &self.unused_write)),
            ];
            // The chunked `reduce` takes the heads as the lanes' last heads, the subgroup
            // one reads them itself.
            match self.kernels {
                ScanKernels::Chunked => {
                    reduce.push(("last_head_quads", quad_view(&self.lane_last_heads, small)))
                }
                ScanKernels::Subgroup => reduce.extend([
                    ("flags_in", flags_in),
                    ("flag_quads_in", quad_view(flags_in, small)),
                ]),
            }
            groups.push(self.reduce.bind(gpu, &reduce)?);
        }
        for level in (0..=top).rev() {
            let (values_in, flags_in) = input_of(level);
            let values_out = if level == 0 {
                output
            } else {
                &self.upper[level - 1].carries
            };
            let carries_in = if level < top {
                &self.upper[level].carries
            } else {
                &self.unused_read
            };
            groups.push(self.rescan.bind(
                gpu,
                &[
                    ("params", &self.params[level]),
                    ("level_counts", &self.level_counts),
                    ("values_in", values_in),
                    ("value_quads_in", quad_view(values_in, small)),
                    ("flags_in", flags_in),
                    ("flag_quads_in", quad_view(flags_in, small)),
                    ("carries_in", carries_in),
                    ("values_out", values_out),
                    ("value_quads_out", quad_view(values_out, &self.small_output)),
                ],
            )?);
        }
        Ok(groups)
    }
}
