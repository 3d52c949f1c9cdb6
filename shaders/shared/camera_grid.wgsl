// Parameters and helpers shared by the camera-grid stages (`camera_grid::gpu`). Mirrors the
// CPU model in `camera_grid`: cell key (tile_y * tiles_x + tile_x) * slices + slice, slices
// between the binned geometry's near and far depth.

#import "shared/dispatch.wgsl"

// `GridConfig::spacing` (`SliceSpacing`): uniform, geometric (1) or adaptive slices.
const SPACING_UNIFORM: u32 = 0u;
const SPACING_ADAPTIVE: u32 = 2u;

struct GridConfig {
    tiles_x: u32,
    tiles_y: u32,
    slices: u32,
    tile_size: u32,
    // Tracing workgroups cover tiles_per_group x tiles_per_group tiles.
    tiles_per_group: u32,
    groups_x: u32,
    groups_y: u32,
    spacing: u32,
    near_clip: f32,
    triangle_capacity: u32,
    pair_capacity: u32,
    cell_count: u32,
    // Always 0; see `shared/exact_math.wgsl`.
    contraction_guard: u32,
    // A tile's front-to-back pairs are traced in runs of this many (`WORK_ITEM_PAIRS`).
    work_item_pairs: u32,
    // A frame with a tile of more pairs sorts them stably (`camera_grid_cells.wgsl`).
    stable_tile_pairs: u32,
    // Tiles of a triangle one emission invocation writes (its chunks; `camera_grid_bin.wgsl`).
    chunk_tiles: u32,
    // 1 when the frame records the stable sort (`camera_grid_cells.wgsl`), else 0.
    stable_sort_recorded: u32,
    // 1 when `finish_cells` lists the tiles with and without pairs.
    list_tiles: u32,
    _pad1: u32,
    _pad2: u32,
}

// The frame's depth slicing (`SliceLayout`); visible = 0 when nothing was binned.
// `depth_bin_step`: adaptive slices' histogram bin step (`camera_grid::depth_bin_step`).
struct SliceBounds {
    near: f32,
    far: f32,
    scale: f32,
    visible: u32,
    depth_bin_step: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// What the histogram and the emission need of a binned triangle, written at binning (16
// bytes where its footprint took 32): its first and last tile column and first tile row (its
// pair count gives the rows) and its padded nearest depth, whose slice its pairs go to once
// the slices are placed (`CellSpan`).
struct GpuBinnedSpan {
    tile_x0: u32,
    tile_x1: u32,
    tile_y0: u32,
    depth_min: f32,
}

// A GpuBinnedSpan as the `spans` buffer holds it: one vector access where a struct's is one
// per member on llvmpipe (as `RayHitWords`).
alias BinnedSpanWords = vec4<u32>;

fn binned_span_words(span: GpuBinnedSpan) -> BinnedSpanWords {
    return BinnedSpanWords(span.tile_x0, span.tile_x1, span.tile_y0, bitcast<u32>(span.depth_min));
}

fn binned_span_from_words(words: BinnedSpanWords) -> GpuBinnedSpan {
    return GpuBinnedSpan(words.x, words.y, words.z, bitcast<f32>(words.w));
}

// Words of the `counters` buffer (`BuildStats` order).
const COUNTER_BINNED_TRIANGLES: u32 = 0u;
const COUNTER_PAIRS: u32 = 1u;
const COUNTER_NON_EMPTY_CELLS: u32 = 2u;
const COUNTER_LARGEST_CELL: u32 = 3u;

// Words of the `overflow` buffer: what a frame asked for beyond capacity (0: it fitted), and
// 1 if it had a crowded tile but no stable sort recorded (then it is redone with the sort).
const OVERFLOW_PAIRS: u32 = 0u;
const OVERFLOW_TRIANGLES: u32 = 1u;
const OVERFLOW_UNSORTED: u32 = 2u;

// Offsets (in u32) of the indirect dispatch arguments: per triangle, per pair, per work item,
// per `BIN_TRIANGLES` triangles, per listed chunk, per occupied and per empty tile, per pixel
// part (`GpuCameraGrid::pixel_dispatch`), per occupied group of several tiles, per batch of
// occupied tiles.
// Rust names them `DispatchArgs` (`tests/shaders.rs` checks both agree).
const DISPATCH_PER_TRIANGLE: u32 = 0u;
const DISPATCH_PER_PAIR: u32 = 3u;
const DISPATCH_PER_WORK_ITEM: u32 = 6u;
const DISPATCH_BIN: u32 = 9u;
const DISPATCH_REST_CHUNKS: u32 = 12u;
const DISPATCH_OCCUPIED_TILES: u32 = 15u;
const DISPATCH_EMPTY_TILES: u32 = 18u;
// A per-pixel pass after the trace (`GpuCameraGrid::pixel_dispatch`): over the whole image,
// or over the occupied and the empty tiles.
const DISPATCH_PIXELS_WHOLE: u32 = 21u;
const DISPATCH_PIXELS_OCCUPIED: u32 = 24u;
const DISPATCH_PIXELS_EMPTY: u32 = 27u;
const DISPATCH_OCCUPIED_GROUPS: u32 = 30u;
// The direct trace's workgroups over the tiles with pairs, `direct_batch_tiles` tiles each.
const DISPATCH_OCCUPIED_TILE_BATCHES: u32 = 33u;

// Words of `tile_list_lens`: the tiles with and without pairs in `tile_lists`, and (groups
// of several tiles) the groups with pairs in `group_lists`.
const LISTED_OCCUPIED_TILES: u32 = 0u;
const LISTED_EMPTY_TILES: u32 = 1u;
const LISTED_OCCUPIED_GROUPS: u32 = 2u;

const GROUP_SIZE: u32 = 256u;

// Listed tiles a workgroup takes, up to GROUP_SIZE invocations: on lavapipe a workgroup of
// either kernel cost 0.3-0.7 us before any work, as much as a small tile's
// (BENCHMARKS.md). `store_empty_tiles` and `shade_misses` take an invocation a tile column
// (`EMPTY_BATCH_TILES` in `camera_grid_trace.wgsl`, `MISS_BATCH_TILES` in `shade.wgsl`), the
// direct trace of single tiles `TILE_INVOCATIONS` (`PIXELS_PER_INVOCATION` = 4 pixels each,
// rounded up; `DIRECT_BATCH_TILES`): the overrides there repeat these formulas, which
// override initialisers cannot call.
fn empty_batch_tiles(tile_size: u32) -> u32 {
    return GROUP_SIZE / tile_size;
}

fn direct_batch_tiles(tile_size: u32) -> u32 {
    return max(GROUP_SIZE / ((tile_size * tile_size + 3u) / 4u), 1u);
}

// Invocation `lid` of a (possibly 2D-folded) dispatch of GROUP_SIZE-invocation workgroups.
fn global_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
}

const NO_PIXEL: u32 = 0xffffffffu;

// The image pixel of invocation `lid` of a tracing workgroup covering tile group `group`
// (row-major pixels of its tiles_per_group x tiles_per_group tiles), or NO_PIXEL outside.
fn group_pixel(config: GridConfig, group: u32, lid: u32, width: u32, height: u32) -> u32 {
    let side = config.tiles_per_group * config.tile_size;
    let x = (group % config.groups_x) * side + lid % side;
    let y = (group / config.groups_x) * side + lid / side;
    if x < width && y < height {
        return y * width + x;
    }
    return NO_PIXEL;
}

fn cell_key(config: GridConfig, tile_x: u32, tile_y: u32, slice: u32) -> u32 {
    return (tile_y * config.tiles_x + tile_x) * config.slices + slice;
}

// Work items of a tile group whose longest tile holds `longest` pairs: its runs of
// `config.work_item_pairs`, or 0 for one run (traced whole by `trace_tiles`).
fn group_work_items(config: GridConfig, longest: u32) -> u32 {
    let runs = div_ceil(longest, config.work_item_pairs);
    return select(0u, runs, runs > 1u);
}

// Tiles [x, y) of chunk `chunk` of a triangle of `count` tiles.
fn chunk_tiles(config: GridConfig, count: u32, chunk: u32) -> vec2<u32> {
    let start = chunk * config.chunk_tiles;
    return vec2<u32>(start, min(count, start + config.chunk_tiles));
}
