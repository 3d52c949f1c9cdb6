//! Light grid fitting (`shaders/light_grid_fit.wgsl`): shadow rays from the primary hits
//! (the CPU model is [`crate::reference::shadow::shadow_ray`]), the compaction of the pixels
//! that cast one, and the light grid's spherical projection fitted to those rays.

use super::{ShadowBuffers, ShadowInputs};
use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

/// Invocations of the per-pixel and per-ray kernels (`GROUP_SIZE` in the shader).
const GROUP_SIZE: u32 = 256;
/// Pixels per invocation of `generate_rays` (`ITEMS` in the shader).
const ITEMS: u32 = 16;
/// Byte offset of `bound_rays`' indirect dispatch arguments (written by `fit_frame`; words
/// 0..3 are the per-ray ones, 3..6 the trace's).
const BOUND_DISPATCH: u64 = 24;

/// The fitting kernels.
pub(crate) struct LightGridFit {
    begin_light: Kernel,
    generate_rays: Kernel,
    fit_frame: Kernel,
    bound_rays: Kernel,
    fit_light: Kernel,
    bind_groups: BindGroupCache,
}

impl LightGridFit {
    pub(crate) fn new(gpu: &Gpu) -> GpuResult<Self> {
        let kernel = |entry| Kernel::new(gpu, "light_grid_fit.wgsl", entry, &[]);
        Ok(LightGridFit {
            begin_light: kernel("begin_light")?,
            generate_rays: kernel("generate_rays")?,
            fit_frame: kernel("fit_frame")?,
            bound_rays: kernel("bound_rays")?,
            fit_light: kernel("fit_light")?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// Records the light's shadow rays and their compaction, then, when `fit_grid`, the
    /// light grid's projection fitted to them.
    pub(crate) fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        b: &ShadowBuffers,
        inputs: ShadowInputs<'_>,
        pixels: u32,
        fit_grid: bool,
    ) -> GpuResult<()> {
        let key = [
            inputs.camera,
            inputs.hits,
            inputs.triangles.vertices,
            &b.shadow_mask,
            &b.params,
        ];
        self.bind_groups.with_groups(
            &key,
            || {
                Ok(vec![
                    self.begin_light
                        .bind(gpu, &[("fit_atomics", &b.fit_atomics)])?,
                    self.generate_rays.bind(
                        gpu,
                        &[
                            ("camera", inputs.camera),
                            ("params", &b.params),
                            ("hits", inputs.hits),
                            ("triangle_vertices", inputs.triangles.vertices),
                            ("rays", &b.rays),
                            ("wanted", &b.wanted),
                            ("shadow_mask", &b.shadow_mask),
                            ("fit_atomics", &b.fit_atomics),
                        ],
                    )?,
                    self.fit_frame.bind(
                        gpu,
                        &[
                            ("params", &b.params),
                            ("fit_atomics", &b.fit_atomics),
                            ("ray_count", &b.ray_count),
                            ("light_camera", &b.light_camera),
                            ("dispatch_args", &b.dispatch_args),
                        ],
                    )?,
                    self.bound_rays.bind(
                        gpu,
                        &[
                            ("params", &b.params),
                            ("rays", &b.rays),
                            ("fit_atomics", &b.fit_atomics),
                            ("ray_count", &b.ray_count),
                            ("ray_pixels", &b.ray_pixels),
                            ("ray_angles", &b.ray_angles),
                            ("light_camera", &b.light_camera),
                        ],
                    )?,
                    self.fit_light.bind(
                        gpu,
                        &[
                            ("params", &b.params),
                            ("fit_atomics", &b.fit_atomics),
                            ("ray_count", &b.ray_count),
                            ("light_camera", &b.light_camera),
                        ],
                    )?,
                ])
            },
            |groups| {
                self.begin_light.dispatch(pass, &groups[0], 1);
                self.generate_rays
                    .dispatch(pass, &groups[1], pixels.div_ceil(GROUP_SIZE * ITEMS));
                // The pixels that cast a ray, in order: the rays' dense indices.
                b.ray_compaction.record(
                    gpu,
                    pass,
                    &b.wanted,
                    &b.pixel_count,
                    &b.ray_pixels,
                    &b.ray_count,
                )?;
                if !fit_grid {
                    return Ok(());
                }
                self.fit_frame.dispatch(pass, &groups[2], 1);
                self.bound_rays.dispatch_indirect(
                    pass,
                    &groups[3],
                    &b.dispatch_args,
                    BOUND_DISPATCH,
                );
                self.fit_light.dispatch(pass, &groups[4], 1);
                Ok(())
            },
        )
    }
}
