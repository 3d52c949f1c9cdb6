//! Shadow-ray reordering and load balancing, the paper's Algorithm 1
//! (`shaders/shadow_reorder.wgsl`: a counting sort by light tile with two scans over the
//! tiles); [`chunk_starts`] is its CPU model.

use super::ShadowBuffers;
use crate::camera_grid::gpu::{GpuCameraGrid, GROUP_SIZE};
use crate::error::GpuResult;
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};

/// Where the chunks of rays sorted by tile start: at every tile's first ray and then every
/// `r` rays within the tile, so each chunk holds at most `r` rays of one tile.
pub fn chunk_starts(sorted_tiles: &[u32], r: u32) -> Vec<u32> {
    let mut starts = Vec::new();
    let mut rank = 0;
    for (i, &tile) in sorted_tiles.iter().enumerate() {
        if i == 0 || sorted_tiles[i - 1] != tile {
            rank = 0;
        }
        if rank % r == 0 {
            starts.push(i as u32);
        }
        rank += 1;
    }
    starts
}

/// The reorder kernels.
pub(crate) struct ShadowReorder {
    begin_reorder: Kernel,
    clear_tiles: Kernel,
    map_rays: Kernel,
    count_chunks: Kernel,
    scatter_rays: Kernel,
    prepare_trace: Kernel,
    bind_groups: BindGroupCache,
}

impl ShadowReorder {
    pub(crate) fn new(gpu: &Gpu, chunk_rays: u32) -> GpuResult<Self> {
        let shader = "shadow_reorder.wgsl";
        let constants = [("CHUNK", f64::from(chunk_rays))];
        let kernel = |entry| Kernel::new(gpu, shader, entry, &[]);
        Ok(ShadowReorder {
            begin_reorder: kernel("begin_reorder")?,
            clear_tiles: kernel("clear_tiles")?,
            map_rays: kernel("map_rays")?,
            count_chunks: Kernel::new(gpu, shader, "count_chunks", &constants)?,
            scatter_rays: Kernel::new(gpu, shader, "scatter_rays", &constants)?,
            prepare_trace: kernel("prepare_trace")?,
            bind_groups: BindGroupCache::new(),
        })
    }

    pub(crate) fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        b: &ShadowBuffers,
        grid: &GpuCameraGrid,
    ) -> GpuResult<()> {
        let dims = grid.dims();
        let tiles = dims.tiles_x * dims.tiles_y;
        let key = [
            grid.camera_buffer(),
            grid.config_buffer(),
            grid.cell_ranges(),
            &b.params,
        ];
        self.bind_groups.with_groups(
            &key,
            || {
                Ok(vec![
                    self.begin_reorder
                        .bind(gpu, &[("trace_info", &b.trace_info)])?,
                    self.clear_tiles.bind(
                        gpu,
                        &[
                            ("config", grid.config_buffer()),
                            ("tile_counts", &b.tile_counts),
                        ],
                    )?,
                    self.map_rays.bind(
                        gpu,
                        &[
                            ("camera", grid.camera_buffer()),
                            ("config", grid.config_buffer()),
                            ("params", &b.params),
                            ("ray_count", &b.ray_count),
                            ("ray_angles", &b.ray_angles),
                            ("ray_tiles", &b.ray_tiles),
                            ("ray_ranks", &b.ray_ranks),
                            ("tile_counts", &b.tile_counts),
                        ],
                    )?,
                    self.count_chunks.bind(
                        gpu,
                        &[
                            ("config", grid.config_buffer()),
                            ("tile_counts", &b.tile_counts),
                            ("tile_chunks", &b.tile_chunks),
                            ("cell_ranges", grid.cell_ranges()),
                            ("trace_info", &b.trace_info),
                        ],
                    )?,
                    self.scatter_rays.bind(
                        gpu,
                        &[
                            ("ray_count", &b.ray_count),
                            ("ray_pixels", &b.ray_pixels),
                            ("ray_tiles", &b.ray_tiles),
                            ("ray_ranks", &b.ray_ranks),
                            ("tile_starts", &b.tile_starts),
                            ("tile_chunk_starts", &b.tile_chunk_starts),
                            ("tile_keys", &b.tile_keys),
                            ("tile_rays", &b.tile_rays),
                            ("chunk_starts", &b.chunk_starts),
                        ],
                    )?,
                    self.prepare_trace.bind(
                        gpu,
                        &[
                            ("config", grid.config_buffer()),
                            ("ray_count", &b.ray_count),
                            ("tile_chunks", &b.tile_chunks),
                            ("tile_chunk_starts", &b.tile_chunk_starts),
                            ("trace_info", &b.trace_info),
                            ("dispatch_args", &b.dispatch_args),
                        ],
                    )?,
                ])
            },
            |groups| {
                let per_ray = &b.dispatch_args;
                let tile_groups = tiles.div_ceil(GROUP_SIZE);
                self.begin_reorder.dispatch(pass, &groups[0], 1);
                self.clear_tiles.dispatch(pass, &groups[1], tile_groups);
                self.map_rays
                    .dispatch_indirect(pass, &groups[2], per_ray, 0);
                self.count_chunks.dispatch(pass, &groups[3], tile_groups);
                b.tile_scan.record(
                    gpu,
                    pass,
                    &b.tile_counts,
                    None,
                    &b.tile_starts,
                    &b.tile_count,
                )?;
                b.chunk_scan.record(
                    gpu,
                    pass,
                    &b.tile_chunks,
                    None,
                    &b.tile_chunk_starts,
                    &b.tile_count,
                )?;
                self.scatter_rays
                    .dispatch_indirect(pass, &groups[4], per_ray, 0);
                self.prepare_trace.dispatch(pass, &groups[5], 1);
                Ok(())
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_split_crowded_tiles_and_start_at_every_tile() {
        assert!(chunk_starts(&[], 4).is_empty());
        let tiles = [3, 3, 3, 3, 3, 3, 3, 3, 3, 5, 7, 7];
        assert_eq!(chunk_starts(&tiles, 4), vec![0, 4, 8, 9, 10]);
        assert_eq!(chunk_starts(&tiles, 1).len(), tiles.len());
    }
}
