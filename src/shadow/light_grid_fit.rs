//! Light grid fitting (`shaders/light_grid_fit.wgsl`): shadow rays from the primary hits
//! (the CPU model is [`crate::reference::shadow::shadow_ray`]), the compaction of the pixels
//! that cast one, and the light grid's spherical projection fitted to those rays.

use super::{ShadowBuffers, ShadowInputs};
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

/// Invocations of the per-pixel and per-ray kernels (`GROUP_SIZE` in the shader).
pub const GROUP_SIZE: u32 = 256;
/// Pixels per invocation of `generate_rays` (`ITEMS` in the shader).
pub const ITEMS: u32 = 16;
/// Byte offset of `bound_rays`' indirect dispatch arguments (written by `fit_frame`; words
/// 0..3 are the per-ray ones, 3..6 the trace's).
const BOUND_DISPATCH: u64 = 24;
/// Word offset of `generate_tile_rays`' indirect dispatch arguments (written by
/// `begin_tile_light`; `TILE_RAYS_DISPATCH` in the shader).
pub const TILE_RAYS_DISPATCH: u32 = 9;
/// Bytes of the shadow passes' indirect dispatch arguments ([`ShadowBuffers`]).
pub(crate) const DISPATCH_BYTES: u64 = 4 * (TILE_RAYS_DISPATCH as u64 + 3);

/// `begin_tile_light` and `generate_tile_rays` compiled for one camera-grid tile size.
struct TileKernels {
    tile_size: u32,
    begin: Kernel,
    generate: Kernel,
}

/// The fitting kernels.
pub(crate) struct LightGridFit {
    begin_light: Kernel,
    generate_rays: Kernel,
    fit_frame: Kernel,
    bound_rays: Kernel,
    fit_light: Kernel,
    /// With the camera grid's tiles ([`LightGridFit::set_tile_size`]): the rays generated
    /// over its occupied tiles only.
    tile_kernels: Option<TileKernels>,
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
            tile_kernels: None,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// Generates the rays, from the next record on, over the camera grid's occupied tiles,
    /// `tile_size` pixels a side, only (`Some`; the record then needs
    /// [`ShadowInputs::tiles`]) or over every pixel (`None`). The same rays either way.
    pub(crate) fn set_tile_size(&mut self, gpu: &Gpu, tile_size: Option<u32>) -> GpuResult<()> {
        let Some(tile_size) = tile_size else {
            self.tile_kernels = None;
            return Ok(());
        };
        if !(1..=GROUP_SIZE).contains(&tile_size) {
            return Err(GpuError::InvalidArgument(format!(
                "shadow rays over camera-grid tiles {tile_size} pixels a side; at most {GROUP_SIZE}"
            )));
        }
        if self.tile_kernels.as_ref().map(|k| k.tile_size) != Some(tile_size) {
            // Bind groups of the old pipelines do not fit the new ones.
            self.bind_groups = BindGroupCache::new();
            let constants = [("TILE_SIZE", f64::from(tile_size))];
            let kernel = |entry| Kernel::new(gpu, "light_grid_fit.wgsl", entry, &constants);
            self.tile_kernels = Some(TileKernels {
                tile_size,
                begin: kernel("begin_tile_light")?,
                generate: kernel("generate_tile_rays")?,
            });
        }
        Ok(())
    }

    /// Whether the rays are generated over the camera grid's occupied tiles only.
    pub(crate) fn over_tiles(&self) -> bool {
        self.tile_kernels.is_some()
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
        let tiles = match (&self.tile_kernels, inputs.tiles) {
            (None, _) => None,
            (Some(kernels), Some(tiles)) if tiles.tile_size == kernels.tile_size => {
                Some((kernels, tiles))
            }
            (Some(kernels), tiles) => {
                return Err(GpuError::InvalidArgument(format!(
                    "shadow rays over camera-grid tiles {} pixels a side recorded with {}",
                    kernels.tile_size,
                    match tiles {
                        Some(t) => format!("tiles {} pixels a side", t.tile_size),
                        None => "no tile lists".into(),
                    }
                )))
            }
        };
        let mut key = vec![
            inputs.camera,
            inputs.hits,
            inputs.triangles.vertices,
            &b.shadow_mask,
            &b.params,
        ];
        if let Some((_, lists)) = tiles {
            key.extend([lists.tiles, lists.lens]);
        }
        let generate = [
            ("camera", inputs.camera),
            ("params", &b.params),
            ("hits", inputs.hits),
            ("triangle_vertices", inputs.triangles.vertices),
            ("rays", &b.rays),
            ("wanted", &b.wanted),
            ("shadow_mask", &b.shadow_mask),
            ("fit_atomics", &b.fit_atomics),
        ];
        self.bind_groups.with_groups(
            &key,
            || {
                let (begin, generate) = match tiles {
                    None => (
                        self.begin_light
                            .bind(gpu, &[("fit_atomics", &b.fit_atomics)])?,
                        self.generate_rays.bind(gpu, &generate)?,
                    ),
                    Some((kernels, lists)) => {
                        let mut listed = generate.to_vec();
                        listed
                            .extend([("tile_lists", lists.tiles), ("tile_list_lens", lists.lens)]);
                        (
                            kernels.begin.bind(
                                gpu,
                                &[
                                    ("fit_atomics", &b.fit_atomics),
                                    ("tile_list_lens", lists.lens),
                                    ("dispatch_args", &b.dispatch_args),
                                ],
                            )?,
                            kernels.generate.bind(gpu, &listed)?,
                        )
                    }
                };
                Ok(vec![
                    begin,
                    generate,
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
                match tiles {
                    None => {
                        self.begin_light.dispatch(pass, &groups[0], 1);
                        self.generate_rays.dispatch(
                            pass,
                            &groups[1],
                            pixels.div_ceil(GROUP_SIZE * ITEMS),
                        );
                    }
                    Some((kernels, _)) => {
                        kernels.begin.dispatch(pass, &groups[0], 1);
                        kernels.generate.dispatch_indirect(
                            pass,
                            &groups[1],
                            &b.dispatch_args,
                            4 * u64::from(TILE_RAYS_DISPATCH),
                        );
                    }
                }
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
