//! The camera grid on the GPU: the stages of [`super::CameraGrid`] as WGSL kernels, built every
//! frame with no CPU readback, and the tile tracer.
//!
//! Per frame ([`GpuCameraGrid::record_frame`]), in one compute pass:
//!
//! 1. `camera_grid_bin.wgsl`: `begin_frame` (triangle count against capacity, counter reset),
//!    `bin_triangles` (8 triangles per invocation: cull, near clip, footprint, pair count =
//!    tiles covered; the depth extent, binned count and pair total reduced in registers,
//!    then one atomic each per invocation; triangles of more than one [`chunk_tiles`] chunk
//!    list their further chunks; compiled for the grid's [`ProjectionKind`] alone where it is
//!    known), `finish_depth_extent` (slice layout, pair total against
//!    capacity, dispatch sizes; for [`SliceSpacing::Adaptive`] then `histogram_depths`, the
//!    depth histogram by atomic adds, and `place_slices`, one invocation turning it into
//!    boundaries);
//! 2. the [`Scan`] of the pair counts (each triangle's first pair slot);
//!    `camera_grid_emit.wgsl`: `emit_pairs`, one invocation per triangle, takes the tiles
//!    and nearest depth binning wrote and writes the pairs of its first chunk, and
//!    `emit_rest_pairs` one listed chunk per invocation; each pair also takes its rank in its
//!    cell from the cell's counter (atomic add);
//! 3. a counting sort by cell (`camera_grid_cells.wgsl`): the [`Scan`] of the cell counts
//!    is the cell ranges, `finish_cells` (one invocation per tile) writes them, the tile
//!    ranges and the counters, lists the tiles with pairs and those without
//!    ([`GpuCameraGrid::tile_lists`]: shading visits the empty ones as misses) and clears
//!    the cell counts for the next frame, and
//!    `scatter_pairs` places each pair's triangle at its cell's start plus its rank. The
//!    order within a cell then follows scheduling, which no output depends on (the hit rule
//!    is lexicographic in (t, triangle id); a ray tests whole cells before its finality
//!    check), except the test counts of tiles traced in several runs: a frame with
//!    such a tile sorts its pairs with the stable [`RadixSort`] instead (ids ascending in
//!    each cell, as in the CPU model; a GPU-side length of 0 in other frames), unless the
//!    grid's consumers never depend on the order ([`CellOrder`]: then it is not recorded).
//!    The sort is recorded only from the first frame with such a tile on: that frame flags
//!    itself ([`GridOverflow::unsorted`]) and is redone, as an overflowed one is;
//! 4. per tile group, the work items of its longest tile (runs of [`WORK_ITEM_PAIRS`] pairs):
//!    counted by `finish_cells` when a group is one tile (the default), else by
//!    `camera_grid_work_items.wgsl`, which also lists the groups with pairs
//!    ([`GpuCameraGrid::group_lists`]); their [`Scan`] and the work-item dispatch size, and
//!    those over the lists (`camera_grid_work_items.wgsl`);
//! 5. `camera_grid_trace.wgsl`: the tile tracer, `trace_tiles` for the tile groups of one run
//!    (only the groups with pairs: `store_empty_tiles` writes the empty tiles' misses) and
//!    `trace_work_items` for the others, whose candidates `camera_grid_resolve.wgsl`
//!    reduces per pixel; each staged through workgroup memory or reading storage directly
//!    (`*_direct`, no barrier, four pixels of a tile per invocation), by [`TraceVariant`],
//!    with bit-identical outputs. Binning and the tracer are compiled for the grid's
//!    [`ProjectionKind`] and [`Sidedness`] where those are known.
//!
//! Loop bound: lavapipe runs at most [`LOOP_ITERATION_LIMIT`] loop iterations per invocation
//! (all its loops together) and then silently ends every loop, and real GPUs' watchdogs kill
//! long invocations. No kernel here loops over a scene-sized range: per-element kernels loop
//! at most over a triangle's 3 vertices, a binary search (32 steps), a tile group's 16
//! tiles, a tile's slices, 8 triangles and the chunks they list (at most
//! [`MAX_CHUNKS_PER_TRIANGLE`] each) or one chunk's tiles (at most 32768 within
//! [`MAX_GRID_TILES`], 64 at 1024x1024 with 8x8 tiles), the one-invocation kernels of adaptive slices over the [`DEPTH_BINS`] bins and
//! the slices (at most `2·DEPTH_BINS + slices` steps, 3072 for the command line's 1024
//! slices), and a trace invocation at most [`trace_loop_bound`] times, whatever the scene,
//! because it traces one run of at most [`WORK_ITEM_PAIRS`] pairs of its tile;
//! [`GpuCameraGrid::new`] refuses configurations whose bound exceeds the limit.
//!
//! Counts chain through GPU buffers and indirect dispatch. A frame that needs more triangles
//! or pairs than the capacities records what it needed in the overflow buffer and builds an
//! empty grid; [`GpuCameraGrid::grow_if_overflowed`] reads that after the frame, grows, and the
//! caller redoes the frame. Same inputs give bit-identical outputs, and on a device whose f32
//! division and square root are correctly rounded (lavapipe's are) they are bit-identical to
//! the CPU model: the shaders keep products out of fused multiply-adds
//! (`shaders/shared/exact_math.wgsl`). With geometric slices, WGSL's `log` may pick other
//! slices than Rust's `ln` (same hits, other test counts).
//!
//! No GPU object is created per frame in steady state: buffers live as long as the grid (or
//! until it grows), and bind groups, here and in [`Scan`] and [`RadixSort`], are made once
//! per set of caller buffers and then reused.

use super::{
    BuildStats, CameraGridError, GridDims, GridParams, PinholeProjection, Projection, SliceSpacing,
    SphericalProjection, DEPTH_BINS, WORK_ITEM_PAIRS,
};
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::Kernel;
use crate::primitives::{RadixSort, Scan};
use crate::reference::{RayHit, TriangleSet};

/// `triangle_flags` bit: the triangle may be hit from behind.
pub const TRIANGLE_DOUBLE_SIDED: u32 = 1;
/// `triangle_flags` bit: the triangle is valid and hittable (finite, non-degenerate).
pub const TRIANGLE_VALID: u32 = 2;

/// What every valid triangle of a scene is as to facing, so that binning and the tracer leave
/// out what they never need ([`GpuCameraGrid::set_sidedness`]; `TRIANGLE_SIDES` in
/// `shaders/shared/triangle_sides.wgsl`): where all are alike, the tracer loads no flags (on
/// lavapipe a load costs a loop over the SIMD lanes, once per triangle test) and drops the
/// face test it never takes, and binning drops the back-face test of double-sided scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sidedness {
    /// Either kind may appear: each triangle's [`TRIANGLE_DOUBLE_SIDED`] flag decides.
    #[default]
    Mixed,
    /// Every triangle is double-sided.
    DoubleSided,
    /// No triangle is double-sided.
    SingleSided,
}

impl Sidedness {
    /// Of triangles whose double-sidedness `double_sided` lists (`Mixed` for none).
    pub fn of(double_sided: impl IntoIterator<Item = bool>) -> Sidedness {
        let mut seen = [false; 2];
        for d in double_sided {
            seen[usize::from(d)] = true;
        }
        match seen {
            [false, true] => Sidedness::DoubleSided,
            [true, false] => Sidedness::SingleSided,
            _ => Sidedness::Mixed,
        }
    }

    /// `TRIANGLE_SIDES` (`SIDES_*` in `shaders/shared/triangle_sides.wgsl`).
    pub(crate) fn override_value(self) -> f64 {
        match self {
            Sidedness::Mixed => 0.0,
            Sidedness::DoubleSided => 1.0,
            Sidedness::SingleSided => 2.0,
        }
    }
}

/// The tile lists of the frame a camera grid built last, for a later pass over the pixels of
/// its occupied tiles only ([`GpuCameraGrid::listed_tiles`]).
#[derive(Debug, Clone, Copy)]
pub struct TileLists<'a> {
    /// [`GpuCameraGrid::tile_lists`]: every tile once, those with pairs first.
    pub tiles: &'a wgpu::Buffer,
    /// [`GpuCameraGrid::tile_list_lens`]: word 0, the tiles with pairs.
    pub lens: &'a wgpu::Buffer,
    /// The tile side in pixels.
    pub tile_size: u32,
}

/// The parts of a per-pixel pass after the trace ([`GpuCameraGrid::pixel_dispatch`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelDispatch {
    /// 8x8-pixel workgroups over the whole image.
    WholeImage,
    /// One workgroup per tile with pairs ([`GpuCameraGrid::tile_lists`], front part).
    OccupiedTiles,
    /// The tiles without pairs (back part), `empty_batch_tiles`
    /// (`shaders/shared/camera_grid.wgsl`) a workgroup.
    EmptyTiles,
}

/// One indirect dispatch's arguments (three words) in the grid's dispatch buffer, written on
/// the GPU by the build; in the order of the `DISPATCH_*` word offsets of
/// `shaders/shared/camera_grid.wgsl` (`tests/shaders.rs` checks that they agree).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DispatchArgs {
    /// One invocation per triangle.
    PerTriangle,
    /// One invocation per pair.
    PerPair,
    /// One workgroup per work item of the trace.
    PerWorkItem,
    /// The binning of the triangles.
    Bin,
    /// One invocation per chunk of the triangles with more tiles than one emission writes.
    RestChunks,
    /// One workgroup per tile with pairs (the staged trace).
    OccupiedTiles,
    /// The tiles without pairs, `empty_batch_tiles` (`shaders/shared/camera_grid.wgsl`) a
    /// workgroup.
    EmptyTiles,
    /// [`PixelDispatch::WholeImage`].
    PixelsWhole,
    /// [`PixelDispatch::OccupiedTiles`].
    PixelsOccupied,
    /// [`PixelDispatch::EmptyTiles`].
    PixelsEmpty,
    /// One workgroup per group of several tiles with pairs.
    OccupiedGroups,
    /// The tiles with pairs, `direct_batch_tiles` a workgroup (the direct trace).
    OccupiedTileBatches,
}

impl DispatchArgs {
    /// Every set, in buffer order.
    pub const ALL: [DispatchArgs; 12] = [
        DispatchArgs::PerTriangle,
        DispatchArgs::PerPair,
        DispatchArgs::PerWorkItem,
        DispatchArgs::Bin,
        DispatchArgs::RestChunks,
        DispatchArgs::OccupiedTiles,
        DispatchArgs::EmptyTiles,
        DispatchArgs::PixelsWhole,
        DispatchArgs::PixelsOccupied,
        DispatchArgs::PixelsEmpty,
        DispatchArgs::OccupiedGroups,
        DispatchArgs::OccupiedTileBatches,
    ];

    /// The bytes of every set.
    const BUFFER_BYTES: u64 = 12 * DispatchArgs::ALL.len() as u64;

    /// The WGSL constant of its first word.
    pub fn wgsl_name(self) -> &'static str {
        match self {
            DispatchArgs::PerTriangle => "DISPATCH_PER_TRIANGLE",
            DispatchArgs::PerPair => "DISPATCH_PER_PAIR",
            DispatchArgs::PerWorkItem => "DISPATCH_PER_WORK_ITEM",
            DispatchArgs::Bin => "DISPATCH_BIN",
            DispatchArgs::RestChunks => "DISPATCH_REST_CHUNKS",
            DispatchArgs::OccupiedTiles => "DISPATCH_OCCUPIED_TILES",
            DispatchArgs::EmptyTiles => "DISPATCH_EMPTY_TILES",
            DispatchArgs::PixelsWhole => "DISPATCH_PIXELS_WHOLE",
            DispatchArgs::PixelsOccupied => "DISPATCH_PIXELS_OCCUPIED",
            DispatchArgs::PixelsEmpty => "DISPATCH_PIXELS_EMPTY",
            DispatchArgs::OccupiedGroups => "DISPATCH_OCCUPIED_GROUPS",
            DispatchArgs::OccupiedTileBatches => "DISPATCH_OCCUPIED_TILE_BATCHES",
        }
    }

    /// Its first word.
    pub fn word(self) -> u32 {
        3 * self as u32
    }

    /// Its byte offset, for `dispatch_indirect`.
    pub fn offset(self) -> u64 {
        4 * u64::from(self.word())
    }
}

/// `GpuCamera::projection_kind` of a pinhole camera (`PROJECTION_PINHOLE` in
/// `shaders/shared/projection.wgsl`).
pub const PROJECTION_PINHOLE: u32 = 0;
/// `GpuCamera::projection_kind` of a spherical light projection.
pub const PROJECTION_SPHERICAL: u32 = 1;

/// The most tiles per side of a tracing workgroup (`MAX_GROUP_TILES` = 16 in the shader).
pub const MAX_TILES_PER_GROUP: u32 = 4;

/// Invocations of the per-element kernels (`GROUP_SIZE` in `shaders/shared/camera_grid.wgsl`).
pub(crate) const GROUP_SIZE: u32 = 256;

/// Loop iterations lavapipe (llvmpipe) lets one shader invocation run, all its loops counted
/// together; after that every loop exits after one iteration, with no error.
pub const LOOP_ITERATION_LIMIT: u64 = 65535;

/// Triangles per workgroup-memory batch of the tracer (`BATCH` in the shader).
const TRACE_BATCH: u64 = 64;

/// The most loop iterations one invocation of `trace_work_items` (which does everything
/// `trace_tiles` does, plus a binary search) can run for a grid of `slices` slices,
/// `tile_size` pixel tiles and `tiles_per_group` tiles per workgroup side, for any scene.
/// Every loop counts its iterations plus one (its exit test), and with `T` tiles per group,
/// `G` invocations, `S` slices, batches of `B` = 64, runs of `C` = [`WORK_ITEM_PAIRS`]:
///
/// - the group search: at most 32 halvings, 33;
/// - the slice loop: `S + 1`; per slice the any-triangles scan and (lid 0) the slice table,
///   `T + 1` each;
/// - the batches: per slice `ceil(total_s / B)` plus 1, where the slice's staged triangles
///   `total_s` sum to at most `T·C` over the slices (every tile stages only its run), so at
///   most `N = T·C / B + S` batches and `S` exits; per batch its own iteration and the
///   staging loop, `ceil(B / G) + 1`, whose every step searches at most `T` tiles (`T - 1`
///   steps + 1);
/// - the test loops: at most `C` tests in all (a ray tests only its own tile's run) plus one
///   exit per batch.
///
/// Total: `33 + (S + 1) + 2·S·(T + 1) + S + N·(ceil(B/G)·(T + 1) + 3) + C`; with the default
/// 8x8 tiles, one per workgroup and 8 slices, 4538. The direct variant runs at most
/// `33 + (ceil(log2(S)) + 1) + (S + 1) + S + C` (group search, first-slice search, slices,
/// one exit per slice's test loop, tests), less.
pub fn trace_loop_bound(tile_size: u32, tiles_per_group: u32, slices: u32) -> u64 {
    let tiles = u64::from(tiles_per_group).pow(2);
    let invocations = (u64::from(tiles_per_group) * u64::from(tile_size))
        .pow(2)
        .max(1);
    let slices = u64::from(slices);
    let run = u64::from(WORK_ITEM_PAIRS);
    let batches = tiles * run / TRACE_BATCH + slices;
    let per_batch = TRACE_BATCH.div_ceil(invocations) * (tiles + 1) + 3;
    33 + (slices + 1) + 2 * slices * (tiles + 1) + slices + batches * per_batch + run
}

crate::gpu_struct! {
    /// The projection uniform (`shaders/shared/projection.wgsl`).
    pub struct GpuCamera {
        pub eye: [f32; 3],
        pub projection_kind: u32,
        pub forward: [f32; 3],
        pub tan_half_fov_y: f32,
        pub right: [f32; 3],
        pub width: u32,
        pub up: [f32; 3],
        pub height: u32,
        /// Spherical window (radians): azimuth min, max, elevation min, max. Pinhole: the
        /// sub-window's corner in the whole image and that image's size, pixels (x0, y0, W, H).
        pub window: [f32; 4],
        /// Spherical: triangles nearer than this are binned (+inf for pinhole cameras).
        pub depth_limit: f32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

crate::gpu_struct! {
    /// Fixed grid parameters (`shaders/shared/camera_grid.wgsl`).
    pub struct GridConfig {
        pub tiles_x: u32,
        pub tiles_y: u32,
        pub slices: u32,
        pub tile_size: u32,
        pub tiles_per_group: u32,
        pub groups_x: u32,
        pub groups_y: u32,
        pub spacing: u32,
        pub near_clip: f32,
        pub triangle_capacity: u32,
        pub pair_capacity: u32,
        pub cell_count: u32,
        /// Always 0: an opaque zero that keeps drivers from fusing multiply-adds.
        pub contraction_guard: u32,
        /// [`WORK_ITEM_PAIRS`].
        pub work_item_pairs: u32,
        /// A frame with a tile of more pairs sorts them stably ([`CellOrder`]).
        pub stable_tile_pairs: u32,
        /// Tiles of a triangle one build invocation enumerates ([`chunk_tiles`]).
        pub chunk_tiles: u32,
        /// 1 when the frame records the stable sort, else 0 (a crowded tile then flags the
        /// frame for a redo, [`GridOverflow::unsorted`]).
        pub stable_sort_recorded: u32,
        /// 1 when `finish_cells` lists the tiles with and without pairs (the camera grid,
        /// whose trace and shading use the lists), else 0.
        pub list_tiles: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

crate::gpu_struct! {
    /// The frame's slice layout, written on the GPU (`SliceLayout`; `visible` = 0 when
    /// nothing was binned; `depth_bin_step`: adaptive slices' [`super::depth_bin_step`]).
    pub struct SliceBounds {
        pub near: f32,
        pub far: f32,
        pub scale: f32,
        pub visible: u32,
        pub depth_bin_step: u32,
        pub _pad0: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

crate::gpu_struct! {
    /// What the histogram and the emission read of a binned triangle, written at binning: its
    /// first and last tile column, first tile row (its pair count gives the rows) and padded
    /// nearest depth (whose slice its pairs go to).
    pub struct GpuBinnedSpan {
        pub tile_x0: u32,
        pub tile_x1: u32,
        pub tile_y0: u32,
        pub depth_min: f32,
    }
}

/// A projection the GPU grid can be built for. The shaders dispatch on the kind, so both use
/// the same build and trace kernels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GpuProjection {
    /// A pinhole camera (primary rays); bit-identical to the CPU model.
    Pinhole(PinholeProjection),
    /// A point light's equirectangular image (shadow rays). The GPU's trigonometry need not
    /// round like the CPU's, so ray directions may differ from the CPU model's by an ulp or so.
    Spherical(SphericalProjection),
}

/// The kind of a [`GpuProjection`], which binning can be compiled for alone
/// ([`GpuCameraGrid::set_projection_kind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProjectionKind {
    /// [`GpuProjection::Pinhole`].
    Pinhole,
    /// [`GpuProjection::Spherical`].
    Spherical,
}

impl ProjectionKind {
    /// `GpuCamera::projection_kind` of the kind.
    fn uniform_value(self) -> u32 {
        match self {
            ProjectionKind::Pinhole => PROJECTION_PINHOLE,
            ProjectionKind::Spherical => PROJECTION_SPHERICAL,
        }
    }
}

impl GpuProjection {
    /// Its kind.
    pub fn kind(&self) -> ProjectionKind {
        match self {
            GpuProjection::Pinhole(_) => ProjectionKind::Pinhole,
            GpuProjection::Spherical(_) => ProjectionKind::Spherical,
        }
    }

    /// `(width, height)` of the image.
    pub fn size(&self) -> (u32, u32) {
        match self {
            GpuProjection::Pinhole(p) => (p.width(), p.height()),
            GpuProjection::Spherical(p) => (p.width(), p.height()),
        }
    }

    /// The uniform the shaders read.
    pub fn uniform(&self) -> GpuCamera {
        let (width, height) = self.size();
        match self {
            GpuProjection::Pinhole(p) => GpuCamera {
                eye: p.eye().to_array(),
                projection_kind: PROJECTION_PINHOLE,
                forward: p.forward().to_array(),
                tan_half_fov_y: p.tan_half_fov_y(),
                right: p.right().to_array(),
                width,
                up: p.up().to_array(),
                height,
                window: {
                    let ((x0, y0), (w, h)) = (p.window_offset(), p.image_size());
                    [x0, y0, w, h].map(|v| v as f32)
                },
                depth_limit: f32::INFINITY,
                ..Default::default()
            },
            GpuProjection::Spherical(p) => {
                let (a0, a1) = p.azimuth_range();
                let (e0, e1) = p.elevation_range();
                GpuCamera {
                    eye: p.eye().to_array(),
                    projection_kind: PROJECTION_SPHERICAL,
                    forward: p.forward().to_array(),
                    tan_half_fov_y: 0.0,
                    right: p.right().to_array(),
                    width,
                    up: p.up().to_array(),
                    height,
                    window: [a0, a1, e0, e1],
                    depth_limit: p.depth_limit(),
                    ..Default::default()
                }
            }
        }
    }
}

impl From<SphericalProjection> for GpuProjection {
    fn from(p: SphericalProjection) -> Self {
        GpuProjection::Spherical(p)
    }
}

impl From<PinholeProjection> for GpuProjection {
    fn from(p: PinholeProjection) -> Self {
        GpuProjection::Pinhole(p)
    }
}

/// The triangle buffers a frame is built from (the triangle-setup pass produces them).
#[derive(Clone, Copy, Debug)]
pub struct GridInputs<'a> {
    /// `array<vec4<f32>>`: 3 world-space corners per triangle, `w` ignored, all zero for
    /// a triangle that is not valid (as [`TriangleSet::tested_corners`]); bound as two
    /// windows (`crate::kernel::WINDOWED`), so at least `windowed_min_bytes` long.
    pub vertices: &'a wgpu::Buffer,
    /// `array<u32>`: [`TRIANGLE_DOUBLE_SIDED`] | [`TRIANGLE_VALID`] bits per triangle.
    pub triangle_flags: &'a wgpu::Buffer,
    /// Word 0: the number of triangles.
    pub triangle_count: &'a wgpu::Buffer,
}

/// [`GridInputs`] uploaded from a [`TriangleSet`] (for tests and tools).
pub struct GpuTriangles {
    /// See [`GridInputs::vertices`].
    pub vertices: wgpu::Buffer,
    /// See [`GridInputs::triangle_flags`].
    pub triangle_flags: wgpu::Buffer,
    /// See [`GridInputs::triangle_count`].
    pub triangle_count: wgpu::Buffer,
}

impl GpuTriangles {
    /// Uploads the tested corners and the flags of `set`.
    pub fn upload(gpu: &Gpu, set: &TriangleSet) -> GpuResult<Self> {
        let none = wgpu::BufferUsages::empty();
        // The corners are bound as two windows (`crate::kernel::WINDOWED`), each at least one
        // triangle, even for an empty set.
        let mut vertices: Vec<[f32; 4]> = set
            .tested_corners()
            .flat_map(|tri| tri.map(|v| v.extend(0.0).to_array()))
            .collect();
        let least = crate::kernel::windowed_min_bytes(gpu, 48) as usize / 16;
        vertices.resize(vertices.len().max(least), [0.0; 4]);
        let flags: Vec<u32> = (0..set.len())
            .map(|i| {
                let double_sided = if set.double_sided()[i] {
                    TRIANGLE_DOUBLE_SIDED
                } else {
                    0
                };
                let valid = if set.is_hittable(i as u32) {
                    TRIANGLE_VALID
                } else {
                    0
                };
                double_sided | valid
            })
            .collect();
        Ok(GpuTriangles {
            vertices: {
                let bytes: &[u8] = bytemuck::cast_slice(&vertices);
                let limit = crate::kernel::windowed_max_bytes(gpu, 48);
                let buffer = gpu.storage_buffer_within(
                    "triangle vertices",
                    bytes.len() as u64,
                    none,
                    limit,
                )?;
                gpu.queue.write_buffer(&buffer, 0, bytes);
                buffer
            },
            triangle_flags: gpu.upload("triangle flags", &flags, none)?,
            triangle_count: gpu.upload("triangle count", &[set.len() as u32], none)?,
        })
    }

    /// The buffers as grid inputs.
    pub fn inputs(&self) -> GridInputs<'_> {
        GridInputs {
            vertices: &self.vertices,
            triangle_flags: &self.triangle_flags,
            triangle_count: &self.triangle_count,
        }
    }
}

/// Everything fixed when a [`GpuCameraGrid`] is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuGridConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Tile size, slices, spacing and near clip, as for the CPU model.
    pub params: GridParams,
    /// A tracing workgroup covers this many tiles per side (1 = direct mapping); at most
    /// [`MAX_TILES_PER_GROUP`], and `(tiles_per_group * tile_size)^2` pixels must fit one
    /// workgroup.
    pub tiles_per_group: u32,
    /// Triangles a frame may hold before it overflows.
    pub triangle_capacity: u32,
    /// (cell, triangle) pairs a frame may emit before it overflows.
    pub pair_capacity: u32,
}

/// Default tile size in pixels.
pub const DEFAULT_TILE_SIZE: u32 = 8;
/// Default tiles per workgroup side: direct mapping. Measured on lavapipe
/// (`benches/primary.rs`, BENCHMARKS.md): 8x8 tiles one per workgroup gave the shortest frame
/// (build + trace) on 7 and 6 of the 8 scene and size pairs in two runs. 4x4 tiles two per workgroup side test
/// 2-3x fewer triangles per ray but have 4x the cells, and on lavapipe every non-empty cell
/// costs tens of microseconds of barriers; on a GPU with cheap barriers that trade may turn.
pub const DEFAULT_TILES_PER_GROUP: u32 = 1;
/// Default slices per tile: on lavapipe 8 slices traced faster than 16 or 32 at about the
/// same tests per ray.
pub const DEFAULT_SLICE_COUNT: u32 = 8;
/// Default slice spacing, on every adapter: on lavapipe (`benches/primary.rs` at 1024x1024,
/// BENCHMARKS.md) adaptive slices tested the fewest triangles per ray (or within 0.1 of the
/// fewest) at 4, 8 and 32 slices on every scene measured, up to 16% fewer than uniform ones
/// on the Sibenik interior, for no measurable build cost; the dragon's frames took 0.57-0.74x
/// the time of uniform slices, the other scenes' were within the noise. No GPU was at hand
/// to measure.
pub const DEFAULT_SLICE_SPACING: SliceSpacing = SliceSpacing::Adaptive;

/// How the tile tracer reads a cell's triangles; both give bit-identical outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceVariant {
    /// The workgroup loads each slice's triangles into workgroup memory in batches between
    /// barriers and every ray tests them there (the paper's tracer, for uncached memory).
    Staged,
    /// Every ray reads its tile's triangles straight from storage: no workgroup memory, no
    /// barrier (the paper measured staging only ~5% faster on a cached GPU). Each invocation
    /// traces four pixels of a tile, one load of each triangle for all of them (on lavapipe
    /// 1.2-1.6x faster than one pixel per invocation, BENCHMARKS.md).
    Direct,
}

impl TraceVariant {
    /// The variant for `adapter`. Every adapter wgpu reaches caches storage reads, and on
    /// lavapipe, where a barrier costs ~1.3 us per workgroup, the direct variant traced
    /// several times faster (BENCHMARKS.md); no uncached device is at hand to measure the
    /// other case, so direct everywhere until a measurement says otherwise.
    pub fn for_adapter(_adapter: &wgpu::AdapterInfo) -> TraceVariant {
        TraceVariant::Direct
    }

    /// The trace kernels' entry points: (whole tile groups, work items).
    fn entry_points(self) -> (&'static str, &'static str) {
        match self {
            TraceVariant::Staged => ("trace_tiles", "trace_work_items"),
            TraceVariant::Direct => ("trace_tiles_direct", "trace_work_items_direct"),
        }
    }

    /// Its name in `gridrt info` and `--stats`.
    pub fn name(self) -> &'static str {
        match self {
            TraceVariant::Staged => "staged",
            TraceVariant::Direct => "direct",
        }
    }
}

impl GpuGridConfig {
    /// The measured defaults for a `width x height` image, with room for
    /// `triangle_capacity` triangles and four pairs per triangle to start with.
    pub fn new(width: u32, height: u32, near_clip: f32, triangle_capacity: u32) -> Self {
        GpuGridConfig {
            width,
            height,
            params: GridParams {
                tile_size: DEFAULT_TILE_SIZE,
                slice_count: DEFAULT_SLICE_COUNT,
                spacing: DEFAULT_SLICE_SPACING,
                near_clip,
            },
            tiles_per_group: DEFAULT_TILES_PER_GROUP,
            triangle_capacity,
            pair_capacity: triangle_capacity.saturating_mul(4),
        }
    }
}

/// Buffers and primitives sized by the triangle capacity.
struct TriangleStage {
    capacity: u32,
    spans: wgpu::Buffer,
    pair_counts: wgpu::Buffer,
    pair_offsets: wgpu::Buffer,
    scan: Scan,
}

impl TriangleStage {
    fn new(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        let n = u64::from(capacity.max(1));
        let none = wgpu::BufferUsages::empty();
        Ok(TriangleStage {
            capacity,
            spans: gpu.storage_buffer("grid spans", 16 * n, none)?,
            pair_counts: gpu.storage_buffer("grid pair counts", 4 * n, none)?,
            pair_offsets: gpu.storage_buffer("grid pair offsets", 4 * n, none)?,
            scan: Scan::exclusive(gpu, capacity.max(1))?,
        })
    }
}

/// Buffers and the sort sized by the pair capacity, and the trace's work-item candidates.
struct PairStage {
    capacity: u32,
    /// The emission's pairs in pair order (stably sorted in place where needed), and each
    /// pair's rank in its cell.
    emitted_keys: wgpu::Buffer,
    emitted_triangles: wgpu::Buffer,
    emitted_ranks: wgpu::Buffer,
    /// (triangle, chunk) of every chunk of a triangle after its first
    /// ([`rest_chunk_capacity`] entries).
    rest_chunks: wgpu::Buffer,
    /// The pairs' triangles sorted by cell key.
    triangles: wgpu::Buffer,
    /// Sorts the emitted pairs in place in frames that need a stable order.
    stable_sort: RadixSort,
    /// Per work item and pixel of a tile group: `RayHit`.
    candidates: wgpu::Buffer,
    /// Per work item and pixel: tests.
    candidate_tested: wgpu::Buffer,
    /// Per work item: its tile group.
    work_item_group: wgpu::Buffer,
}

/// Tiles of a triangle that one invocation of the build enumerates, its "chunk": a triangle
/// covering more tiles lists its further chunks for one invocation each
/// (`camera_grid_bin.wgsl`). At least [`MIN_CHUNK_TILES`], and large enough that a triangle
/// has at most [`MAX_CHUNKS_PER_TRIANGLE`] chunks, so that neither the chunk a invocation
/// walks nor the chunks a binning invocation lists run long ([`MAX_GRID_TILES`] bounds both).
pub fn chunk_tiles(dims: GridDims) -> u32 {
    let tiles = dims.tiles_x * dims.tiles_y;
    tiles.div_ceil(MAX_CHUNKS_PER_TRIANGLE).max(MIN_CHUNK_TILES)
}

/// The smallest chunk ([`chunk_tiles`]): at 1024x1024 with 8x8 tiles nearly every triangle
/// fits one, and a lane walking 64 tiles keeps its SIMD neighbours waiting only briefly.
pub const MIN_CHUNK_TILES: u32 = 64;
/// The most chunks of one triangle ([`chunk_tiles`]).
pub const MAX_CHUNKS_PER_TRIANGLE: u32 = 256;
/// The most tiles a grid may have: a chunk then holds at most 32768 tiles, and a binning
/// invocation lists at most `8 x 256` chunks, both well inside [`LOOP_ITERATION_LIMIT`]. (A
/// grid's image is bounded by its per-pixel storage binding: 8M pixels on lavapipe, so even
/// 1x1 tiles stay within this.)
pub const MAX_GRID_TILES: u32 = MAX_CHUNKS_PER_TRIANGLE * 32768;

/// Entries of the chunk list a frame of at most `pair_capacity` pairs can need: a triangle of
/// `c > chunk` tiles lists `ceil(c / chunk) - 1 < c / chunk` chunks, so fewer than
/// `pairs / chunk` in all (the pairs overflow first, and growing them grows this).
fn rest_chunk_capacity(pair_capacity: u32, chunk_tiles: u32) -> u32 {
    pair_capacity / chunk_tiles + 1
}

/// Work items a frame of at most `pair_capacity` pairs can need: a tile group with work items
/// has `ceil(L / C) < 2·L / C` of them, `L > C` pairs of its longest tile, and the groups'
/// longest tiles hold at most all pairs, so there are fewer than `2·pairs / C`. (So the
/// work items never overflow: the pairs overflow first, and growing them grows these.)
fn work_item_capacity(pair_capacity: u32) -> u32 {
    (2 * u64::from(pair_capacity) / u64::from(WORK_ITEM_PAIRS) + 1) as u32
}

impl PairStage {
    fn new(
        gpu: &Gpu,
        capacity: u32,
        key_bits: u32,
        group_pixels: u32,
        chunk_tiles: u32,
    ) -> GpuResult<Self> {
        let bytes = 4 * u64::from(capacity.max(1));
        let none = wgpu::BufferUsages::empty();
        let items = work_item_capacity(capacity);
        let slots = u64::from(items) * u64::from(group_pixels);
        Ok(PairStage {
            capacity,
            emitted_keys: gpu.storage_buffer("grid emitted keys", bytes, none)?,
            emitted_triangles: gpu.storage_buffer("grid emitted triangles", bytes, none)?,
            emitted_ranks: gpu.storage_buffer("grid emitted ranks", bytes, none)?,
            rest_chunks: gpu.storage_buffer(
                "grid rest chunks",
                8 * u64::from(rest_chunk_capacity(capacity, chunk_tiles)),
                none,
            )?,
            triangles: gpu.storage_buffer("grid pair triangles", bytes, none)?,
            stable_sort: RadixSort::new(gpu, capacity.max(1), key_bits)?,
            candidates: gpu.storage_buffer("grid trace candidates", 16 * slots, none)?,
            candidate_tested: gpu.storage_buffer("grid candidate tests", 4 * slots, none)?,
            work_item_group: gpu.storage_buffer(
                "grid work item groups",
                4 * u64::from(items),
                none,
            )?,
        })
    }
}

/// The kernels of the build and trace.
struct Kernels {
    begin_frame: Kernel,
    finish_depth_extent: Kernel,
    histogram_depths: Kernel,
    place_slices: Kernel,
    emit_pairs: Kernel,
    emit_rest_pairs: Kernel,
    finish_cells: Kernel,
    scatter_pairs: Kernel,
    count_work_items: Kernel,
    prepare_work_items: Kernel,
    resolve_depth: Kernel,
    resolve_triangle: Kernel,
    resolve_barycentrics: Kernel,
}

/// The tracer of one [`TraceVariant`] for one projection kind and [`Sidedness`].
struct TraceKernels {
    /// Whole tile groups: where the grid lists its tiles the groups with pairs, else all.
    tiles: Kernel,
    /// Work items.
    work_items: Kernel,
    /// Where the grid lists its tiles, the pixels of the tiles without pairs (as misses).
    empty_tiles: Option<Kernel>,
}

impl TraceKernels {
    /// `variant`'s kernels for `config`, for projections of `kind` (`TRACED_PROJECTION` in the
    /// shader; `None`: any) and triangles of `sidedness`, tracing only the groups with pairs
    /// where the grid lists them (`listed`, [`GpuCameraGrid::lists_tiles`]).
    fn new(
        gpu: &Gpu,
        config: &GpuGridConfig,
        variant: TraceVariant,
        kind: Option<ProjectionKind>,
        sidedness: Sidedness,
        listed: bool,
    ) -> GpuResult<Self> {
        let tile_size = config.params.tile_size;
        let side = config.tiles_per_group * tile_size;
        let traced = kind.map_or(u32::MAX, ProjectionKind::uniform_value);
        let constants = [
            ("GROUP_PIXELS", f64::from(side * side)),
            ("TILE_SIZE", f64::from(tile_size)),
            ("LISTED_TILES", f64::from(u8::from(listed))),
            ("TRACED_PROJECTION", f64::from(traced)),
            ("TRIANGLE_SIDES", sidedness.override_value()),
            spacing_constant(config.params.spacing),
        ];
        let (tiles, work_items) = variant.entry_points();
        let trace = "camera_grid_trace.wgsl";
        Ok(TraceKernels {
            tiles: Kernel::new(gpu, trace, tiles, &constants)?,
            work_items: Kernel::new(gpu, trace, work_items, &constants)?,
            empty_tiles: listed
                .then(|| Kernel::new(gpu, trace, "store_empty_tiles", &constants))
                .transpose()?,
        })
    }
}

/// Bind groups of one set of input buffers.
struct FrameBindings {
    inputs: [wgpu::Buffer; 3],
    begin_frame: wgpu::BindGroup,
    bin_triangles: wgpu::BindGroup,
    finish_depth_extent: wgpu::BindGroup,
    histogram_depths: wgpu::BindGroup,
    place_slices: wgpu::BindGroup,
    emit_pairs: wgpu::BindGroup,
    emit_rest_pairs: wgpu::BindGroup,
    finish_cells: wgpu::BindGroup,
    scatter_pairs: wgpu::BindGroup,
    count_work_items: wgpu::BindGroup,
    prepare_work_items: wgpu::BindGroup,
    trace_tiles: wgpu::BindGroup,
    store_empty_tiles: Option<wgpu::BindGroup>,
    trace_work_items: wgpu::BindGroup,
    resolve_depth: wgpu::BindGroup,
    resolve_triangle: wgpu::BindGroup,
    resolve_barycentrics: wgpu::BindGroup,
}

/// A perspective grid built and traced on the GPU every frame.
pub struct GpuCameraGrid {
    config: GpuGridConfig,
    trace_variant: TraceVariant,
    dims: GridDims,
    key_bits: u32,
    groups: [u32; 2],
    /// [`chunk_tiles`] of the grid.
    chunk_tiles: u32,
    kernels: Kernels,
    /// The projection kind `bin_triangles` bins (`None`: the camera's, read on the GPU).
    binned_projection: Option<ProjectionKind>,
    /// What binning and the tracer are compiled to assume of the triangles' faces.
    sidedness: Sidedness,
    /// `bin_triangles` compiled for `binned_projection`: made with the first frame's bindings
    /// after the kind changes, so a grid whose kind is set before its first frame compiles
    /// binning once.
    bin_triangles: Option<Kernel>,
    /// The tracer of `trace_variant` compiled for `binned_projection`, made like
    /// `bin_triangles` (a camera of another kind bins nothing, so it never meets the rays).
    trace_kernels: Option<TraceKernels>,
    camera: wgpu::Buffer,
    grid_config: wgpu::Buffer,
    triangle_len: wgpu::Buffer,
    pair_len: wgpu::Buffer,
    /// Word 0: the frame's listed chunks (`rest_chunks`).
    rest_len: wgpu::Buffer,
    build_atomics: wgpu::Buffer,
    overflow: wgpu::Buffer,
    counters: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    slice_bounds: wgpu::Buffer,
    /// Adaptive slices: the depth histogram ([`DEPTH_BINS`] words).
    depth_histogram: wgpu::Buffer,
    /// Adaptive slices: the `slices + 1` boundaries (f32).
    slice_boundaries: wgpu::Buffer,
    cell_order: CellOrder,
    /// Whether frames record the stable sort: from the first frame that had a crowded tile
    /// on ([`GpuCameraGrid::grow_for`]), as grown capacities stay; its 13-17 dispatches cost
    /// 0.4-0.6 ms a frame even when they sort nothing.
    stable_sort_recorded: bool,
    /// Per cell key: its pairs (counted by the emission). Zero when a frame starts: created
    /// zeroed, and each frame's `finish_cells` clears what its emission counted.
    cell_counts: wgpu::Buffer,
    /// Exclusive scan of `cell_counts`.
    cell_starts: wgpu::Buffer,
    /// Word 0: the cell count (the scan's length).
    cell_len: wgpu::Buffer,
    cell_scan: Scan,
    /// Word 0: pairs the stable sort sorts this frame (0 unless a tile is crowded).
    stable_sort_len: wgpu::Buffer,
    cell_ranges: wgpu::Buffer,
    /// Per tile: `[start, end)` of its pairs.
    tile_ranges: wgpu::Buffer,
    /// Every tile (column, row) once: those with pairs from the front, those without (all
    /// misses) from the back, each part in no fixed order, so per-pixel passes after the trace can treat the
    /// two apart.
    tile_lists: wgpu::Buffer,
    /// Words 0 and 1: tiles with pairs and tiles without in `tile_lists` this frame; word 2
    /// (groups of several tiles): groups with pairs in `group_lists`.
    tile_list_lens: wgpu::Buffer,
    /// Groups of several tiles: those with pairs (column, row), in no fixed order.
    group_lists: wgpu::Buffer,
    /// Per tile group: work items (0: traced whole).
    group_items: wgpu::Buffer,
    group_item_offsets: wgpu::Buffer,
    /// Word 0: the number of tile groups (the length of the work-item scan).
    group_len: wgpu::Buffer,
    group_scan: Scan,
    /// Word 0: the frame's work items.
    work_item_len: wgpu::Buffer,
    hits: wgpu::Buffer,
    triangles_tested: wgpu::Buffer,
    triangle_stage: TriangleStage,
    pair_stage: PairStage,
    bindings: Option<FrameBindings>,
}

/// Whether a grid's pairs must keep triangle ids ascending within each cell where the order
/// could show. The counting sort places a cell's triangles in scheduling order; closest hits
/// (lexicographic in (t, triangle id)) and any-hit flags do not depend on it, but the test
/// counts of a tile traced in several runs ([`WORK_ITEM_PAIRS`] pairs each) do, because the
/// runs cut its cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellOrder {
    /// A frame with a tile of more than [`WORK_ITEM_PAIRS`] pairs sorts its pairs stably
    /// (radix sort): every output, the per-pixel test counts (heat) included, is the same
    /// from run to run. The default, for grids traced by `record_trace`.
    StableInCrowdedTiles,
    /// Always the counting sort: for grids whose consumers depend on no order within a cell
    /// (light grids: any-hit shadow rays).
    Any,
}

/// Words of the overflow buffer (`OVERFLOW_*` in `shaders/shared/camera_grid.wgsl`).
pub(crate) const OVERFLOW_WORDS: u64 = 3;

/// Reads of the overflow buffer: what a frame asked for beyond capacity or beyond what it
/// recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GridOverflow {
    /// Pairs the frame needed (`u32::MAX`: at least 2^32), or 0 if they fitted.
    pub pairs: u32,
    /// Triangles the frame held, or 0 if they fitted.
    pub triangles: u32,
    /// The frame had a tile of more than [`WORK_ITEM_PAIRS`] pairs under
    /// [`CellOrder::StableInCrowdedTiles`] but did not record the stable sort: its grid is
    /// valid, but the order within such a tile's cells (and with it the test counts) followed
    /// scheduling. [`GpuCameraGrid::grow_for`] turns the sort on; redo the frame.
    pub unsorted: bool,
}

impl GridOverflow {
    /// The overflow words as the GPU wrote them (`[pairs, triangles, unsorted]`; missing
    /// words read as 0).
    pub fn from_words(words: &[u32]) -> Self {
        let word = |i: usize| words.get(i).copied().unwrap_or(0);
        GridOverflow {
            pairs: word(0),
            triangles: word(1),
            unsorted: word(2) != 0,
        }
    }
}

impl GpuCameraGrid {
    /// Compiles the kernels and allocates every buffer for `config`.
    pub fn new(gpu: &Gpu, config: GpuGridConfig) -> GpuResult<Self> {
        let dims = check_config(gpu, &config)?;
        let key_bits = u32::BITS - (dims.cell_count() - 1).leading_zeros();
        let side = config.tiles_per_group * config.params.tile_size;
        let groups = [config.width.div_ceil(side), config.height.div_ceil(side)];
        let trace_constants = [("GROUP_PIXELS", f64::from(side * side))];
        let trace_variant = TraceVariant::for_adapter(&gpu.adapter_info);
        let resolve = "camera_grid_resolve.wgsl";
        let work_items = "camera_grid_work_items.wgsl";
        let group_count = groups[0] * groups[1];
        let kernel = |shader: &str, entry: &str| Kernel::new(gpu, shader, entry, &[]);
        let bin = "camera_grid_bin.wgsl";
        let cells = "camera_grid_cells.wgsl";
        let emit = "camera_grid_emit.wgsl";
        let spacing = [spacing_constant(config.params.spacing)];
        let kernels = Kernels {
            begin_frame: kernel(bin, "begin_frame")?,
            finish_depth_extent: kernel(bin, "finish_depth_extent")?,
            histogram_depths: kernel(bin, "histogram_depths")?,
            place_slices: kernel(bin, "place_slices")?,
            emit_pairs: Kernel::new(gpu, emit, "emit_pairs", &spacing)?,
            emit_rest_pairs: Kernel::new(gpu, emit, "emit_rest_pairs", &spacing)?,
            finish_cells: kernel(cells, "finish_cells")?,
            scatter_pairs: kernel(cells, "scatter_pairs")?,
            count_work_items: kernel(work_items, "count_work_items")?,
            prepare_work_items: kernel(work_items, "prepare_work_items")?,
            resolve_depth: Kernel::new(gpu, resolve, "resolve_depth", &trace_constants)?,
            resolve_triangle: Kernel::new(gpu, resolve, "resolve_triangle", &trace_constants)?,
            resolve_barycentrics: Kernel::new(
                gpu,
                resolve,
                "resolve_barycentrics",
                &trace_constants,
            )?,
        };
        let none = wgpu::BufferUsages::empty();
        let indirect = wgpu::BufferUsages::INDIRECT;
        let pixels = u64::from(config.width) * u64::from(config.height);
        let chunk_tiles = chunk_tiles(dims);
        let mut grid = GpuCameraGrid {
            config,
            trace_variant,
            dims,
            key_bits,
            groups,
            chunk_tiles,
            kernels,
            binned_projection: None,
            sidedness: Sidedness::Mixed,
            bin_triangles: None,
            trace_kernels: None,
            camera: gpu.uniform("grid camera", &GpuCamera::default()),
            grid_config: gpu.uniform("grid config", &GridConfig::default()),
            triangle_len: gpu.storage_buffer("grid triangle len", 4, none)?,
            pair_len: gpu.storage_buffer("grid pair len", 4, none)?,
            rest_len: gpu.storage_buffer("grid rest len", 4, none)?,
            // `REDUCTION_SLOTS` x `SLOT_WORDS` words (`camera_grid_bin.wgsl`).
            build_atomics: gpu.storage_buffer("grid build atomics", 4 * 64 * 16, none)?,
            overflow: gpu.storage_buffer("grid overflow", 4 * OVERFLOW_WORDS, none)?,
            counters: gpu.storage_buffer("grid counters", 16, none)?,
            dispatch_args: gpu.storage_buffer(
                "grid dispatch",
                DispatchArgs::BUFFER_BYTES,
                indirect,
            )?,
            slice_bounds: gpu.storage_buffer(
                "grid slice bounds",
                std::mem::size_of::<SliceBounds>() as u64,
                none,
            )?,
            depth_histogram: gpu.storage_buffer(
                "grid depth histogram",
                4 * u64::from(DEPTH_BINS),
                none,
            )?,
            slice_boundaries: gpu.storage_buffer(
                "grid slice boundaries",
                4 * (u64::from(dims.slices) + 1),
                none,
            )?,
            cell_order: CellOrder::StableInCrowdedTiles,
            stable_sort_recorded: false,
            cell_counts: gpu.storage_buffer(
                "grid cell counts",
                4 * u64::from(dims.cell_count()),
                none,
            )?,
            cell_starts: gpu.storage_buffer(
                "grid cell starts",
                4 * u64::from(dims.cell_count()),
                none,
            )?,
            cell_len: gpu.upload("grid cell len", &[dims.cell_count()], none)?,
            cell_scan: Scan::exclusive(gpu, dims.cell_count())?,
            stable_sort_len: gpu.storage_buffer("grid stable sort len", 4, none)?,
            cell_ranges: gpu.storage_buffer(
                "grid cell ranges",
                8 * u64::from(dims.cell_count()),
                none,
            )?,
            tile_ranges: gpu.storage_buffer(
                "grid tile ranges",
                8 * u64::from(dims.tiles_x) * u64::from(dims.tiles_y),
                none,
            )?,
            tile_lists: gpu.storage_buffer(
                "grid tile lists",
                8 * u64::from(dims.tiles_x) * u64::from(dims.tiles_y),
                none,
            )?,
            tile_list_lens: gpu.storage_buffer("grid tile list lens", 12, none)?,
            group_lists: gpu.storage_buffer(
                "grid group lists",
                8 * u64::from(group_count),
                none,
            )?,
            group_items: gpu.storage_buffer(
                "grid group items",
                4 * u64::from(group_count),
                none,
            )?,
            group_item_offsets: gpu.storage_buffer(
                "grid group item offsets",
                4 * u64::from(group_count),
                none,
            )?,
            group_len: gpu.upload("grid group len", &[group_count], none)?,
            group_scan: Scan::exclusive(gpu, group_count)?,
            work_item_len: gpu.storage_buffer("grid work item len", 4, none)?,
            hits: gpu.storage_buffer("grid hits", 16 * pixels, none)?,
            triangles_tested: gpu.storage_buffer("grid triangles tested", 4 * pixels, none)?,
            triangle_stage: TriangleStage::new(gpu, config.triangle_capacity)?,
            pair_stage: PairStage::new(
                gpu,
                config.pair_capacity,
                key_bits,
                side * side,
                chunk_tiles,
            )?,
            bindings: None,
        };
        grid.write_config(gpu);
        Ok(grid)
    }

    fn write_config(&mut self, gpu: &Gpu) {
        let p = &self.config.params;
        let uniform = GridConfig {
            tiles_x: self.dims.tiles_x,
            tiles_y: self.dims.tiles_y,
            slices: self.dims.slices,
            tile_size: p.tile_size,
            tiles_per_group: self.config.tiles_per_group,
            groups_x: self.groups[0],
            groups_y: self.groups[1],
            spacing: spacing_value(p.spacing),
            near_clip: p.near_clip,
            triangle_capacity: self.triangle_stage.capacity,
            pair_capacity: self.pair_stage.capacity,
            cell_count: self.dims.cell_count(),
            contraction_guard: 0,
            work_item_pairs: WORK_ITEM_PAIRS,
            stable_tile_pairs: match self.cell_order {
                CellOrder::StableInCrowdedTiles => WORK_ITEM_PAIRS,
                CellOrder::Any => u32::MAX,
            },
            chunk_tiles: self.chunk_tiles,
            stable_sort_recorded: u32::from(self.stable_sort_recorded),
            list_tiles: u32::from(self.lists_tiles()),
            _pad1: 0,
            _pad2: 0,
        };
        gpu.queue
            .write_buffer(&self.grid_config, 0, bytemuck::bytes_of(&uniform));
    }

    /// The configuration (with the capacities grown so far).
    pub fn config(&self) -> GpuGridConfig {
        GpuGridConfig {
            triangle_capacity: self.triangle_stage.capacity,
            pair_capacity: self.pair_stage.capacity,
            ..self.config
        }
    }

    /// Tile and slice counts.
    pub fn dims(&self) -> GridDims {
        self.dims
    }

    /// The tracer's variant ([`TraceVariant::for_adapter`] unless set).
    pub fn trace_variant(&self) -> TraceVariant {
        self.trace_variant
    }

    /// Traces the next frames with `variant` (compiles its kernels if it is another).
    pub fn set_trace_variant(&mut self, gpu: &Gpu, variant: TraceVariant) -> GpuResult<()> {
        if variant == self.trace_variant {
            return Ok(());
        }
        self.trace_kernels = Some(TraceKernels::new(
            gpu,
            &self.config,
            variant,
            self.binned_projection,
            self.sidedness,
            self.lists_tiles(),
        )?);
        self.trace_variant = variant;
        self.bindings = None;
        Ok(())
    }

    /// What the grid's consumers may depend on in the order of a cell's triangles.
    pub fn cell_order(&self) -> CellOrder {
        self.cell_order
    }

    /// Sets [`GpuCameraGrid::cell_order`] for the frames recorded from now on.
    pub fn set_cell_order(&mut self, gpu: &Gpu, order: CellOrder) {
        if order != self.cell_order {
            self.cell_order = order;
            // Whether the tracer reads the tile lists follows.
            self.trace_kernels = None;
            self.bindings = None;
        }
        self.write_config(gpu);
    }

    /// Whether the build lists the tiles and groups with pairs ([`GpuCameraGrid::tile_lists`],
    /// [`GpuCameraGrid::group_lists`]) and the trace visits only those: camera grids
    /// ([`CellOrder::StableInCrowdedTiles`]).
    /// Light grids (any cell order) are traced by the shadow trace, which reads no lists, and
    /// save the listing; traced here, they visit every group.
    pub fn lists_tiles(&self) -> bool {
        self.cell_order == CellOrder::StableInCrowdedTiles
    }

    /// Key bits the stable pair sort sorts on: `ceil(log2(cell_count))`.
    pub fn key_bits(&self) -> u32 {
        self.key_bits
    }

    /// Sets the projection of the next frames (written to the camera uniform before the next
    /// submission) and bins for its kind alone ([`GpuCameraGrid::set_projection_kind`]).
    /// Its image size must be the grid's.
    pub fn set_projection(&mut self, gpu: &Gpu, projection: &GpuProjection) -> GpuResult<()> {
        let size = projection.size();
        if size != (self.config.width, self.config.height) {
            return Err(GpuError::InvalidArgument(format!(
                "projection is {}x{}, the grid was made for {}x{}",
                size.0, size.1, self.config.width, self.config.height
            )));
        }
        self.set_projection_kind(Some(projection.kind()));
        gpu.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(&projection.uniform()));
        Ok(())
    }

    /// Bins and traces projections of `kind` alone (`None`: any kind, read from the camera on
    /// the GPU) in the frames recorded from now on, compiling binning and the tracer for it
    /// when the next frame is recorded; a no-op if it already does. Callers that write the
    /// camera buffer themselves (light grids) name the kind they write: a camera of another
    /// kind then bins nothing, and its rays meet an empty grid. One kind leaves the other's
    /// code out, which on lavapipe costs even untaken (BENCHMARKS.md).
    pub fn set_projection_kind(&mut self, kind: Option<ProjectionKind>) {
        if kind != self.binned_projection {
            self.binned_projection = kind;
            self.bin_triangles = None;
            self.trace_kernels = None;
            self.bindings = None;
        }
    }

    /// Compiles binning and the tracer, when the next frame is recorded, for triangles of
    /// `sidedness` (a no-op if they already are): the caller vouches that every valid
    /// triangle of the frames from now on is as it says ([`Sidedness::Mixed`] always holds).
    pub fn set_sidedness(&mut self, sidedness: Sidedness) {
        if sidedness != self.sidedness {
            self.sidedness = sidedness;
            self.bin_triangles = None;
            self.trace_kernels = None;
            self.bindings = None;
        }
    }

    /// What binning and the tracer assume of the triangles' faces
    /// ([`GpuCameraGrid::set_sidedness`]).
    pub fn sidedness(&self) -> Sidedness {
        self.sidedness
    }

    /// The projection kind binning bins and the tracer traces
    /// ([`GpuCameraGrid::set_projection_kind`]).
    pub fn projection_kind(&self) -> Option<ProjectionKind> {
        self.binned_projection
    }

    /// Records the build and the trace of one frame.
    pub fn record_frame(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: GridInputs<'_>,
    ) -> GpuResult<()> {
        self.record_build(gpu, pass, inputs)?;
        self.record_trace(gpu, pass, inputs)
    }

    /// The bind groups of `inputs`, made on the first frame with these buffers (and after
    /// growth), then reused.
    fn bindings(&mut self, gpu: &Gpu, inputs: GridInputs<'_>) -> GpuResult<&FrameBindings> {
        let key = [
            inputs.vertices.clone(),
            inputs.triangle_flags.clone(),
            inputs.triangle_count.clone(),
        ];
        if self.bin_triangles.is_none() {
            self.bin_triangles = Some(bin_kernel(gpu, self.binned_projection, self.sidedness)?);
            self.bindings = None;
        }
        if self.trace_kernels.is_none() {
            let kernels = TraceKernels::new(
                gpu,
                &self.config,
                self.trace_variant,
                self.binned_projection,
                self.sidedness,
                self.lists_tiles(),
            )?;
            self.trace_kernels = Some(kernels);
            self.bindings = None;
        }
        if !matches!(&self.bindings, Some(b) if b.inputs == key) {
            self.bindings = Some(self.make_bindings(gpu, inputs, key)?);
        }
        Ok(self.bindings.as_ref().expect("just made"))
    }

    /// The tracer, compiled by [`GpuCameraGrid::bindings`].
    fn tracer(&self) -> &TraceKernels {
        self.trace_kernels
            .as_ref()
            .expect("compiled with the bindings")
    }

    /// `bin_triangles`, compiled by [`GpuCameraGrid::bindings`].
    fn binning(&self) -> &Kernel {
        self.bin_triangles
            .as_ref()
            .expect("compiled with the bindings")
    }

    fn make_bindings(
        &self,
        gpu: &Gpu,
        inputs: GridInputs<'_>,
        key: [wgpu::Buffer; 3],
    ) -> GpuResult<FrameBindings> {
        let k = &self.kernels;
        let t = &self.triangle_stage;
        let p = &self.pair_stage;
        // The tracer's and resolve's buffers (each kernel binds those it uses).
        let trace_buffers = [
            ("camera", &self.camera),
            ("config", &self.grid_config),
            ("slice_bounds", &self.slice_bounds),
            ("slice_boundaries", &self.slice_boundaries),
            ("cell_ranges", &self.cell_ranges),
            ("pair_triangles", &p.triangles),
            ("triangle_vertices", inputs.vertices),
            ("triangle_flags", inputs.triangle_flags),
            ("tile_ranges", &self.tile_ranges),
            ("group_items", &self.group_items),
            ("group_item_offsets", &self.group_item_offsets),
            ("work_item_len", &self.work_item_len),
            ("hits", &self.hits),
            ("triangles_tested", &self.triangles_tested),
            ("candidates", &p.candidates),
            ("candidate_tested", &p.candidate_tested),
            ("work_item_group", &p.work_item_group),
            ("tile_lists", &self.tile_lists),
            ("group_lists", &self.group_lists),
        ];
        let bind_trace = |kernel: &Kernel| kernel.bind_used(gpu, &trace_buffers);
        Ok(FrameBindings {
            inputs: key,
            begin_frame: k.begin_frame.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("triangle_count", inputs.triangle_count),
                    ("triangle_len", &self.triangle_len),
                    ("build_atomics", &self.build_atomics),
                    ("overflow", &self.overflow),
                    ("counters", &self.counters),
                    ("dispatch_args", &self.dispatch_args),
                    ("tile_list_lens", &self.tile_list_lens),
                ],
            )?,
            bin_triangles: self.binning().bind(
                gpu,
                &[
                    ("camera", &self.camera),
                    ("config", &self.grid_config),
                    ("triangle_vertices", inputs.vertices),
                    ("triangle_flags", inputs.triangle_flags),
                    ("triangle_len", &self.triangle_len),
                    ("build_atomics", &self.build_atomics),
                    ("spans", &t.spans),
                    ("pair_counts", &t.pair_counts),
                    ("rest_chunks", &p.rest_chunks),
                ],
            )?,
            finish_depth_extent: k.finish_depth_extent.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("build_atomics", &self.build_atomics),
                    ("slice_bounds", &self.slice_bounds),
                    ("depth_histogram", &self.depth_histogram),
                    ("overflow", &self.overflow),
                    ("counters", &self.counters),
                    ("dispatch_args", &self.dispatch_args),
                    ("pair_len", &self.pair_len),
                    ("rest_len", &self.rest_len),
                    ("stable_sort", &self.stable_sort_len),
                ],
            )?,
            histogram_depths: k.histogram_depths.bind(
                gpu,
                &[
                    ("triangle_len", &self.triangle_len),
                    ("spans", &t.spans),
                    ("pair_counts", &t.pair_counts),
                    ("slice_bounds", &self.slice_bounds),
                    ("depth_histogram", &self.depth_histogram),
                ],
            )?,
            place_slices: k.place_slices.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("slice_bounds", &self.slice_bounds),
                    ("depth_histogram", &self.depth_histogram),
                    ("slice_boundaries", &self.slice_boundaries),
                ],
            )?,
            emit_pairs: k.emit_pairs.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("triangle_len", &self.triangle_len),
                    ("pair_len", &self.pair_len),
                    ("pair_offsets", &t.pair_offsets),
                    ("spans", &t.spans),
                    ("emitted_keys", &p.emitted_keys),
                    ("emitted_triangles", &p.emitted_triangles),
                    ("emitted_ranks", &p.emitted_ranks),
                    ("cell_counts", &self.cell_counts),
                    ("pair_counts", &t.pair_counts),
                    ("slice_bounds", &self.slice_bounds),
                    ("slice_boundaries", &self.slice_boundaries),
                ],
            )?,
            emit_rest_pairs: k.emit_rest_pairs.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("pair_offsets", &t.pair_offsets),
                    ("spans", &t.spans),
                    ("emitted_keys", &p.emitted_keys),
                    ("emitted_triangles", &p.emitted_triangles),
                    ("emitted_ranks", &p.emitted_ranks),
                    ("cell_counts", &self.cell_counts),
                    ("pair_counts", &t.pair_counts),
                    ("slice_bounds", &self.slice_bounds),
                    ("slice_boundaries", &self.slice_boundaries),
                    ("rest_len", &self.rest_len),
                    ("rest_chunks", &p.rest_chunks),
                ],
            )?,
            finish_cells: k.finish_cells.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("pair_len", &self.pair_len),
                    ("cell_counts", &self.cell_counts),
                    ("cell_starts", &self.cell_starts),
                    ("cell_ranges", &self.cell_ranges),
                    ("tile_ranges", &self.tile_ranges),
                    ("counters", &self.counters),
                    ("stable_sort", &self.stable_sort_len),
                    ("group_items", &self.group_items),
                    ("overflow", &self.overflow),
                    ("tile_lists", &self.tile_lists),
                    ("tile_list_lens", &self.tile_list_lens),
                ],
            )?,
            scatter_pairs: k.scatter_pairs.bind(
                gpu,
                &[
                    ("pair_len", &self.pair_len),
                    ("cell_starts", &self.cell_starts),
                    ("stable_sort", &self.stable_sort_len),
                    ("emitted_keys", &p.emitted_keys),
                    ("emitted_triangles", &p.emitted_triangles),
                    ("emitted_ranks", &p.emitted_ranks),
                    ("pair_triangles", &p.triangles),
                ],
            )?,
            count_work_items: k.count_work_items.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("tile_ranges", &self.tile_ranges),
                    ("group_items", &self.group_items),
                    ("tile_list_lens", &self.tile_list_lens),
                    ("group_lists", &self.group_lists),
                ],
            )?,
            prepare_work_items: k.prepare_work_items.bind(
                gpu,
                &[
                    ("config", &self.grid_config),
                    ("group_items", &self.group_items),
                    ("group_item_offsets", &self.group_item_offsets),
                    ("work_item_len", &self.work_item_len),
                    ("dispatch_args", &self.dispatch_args),
                    ("tile_list_lens", &self.tile_list_lens),
                    ("camera", &self.camera),
                ],
            )?,
            trace_tiles: bind_trace(&self.tracer().tiles)?,
            store_empty_tiles: self
                .tracer()
                .empty_tiles
                .as_ref()
                .map(bind_trace)
                .transpose()?,
            trace_work_items: bind_trace(&self.tracer().work_items)?,
            resolve_depth: bind_trace(&k.resolve_depth)?,
            resolve_triangle: bind_trace(&k.resolve_triangle)?,
            resolve_barycentrics: bind_trace(&k.resolve_barycentrics)?,
        })
    }

    /// Records the grid build: bin (and count pairs), scan, emit (and count per cell), the
    /// counting sort (scan of the cell counts, cell ranges, scatter; the stable sort where
    /// needed), the trace's work items.
    pub fn record_build(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: GridInputs<'_>,
    ) -> GpuResult<()> {
        self.bindings(gpu, inputs)?;
        let b = self.bindings.as_ref().expect("made above");
        let k = &self.kernels;
        let t = &self.triangle_stage;
        let p = &self.pair_stage;
        let args = &self.dispatch_args;
        let per_triangle = DispatchArgs::PerTriangle.offset();
        let tile_groups = (self.dims.tiles_x * self.dims.tiles_y).div_ceil(GROUP_SIZE);
        k.begin_frame.dispatch(pass, &b.begin_frame, 1);
        self.binning()
            .dispatch_indirect(pass, &b.bin_triangles, args, DispatchArgs::Bin.offset());
        k.finish_depth_extent
            .dispatch(pass, &b.finish_depth_extent, 1);
        if self.config.params.spacing == SliceSpacing::Adaptive {
            k.histogram_depths
                .dispatch_indirect(pass, &b.histogram_depths, args, per_triangle);
            k.place_slices.dispatch(pass, &b.place_slices, 1);
        }
        t.scan.record(
            gpu,
            pass,
            &t.pair_counts,
            None,
            &t.pair_offsets,
            &self.triangle_len,
        )?;
        k.emit_pairs
            .dispatch_indirect(pass, &b.emit_pairs, args, per_triangle);
        k.emit_rest_pairs.dispatch_indirect(
            pass,
            &b.emit_rest_pairs,
            args,
            DispatchArgs::RestChunks.offset(),
        );
        self.cell_scan.record(
            gpu,
            pass,
            &self.cell_counts,
            None,
            &self.cell_starts,
            &self.cell_len,
        )?;
        k.finish_cells.dispatch(pass, &b.finish_cells, tile_groups);
        // Empty unless `finish_cells` flagged the frame; never needed in any order, nor before
        // a frame had a crowded tile.
        if self.cell_order == CellOrder::StableInCrowdedTiles && self.stable_sort_recorded {
            p.stable_sort.record(
                gpu,
                pass,
                &p.emitted_keys,
                &p.emitted_triangles,
                &self.stable_sort_len,
            )?;
        }
        k.scatter_pairs.dispatch_indirect(
            pass,
            &b.scatter_pairs,
            args,
            DispatchArgs::PerPair.offset(),
        );
        // With one tile per group `finish_cells` counted the work items.
        if self.config.tiles_per_group > 1 {
            let group_count = self.groups[0] * self.groups[1];
            k.count_work_items.dispatch(
                pass,
                &b.count_work_items,
                group_count.div_ceil(GROUP_SIZE),
            );
        }
        self.group_scan.record(
            gpu,
            pass,
            &self.group_items,
            None,
            &self.group_item_offsets,
            &self.group_len,
        )?;
        k.prepare_work_items
            .dispatch(pass, &b.prepare_work_items, 1);
        Ok(())
    }

    /// Records the trace of the grid built last into [`GpuCameraGrid::hits`] and
    /// [`GpuCameraGrid::triangles_tested`].
    pub fn record_trace(
        &mut self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: GridInputs<'_>,
    ) -> GpuResult<()> {
        self.bindings(gpu, inputs)?;
        let b = self.bindings.as_ref().expect("made above");
        let k = &self.kernels;
        let args = &self.dispatch_args;
        let per_work_item = DispatchArgs::PerWorkItem.offset();
        let tracer = self.tracer();
        match (&tracer.empty_tiles, &b.store_empty_tiles) {
            // Listed: the groups with pairs traced, the empty tiles stored as misses. Misses
            // first: the trace overwrites what they reach past theirs, and the empty tiles of
            // the groups it traces with what they are.
            (Some(empty_tiles), Some(group)) => {
                empty_tiles.dispatch_indirect(pass, group, args, DispatchArgs::EmptyTiles.offset());
                let occupied = match (self.config.tiles_per_group, self.trace_variant) {
                    (1, TraceVariant::Direct) => DispatchArgs::OccupiedTileBatches,
                    (1, TraceVariant::Staged) => DispatchArgs::OccupiedTiles,
                    _ => DispatchArgs::OccupiedGroups,
                };
                tracer
                    .tiles
                    .dispatch_indirect(pass, &b.trace_tiles, args, occupied.offset());
            }
            _ => tracer
                .tiles
                .dispatch(pass, &b.trace_tiles, self.groups[0] * self.groups[1]),
        }
        tracer
            .work_items
            .dispatch_indirect(pass, &b.trace_work_items, args, per_work_item);
        k.resolve_depth
            .dispatch_indirect(pass, &b.resolve_depth, args, per_work_item);
        k.resolve_triangle
            .dispatch_indirect(pass, &b.resolve_triangle, args, per_work_item);
        k.resolve_barycentrics.dispatch_indirect(
            pass,
            &b.resolve_barycentrics,
            args,
            per_work_item,
        );
        Ok(())
    }

    /// Reads the overflow words of the last frame (a readback: after the frame, not inside it).
    pub fn read_overflow(&self, gpu: &Gpu) -> GpuResult<GridOverflow> {
        let words: Vec<u32> = gpu.read_buffer(&self.overflow, OVERFLOW_WORDS as usize)?;
        Ok(GridOverflow::from_words(&words))
    }

    /// After a frame: if it overflowed a capacity, grows that capacity to what the frame
    /// needed (at least doubling), and if it had a crowded tile without the stable sort,
    /// records the sort in every later frame; then returns `true` and the caller redoes the
    /// frame. Fails if the needed size exceeds what the device can bind.
    pub fn grow_if_overflowed(&mut self, gpu: &Gpu) -> GpuResult<bool> {
        let overflow = self.read_overflow(gpu)?;
        self.grow_for(gpu, overflow)
    }

    /// The `[pairs, triangles, unsorted]` overflow words (u32 each) of the last frame, for
    /// callers that read them back together with other outputs and then call
    /// [`GpuCameraGrid::grow_for`].
    pub fn overflow_buffer(&self) -> &wgpu::Buffer {
        &self.overflow
    }

    /// Like [`GpuCameraGrid::grow_if_overflowed`], with overflow words the caller read back.
    pub fn grow_for(&mut self, gpu: &Gpu, overflow: GridOverflow) -> GpuResult<bool> {
        if overflow == GridOverflow::default() {
            return Ok(false);
        }
        if overflow.unsorted {
            self.stable_sort_recorded = true;
        }
        if overflow.triangles > 0 {
            // Spans: 16 bytes per triangle, the largest per-triangle buffer.
            let limit = (gpu.max_storage_binding() / 16).min(u64::from(u32::MAX)) as u32;
            let capacity = grown(self.triangle_stage.capacity, overflow.triangles, limit);
            self.triangle_stage = TriangleStage::new(gpu, capacity)?;
        }
        if overflow.pairs > 0 {
            if overflow.pairs == u32::MAX {
                return Err(GpuError::CapacityTooLarge {
                    what: "camera grid pairs (at least 2^32)",
                    requested: 8 << 32,
                    limit: gpu.max_storage_binding(),
                });
            }
            let limit = (gpu.max_storage_binding() / 4).min(u64::from(u32::MAX)) as u32;
            let capacity = grown(self.pair_stage.capacity, overflow.pairs, limit);
            let side = self.config.tiles_per_group * self.config.params.tile_size;
            self.pair_stage =
                PairStage::new(gpu, capacity, self.key_bits, side * side, self.chunk_tiles)?;
        }
        self.bindings = None;
        self.write_config(gpu);
        Ok(true)
    }

    /// Per pixel (row-major), the closest hit: `array<RayHit>`, 16 bytes each.
    pub fn hits(&self) -> &wgpu::Buffer {
        &self.hits
    }

    /// The projection uniform (one [`GpuCamera`]); light grids copy their GPU-fitted
    /// projection into it before the build.
    pub fn camera_buffer(&self) -> &wgpu::Buffer {
        &self.camera
    }

    /// The grid's [`GridConfig`] uniform.
    pub fn config_buffer(&self) -> &wgpu::Buffer {
        &self.grid_config
    }

    /// Per pixel, the ray-triangle tests its ray made: `array<u32>`.
    pub fn triangles_tested(&self) -> &wgpu::Buffer {
        &self.triangles_tested
    }

    /// `[binned triangles, pairs, non-empty cells, largest cell]` (u32 each, [`BuildStats`]).
    pub fn counters(&self) -> &wgpu::Buffer {
        &self.counters
    }

    /// Triangle ids of the sorted pairs (`array<u32>`).
    pub fn pair_triangles(&self) -> &wgpu::Buffer {
        &self.pair_stage.triangles
    }

    /// Every tile (column, row: `array<vec2<u32>>`) once: the
    /// [`GpuCameraGrid::tile_list_lens`]`[0]` tiles with at least one pair from the front, the
    /// `[1]` others (all misses) from the back, each part in no fixed order.
    /// The trace dispatches workgroups over either part ([`DispatchArgs::OccupiedTiles`] or
    /// [`DispatchArgs::OccupiedTileBatches`], [`DispatchArgs::EmptyTiles`]).
    pub fn tile_lists(&self) -> &wgpu::Buffer {
        &self.tile_lists
    }

    /// The tile lists and their lengths, where the build lists tiles
    /// ([`GpuCameraGrid::lists_tiles`]).
    pub fn listed_tiles(&self) -> Option<TileLists<'_>> {
        self.lists_tiles().then_some(TileLists {
            tiles: &self.tile_lists,
            lens: &self.tile_list_lens,
            tile_size: self.config.params.tile_size,
        })
    }

    /// Words 0 and 1 (`array<u32>`): the occupied and the empty tiles in
    /// [`GpuCameraGrid::tile_lists`] this frame; word 2, with several tiles a group, the
    /// groups with pairs in [`GpuCameraGrid::group_lists`].
    pub fn tile_list_lens(&self) -> &wgpu::Buffer {
        &self.tile_list_lens
    }

    /// With several tiles a group, the [`GpuCameraGrid::tile_list_lens`]`[2]` groups with
    /// at least one pair (group column, row: `array<vec2<u32>>`), in no fixed order: the
    /// groups the trace visits.
    pub fn group_lists(&self) -> &wgpu::Buffer {
        &self.group_lists
    }

    /// The indirect dispatch arguments (buffer, byte offset) of a per-pixel pass after the
    /// trace, chosen on the GPU each frame: the 8x8-pixel workgroups over the whole image
    /// ([`PixelDispatch::WholeImage`]) where more than three tiles in four hold pairs, else
    /// none of those and one workgroup per occupied tile and per `empty_batch_tiles` empty
    /// ones (`shaders/shared/camera_grid.wgsl`); the others are 0.
    /// Per-tile workgroups save the empty tiles' work but cost a load each, which loses when
    /// nearly every tile is occupied (BENCHMARKS.md).
    pub fn pixel_dispatch(&self, part: PixelDispatch) -> (&wgpu::Buffer, u64) {
        let args = match part {
            PixelDispatch::WholeImage => DispatchArgs::PixelsWhole,
            PixelDispatch::OccupiedTiles => DispatchArgs::PixelsOccupied,
            PixelDispatch::EmptyTiles => DispatchArgs::PixelsEmpty,
        };
        (&self.dispatch_args, args.offset())
    }

    /// Per cell key, `[start, end)` into the sorted pairs (`array<vec2<u32>>`).
    pub fn cell_ranges(&self) -> &wgpu::Buffer {
        &self.cell_ranges
    }

    /// The frame's slice layout (one [`SliceBounds`]).
    pub fn slice_bounds(&self) -> &wgpu::Buffer {
        &self.slice_bounds
    }

    /// Adaptive slices: the frame's depth histogram (`array<u32>`, [`DEPTH_BINS`] words:
    /// per bin, the pairs of the triangles whose padded nearest depth falls in it).
    pub fn depth_histogram(&self) -> &wgpu::Buffer {
        &self.depth_histogram
    }

    /// Adaptive slices: the frame's `slices + 1` boundaries (`array<f32>`, as
    /// [`super::SliceLayout::boundaries`]; not written for analytic spacings).
    pub fn slice_boundaries(&self) -> &wgpu::Buffer {
        &self.slice_boundaries
    }

    /// Reads the counters of the last frame back (after the frame).
    pub fn read_stats(&self, gpu: &Gpu) -> GpuResult<BuildStats> {
        let c: Vec<u32> = gpu.read_buffer(&self.counters, 4)?;
        Ok(BuildStats {
            binned_triangles: c[0],
            pairs: c[1],
            non_empty_cells: c[2],
            largest_cell: c[3],
        })
    }

    /// Reads the last frame's hits and per-pixel test counts back (after the frame).
    pub fn read_trace(&self, gpu: &Gpu) -> GpuResult<super::TraceOutput> {
        let pixels = self.config.width as usize * self.config.height as usize;
        Ok(super::TraceOutput {
            hits: gpu.read_buffer::<RayHit>(&self.hits, pixels)?,
            triangles_tested: gpu.read_buffer(&self.triangles_tested, pixels)?,
        })
    }
}

/// `spacing` as `GridConfig::spacing` and the `SLICE_SPACING` override of
/// `shaders/shared/slices.wgsl` hold it (`SPACING_*`).
fn spacing_value(spacing: SliceSpacing) -> u32 {
    match spacing {
        SliceSpacing::Uniform => 0,
        SliceSpacing::Geometric => 1,
        SliceSpacing::Adaptive => 2,
    }
}

/// The pipeline constant that compiles `spacing` into a kernel importing
/// `shaders/shared/slices.wgsl`: llvmpipe would run every spacing's code under lane masks.
pub(crate) fn spacing_constant(spacing: SliceSpacing) -> (&'static str, f64) {
    ("SLICE_SPACING", f64::from(spacing_value(spacing)))
}

/// `bin_triangles` for projections of `kind` (`BINNED_PROJECTION` in the shader; `None`: any)
/// and triangles of `sidedness`.
fn bin_kernel(gpu: &Gpu, kind: Option<ProjectionKind>, sidedness: Sidedness) -> GpuResult<Kernel> {
    let binned = kind.map_or(u32::MAX, ProjectionKind::uniform_value);
    Kernel::new(
        gpu,
        "camera_grid_bin.wgsl",
        "bin_triangles",
        &[
            ("BINNED_PROJECTION", f64::from(binned)),
            ("TRIANGLE_SIDES", sidedness.override_value()),
        ],
    )
}

/// The capacity after an overflow that needed `needed`: at least double, at least `needed`.
/// Doubles a capacity (so a growing scene reallocates rarely) but never past `limit` when
/// `needed` itself fits; a `needed` beyond it is refused by the allocation.
fn grown(current: u32, needed: u32, limit: u32) -> u32 {
    needed.max(current.saturating_mul(2).min(limit))
}

/// Checks `config` as the CPU model checks its parameters, plus the tracer's workgroup limits.
fn check_config(gpu: &Gpu, config: &GpuGridConfig) -> GpuResult<GridDims> {
    let p = &config.params;
    if p.tile_size == 0 {
        return Err(CameraGridError::ZeroTileSize.into());
    }
    if p.slice_count == 0 {
        return Err(CameraGridError::ZeroSliceCount.into());
    }
    if !(p.near_clip > 0.0 && p.near_clip.is_finite()) {
        return Err(CameraGridError::InvalidNearClip(p.near_clip).into());
    }
    if config.width == 0 || config.height == 0 {
        return Err(CameraGridError::EmptyImage {
            width: config.width,
            height: config.height,
        }
        .into());
    }
    let k = config.tiles_per_group;
    let side = u64::from(k) * u64::from(p.tile_size);
    let max_invocations = u64::from(gpu.limits.max_compute_invocations_per_workgroup).min(256);
    if k == 0 || k > MAX_TILES_PER_GROUP || side * side > max_invocations {
        return Err(GpuError::InvalidArgument(format!(
            "tiles_per_group {k} with tile size {}: need 1..={MAX_TILES_PER_GROUP} tiles per \
             side and at most {max_invocations} pixels per workgroup",
            p.tile_size
        )));
    }
    let bound = trace_loop_bound(p.tile_size, k, p.slice_count);
    if bound > LOOP_ITERATION_LIMIT {
        return Err(GpuError::InvalidArgument(format!(
            "tile size {}, {k} tiles per group side and {} slices: a trace invocation could run \
             {bound} loop iterations, more than the {LOOP_ITERATION_LIMIT} lavapipe allows",
            p.tile_size, p.slice_count
        )));
    }
    let dims = GridDims {
        tiles_x: config.width.div_ceil(p.tile_size),
        tiles_y: config.height.div_ceil(p.tile_size),
        slices: p.slice_count,
    };
    let cells = u64::from(dims.tiles_x) * u64::from(dims.tiles_y) * u64::from(dims.slices);
    if cells > u64::from(u32::MAX) {
        return Err(CameraGridError::TooManyCells { cells }.into());
    }
    let tiles = u64::from(dims.tiles_x) * u64::from(dims.tiles_y);
    if tiles > u64::from(MAX_GRID_TILES) {
        return Err(GpuError::InvalidArgument(format!(
            "{}x{} pixels in {}-pixel tiles make {tiles} tiles, more than the {MAX_GRID_TILES} \
             the build's loops are bounded for: use larger tiles",
            config.width, config.height, p.tile_size
        )));
    }
    Ok(dims)
}

crate::gpu_struct! {
    /// Parameters of `shaders/brute_force_trace.wgsl`: one per dispatched triangle range.
    pub struct BruteForceParams {
        pub near_clip: f32,
        pub contraction_guard: u32,
        pub first_triangle: u32,
        pub end_triangle: u32,
    }
}

/// Every pixel ray against every triangle on the GPU, with the grid tracer's intersection
/// code and either way of reading triangles ([`TraceVariant`]; both give the same hits): the
/// ceiling of ray-triangle tests per second that the grid tracer is measured against (for
/// small sets; it tests `pixels * triangles` pairs).
pub struct GpuBruteForce {
    width: u32,
    height: u32,
    /// Pixels one workgroup traces.
    group_pixels: u32,
    kernel: Kernel,
    camera: wgpu::Buffer,
    /// One uniform per range of [`GpuBruteForce::RANGE`] triangles.
    ranges: Vec<wgpu::Buffer>,
    hits: wgpu::Buffer,
}

impl GpuBruteForce {
    /// Invocations per workgroup of the brute-force kernels (`BATCH` in the shader;
    /// `tests/shaders.rs` checks both agree).
    pub const GROUP_SIZE: u32 = 64;
    /// Rays of each invocation of `trace_all_direct` (`RAYS_PER_INVOCATION`, checked alike).
    pub const DIRECT_RAYS_PER_INVOCATION: u32 = 4;

    /// Triangles one dispatch tests: each invocation loops about `RANGE * 65 / 64` times,
    /// well inside lavapipe's 65535 iterations per invocation.
    pub const RANGE: u32 = 16384;

    /// A tracer for `width x height` pixel rays starting at `near_clip` depth, over sets of
    /// at most `max_triangles` triangles (more are not tested), reading them as `variant`.
    pub fn new(
        gpu: &Gpu,
        width: u32,
        height: u32,
        near_clip: f32,
        max_triangles: u32,
        variant: TraceVariant,
    ) -> GpuResult<Self> {
        let (entry, group_pixels) = match variant {
            TraceVariant::Staged => ("trace_all", Self::GROUP_SIZE),
            TraceVariant::Direct => (
                "trace_all_direct",
                Self::GROUP_SIZE * Self::DIRECT_RAYS_PER_INVOCATION,
            ),
        };
        let pixels = u64::from(width) * u64::from(height);
        let ranges = (0..max_triangles.div_ceil(Self::RANGE).max(1))
            .map(|i| {
                gpu.uniform(
                    "brute force range",
                    &BruteForceParams {
                        near_clip,
                        contraction_guard: 0,
                        first_triangle: i * Self::RANGE,
                        end_triangle: (i * Self::RANGE).saturating_add(Self::RANGE),
                    },
                )
            })
            .collect();
        Ok(GpuBruteForce {
            width,
            height,
            group_pixels,
            kernel: Kernel::new(gpu, "brute_force_trace.wgsl", entry, &[])?,
            camera: gpu.uniform("brute force camera", &GpuCamera::default()),
            ranges,
            hits: gpu.storage_buffer(
                "brute force hits",
                16 * pixels,
                wgpu::BufferUsages::empty(),
            )?,
        })
    }

    /// Sets the projection (its image size must be the tracer's).
    pub fn set_projection(&self, gpu: &Gpu, projection: &GpuProjection) -> GpuResult<()> {
        if projection.size() != (self.width, self.height) {
            return Err(GpuError::InvalidArgument(format!(
                "projection is {:?}, the tracer was made for {}x{}",
                projection.size(),
                self.width,
                self.height
            )));
        }
        gpu.queue
            .write_buffer(&self.camera, 0, bytemuck::bytes_of(&projection.uniform()));
        Ok(())
    }

    /// Records the trace of every pixel against every triangle of `inputs`, one dispatch
    /// per range of triangles (each keeps the best hit of the ones before).
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: GridInputs<'_>,
    ) -> GpuResult<()> {
        let pixels = self.width * self.height;
        for range in &self.ranges {
            let group = self.kernel.bind(
                gpu,
                &[
                    ("camera", &self.camera),
                    ("params", range),
                    ("triangle_count", inputs.triangle_count),
                    ("triangle_vertices", inputs.vertices),
                    ("triangle_flags", inputs.triangle_flags),
                    ("hits", &self.hits),
                ],
            )?;
            self.kernel
                .dispatch(pass, &group, pixels.div_ceil(self.group_pixels));
        }
        Ok(())
    }

    /// Per pixel (row-major), the closest hit: `array<RayHit>`.
    pub fn hits(&self) -> &wgpu::Buffer {
        &self.hits
    }
}
