//! Kernel shapes of the primitives per adapter class.

use crate::gpu::Gpu;

/// Which kernels run the scans (and the scans inside compaction and the radix sort).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScanKernels {
    /// `shaders/scan.wgsl`: one chunk of consecutive elements per invocation, no barrier; runs
    /// everywhere.
    Chunked,
    /// `shaders/scan_subgroup.wgsl`: one tile per workgroup, subgroup scans and one barrier;
    /// needs `wgpu::Features::SUBGROUP` ([`Gpu::supports_subgroups`]).
    Subgroup,
}

impl ScanKernels {
    /// The name `gridrt info` prints.
    pub fn name(self) -> &'static str {
        match self {
            ScanKernels::Chunked => "chunked",
            ScanKernels::Subgroup => "subgroup",
        }
    }
}

/// Shapes of the primitives' kernels: [`PrimitiveConfig::for_gpu`] gives the adapter's
/// defaults, which `Scan::exclusive`, `Scan::segmented`, `Compaction::new` and
/// `RadixSort::new` use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrimitiveConfig {
    /// The scan kernels.
    pub scan_kernels: ScanKernels,
    /// Elements per invocation of the chunked scan and of compaction (2..=1024), striped over
    /// blocks of 8 invocations (for compaction where a multiple of 32; `shaders/scan.wgsl`,
    /// `shaders/compact.wgsl`).
    pub chunk_items: u32,
    /// Consecutive elements per invocation of the subgroup scan (a multiple of 4, 4..=64).
    pub subgroup_items: u32,
    /// Invocations per workgroup of the scan and compaction kernels (1..=256; a power of two
    /// for the subgroup scan).
    pub workgroup_size: u32,
    /// Consecutive pairs per invocation of the radix sort (1..=16384).
    pub sort_items: u32,
}

impl PrimitiveConfig {
    /// The shapes measured fastest on lavapipe (BENCHMARKS.md, primitives): 64 elements and
    /// 4096 pairs per invocation, 256-invocation workgroups, chunked scans.
    pub const CPU_DEVICE: PrimitiveConfig = PrimitiveConfig {
        scan_kernels: ScanKernels::Chunked,
        chunk_items: 64,
        subgroup_items: 8,
        workgroup_size: 256,
        sort_items: 4096,
    };

    /// Shapes for GPUs, not measured yet (no GPU was lent; `scripts/gpu_bench.sh` measures
    /// them): short chunks so that tens of thousands of invocations share the work, and
    /// subgroup scans where the device has subgroups.
    pub const GPU: PrimitiveConfig = PrimitiveConfig {
        scan_kernels: ScanKernels::Subgroup,
        chunk_items: 8,
        subgroup_items: 8,
        workgroup_size: 256,
        sort_items: 256,
    };

    /// The defaults for `gpu`'s adapter class: [`Self::CPU_DEVICE`] on a CPU device (lavapipe,
    /// llvmpipe) or an adapter of unknown type, else [`Self::GPU`], with chunked scans where
    /// the device has no subgroups.
    pub fn for_gpu(gpu: &Gpu) -> PrimitiveConfig {
        Self::for_adapter(&gpu.adapter_info, gpu.supports_subgroups())
    }

    /// The defaults for an adapter of `info`, with or without subgroups.
    pub fn for_adapter(info: &wgpu::AdapterInfo, subgroups: bool) -> PrimitiveConfig {
        let mut config = match info.device_type {
            wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu => Self::GPU,
            wgpu::DeviceType::Cpu | wgpu::DeviceType::Other => Self::CPU_DEVICE,
        };
        if !subgroups {
            config.scan_kernels = ScanKernels::Chunked;
        }
        config
    }
}
