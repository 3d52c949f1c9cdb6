//! CPU model of the per-frame perspective (camera-space) grid.
//!
//! The screen is cut into `tile_size`² pixel tiles and each tile's view
//! frustum into depth slices; every tile lists the triangles that may be seen
//! in it, each in the first slice it reaches there (so a ray tests it once; see
//! `stages::emit_pairs`). This module is the exact algorithm the GPU runs, as plain loops,
//! so GPU build buffers and traced images can be compared against it:
//!
//! 1. **bin** (per triangle): skip never-hit triangles, cull back faces of
//!    single-sided ones, clip to the near plane and bound on screen
//!    ([`Projection::footprint`]), cull what is off screen.
//! 2. **depth extent** (reduction): near and far of the binned footprints,
//!    near clamped to [`GridParams::near_clip`].
//! 3. adaptive slices only ([`SliceSpacing::Adaptive`]): **depth histogram** (per
//!    triangle: its pair count added to the bin of its nearest depth) and **boundaries**
//!    (one pass over the bins: running quantiles, [`adaptive_boundaries`]).
//! 4. **span** (per triangle): conservative tile rectangle and slice range.
//! 5. `count_pairs`, `exclusive_scan`, `emit_pairs`, `sort_pairs_by_cell` (a stable
//!    counting sort whose scan of the cell counts is the cell ranges; see [`stages`]).
//!
//! Tracing ([`CameraGrid::trace`]) walks each pixel's tile front to back and
//! stops once the best hit lies in a slice already searched. A tile's front-to-back pair
//! list is walked in runs of [`WORK_ITEM_PAIRS`], each run on its own with that early exit,
//! and the best of the runs' hits wins: the GPU traces each run in its own work item, so no
//! GPU invocation loops over more than one run, however crowded the tile.
//!
//! [`gpu`] runs the same stages as WGSL kernels every frame ([`GpuCameraGrid`]), and its
//! hits, cells and test counts are bit-identical to this model's; its cells hold the same
//! triangles, in this model's order where the order could show (crowded tiles, see
//! [`CellOrder`]) and in scheduling order elsewhere.
//!
//! Conservativeness: a triangle is placed in every tile that can contain a
//! point of it a pixel ray may hit, in a slice no later than any such point. Screen rectangles are widened by
//! `0.01 + 1e-5·|x|` pixels and depth ranges by a relative `1e-4`, far more
//! than the f32 rounding of projection and intersection, before tile and
//! slice indices are taken with `floor`. (Pixel centres sit half a pixel
//! inside their tile, so for the screen the pad is a second margin; the depth
//! pad is needed: a hit on a camera-facing triangle can round to just below
//! its vertices' depth.) Back faces are culled only when the eye is clearly
//! (relative margin `1e-4`) behind the triangle's plane, and every ray
//! re-checks facing with the exact test. So the grid trace returns
//! bit-for-bit the closest hit the BVH returns for the same ray.

pub mod gpu;
pub mod projection;
pub mod stages;

pub use gpu::{
    CellOrder, DispatchArgs, GpuBruteForce, GpuCameraGrid, GpuGridConfig, GpuProjection,
    GpuTriangles, GridInputs, PixelDispatch, ProjectionKind, Sidedness, TraceVariant,
};
pub use projection::{
    Footprint, PinholeProjection, Projection, ProjectionError, ScreenPoint, SphericalProjection,
};
pub use stages::{CellPair, CellRange, CellSpan, GridDims};

use crate::reference::intersect::{cross3, dot3};
use crate::reference::{CullMode, RayHit, TriangleSet, WatertightRay};

/// Pairs of one tile that one trace work item walks at most: a tile with more pairs is
/// traced in runs of this many (positions `[r·N, (r + 1)·N)` of its front-to-back pair list),
/// each with the early exit of a whole tile, and per ray the best hit of its runs wins. This
/// bounds the GPU tracer's loop trips per invocation (`gpu::trace_loop_bound`).
pub const WORK_ITEM_PAIRS: u32 = 4096;

/// Extra screen padding in pixels, absolute part.
const PIXEL_PAD: f32 = 0.01;
/// Extra screen padding, relative to the coordinate's magnitude.
const PIXEL_PAD_RELATIVE: f32 = 1e-5;
/// Relative widening of a footprint's depth range.
const DEPTH_PAD_RELATIVE: f32 = 1e-4;
/// A single-sided triangle is culled only if the cosine between its normal
/// and the direction to its farthest vertex exceeds this.
const BACK_FACE_MARGIN: f32 = 1e-4;

/// Errors from building a camera grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraGridError {
    /// `tile_size` is zero.
    #[error("tile size must be at least 1 pixel")]
    ZeroTileSize,
    /// `slice_count` is zero.
    #[error("slice count must be at least 1")]
    ZeroSliceCount,
    /// `near_clip` is not a finite positive depth.
    #[error("near clip depth {0} is not finite and positive")]
    InvalidNearClip(f32),
    /// The projection has no pixels.
    #[error("projection image {width}x{height} has no pixels")]
    EmptyImage {
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// Cell keys are u32.
    #[error("{cells} cells do not fit u32 keys")]
    TooManyCells {
        /// Requested cell count.
        cells: u64,
    },
    /// Pair indices are u32.
    #[error("{pairs} (cell, triangle) pairs do not fit u32 indices")]
    TooManyPairs {
        /// Pairs the build would emit.
        pairs: u64,
    },
}

/// How slice boundaries are spread between the near and far extent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SliceSpacing {
    /// Equal depth steps: boundary `k` at `near + k·(far - near)/slices`.
    Uniform,
    /// Equal depth ratios ("logarithmic"): boundary `k` at `near·(far/near)^(k/slices)`.
    Geometric,
    /// From each frame's depth distribution: about equal numbers of (cell, triangle) pairs
    /// per slice. Every binned triangle adds its pair count (the tiles it covers) to the
    /// [`DEPTH_BINS`]-bin histogram bin of its padded nearest depth ([`depth_bin`]: bins
    /// even in the f32 bit pattern, about logarithmic in depth), and the boundaries are bin
    /// edges at the histogram's running quantiles ([`adaptive_boundaries`]). So an interior
    /// view with a long depth range gets thin slices where its geometry crowds.
    Adaptive,
}

impl SliceSpacing {
    /// Its name on the command line, in `gridrt info` and in `--stats`.
    pub fn name(self) -> &'static str {
        match self {
            SliceSpacing::Uniform => "uniform",
            SliceSpacing::Geometric => "geometric",
            SliceSpacing::Adaptive => "adaptive",
        }
    }
}

/// Bins of the depth histogram of [`SliceSpacing::Adaptive`] (`DEPTH_BINS` in
/// `shaders/shared/slices.wgsl`): about 1% of depth per bin over a 1:10^4 depth range,
/// and one pass of at most this many steps turns it into boundaries.
pub const DEPTH_BINS: u32 = 1024;

/// The histogram bin step of [`SliceSpacing::Adaptive`] over `[near, far]` (`0 < near <=
/// far`), in units of the f32 bit pattern: the bins cover `near`'s to `far`'s bits.
pub fn depth_bin_step(near: f32, far: f32) -> u32 {
    (far.to_bits() - near.to_bits()).div_ceil(DEPTH_BINS).max(1)
}

/// The histogram bin of `depth` (`(bits(depth) - bits(near)) / step`, clamped to the last
/// bin; bin 0 at or below `near`, and for NaN). Positive floats order like their bit
/// patterns, so bins are monotone in depth, and the integer math is exact on every device.
pub fn depth_bin(depth: f32, near: f32, step: u32) -> u32 {
    if depth.is_nan() || depth <= near {
        return 0;
    }
    ((depth.to_bits() - near.to_bits()) / step).min(DEPTH_BINS - 1)
}

/// The depth where histogram bin `bin` starts (at most `far`).
fn depth_bin_edge(bin: u32, near: f32, far: f32, step: u32) -> f32 {
    // bin * step <= DEPTH_BINS * step < (far - near bits) + DEPTH_BINS: no overflow.
    f32::from_bits((near.to_bits() + bin * step).min(far.to_bits()))
}

/// Adaptive slice boundaries from a [`DEPTH_BINS`]-bin histogram over `[near, far]`:
/// `count + 1` depths, `near` first, `far` last, non-decreasing. Bins are taken front to
/// back into the current slice until it holds at least its share of what is left
/// (`remaining / slices left`, rounded up); then the next bin edge closes it. Slices a
/// crowded bin leaves unused end at `far`, empty. Integer math (wrapping like the GPU's
/// atomics), so the GPU computes the same boundaries.
pub fn adaptive_boundaries(histogram: &[u32], near: f32, far: f32, count: u32) -> Vec<f32> {
    let step = depth_bin_step(near, far);
    let mut boundaries = vec![far; count as usize + 1];
    boundaries[0] = near;
    let mut remaining = histogram.iter().fold(0u32, |a, &b| a.wrapping_add(b));
    let mut taken = 0u32;
    let mut closed = 0u32;
    // Nothing lies beyond the last bin, so it never closes a slice.
    for (bin, &weight) in (0..DEPTH_BINS - 1).zip(histogram) {
        taken = taken.wrapping_add(weight);
        if closed + 1 < count && taken > 0 && taken >= remaining.div_ceil(count - closed) {
            closed += 1;
            boundaries[closed as usize] = depth_bin_edge(bin + 1, near, far, step);
            remaining = remaining.wrapping_sub(taken);
            taken = 0;
        }
    }
    boundaries
}

/// Grid build settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridParams {
    /// Tile edge in pixels (e.g. 8 or 16).
    pub tile_size: u32,
    /// Depth slices per tile.
    pub slice_count: u32,
    /// Slice boundary placement.
    pub spacing: SliceSpacing,
    /// Smallest depth the grid sees: geometry is clipped here and rays start
    /// at this depth (a tiny distance in front of the eye).
    pub near_clip: f32,
}

/// Depth slices between the visible geometry's near and far extent.
#[derive(Clone, Debug, PartialEq)]
pub struct SliceLayout {
    near: f32,
    far: f32,
    count: u32,
    spacing: SliceSpacing,
    scale: f32,
    /// Adaptive only: the `count + 1` boundaries (empty otherwise).
    boundaries: Vec<f32>,
}

impl SliceLayout {
    /// Analytic slices over `[near, far]`, `0 < near < far` (adaptive slices: see
    /// [`SliceLayout::adaptive`]).
    fn new(near: f32, far: f32, count: u32, spacing: SliceSpacing) -> SliceLayout {
        let scale = match spacing {
            SliceSpacing::Uniform => count as f32 / (far - near),
            SliceSpacing::Geometric => count as f32 / (far / near).ln(),
            SliceSpacing::Adaptive => 0.0,
        };
        SliceLayout {
            near,
            far,
            count,
            spacing,
            scale,
            boundaries: Vec::new(),
        }
    }

    /// Adaptive slices over `[near, far]` from the depth histogram of the binned footprints.
    fn adaptive(near: f32, far: f32, count: u32, histogram: &[u32]) -> SliceLayout {
        SliceLayout {
            boundaries: adaptive_boundaries(histogram, near, far, count),
            ..SliceLayout::new(near, far, count, SliceSpacing::Adaptive)
        }
    }

    /// Adaptive slices: the `count + 1` depths where slices start (the last: where the last
    /// one ends); empty for analytic spacings.
    pub fn boundaries(&self) -> &[f32] {
        &self.boundaries
    }

    /// Depth where slice 0 starts.
    pub fn near(&self) -> f32 {
        self.near
    }

    /// Depth where the last slice ends.
    pub fn far(&self) -> f32 {
        self.far
    }

    /// Number of slices.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Boundary placement.
    pub fn spacing(&self) -> SliceSpacing {
        self.spacing
    }

    /// `count / (far - near)` (uniform), `count / ln(far / near)`
    /// (geometric) or 0 (adaptive), as computed once here; a GPU uniform must carry this
    /// value rather than recompute it, to pick the same slices.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The slice holding `depth`, clamped to `[0, count - 1]`. Binning and
    /// the trace's stopping test both use this one function, so they cannot
    /// disagree on a boundary through rounding.
    pub fn slice_of(&self, depth: f32) -> u32 {
        let position = match self.spacing {
            SliceSpacing::Uniform => (depth - self.near) * self.scale,
            SliceSpacing::Geometric => (depth / self.near).ln() * self.scale,
            // The inner boundaries at or below depth (none for NaN).
            SliceSpacing::Adaptive => {
                let inner = &self.boundaries[1..self.count as usize];
                return inner.partition_point(|&b| b <= depth) as u32;
            }
        };
        let last = (self.count - 1) as f32;
        // NaN takes the else branch (slice 0); clamp before converting, as WGSL must.
        if position > 0.0 {
            position.min(last).floor() as u32
        } else {
            0
        }
    }
}

/// Build counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BuildStats {
    /// Triangles that survived culling and were binned.
    pub binned_triangles: u32,
    /// (cell, triangle) pairs emitted.
    pub pairs: u32,
    /// Cells holding at least one triangle.
    pub non_empty_cells: u32,
    /// Most triangles in one cell.
    pub largest_cell: u32,
}

/// Per-pixel output of [`CameraGrid::trace`], row-major (`y · width + x`).
#[derive(Clone, Debug, PartialEq)]
pub struct TraceOutput {
    /// Closest hit per pixel.
    pub hits: Vec<RayHit>,
    /// Ray-triangle tests per pixel (a triangle in several cells counts each time).
    pub triangles_tested: Vec<u32>,
}

/// A built camera-space grid over a [`TriangleSet`].
#[derive(Debug)]
pub struct CameraGrid<'a, P: Projection> {
    projection: P,
    triangles: &'a TriangleSet,
    params: GridParams,
    dims: GridDims,
    slices: Option<SliceLayout>,
    spans: Vec<Option<CellSpan>>,
    pairs: Vec<CellPair>,
    ranges: Vec<CellRange>,
    stats: BuildStats,
}

impl<'a, P: Projection> CameraGrid<'a, P> {
    /// Bins `triangles` as seen through `projection`. Back faces of
    /// single-sided triangles are culled (and rejected again per ray when tracing).
    pub fn build(
        projection: P,
        triangles: &'a TriangleSet,
        params: GridParams,
    ) -> Result<Self, CameraGridError> {
        if params.tile_size == 0 {
            return Err(CameraGridError::ZeroTileSize);
        }
        if params.slice_count == 0 {
            return Err(CameraGridError::ZeroSliceCount);
        }
        if !(params.near_clip > 0.0 && params.near_clip.is_finite()) {
            return Err(CameraGridError::InvalidNearClip(params.near_clip));
        }
        let (width, height) = (projection.width(), projection.height());
        if width == 0 || height == 0 {
            return Err(CameraGridError::EmptyImage { width, height });
        }
        let dims = GridDims {
            tiles_x: width.div_ceil(params.tile_size),
            tiles_y: height.div_ceil(params.tile_size),
            slices: params.slice_count,
        };
        let cells = dims.tiles_x as u64 * dims.tiles_y as u64 * dims.slices as u64;
        if cells > u32::MAX as u64 {
            return Err(CameraGridError::TooManyCells { cells });
        }

        let footprints: Vec<Option<Footprint>> = (0..triangles.len() as u32)
            .map(|id| bin_triangle(&projection, triangles, id, params.near_clip))
            .collect();
        let slices = depth_extent(&footprints, params.near_clip).map(|(near, far)| {
            if params.spacing == SliceSpacing::Adaptive {
                let histogram = depth_histogram(&footprints, near, far, dims, params.tile_size);
                SliceLayout::adaptive(near, far, params.slice_count, &histogram)
            } else {
                SliceLayout::new(near, far, params.slice_count, params.spacing)
            }
        });
        let spans: Vec<Option<CellSpan>> = match &slices {
            Some(layout) => footprints
                .iter()
                .map(|f| f.map(|f| cell_span(&f, layout, dims, params.tile_size)))
                .collect(),
            None => vec![None; footprints.len()],
        };
        let counts = stages::count_pairs(&spans);
        let (offsets, total) = stages::exclusive_scan(&counts)?;
        let emitted = stages::emit_pairs(&spans, &offsets, total, dims);
        let (pairs, ranges) = stages::sort_pairs_by_cell(&emitted, dims.cell_count());
        let stats = BuildStats {
            binned_triangles: spans.iter().filter(|s| s.is_some()).count() as u32,
            pairs: total,
            non_empty_cells: ranges.iter().filter(|r| r.end > r.start).count() as u32,
            largest_cell: ranges.iter().map(|r| r.end - r.start).max().unwrap_or(0),
        };
        Ok(CameraGrid {
            projection,
            triangles,
            params,
            dims,
            slices,
            spans,
            pairs,
            ranges,
            stats,
        })
    }

    /// The projection the grid was built for.
    pub fn projection(&self) -> &P {
        &self.projection
    }

    /// Tile and slice counts.
    pub fn dims(&self) -> GridDims {
        self.dims
    }

    /// Depth slicing; `None` when nothing is visible.
    pub fn slice_layout(&self) -> Option<&SliceLayout> {
        self.slices.as_ref()
    }

    /// Per triangle id, the cells it was binned into (`None`: culled or never hit).
    pub fn spans(&self) -> &[Option<CellSpan>] {
        &self.spans
    }

    /// The (cell, triangle) pairs sorted by key (ids ascending within a cell).
    pub fn pairs(&self) -> &[CellPair] {
        &self.pairs
    }

    /// `[start, end)` into [`CameraGrid::pairs`] for every cell key.
    pub fn cell_ranges(&self) -> &[CellRange] {
        &self.ranges
    }

    /// Build counters.
    pub fn stats(&self) -> BuildStats {
        self.stats
    }

    /// The ray parameter where pixel ray `dir` reaches `near_clip` depth; the
    /// grid only holds geometry beyond it, so comparisons must start there too.
    pub fn ray_t_min(&self, dir: glam::Vec3) -> f32 {
        self.params.near_clip / self.projection.depth_per_unit_t(dir)
    }

    /// Traces every pixel's ray from the eye (CPU mirror of the GPU tracer):
    /// per tile, per pixel, per run of [`WORK_ITEM_PAIRS`] of the tile's pairs, visit the
    /// tile's cells front to back, test every triangle of the run in the cell with the
    /// shared hit rule and back faces of single-sided triangles culled, and stop after the
    /// slice that holds the run's best hit's depth (`t · depth_per_unit_t(dir)`) or at the
    /// run's end; the best hit of the runs wins, and the tests of all runs count. (The best
    /// hit is the one a single run would find: the run holding it in the hit's slice stops
    /// no earlier than that slice, since stopping earlier needs a hit in an earlier slice,
    /// which would be nearer.)
    pub fn trace(&self) -> TraceOutput {
        let (width, height) = (self.projection.width(), self.projection.height());
        let pixel_count = width as usize * height as usize;
        let mut output = TraceOutput {
            hits: vec![RayHit::MISS; pixel_count],
            triangles_tested: vec![0; pixel_count],
        };
        let Some(layout) = &self.slices else {
            return output;
        };
        let eye = self.projection.eye();
        let tile = self.params.tile_size;
        let run_length = WORK_ITEM_PAIRS as usize;
        for tile_y in 0..self.dims.tiles_y {
            for tile_x in 0..self.dims.tiles_x {
                let cells: Vec<&[CellPair]> = (0..layout.count)
                    .map(|slice| {
                        let range = self.ranges[self.dims.cell_key(tile_x, tile_y, slice) as usize];
                        &self.pairs[range.start as usize..range.end as usize]
                    })
                    .collect();
                let tile_pairs: usize = cells.iter().map(|c| c.len()).sum();
                let runs = tile_pairs.div_ceil(run_length).max(1);
                for y in tile_y * tile..(tile_y + 1).saturating_mul(tile).min(height) {
                    for x in tile_x * tile..(tile_x + 1).saturating_mul(tile).min(width) {
                        let dir = self.projection.pixel_ray(x, y);
                        let ray = WatertightRay::new(eye, dir);
                        let depth_per_t = self.projection.depth_per_unit_t(dir);
                        let t_min = self.ray_t_min(dir);
                        let mut best = RayHit::MISS;
                        let mut tested = 0;
                        for run in 0..runs {
                            let run_start = run * run_length;
                            let run_end = run_start + run_length;
                            let mut run_best = RayHit::MISS;
                            // Positions of the tile's pair list before this slice.
                            let mut position = 0;
                            for (slice, cell) in (0..).zip(&cells) {
                                let first = run_start.clamp(position, position + cell.len());
                                let end = run_end.clamp(position, position + cell.len());
                                for pair in &cell[first - position..end - position] {
                                    tested += 1;
                                    let hit = self.triangles.intersect_ray(
                                        pair.triangle,
                                        &ray,
                                        t_min,
                                        f32::INFINITY,
                                        CullMode::SingleSidedBackFaces,
                                    );
                                    if let Some(hit) = hit {
                                        run_best.offer(pair.triangle, hit);
                                    }
                                }
                                position += cell.len();
                                // Final once the hit's slice has been searched: any
                                // triangle at smaller (or equal) depth starts in a
                                // slice no later than it.
                                let final_hit = run_best.is_hit()
                                    && layout.slice_of(run_best.t * depth_per_t) <= slice;
                                if final_hit || position >= run_end {
                                    break;
                                }
                            }
                            // The hit rule across runs.
                            if run_best.is_hit()
                                && (run_best.t < best.t
                                    || (run_best.t == best.t && run_best.triangle < best.triangle))
                            {
                                best = run_best;
                            }
                        }
                        let pixel = y as usize * width as usize + x as usize;
                        output.hits[pixel] = best;
                        output.triangles_tested[pixel] = tested;
                    }
                }
            }
        }
        output
    }
}

/// Bin stage for one triangle: its footprint, or `None` if it is never hit,
/// a clear back face of a single-sided triangle, behind the near clip, or off screen.
fn bin_triangle(
    projection: &impl Projection,
    triangles: &TriangleSet,
    id: u32,
    near_clip: f32,
) -> Option<Footprint> {
    if !triangles.is_hittable(id) {
        return None;
    }
    let [v0, v1, v2] = triangles.vertices()[id as usize];
    if !triangles.double_sided()[id as usize] {
        let eye = projection.eye();
        let n = cross3(v1 - v0, v2 - v0);
        let farthest = [v0, v1, v2]
            .map(|v| dot3(v - eye, v - eye))
            .into_iter()
            .fold(0.0f32, f32::max)
            .sqrt();
        // dot(n, v0 - eye) is dot(n, p - eye) for every p in the plane: its sign
        // is the facing of every eye ray. Cull only with a clear margin.
        if dot3(n, v0 - eye) > BACK_FACE_MARGIN * dot3(n, n).sqrt() * farthest {
            return None;
        }
    }
    let f = projection.footprint(&[v0, v1, v2], near_clip)?;
    // A footprint that is inverted, NaN or entirely nearer than near_clip breaks
    // the Projection contract; dropping it keeps the later integer math in range.
    let well_formed = f.x_min <= f.x_max
        && f.y_min <= f.y_max
        && f.depth_min <= f.depth_max
        && f.depth_max >= near_clip;
    let (width, height) = (projection.width() as f32, projection.height() as f32);
    // Frustum culling: the rectangle must reach the screen.
    let on_screen = f.x_max >= 0.0 && f.x_min <= width && f.y_max >= 0.0 && f.y_min <= height;
    (well_formed && on_screen).then_some(f)
}

/// Depth-extent reduction: `(near, far)` over the binned footprints, padded,
/// near clamped to `near_clip`; `None` if nothing was binned. (On the GPU an
/// atomic min/max on the f32 bit patterns, which order like u32 for positive floats.)
fn depth_extent(footprints: &[Option<Footprint>], near_clip: f32) -> Option<(f32, f32)> {
    let mut extent: Option<(f32, f32)> = None;
    for f in footprints.iter().flatten() {
        let (lo, hi) = padded_depth_range(f);
        extent = Some(extent.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
    }
    // depth_max >= near_clip for every binned footprint, and padding makes it
    // strictly larger, so near < far.
    extent.map(|(lo, hi)| (lo.max(near_clip), hi))
}

fn padded_depth_range(f: &Footprint) -> (f32, f32) {
    (
        f.depth_min - DEPTH_PAD_RELATIVE * f.depth_min.abs(),
        f.depth_max + DEPTH_PAD_RELATIVE * f.depth_max.abs(),
    )
}

/// Histogram stage of adaptive slices: per bin of the padded nearest depth, the pairs of
/// the binned footprints there (their tile counts; wrapping, like the GPU's atomic adds).
fn depth_histogram(
    footprints: &[Option<Footprint>],
    near: f32,
    far: f32,
    dims: GridDims,
    tile_size: u32,
) -> Vec<u32> {
    let step = depth_bin_step(near, far);
    let mut histogram = vec![0u32; DEPTH_BINS as usize];
    for f in footprints.iter().flatten() {
        let (tile_x, tile_y) = tile_rect(f, dims, tile_size);
        let pairs = (tile_x[1] - tile_x[0] + 1) * (tile_y[1] - tile_y[0] + 1);
        let bin = depth_bin(padded_depth_range(f).0, near, step) as usize;
        histogram[bin] = histogram[bin].wrapping_add(pairs);
    }
    histogram
}

/// Span stage for one binned triangle: tiles covered by the padded screen
/// rectangle (clamped to the screen) and slices covered by the padded depth range.
fn cell_span(f: &Footprint, layout: &SliceLayout, dims: GridDims, tile_size: u32) -> CellSpan {
    let (tile_x, tile_y) = tile_rect(f, dims, tile_size);
    let (depth_lo, depth_hi) = padded_depth_range(f);
    CellSpan {
        tile_x,
        tile_y,
        slice: [layout.slice_of(depth_lo), layout.slice_of(depth_hi)],
    }
}

/// First and last tile column and row of the padded screen rectangle, clamped to the screen.
fn tile_rect(f: &Footprint, dims: GridDims, tile_size: u32) -> ([u32; 2], [u32; 2]) {
    let pad = |v: f32| PIXEL_PAD + PIXEL_PAD_RELATIVE * v.abs();
    let tiles = |lo: f32, hi: f32, limit: f32, tile_count: u32| -> [u32; 2] {
        // Clamp in float before converting, so huge or infinite bounds are safe.
        let lo = (lo - pad(lo)).max(0.0).min(limit);
        let hi = (hi + pad(hi)).max(0.0).min(limit);
        let s = tile_size as f32;
        [
            ((lo / s).floor() as u32).min(tile_count - 1),
            ((hi / s).floor() as u32).min(tile_count - 1),
        ]
    };
    (
        tiles(
            f.x_min,
            f.x_max,
            dims.tiles_x as f32 * tile_size as f32,
            dims.tiles_x,
        ),
        tiles(
            f.y_min,
            f.y_max,
            dims.tiles_y as f32 * tile_size as f32,
            dims.tiles_y,
        ),
    )
}

#[cfg(test)]
mod tests;
