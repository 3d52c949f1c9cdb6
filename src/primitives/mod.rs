//! Data-parallel primitives in WGSL: exclusive scan, segmented exclusive scan, stream
//! compaction and a stable key-value radix sort.
//!
//! Every primitive reads its element count from a GPU buffer (word 0), so that calls chain
//! without a CPU readback; each sizes its own dispatches with a one-invocation `prepare` kernel
//! and indirect dispatch, folding counts beyond 65535 workgroups into 2D. Each has a capacity
//! fixed at creation: a count above it is written to the primitive's `overflow` buffer (the
//! count that was asked for) and nothing is processed, so the caller can grow and redo the
//! pass. The overflow word is sticky: the caller clears it. The caller's buffers must hold at
//! least `len[0]` elements: the length lives on the GPU, so the CPU cannot check it, and
//! WGSL's bounds rules would clamp accesses past the end instead of failing. Bind groups are
//! cached per set of caller buffers, so repeating a call with the same buffers creates no GPU
//! objects (the compaction makes its few bind groups per call). No workgroup ever waits on
//! another (reduce-then-scan), so the primitives run where forward progress is not
//! guaranteed.
//!
//! The kernels have no workgroup barrier: each invocation handles one chunk of consecutive
//! elements serially (read as vec4 where the chunk is whole), and the hierarchy runs across
//! dispatches instead of within workgroups. On lavapipe a barrier costs about 1.3 us per
//! workgroup and a barrier-free kernel skips llvmpipe's coroutines; the measurements are in
//! BENCHMARKS.md. Where the device has `wgpu::Features::SUBGROUP` (real GPUs; wgpu does not
//! expose subgroups on lavapipe) the scans can run `shaders/scan_subgroup.wgsl` instead, one
//! workgroup per tile with subgroup scans and one barrier ([`ScanKernels`]). Kernel shapes are
//! chosen per adapter class ([`PrimitiveConfig::for_gpu`], reported by `gridrt info`).
//! [`cpu`] holds the plain-Rust references.

mod compact;
pub mod cpu;
mod radix_sort;
mod scan;

pub use compact::{CompactParams, Compaction};
pub use radix_sort::{sort_passes, RadixSort, SortPass, MAX_BITS_PER_PASS};
pub use scan::{Scan, ScanLevel};

mod config;
pub use config::{PrimitiveConfig, ScanKernels};

use crate::error::GpuResult;
use crate::gpu::Gpu;

/// Invocations per workgroup of the scan and compaction kernels (their `WORKGROUP_SIZE`
/// override) where no shape is given, and their largest. The chunked kernels have no
/// barriers, so the size only sets how many chunks one workgroup launch covers.
pub const WORKGROUP_SIZE: u32 = 256;

/// Invocations that read one block striped (the `STRIPE` override of the chunked scan's
/// `last_heads` and `reduce` and of compaction's `count_chunks`): one llvmpipe SIMD row of 8
/// lanes, so that a row's vec4 loads touch two cache lines, as the copy kernel's do.
const STRIPE: u32 = 8;

/// Checks a per-invocation count or workgroup size against the shader's limits.
fn check_items(items: u32, min: u32, max: u32) -> GpuResult<()> {
    if items < min || items > max {
        return Err(crate::error::GpuError::InvalidArgument(format!(
            "items per thread and workgroup sizes must be in {min}..={max}, got {items}"
        )));
    }
    Ok(())
}

/// A primitive's own u32 buffer of `words`, padded to whole vec4 so that the shaders may read
/// it four words at a time.
fn words_buffer(gpu: &Gpu, label: &str, words: u32) -> GpuResult<wgpu::Buffer> {
    let bytes = (4 * u64::from(words.max(1))).next_multiple_of(16);
    gpu.storage_buffer(label, bytes, wgpu::BufferUsages::empty())
}

/// The buffer to bind as the vec4 view of `words`: itself, or `small` (16 bytes) when it is
/// too short for one vec4. The shaders read a vec4 only where four elements lie below the
/// element count, which such a buffer cannot hold.
fn quad_view<'a>(words: &'a wgpu::Buffer, small: &'a wgpu::Buffer) -> &'a wgpu::Buffer {
    if words.size() < 16 {
        small
    } else {
        words
    }
}

/// Buffer usages of the small buffers a primitive writes its counts and dispatch sizes to.
const COUNT_USAGES: wgpu::BufferUsages = wgpu::BufferUsages::INDIRECT;

/// A u32 buffer for counts and flags, `words` long.
fn count_buffer(gpu: &Gpu, label: &str, words: u64) -> GpuResult<wgpu::Buffer> {
    gpu.storage_buffer(label, 4 * words, COUNT_USAGES)
}

/// Checks that `elements` u32 fit one storage binding.
/// Also keeps element indices, and the spare ones of a 2D-folded dispatch, below 2^32: at
/// most 2^31 elements, whatever the adapter allows per binding.
fn check_capacity(gpu: &Gpu, what: &'static str, elements: u64) -> GpuResult<()> {
    let bytes = elements * 4;
    let limit = gpu.max_storage_binding().min(4 << 31);
    if bytes > limit {
        return Err(crate::error::GpuError::CapacityTooLarge {
            what,
            requested: bytes,
            limit,
        });
    }
    Ok(())
}
