//! The shadow trace (`shaders/shadow_trace.wgsl`): one workgroup per chunk and triangle
//! range, any-hit against the light grid tile's triangles, staged through workgroup memory
//! or read directly ([`TraceVariant`]), compiled for the scene's [`Sidedness`]; its CPU model
//! is [`crate::reference::shadow::light_visible`].

use super::{ShadowBuffers, ShadowInputs};
use crate::camera_grid::gpu::{spacing_constant, GpuCameraGrid, Sidedness, TraceVariant};
use crate::camera_grid::SliceSpacing;
use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

/// Byte offset of the trace's indirect dispatch arguments (written by `prepare_trace`).
const TRACE_DISPATCH: u64 = 12;

/// The trace kernels.
pub(crate) struct ShadowTrace {
    sidedness: Sidedness,
    trace_shadows: Kernel,
    finish_light: Kernel,
    bind_groups: BindGroupCache,
}

impl ShadowTrace {
    /// The trace of chunks of `chunk_rays` rays for triangles of `sidedness`, through light
    /// grids sliced by `spacing`.
    pub(crate) fn new(
        gpu: &Gpu,
        chunk_rays: u32,
        variant: TraceVariant,
        sidedness: Sidedness,
        spacing: SliceSpacing,
    ) -> GpuResult<Self> {
        let shader = "shadow_trace.wgsl";
        let entry = match variant {
            TraceVariant::Staged => "trace_shadows",
            TraceVariant::Direct => "trace_shadows_direct",
        };
        let constants = [
            ("CHUNK", f64::from(chunk_rays)),
            ("TRIANGLE_SIDES", sidedness.override_value()),
            spacing_constant(spacing),
        ];
        Ok(ShadowTrace {
            sidedness,
            trace_shadows: Kernel::new(gpu, shader, entry, &constants)?,
            finish_light: Kernel::new(gpu, shader, "finish_light", &[])?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// What the trace is compiled to assume of the triangles' faces.
    pub(crate) fn sidedness(&self) -> Sidedness {
        self.sidedness
    }

    pub(crate) fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        b: &ShadowBuffers,
        grid: &GpuCameraGrid,
        inputs: ShadowInputs<'_>,
    ) -> GpuResult<()> {
        let t = inputs.triangles;
        let key = [
            grid.config_buffer(),
            grid.slice_bounds(),
            grid.slice_boundaries(),
            grid.cell_ranges(),
            grid.pair_triangles(),
            grid.counters(),
            grid.overflow_buffer(),
            t.vertices,
            t.triangle_flags,
            &b.params,
            &b.shadow_mask,
            &b.light_stats,
        ];
        self.bind_groups.with_groups(
            &key,
            || {
                Ok(vec![
                    // Compiled for one sidedness, the trace declares no flags binding.
                    self.trace_shadows.bind_used(
                        gpu,
                        &[
                            ("config", grid.config_buffer()),
                            ("params", &b.params),
                            ("slice_bounds", grid.slice_bounds()),
                            ("slice_boundaries", grid.slice_boundaries()),
                            ("cell_ranges", grid.cell_ranges()),
                            ("pair_triangles", grid.pair_triangles()),
                            ("triangle_vertices", t.vertices),
                            ("triangle_flags", t.triangle_flags),
                            ("rays", &b.rays),
                            ("tile_keys", &b.tile_keys),
                            ("tile_rays", &b.tile_rays),
                            ("chunk_starts", &b.chunk_starts),
                            ("trace_info", &b.trace_info),
                            ("shadow_mask", &b.shadow_mask),
                        ],
                    )?,
                    self.finish_light.bind(
                        gpu,
                        &[
                            ("params", &b.params),
                            ("trace_info", &b.trace_info),
                            ("grid_counters", grid.counters()),
                            ("grid_overflow", grid.overflow_buffer()),
                            ("light_stats", &b.light_stats),
                        ],
                    )?,
                ])
            },
            |groups| {
                self.trace_shadows.dispatch_indirect(
                    pass,
                    &groups[0],
                    &b.dispatch_args,
                    TRACE_DISPATCH,
                );
                self.finish_light.dispatch(pass, &groups[1], 1);
                Ok(())
            },
        )
    }
}
