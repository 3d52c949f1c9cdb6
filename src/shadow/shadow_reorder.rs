//! Shadow-ray reordering and load balancing, the paper's Algorithm 1
//! (`shaders/shadow_reorder.wgsl` with the radix sort, the segmented scan and the
//! compaction); [`chunk_starts`] is its CPU model.

use super::ShadowBuffers;
use crate::camera_grid::gpu::GpuCameraGrid;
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
    map_rays: Kernel,
    mark_tiles: Kernel,
    mark_chunks: Kernel,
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
            map_rays: kernel("map_rays")?,
            mark_tiles: kernel("mark_tiles")?,
            mark_chunks: Kernel::new(gpu, shader, "mark_chunks", &constants)?,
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
                    self.map_rays.bind(
                        gpu,
                        &[
                            ("camera", grid.camera_buffer()),
                            ("config", grid.config_buffer()),
                            ("params", &b.params),
                            ("ray_count", &b.ray_count),
                            ("ray_pixels", &b.ray_pixels),
                            ("rays", &b.rays),
                            ("tile_keys", &b.tile_keys),
                            ("tile_rays", &b.tile_rays),
                        ],
                    )?,
                    self.mark_tiles.bind(
                        gpu,
                        &[
                            ("ray_count", &b.ray_count),
                            ("tile_keys", &b.tile_keys),
                            ("tile_heads", &b.tile_heads),
                        ],
                    )?,
                    self.mark_chunks.bind(
                        gpu,
                        &[
                            ("config", grid.config_buffer()),
                            ("ray_count", &b.ray_count),
                            ("tile_keys", &b.tile_keys),
                            ("tile_heads", &b.tile_heads),
                            ("ranks", &b.ranks),
                            ("chunk_heads", &b.chunk_heads),
                            ("cell_ranges", grid.cell_ranges()),
                            ("trace_info", &b.trace_info),
                        ],
                    )?,
                    self.prepare_trace.bind(
                        gpu,
                        &[
                            ("ray_count", &b.ray_count),
                            ("trace_info", &b.trace_info),
                            ("chunk_count", &b.chunk_count),
                            ("dispatch_args", &b.dispatch_args),
                        ],
                    )?,
                ])
            },
            |groups| {
                let per_ray = &b.dispatch_args;
                self.begin_reorder.dispatch(pass, &groups[0], 1);
                self.map_rays
                    .dispatch_indirect(pass, &groups[1], per_ray, 0);
                b.sort
                    .record(gpu, pass, &b.tile_keys, &b.tile_rays, &b.ray_count)?;
                self.mark_tiles
                    .dispatch_indirect(pass, &groups[2], per_ray, 0);
                b.rank_scan.record(
                    gpu,
                    pass,
                    &b.ones,
                    Some(&b.tile_heads),
                    &b.ranks,
                    &b.ray_count,
                )?;
                self.mark_chunks
                    .dispatch_indirect(pass, &groups[3], per_ray, 0);
                b.chunk_compaction.record(
                    gpu,
                    pass,
                    &b.chunk_heads,
                    &b.ray_count,
                    &b.chunk_starts,
                    &b.chunk_count,
                )?;
                self.prepare_trace.dispatch(pass, &groups[4], 1);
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
