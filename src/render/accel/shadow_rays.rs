//! Shadow rays as a ray batch (`shaders/shadow_rays.wgsl`): each light's rays from its
//! generation in [`Shadows::record_rays`] for the object-space tracers, and the any-hit
//! results folded into the shadow mask.

use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};
use crate::shadow::Shadows;

/// Invocations per workgroup (`GROUP_SIZE` of the shader).
const GROUP_SIZE: u32 = 256;

/// Which any-hit result the mask is updated from.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Occlusion<'a> {
    /// `array<RayHit>` of a uniform-grid walk (a hit occludes), and the walk's unfinished
    /// ray count.
    Hits {
        hits: &'a wgpu::Buffer,
        walks_left: &'a wgpu::Buffer,
    },
    /// `array<u32>` of the LBVH's any hit (non-zero occludes).
    Flags(&'a wgpu::Buffer),
}

/// The kernels of `shadow_rays.wgsl`.
pub(crate) struct ShadowRays {
    make_rays: Kernel,
    apply_hits: Kernel,
    apply_flags: Kernel,
    make_groups: BindGroupCache,
    /// Of `apply_hits`, then `apply_flags`.
    apply_groups: [BindGroupCache; 2],
}

impl ShadowRays {
    pub(crate) fn new(gpu: &Gpu) -> GpuResult<Self> {
        let kernel = |entry| Kernel::new(gpu, "shadow_rays.wgsl", entry, &[]);
        Ok(ShadowRays {
            make_rays: kernel("make_shadow_rays")?,
            apply_hits: kernel("apply_occluding_hits")?,
            apply_flags: kernel("apply_occluded_flags")?,
            make_groups: BindGroupCache::new(),
            apply_groups: [BindGroupCache::new(), BindGroupCache::new()],
        })
    }

    /// Records the current light's shadow rays into the first [`Shadows::ray_count`]
    /// entries of `rays` (`array<Ray>` of `pixels` entries).
    pub(crate) fn record_make(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        shadows: &Shadows,
        rays: &wgpu::Buffer,
        pixels: u32,
    ) -> GpuResult<()> {
        let key = [
            shadows.light_params(),
            shadows.ray_count(),
            shadows.ray_pixels(),
            shadows.ray_origins(),
            rays,
        ];
        self.make_groups.with_groups(
            &key,
            || {
                Ok(vec![self.make_rays.bind(
                    gpu,
                    &[
                        ("params", shadows.light_params()),
                        ("ray_count", shadows.ray_count()),
                        ("ray_pixels", shadows.ray_pixels()),
                        ("origins", shadows.ray_origins()),
                        ("batch_rays", rays),
                    ],
                )?])
            },
            |groups| {
                self.make_rays
                    .dispatch(pass, &groups[0], pixels.div_ceil(GROUP_SIZE));
                Ok(())
            },
        )
    }

    /// Records the update of the shadow mask and the light's counters from `occlusion`
    /// (indexed like the rays of [`ShadowRays::record_make`]); a walk's unfinished rays are
    /// folded into `status`.
    pub(crate) fn record_apply(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        shadows: &Shadows,
        occlusion: Occlusion<'_>,
        status: &wgpu::Buffer,
        pixels: u32,
    ) -> GpuResult<()> {
        let (kernel, cache, results, walks_left) = match occlusion {
            Occlusion::Hits { hits, walks_left } => (&self.apply_hits, 0, hits, walks_left),
            // The flags' kernel reads no walk count: any buffer keys the cache.
            Occlusion::Flags(flags) => (&self.apply_flags, 1, flags, flags),
        };
        let key = [
            shadows.light_params(),
            shadows.ray_count(),
            shadows.ray_pixels(),
            shadows.shadow_mask(),
            shadows.stats_buffer(),
            results,
            walks_left,
            status,
        ];
        self.apply_groups[cache].with_groups(
            &key,
            || {
                let all: [(&str, &wgpu::Buffer); 9] = [
                    ("params", shadows.light_params()),
                    ("ray_count", shadows.ray_count()),
                    ("ray_pixels", shadows.ray_pixels()),
                    ("hits", results),
                    ("occluded", results),
                    ("shadow_mask", shadows.shadow_mask()),
                    ("light_stats", shadows.stats_buffer()),
                    ("walks_left", walks_left),
                    ("accel_status", status),
                ];
                Ok(vec![kernel.bind_used(gpu, &all)?])
            },
            |groups| {
                kernel.dispatch(pass, &groups[0], pixels.div_ceil(GROUP_SIZE));
                Ok(())
            },
        )
    }
}
