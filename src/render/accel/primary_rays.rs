//! Primary rays as a ray batch (`shaders/primary_rays.wgsl`): each pixel's camera-grid ray
//! for the object-space tracers, and the copy of a tracer's hits into the frame's hits.

use crate::camera_grid::gpu::GpuCameraGrid;
use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

/// Invocations per workgroup (`GROUP_SIZE` of `shared/camera_grid.wgsl`).
const GROUP_SIZE: u32 = 256;

/// The kernels of `primary_rays.wgsl`.
pub(crate) struct PrimaryRays {
    generate: Kernel,
    store_hits: Kernel,
    generate_groups: BindGroupCache,
    store_groups: BindGroupCache,
}

impl PrimaryRays {
    pub(crate) fn new(gpu: &Gpu) -> GpuResult<Self> {
        let kernel = |entry| Kernel::new(gpu, "primary_rays.wgsl", entry, &[]);
        Ok(PrimaryRays {
            generate: kernel("generate_primary_rays")?,
            store_hits: kernel("store_primary_hits")?,
            generate_groups: BindGroupCache::new(),
            store_groups: BindGroupCache::new(),
        })
    }

    /// Records each of the `pixels` pixels' rays of `grid`'s camera into `rays`
    /// (`array<Ray>`).
    pub(crate) fn record_generate(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &GpuCameraGrid,
        rays: &wgpu::Buffer,
        pixels: u32,
    ) -> GpuResult<()> {
        let key = [grid.camera_buffer(), grid.config_buffer(), rays];
        self.generate_groups.with_groups(
            &key,
            || {
                Ok(vec![self.generate.bind(
                    gpu,
                    &[
                        ("camera", grid.camera_buffer()),
                        ("config", grid.config_buffer()),
                        ("rays", rays),
                    ],
                )?])
            },
            |groups| {
                self.generate
                    .dispatch(pass, &groups[0], pixels.div_ceil(GROUP_SIZE));
                Ok(())
            },
        )
    }

    /// Records the copy of a tracer's `traced_hits` into `grid`'s hits, the frame's primary
    /// hits.
    pub(crate) fn record_store_hits(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        grid: &GpuCameraGrid,
        traced_hits: &wgpu::Buffer,
        pixels: u32,
    ) -> GpuResult<()> {
        let key = [grid.camera_buffer(), traced_hits, grid.hits()];
        self.store_groups.with_groups(
            &key,
            || {
                Ok(vec![self.store_hits.bind(
                    gpu,
                    &[
                        ("camera", grid.camera_buffer()),
                        ("traced_hits", traced_hits),
                        ("hits", grid.hits()),
                    ],
                )?])
            },
            |groups| {
                self.store_hits
                    .dispatch(pass, &groups[0], pixels.div_ceil(GROUP_SIZE));
                Ok(())
            },
        )
    }
}
