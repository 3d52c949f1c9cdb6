//! Frames larger than one storage binding, rendered in tiles: each tile is a sub-window of
//! the frame's one pinhole camera ([`PinholeProjection::sub_window`]), so its pixels get the
//! frame's rays bit for bit; it is traced through its own camera and light grids and its
//! outputs are copied into the frame on the CPU. Every tile has the same size (the renderer's
//! buffers are made for it); tiles at the right and bottom edges reach past the image and
//! their extra pixels are dropped.
//!
//! Pixel outputs (image, radiance, depth, triangle, normal, barycentrics, shadow mask) equal
//! the untiled frame's: each pixel's result depends only on its ray and the scene, never on
//! the grid that found it. What depends on the grids differs: `heat` (triangles a ray tested)
//! and the grid counters of [`FrameStats`], summed over the tiles' grids.

use super::{Frame, FrameStats, CPU_TIMED_FRAME};
use crate::camera_grid::PinholeProjection;
use crate::error::{GpuError, GpuResult};

/// How a `width` x `height` frame is cut into equal tiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TilePlan {
    width: u32,
    height: u32,
    tile_width: u32,
    tile_height: u32,
    columns: u32,
    rows: u32,
}

impl TilePlan {
    /// The tiling of a `width` x `height` frame with at most `max_pixels` pixels a tile that
    /// traces the fewest pixels (then has the fewest tiles); tile sides are multiples of
    /// `align` (the camera grid's workgroup side) where that fits. One tile, the frame
    /// itself, when the frame fits.
    pub fn new(width: u32, height: u32, max_pixels: u64, align: u32) -> GpuResult<Self> {
        if max_pixels == 0 {
            return Err(GpuError::InvalidArgument(
                "a tile must be allowed at least one pixel".into(),
            ));
        }
        let whole = TilePlan {
            width,
            height,
            tile_width: width,
            tile_height: height,
            columns: 1,
            rows: 1,
        };
        if u64::from(width) * u64::from(height) <= max_pixels {
            return Ok(whole);
        }
        let align = if u64::from(align) * u64::from(align) <= max_pixels {
            align.max(1)
        } else {
            1
        };
        let round_up = |v: u32| v.div_ceil(align).saturating_mul(align);
        let mut best: Option<(u64, u32, TilePlan)> = None;
        // Tile widths from the whole width down, one per column count that changes it.
        let mut columns = 1;
        while columns <= width {
            let tile_width = if columns == 1 {
                width
            } else {
                round_up(width.div_ceil(columns)).min(width)
            };
            let columns_needed = width.div_ceil(tile_width);
            let rows_fit = (max_pixels / u64::from(tile_width)).min(u64::from(height)) as u32;
            let rows_fit = if rows_fit >= height {
                height
            } else {
                rows_fit / align * align
            };
            if rows_fit > 0 {
                let rows = height.div_ceil(rows_fit);
                let tile_height = if rows == 1 {
                    height
                } else {
                    round_up(height.div_ceil(rows)).min(rows_fit)
                };
                let rows = height.div_ceil(tile_height);
                let traced = u64::from(columns_needed * rows)
                    * u64::from(tile_width)
                    * u64::from(tile_height);
                let tiles = columns_needed * rows;
                let plan = TilePlan {
                    tile_width,
                    tile_height,
                    columns: columns_needed,
                    rows,
                    ..whole
                };
                if best.is_none() || best.is_some_and(|(t, n, _)| (traced, tiles) < (t, n)) {
                    best = Some((traced, tiles, plan));
                }
            }
            columns = (columns + 1).max(columns_needed + 1);
        }
        // One column of one-pixel-wide tiles always fits, so some plan was found.
        best.map(|(_, _, plan)| plan).ok_or_else(|| {
            GpuError::InvalidArgument(format!("no tiling of {width}x{height} found"))
        })
    }

    /// How many tiles a frame has (1: untiled).
    pub fn count(&self) -> u32 {
        self.columns * self.rows
    }

    /// `(width, height)` of every tile.
    pub fn tile_size(&self) -> (u32, u32) {
        (self.tile_width, self.tile_height)
    }

    /// The frame pixel that is tile `tile`'s pixel `(0, 0)` (tiles in row-major order).
    fn origin(&self, tile: u32) -> (u32, u32) {
        (
            tile % self.columns * self.tile_width,
            tile / self.columns * self.tile_height,
        )
    }

    /// The camera of tile `tile` of a frame seen by `whole`.
    pub fn projection(&self, whole: &PinholeProjection, tile: u32) -> GpuResult<PinholeProjection> {
        if self.count() == 1 {
            return Ok(*whole);
        }
        let (x, y) = self.origin(tile);
        whole
            .sub_window(x, y, self.tile_width, self.tile_height)
            .map_err(|e| GpuError::InvalidArgument(format!("camera tile {tile}: {e}")))
    }

    /// Puts tile `tile`'s frame `part` into the frame being stitched (`None` before the
    /// first tile); the frame is whole after the last tile.
    pub fn stitch(&self, stitched: Option<Frame>, tile: u32, part: Frame) -> Frame {
        if self.count() == 1 {
            return part;
        }
        let mut frame = stitched.unwrap_or_else(|| Frame {
            width: self.width,
            height: self.height,
            rgba8: Vec::new(),
            linear: Vec::new(),
            aovs: Default::default(),
            stats: FrameStats {
                time: part.stats.time,
                triangles: part.stats.triangles,
                pass_ms: part
                    .stats
                    .pass_ms
                    .iter()
                    .map(|(name, _)| (name.clone(), 0.0))
                    .collect(),
                lights: vec![Default::default(); part.stats.lights.len()],
                secondary: part.stats.secondary.clone(),
                trace_variant: part.stats.trace_variant,
                accel: part.stats.accel,
                ..Default::default()
            },
        });
        self.place(&mut frame.rgba8, &part.rgba8, tile, 4);
        self.place(&mut frame.linear, &part.linear, tile, 1);
        let (whole, aovs) = (&mut frame.aovs, &part.aovs);
        self.place(&mut whole.depth, &aovs.depth, tile, 1);
        self.place(&mut whole.prim, &aovs.prim, tile, 1);
        self.place(&mut whole.normal, &aovs.normal, tile, 1);
        self.place(&mut whole.heat, &aovs.heat, tile, 1);
        self.place(&mut whole.barycentric, &aovs.barycentric, tile, 1);
        self.place(&mut whole.shadow, &aovs.shadow, tile, 1);
        self.place(&mut whole.light_mask, &aovs.light_mask, tile, 1);
        self.place(&mut whole.bounce1_prim, &aovs.bounce1_prim, tile, 1);
        self.place(&mut whole.bounce1_depth, &aovs.bounce1_depth, tile, 1);
        add_stats(&mut frame.stats, &part.stats);
        // Out-of-image pixels of edge tiles tested triangles too: count the frame's own.
        frame.stats.triangles_tested = frame.aovs.heat.iter().map(|&h| u64::from(h)).sum();
        frame
    }

    /// Copies the frame's pixels of tile `tile` from `part` (`elements` values a pixel, in
    /// one or more planes of a tile's pixels, as the shadow mask's words) into `whole`.
    fn place<T: Copy + Default>(&self, whole: &mut Vec<T>, part: &[T], tile: u32, elements: usize) {
        let tile_pixels = self.tile_width as usize * self.tile_height as usize;
        if part.is_empty() {
            return;
        }
        let planes = part.len() / (tile_pixels * elements);
        let (width, image_pixels) = (
            self.width as usize,
            self.width as usize * self.height as usize,
        );
        if whole.is_empty() {
            *whole = vec![T::default(); planes * image_pixels * elements];
        }
        let (x0, y0) = self.origin(tile);
        let columns = self.tile_width.min(self.width - x0) as usize * elements;
        let rows = self.tile_height.min(self.height - y0) as usize;
        let (x0, y0) = (x0 as usize, y0 as usize);
        for plane in 0..planes {
            for row in 0..rows {
                let from = (plane * tile_pixels + row * self.tile_width as usize) * elements;
                let to = (plane * image_pixels + (y0 + row) * width + x0) * elements;
                whole[to..to + columns].copy_from_slice(&part[from..from + columns]);
            }
        }
    }
}

/// Adds a tile's timings and counters to the frame's (the wall clock is the last tile's:
/// every tile counts from the frame's start).
fn add_stats(frame: &mut FrameStats, tile: &FrameStats) {
    for ((name, total), (_, ms)) in frame.pass_ms.iter_mut().zip(&tile.pass_ms) {
        // Without GPU timers the one "frame" entry is the wall clock since the frame began.
        *total = if name == CPU_TIMED_FRAME {
            *ms
        } else {
            *total + ms
        };
    }
    frame.wall_ms = tile.wall_ms;
    frame.binned_triangles += tile.binned_triangles;
    frame.pairs += tile.pairs;
    frame.non_empty_cells += tile.non_empty_cells;
    frame.largest_cell = frame.largest_cell.max(tile.largest_cell);
    frame.redone += tile.redone;
    // Each tile rebuilds the same object-space grid.
    frame.uniform_grid_pairs = tile.uniform_grid_pairs;
    frame.uniform_grid_cells = tile.uniform_grid_cells;
    if frame.bounce_rays.len() < tile.bounce_rays.len() {
        frame.bounce_rays.resize(tile.bounce_rays.len(), 0);
    }
    for (total, rays) in frame.bounce_rays.iter_mut().zip(&tile.bounce_rays) {
        *total += rays;
    }
    for (total, light) in frame.lights.iter_mut().zip(&tile.lights) {
        total.shadow_rays += light.shadow_rays;
        total.light_grid_pairs += light.light_grid_pairs;
        total.non_empty_light_cells += light.non_empty_light_cells;
        total.chunks += light.chunks;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_that_fits_is_one_tile() {
        let plan = TilePlan::new(300, 200, 60_000, 8).unwrap();
        assert_eq!((plan.count(), plan.tile_size()), (1, (300, 200)));
    }

    #[test]
    fn tiles_cover_the_frame_within_the_limit() {
        for (width, height, max_pixels, align) in [
            (8192, 8192, 1 << 23, 8),
            (1000, 3, 7, 8),
            (37, 53, 100, 8),
            (1, 1_000_000, 999, 16),
            (513, 257, 4096, 8),
        ] {
            let plan = TilePlan::new(width, height, max_pixels, align).unwrap();
            let (tw, th) = plan.tile_size();
            assert!(u64::from(tw) * u64::from(th) <= max_pixels, "{plan:?}");
            assert!(plan.count() > 1, "{plan:?}");
            let mut covered = vec![0u8; (width * height) as usize];
            for tile in 0..plan.count() {
                let (x0, y0) = plan.origin(tile);
                assert!(
                    x0 < width && y0 < height,
                    "tile {tile} of {plan:?} is empty"
                );
                for y in y0..(y0 + th).min(height) {
                    for x in x0..(x0 + tw).min(width) {
                        covered[(y * width + x) as usize] += 1;
                    }
                }
            }
            assert!(covered.iter().all(|&c| c == 1), "{plan:?}");
        }
        // 8192^2 in 8 tiles of exactly the limit: nothing traced twice or past the image.
        let plan = TilePlan::new(8192, 8192, 1 << 23, 8).unwrap();
        assert_eq!(plan.count(), 8);
    }

    #[test]
    fn no_pixels_a_tile_is_an_error() {
        assert!(TilePlan::new(4, 4, 0, 8).is_err());
    }

    #[test]
    fn stitching_puts_every_tile_pixel_in_its_place() {
        let plan = TilePlan::new(5, 3, 4, 1).unwrap();
        let (tw, th) = plan.tile_size();
        let mut frame = None;
        for tile in 0..plan.count() {
            let (x0, y0) = plan.origin(tile);
            let pixel = |i: u32| (y0 + i / tw) * 100 + x0 + i % tw;
            let pixels = tw * th;
            let part = Frame {
                width: tw,
                height: th,
                rgba8: (0..pixels).flat_map(|i| [pixel(i) as u8; 4]).collect(),
                linear: Vec::new(),
                aovs: crate::render::Aovs {
                    prim: (0..pixels).map(pixel).collect(),
                    // Two words a pixel, plane by plane.
                    light_mask: (0..2 * pixels)
                        .map(|i| pixel(i % pixels) + 10_000 * (i / pixels))
                        .collect(),
                    ..Default::default()
                },
                stats: FrameStats {
                    pairs: 1,
                    ..Default::default()
                },
            };
            frame = Some(plan.stitch(frame, tile, part));
        }
        let frame = frame.unwrap();
        let want: Vec<u32> = (0..15).map(|p| p / 5 * 100 + p % 5).collect();
        assert_eq!(frame.aovs.prim, want);
        assert_eq!(frame.rgba8.len(), 60);
        assert!(frame.linear.is_empty(), "outputs not read back stay empty");
        let mask: Vec<u32> = (0..30)
            .map(|i| want[i % 15] + 10_000 * (i / 15) as u32)
            .collect();
        assert_eq!(frame.aovs.light_mask, mask);
        assert_eq!(frame.stats.pairs, plan.count());
    }
}
