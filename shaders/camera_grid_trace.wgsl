// Camera grid trace (CPU model: `CameraGrid::trace`). One workgroup traces
// tiles_per_group x tiles_per_group grid tiles, one invocation per pixel ("indirect mapping"
// when tiles_per_group > 1: small tiles bin tightly, and the workgroup still loads many
// triangles at once). Slice by slice, front to back, the workgroup loads the triangles of its
// tiles' cells in that slice into workgroup memory in batches, and every ray tests the
// entries of its own tile's cell. A ray's hit is final once `slice_of(depth)` is at most the
// slice just searched (`slice_ends_at_or_before`); cells of tiles whose rays are all final are not loaded, and the
// workgroup stops when all its rays are final. No workgroup waits on another.
//
// Work items bound every invocation's loop trips (lavapipe ends loops silently after 65535):
// each tile's pairs, front to back, are cut into runs of `config.work_item_pairs`, and work
// item `part` of a workgroup traces run `part` of each of its tiles, with the early exit
// inside the run. `trace_tiles` traces the workgroups whose tiles are one run each (the
// common case) straight into the outputs. A workgroup with a longer tile has
// `group_items[group]` work items instead, traced by `trace_work_items` into candidate slots;
// `camera_grid_resolve.wgsl` then keeps per pixel the best candidate by the hit rule. The
// trip bound per invocation is `camera_grid::gpu::trace_loop_bound`.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/slices.wgsl"
#import "shared/triangle_corners.wgsl"
#import "shared/triangle_sides.wgsl"

// (tiles_per_group * tile_size)^2, at most 256.
override GROUP_PIXELS: u32 = 64u;
// The projection kind the trace is compiled for (`PROJECTION_PINHOLE`,
// `PROJECTION_SPHERICAL`) or `PROJECTION_ANY`: the grid's binned kind (`BINNED_PROJECTION`,
// which bins nothing for a camera of another kind, so such a camera's rays meet an empty
// grid). One kind leaves the other's ray setup out: on lavapipe every invocation runs the
// untaken spherical trigonometry too (BENCHMARKS.md).
override TRACED_PROJECTION: u32 = PROJECTION_ANY;
// Triangles per workgroup-memory batch (3 KiB of corners).
const BATCH: u32 = 64u;
// tiles_per_group is at most 4.
const MAX_GROUP_TILES: u32 = 16u;

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<storage, read> slice_bounds: SliceBounds;
@group(0) @binding(3) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> pair_triangles: array<u32>;
@group(0) @binding(5) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> triangle_flags: array<u32>;
// Per tile: [start, end) of its pairs (all its cells, which are contiguous).
@group(0) @binding(7) var<storage, read> tile_ranges: array<vec2<u32>>;
// Per tile group: its work items, 0 when `trace_tiles` traces it whole.
@group(0) @binding(8) var<storage, read> group_items: array<u32>;
// Exclusive scan of `group_items`: each group's first work item.
@group(0) @binding(9) var<storage, read> group_item_offsets: array<u32>;
// Word 0: the frame's work items.
@group(0) @binding(10) var<storage, read> work_item_len: array<u32>;
@group(0) @binding(11) var<storage, read_write> hits: array<RayHitWords>;
@group(0) @binding(12) var<storage, read_write> triangles_tested: array<u32>;
// Per work item and invocation: the run's best hit and its tests.
@group(0) @binding(13) var<storage, read_write> candidates: array<RayHitWords>;
@group(0) @binding(14) var<storage, read_write> candidate_tested: array<u32>;
// Every tile (column, row) once, those with pairs from the front and the others from the back
// (`finish_cells`), each part dispatched indirectly over its count.
@group(0) @binding(18) var<storage, read> tile_lists: array<vec2<u32>>;

// `trace_tiles*` trace only the groups with pairs (one workgroup each, dispatched
// indirectly): with one tile per group the tiles from the front of `tile_lists`, else the
// groups of `group_lists`; `store_empty_tiles` writes the empty tiles' pixels as misses with
// no tests, which is what tracing them gives, without their per-pixel ray setup (on a model
// seen from outside most tiles are empty, BENCHMARKS.md).
override LISTED_TILES: bool = false;
const NO_GROUP: u32 = 0xffffffffu;
// Groups of several tiles with pairs, (column, row) (`camera_grid_work_items.wgsl`).
@group(0) @binding(19) var<storage, read> group_lists: array<vec2<u32>>;

// The tile group that tile `slot` of workgroup (`wid`, `nwg`) of `trace_tiles*` traces
// (`batch` listed tiles a workgroup; one group of several tiles), or NO_GROUP.
fn traced_group(wid: vec3<u32>, nwg: vec3<u32>, batch: u32, slot: u32) -> u32 {
    let entry = linear_workgroup_id(wid, nwg) * batch + slot;
    if LISTED_TILES && GROUP_PIXELS == TILE_PIXELS {
        // Past the listed tiles (in the last batch, or a dispatch folded into 2D) lie empty
        // ones, whose trace is what `store_empty_tiles` stored before: comparing with the
        // tile count spares a load.
        if entry >= config.tiles_x * config.tiles_y {
            return NO_GROUP;
        }
        let tile = tile_lists[entry];
        return tile.y * config.groups_x + tile.x;
    }
    if LISTED_TILES {
        // Past the listed groups (a dispatch folded into 2D) lie earlier frames' entries (or
        // zeros): groups of this grid, traced again as the frame traces them.
        if entry >= config.groups_x * config.groups_y {
            return NO_GROUP;
        }
        let group = group_lists[entry];
        return group.y * config.groups_x + group.x;
    }
    if entry >= config.groups_x * config.groups_y {
        return NO_GROUP;
    }
    return entry;
}
// Per work item: its tile group.
@group(0) @binding(15) var<storage, read_write> work_item_group: array<u32>;
// Adaptive slices: the depths where slices start (`shared/slices.wgsl`).
@group(0) @binding(16) var<storage, read> slice_boundaries: array<f32>;

var<workgroup> batch_p0: array<vec4<f32>, BATCH>;
var<workgroup> batch_p1: array<vec4<f32>, BATCH>;
var<workgroup> batch_p2: array<vec4<f32>, BATCH>;
var<workgroup> batch_triangle: array<u32, BATCH>;
var<workgroup> batch_cull: array<u32, BATCH>;
// Rays not yet final, per tile of the workgroup.
var<workgroup> pending_rays: array<atomic<u32>, MAX_GROUP_TILES>;
// Per tile: positions of its front-to-back pair list before the current slice (lid 0's).
var<workgroup> tile_position: array<u32, MAX_GROUP_TILES>;

// The current slice's cells of the workgroup's tiles, cut to the run, concatenated in tile
// order; the cells of tiles whose rays are all final count as empty.
struct SliceTable {
    // Triangles over all the tiles' cells.
    total: u32,
    // Rays of the workgroup not yet final.
    pending_rays: u32,
}
var<workgroup> slice_table: SliceTable;
// Per tile: first pair of its cell's part in the run, that part's length, and where it
// starts in the concatenation.
var<workgroup> cell_start: array<u32, MAX_GROUP_TILES>;
var<workgroup> cell_length: array<u32, MAX_GROUP_TILES>;
var<workgroup> cell_first: array<u32, MAX_GROUP_TILES>;

// `pixel_ray` for `TRACED_PROJECTION`.
fn traced_pixel_ray(x: u32, y: u32) -> vec3<f32> {
    if TRACED_PROJECTION == PROJECTION_PINHOLE {
        return pinhole_pixel_ray(camera, x, y);
    }
    if TRACED_PROJECTION == PROJECTION_SPHERICAL {
        return spherical_pixel_ray(camera, x, y);
    }
    return pixel_ray(camera, x, y);
}

struct TraceResult {
    best: RayHit,
    tested: u32,
}

// Grid coordinates of tile `i` (row-major) of the workgroup's k x k tiles.
fn group_tile(group_x: u32, group_y: u32, i: u32) -> vec2<u32> {
    let k = config.tiles_per_group;
    return vec2<u32>(group_x * k + i % k, group_y * k + i / k);
}

// The cell of tile `i` in `slice`, [start, end).
fn group_cell_range(group_x: u32, group_y: u32, i: u32, slice: u32) -> vec2<u32> {
    let tile = group_tile(group_x, group_y, i);
    if tile.x < config.tiles_x && tile.y < config.tiles_y {
        return cell_ranges[cell_key(config, tile.x, tile.y, slice)];
    }
    return vec2<u32>(0u, 0u);
}

// Pairs of tile `i` over all its slices.
fn group_tile_pairs(group_x: u32, group_y: u32, i: u32) -> u32 {
    let tile = group_tile(group_x, group_y, i);
    if tile.x < config.tiles_x && tile.y < config.tiles_y {
        let range = tile_ranges[tile.y * config.tiles_x + tile.x];
        return range.y - range.x;
    }
    return 0u;
}

// One invocation fills the slice table (at most 16 tiles: cheaper than a parallel scan's
// barriers), keeping of each cell the positions in [run_begin, run_end). Call between
// barriers, on every slice with triangles.
fn fill_slice_table(group_x: u32, group_y: u32, slice: u32, run_begin: u32, run_end: u32) {
    var total = 0u;
    var pending = 0u;
    for (var i = 0u; i < config.tiles_per_group * config.tiles_per_group; i++) {
        let range = group_cell_range(group_x, group_y, i, slice);
        let tile_pending = atomicLoad(&pending_rays[i]);
        let position = tile_position[i];
        tile_position[i] = position + range.y - range.x;
        let first = max(position, run_begin);
        let end = min(position + range.y - range.x, run_end);
        let length = select(0u, end - first, end > first && tile_pending > 0u);
        cell_start[i] = range.x + first - position;
        cell_length[i] = length;
        cell_first[i] = total;
        total += length;
        pending += tile_pending;
    }
    slice_table = SliceTable(total, pending);
}

// The one place a staged triangle is tested (the intersection test's call).
fn test_staged(j: u32, ray: WatertightRay, t_min: f32, best: ptr<function, RayHit>) {
    let hit = intersect_triangle(
        ray,
        batch_p0[j].xyz,
        batch_p1[j].xyz,
        batch_p2[j].xyz,
        t_min,
        f32_infinity(),
        batch_cull[j] != 0u,
    );
    offer_hit(best, batch_triangle[j], hit);
}

// Stages triangle `position` of the slice table into batch slot `j`.
fn stage_triangle(position: u32, j: u32) {
    // The tile whose run of the concatenation holds this position.
    var tile = 0u;
    while position >= cell_first[tile] + cell_length[tile] {
        tile++;
    }
    let triangle = pair_triangles[cell_start[tile] + position - cell_first[tile]];
    batch_p0[j] = triangle_corner(triangle, 0u);
    batch_p1[j] = triangle_corner(triangle, 1u);
    batch_p2[j] = triangle_corner(triangle, 2u);
    batch_triangle[j] = triangle;
    batch_cull[j] = select(0u, 1u, single_sided(triangle));
}

// Traces run `part` of every tile of tile group `group`; call in uniform control flow.
fn trace_item(lid: u32, group: u32, part: u32) -> TraceResult {
    let k = config.tiles_per_group;
    let group_tiles = k * k;
    let tile_size = config.tile_size;
    let side = k * tile_size;
    let group_x = group % config.groups_x;
    let group_y = group / config.groups_x;
    let local_x = lid % side;
    let local_y = lid / side;
    let my_tile = (local_y / tile_size) * k + local_x / tile_size;
    let x = group_x * side + local_x;
    let y = group_y * side + local_y;
    let in_image = x < camera.width && y < camera.height;
    let bounds = slice_bounds;
    // part * work_item_pairs < a tile's pair count, so it fits; the end saturates.
    let run_begin = part * config.work_item_pairs;
    let run_end = run_begin + min(config.work_item_pairs, 0xffffffffu - run_begin);

    // Every in-image ray with pairs in the run starts pending (run 0: every ray). Counted per
    // tile here, before the barrier, so that later reads can only see too many pending rays
    // (stale), never too few.
    if lid < group_tiles {
        let tile = group_tile(group_x, group_y, lid);
        let columns = min(tile_size, camera.width - min(camera.width, tile.x * tile_size));
        let rows = min(tile_size, camera.height - min(camera.height, tile.y * tile_size));
        let has_run = part == 0u || group_tile_pairs(group_x, group_y, lid) > run_begin;
        atomicStore(&pending_rays[lid], select(0u, columns * rows, has_run));
        tile_position[lid] = 0u;
    }
    workgroupBarrier();
    let dir = traced_pixel_ray(x, y);
    let ray = watertight_ray(camera.eye, dir);
    let depth_per_t = depth_per_unit_t(camera, dir);
    let t_min = config.near_clip / depth_per_t;
    var best = ray_miss();
    var tested = 0u;
    let no_run = part > 0u && group_tile_pairs(group_x, group_y, my_tile) <= run_begin;
    var done = !in_image || bounds.visible == 0u || no_run;
    // Positions of my tile's pair list before the next slice.
    var my_position = 0u;
    if bounds.visible != 0u {
        for (var slice = 0u; slice < config.slices; slice++) {
            // Whether any of the workgroup's tiles has triangles in this slice (uniform:
            // read-only storage at uniform indices).
            var any_triangles = false;
            for (var i = 0u; i < group_tiles; i++) {
                let range = group_cell_range(group_x, group_y, i, slice);
                any_triangles = any_triangles || range.y > range.x;
            }
            if any_triangles {
                // No barrier first: after the last batch's barrier nobody reads the table, and
                // the uniform load's barrier keeps the batch memory until all tests are done.
                // The pending counts may miss the last slice's finality updates of other
                // invocations; that only delays skipping and stopping by a slice (outputs do
                // not depend on it), and saves a barrier per slice.
                if lid == 0u {
                    fill_slice_table(group_x, group_y, slice, run_begin, run_end);
                }
                let table = workgroupUniformLoad(&slice_table);
                if table.pending_rays == 0u {
                    break;
                }
                // Read the table only when a batch follows: its barrier keeps lid 0 from
                // refilling the table before these reads.
                var my_first = 0u;
                var my_end = 0u;
                if table.total > 0u {
                    my_first = cell_first[my_tile];
                    my_end = my_first + cell_length[my_tile];
                }
                for (var batch_start = 0u; batch_start < table.total; batch_start += BATCH) {
                    if batch_start > 0u {
                        workgroupBarrier();
                    }
                    for (var j = lid; j < BATCH; j += GROUP_PIXELS) {
                        if batch_start + j < table.total {
                            stage_triangle(batch_start + j, j);
                        }
                    }
                    workgroupBarrier();
                    if !done {
                        let first = max(my_first, batch_start);
                        let end = min(my_end, batch_start + BATCH);
                        for (var q = first; q < end; q++) {
                            test_staged(q - batch_start, ray, t_min, &best);
                            tested++;
                        }
                    }
                }
            }
            if !done {
                let my_cell = group_cell_range(group_x, group_y, my_tile, slice);
                my_position += my_cell.y - my_cell.x;
                // Final once the hit's slice has been searched: anything at smaller or equal
                // depth starts in a slice no later than it. Done too once the run is spent.
                let final_hit = best.triangle != NO_TRIANGLE && slice_ends_at_or_before(mul(best.t, depth_per_t), slice);
                if final_hit || my_position >= run_end {
                    done = true;
                    atomicSub(&pending_rays[my_tile], 1u);
                }
            }
        }
    }
    return TraceResult(best, tested);
}

// Every tile group once (with `LISTED_TILES`, every group with pairs): groups of one run per
// tile are traced into the outputs; the pixels of the others start as misses with no tests,
// for the resolve.
@compute @workgroup_size(GROUP_PIXELS)
fn trace_tiles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let group = traced_group(wid, nwg, 1u, 0u);
    if group == NO_GROUP {
        return;
    }
    let pixel = group_pixel(config, group, lid, camera.width, camera.height);
    if group_items[group] > 0u {
        if pixel != NO_PIXEL {
            hits[pixel] = ray_hit_words(ray_miss());
            triangles_tested[pixel] = 0u;
        }
        return;
    }
    let result = trace_item(lid, group, 0u);
    if pixel != NO_PIXEL {
        hits[pixel] = ray_hit_words(result.best);
        triangles_tested[pixel] = result.tested;
    }
}

// One workgroup per work item of the groups with longer tiles, into its candidate slots.
@compute @workgroup_size(GROUP_PIXELS)
fn trace_work_items(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let item = linear_workgroup_id(wid, nwg);
    if item >= work_item_len[0] {
        return;
    }
    let group = work_item_group_of(item);
    if lid == 0u {
        work_item_group[item] = group;
    }
    let result = trace_item(lid, group, item - group_item_offsets[group]);
    candidates[item * GROUP_PIXELS + lid] = ray_hit_words(result.best);
    candidate_tested[item * GROUP_PIXELS + lid] = result.tested;
}

// The tile group of work item `item`: the last group whose first item is <= item (a group
// traced whole shares its successor's offset). At most 32 steps.
fn work_item_group_of(item: u32) -> u32 {
    var lo = 0u;
    var hi = config.groups_x * config.groups_y;
    while hi - lo > 1u {
        let mid = lo + (hi - lo) / 2u;
        if group_item_offsets[mid] <= item {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

// The direct variant (`TraceVariant::Direct`): the same runs, tests, order and early exit
// per ray as `trace_item`, but read straight from storage, with no workgroup memory and no
// barrier, so its outputs are bit-identical to the staged variant's. On a cached device
// (lavapipe) this saves the staging barriers, which cost more than the tests (BENCHMARKS.md).
// Each invocation traces PIXELS_PER_INVOCATION pixels of one tile, which walk the same pairs:
// every triangle is loaded once for all of them (on lavapipe the loads, lane by lane, cost
// more than the test), each pixel tests it until its own hit is final, and the walk ends
// when all of them are.
//
// The tile's cells are contiguous and front to back (`camera_grid_cells.wgsl`), so each cell
// starts where the one before ends: the walk reads only cell ends, starts at the first cell
// ending after the run begins (a binary search over the ends: leading empty slices and the
// earlier runs' cells cost no loads) and stops at the run's end, which is at most the tile's
// last pair (trailing empty slices are not visited). The visited cells, tests and stopping
// slice of each pixel are those of the walk over every slice, whose skipped slices test
// nothing. Loop trips: log2(slices) + 1 search steps, at most `slices` cells and one run of
// tests, well within `trace_loop_bound`.

// A tile's side and pixels.
override TILE_SIZE: u32 = 8u;
override TILE_PIXELS: u32 = TILE_SIZE * TILE_SIZE;
// Pixels one invocation of the direct variant traces, written out (arrays walked by loops
// traced slower in the shadow trace); on lavapipe two were slower than four, and eight no
// faster (BENCHMARKS.md).
const PIXELS_PER_INVOCATION: u32 = 4u;
// Invocations per tile: tile pixel p is traced by its tile's invocation
// p / PIXELS_PER_INVOCATION.
override TILE_INVOCATIONS: u32 = (TILE_PIXELS + PIXELS_PER_INVOCATION - 1u) / PIXELS_PER_INVOCATION;
override DIRECT_GROUP_INVOCATIONS: u32 = GROUP_PIXELS / TILE_PIXELS * TILE_INVOCATIONS;
// Listed single tiles a `trace_tiles_direct` workgroup traces (`direct_batch_tiles`), else
// one group.
override DIRECT_BATCH_TILES: u32 = select(1u, max(GROUP_SIZE / TILE_INVOCATIONS, 1u), LISTED_TILES && GROUP_PIXELS == TILE_PIXELS);
// Listed empty tiles a `store_empty_tiles` workgroup writes (`empty_batch_tiles`).
override EMPTY_BATCH_TILES: u32 = GROUP_SIZE / TILE_SIZE;

// One pixel of a direct-trace invocation.
struct PixelTrace {
    // Its index in the tile group (row-major over the group's pixels, as `lid` of
    // `trace_tiles`), or NO_PIXEL past the tile's last pixel.
    group_pixel: u32,
    // Its image pixel (row-major), or NO_PIXEL outside the image.
    pixel: u32,
    ray: WatertightRay,
    depth_per_t: f32,
    t_min: f32,
    best: RayHit,
    tested: u32,
    // Tests nothing more: outside the image, or its hit is final.
    done: bool,
}

// Pixel `p` (row-major) of tile `tile` (row-major) of tile group (group_x, group_y).
fn start_pixel(group_x: u32, group_y: u32, tile: u32, p: u32) -> PixelTrace {
    var pixel = PixelTrace(NO_PIXEL, NO_PIXEL, WatertightRay(), 1.0, 0.0, ray_miss(), 0u, true);
    if p >= TILE_PIXELS {
        return pixel;
    }
    let k = config.tiles_per_group;
    let tile_size = config.tile_size;
    let local_x = (tile % k) * tile_size + p % tile_size;
    let local_y = (tile / k) * tile_size + p / tile_size;
    pixel.group_pixel = local_y * k * tile_size + local_x;
    let x = group_x * k * tile_size + local_x;
    let y = group_y * k * tile_size + local_y;
    if x >= camera.width || y >= camera.height {
        return pixel;
    }
    pixel.pixel = y * camera.width + x;
    let dir = traced_pixel_ray(x, y);
    pixel.ray = watertight_ray(camera.eye, dir);
    pixel.depth_per_t = depth_per_unit_t(camera, dir);
    pixel.t_min = config.near_clip / pixel.depth_per_t;
    pixel.done = false;
    return pixel;
}

// The one place the direct variant tests a triangle.
fn test_pixel(
    pixel: ptr<function, PixelTrace>,
    triangle: u32,
    p0: vec3<f32>,
    p1: vec3<f32>,
    p2: vec3<f32>,
    cull_back_face: bool,
) {
    if !(*pixel).done {
        let hit = intersect_triangle((*pixel).ray, p0, p1, p2, (*pixel).t_min, f32_infinity(), cull_back_face);
        var best = (*pixel).best;
        offer_hit(&best, triangle, hit);
        (*pixel).best = best;
        (*pixel).tested++;
    }
}

// After `slice` is searched: final once the hit's slice has been searched (anything at
// smaller or equal depth starts in a slice no later than it).
fn finish_slice(pixel: ptr<function, PixelTrace>, slice: u32) {
    let best = (*pixel).best;
    let final_hit = best.triangle != NO_TRIANGLE && slice_ends_at_or_before(mul(best.t, (*pixel).depth_per_t), slice);
    (*pixel).done = (*pixel).done || final_hit;
}

struct DirectPixels {
    a: PixelTrace,
    b: PixelTrace,
    c: PixelTrace,
    d: PixelTrace,
}

// Invocation `invocation` of run `part` of tile group `group`: its PIXELS_PER_INVOCATION
// pixels (consecutive in its tile's row-major order), traced, or left misses with no tests
// unless `traced`.
fn trace_item_direct(invocation: u32, group: u32, part: u32, traced: bool) -> DirectPixels {
    let group_x = group % config.groups_x;
    let group_y = group / config.groups_x;
    let tile = invocation / TILE_INVOCATIONS;
    let first = (invocation % TILE_INVOCATIONS) * PIXELS_PER_INVOCATION;
    // Separate variables: naga 30's SPIR-V output panics on a struct member's pointer
    // passed to a function.
    var a = start_pixel(group_x, group_y, tile, first);
    var b = start_pixel(group_x, group_y, tile, first + 1u);
    var c = start_pixel(group_x, group_y, tile, first + 2u);
    var d = start_pixel(group_x, group_y, tile, first + 3u);
    // All outside the image (the four may wrap to the tile's next row).
    let outside = a.done && b.done && c.done && d.done;
    if !traced || outside || slice_bounds.visible == 0u {
        return DirectPixels(a, b, c, d);
    }
    let k = config.tiles_per_group;
    let tile_x = group_x * k + tile % k;
    let tile_y = group_y * k + tile / k;
    let tile_range = tile_ranges[tile_y * config.tiles_x + tile_x];
    let tile_pairs = tile_range.y - tile_range.x;
    let run_begin = part * config.work_item_pairs;
    if tile_pairs <= run_begin {
        return DirectPixels(a, b, c, d);
    }
    // The run's pairs, [run_first, run_end) in `pair_triangles`.
    let run_first = tile_range.x + run_begin;
    let run_end = run_first + min(config.work_item_pairs, tile_pairs - run_begin);
    let tile_cells = cell_key(config, tile_x, tile_y, 0u);
    // The first slice whose cell ends after run_first (one does: the last cell ends at
    // tile_range.y > run_first).
    var slice = 0u;
    var last = config.slices - 1u;
    while slice < last {
        let mid = slice + (last - slice) / 2u;
        if cell_ranges[tile_cells + mid].y <= run_first {
            slice = mid + 1u;
        } else {
            last = mid;
        }
    }
    var cell_start = tile_range.x;
    if slice > 0u {
        cell_start = cell_ranges[tile_cells + slice - 1u].y;
    }
    for (; slice < config.slices; slice++) {
        let cell_end = cell_ranges[tile_cells + slice].y;
        for (var q = max(run_first, cell_start); q < min(run_end, cell_end); q++) {
            let triangle = pair_triangles[q];
            let p0 = triangle_corner(triangle, 0u).xyz;
            let p1 = triangle_corner(triangle, 1u).xyz;
            let p2 = triangle_corner(triangle, 2u).xyz;
            let cull = single_sided(triangle);
            test_pixel(&a, triangle, p0, p1, p2, cull);
            test_pixel(&b, triangle, p0, p1, p2, cull);
            test_pixel(&c, triangle, p0, p1, p2, cull);
            test_pixel(&d, triangle, p0, p1, p2, cull);
        }
        cell_start = cell_end;
        finish_slice(&a, slice);
        finish_slice(&b, slice);
        finish_slice(&c, slice);
        finish_slice(&d, slice);
        if (a.done && b.done && c.done && d.done) || cell_end >= run_end {
            break;
        }
    }
    return DirectPixels(a, b, c, d);
}

// A traced pixel into the outputs.
fn store_hit(pixel: PixelTrace) {
    if pixel.pixel != NO_PIXEL {
        hits[pixel.pixel] = ray_hit_words(pixel.best);
        triangles_tested[pixel.pixel] = pixel.tested;
    }
}

// `trace_tiles` with `trace_item_direct`, DIRECT_BATCH_TILES groups a workgroup.
@compute @workgroup_size(DIRECT_GROUP_INVOCATIONS * DIRECT_BATCH_TILES)
fn trace_tiles_direct(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let group = traced_group(wid, nwg, DIRECT_BATCH_TILES, lid / DIRECT_GROUP_INVOCATIONS);
    if group == NO_GROUP {
        return;
    }
    // A group traced as work items starts as misses with no tests, for the resolve.
    let pixels = trace_item_direct(lid % DIRECT_GROUP_INVOCATIONS, group, 0u, group_items[group] == 0u);
    store_hit(pixels.a);
    store_hit(pixels.b);
    store_hit(pixels.c);
    store_hit(pixels.d);
}

// A traced pixel into its work item's candidate slot.
fn store_candidate(item: u32, pixel: PixelTrace) {
    if pixel.group_pixel != NO_PIXEL {
        candidates[item * GROUP_PIXELS + pixel.group_pixel] = ray_hit_words(pixel.best);
        candidate_tested[item * GROUP_PIXELS + pixel.group_pixel] = pixel.tested;
    }
}

// `trace_work_items` with `trace_item_direct`.
@compute @workgroup_size(DIRECT_GROUP_INVOCATIONS)
fn trace_work_items_direct(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let item = linear_workgroup_id(wid, nwg);
    if item >= work_item_len[0] {
        return;
    }
    let group = work_item_group_of(item);
    if lid == 0u {
        work_item_group[item] = group;
    }
    let pixels = trace_item_direct(lid, group, item - group_item_offsets[group], true);
    store_candidate(item, pixels.a);
    store_candidate(item, pixels.b);
    store_candidate(item, pixels.c);
    store_candidate(item, pixels.d);
}

// With LISTED_TILES: the pixels of the tiles without pairs (from the back of `tile_lists`),
// as misses with no tests; EMPTY_BATCH_TILES tiles a workgroup, an invocation a tile column,
// down the column.
@compute @workgroup_size(TILE_SIZE * EMPTY_BATCH_TILES)
fn store_empty_tiles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // Runs before `trace_tiles*`, which trace again any occupied tile a workgroup reaches
    // past the listed empty ones.
    let entry = linear_workgroup_id(wid, nwg) * EMPTY_BATCH_TILES + lid / TILE_SIZE;
    if entry >= config.tiles_x * config.tiles_y {
        return;
    }
    let tile = tile_lists[config.tiles_x * config.tiles_y - 1u - entry];
    let x = tile.x * TILE_SIZE + lid % TILE_SIZE;
    if x >= camera.width {
        return;
    }
    for (var row = 0u; row < TILE_SIZE; row++) {
        let y = tile.y * TILE_SIZE + row;
        if y < camera.height {
            hits[y * camera.width + x] = ray_hit_words(ray_miss());
            triangles_tested[y * camera.width + x] = 0u;
        }
    }
}
