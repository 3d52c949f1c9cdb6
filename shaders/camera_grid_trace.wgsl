// Camera grid trace (CPU model: `CameraGrid::trace`). One workgroup traces
// tiles_per_group x tiles_per_group grid tiles, one invocation per pixel ("indirect mapping"
// when tiles_per_group > 1: small tiles bin tightly, and the workgroup still loads many
// triangles at once). Slice by slice, front to back, the workgroup loads the triangles of its
// tiles' cells in that slice into workgroup memory in batches, and every ray tests the
// entries of its own tile's cell. A ray's hit is final once `slice_of(depth)` is at most the
// slice just searched; cells of tiles whose rays are all final are not loaded, and the
// workgroup stops when all its rays are final. No workgroup waits on another.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"

// (tiles_per_group * tile_size)^2, at most 256.
override GROUP_PIXELS: u32 = 64u;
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
@group(0) @binding(6) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(7) var<storage, read_write> hits: array<RayHit>;
@group(0) @binding(8) var<storage, read_write> triangles_tested: array<u32>;

var<workgroup> batch_p0: array<vec4<f32>, BATCH>;
var<workgroup> batch_p1: array<vec4<f32>, BATCH>;
var<workgroup> batch_p2: array<vec4<f32>, BATCH>;
var<workgroup> batch_triangle: array<u32, BATCH>;
var<workgroup> batch_cull: array<u32, BATCH>;
// Rays not yet final, per tile of the workgroup.
var<workgroup> pending_rays: array<atomic<u32>, MAX_GROUP_TILES>;

// The current slice's cells of the workgroup's tiles, concatenated in tile order; the cells
// of tiles whose rays are all final count as empty.
struct SliceTable {
    // Triangles over all the tiles' cells.
    total: u32,
    // Rays of the workgroup not yet final.
    pending_rays: u32,
}
var<workgroup> slice_table: SliceTable;
// Per tile: first pair of its cell, the cell's length, and where it starts in the
// concatenation.
var<workgroup> cell_start: array<u32, MAX_GROUP_TILES>;
var<workgroup> cell_length: array<u32, MAX_GROUP_TILES>;
var<workgroup> cell_first: array<u32, MAX_GROUP_TILES>;

// The cell of tile `i` (in the workgroup's k x k tiles, row-major) in `slice`, [start, end).
fn group_cell_range(group_x: u32, group_y: u32, i: u32, slice: u32) -> vec2<u32> {
    let k = config.tiles_per_group;
    let tile_x = group_x * k + i % k;
    let tile_y = group_y * k + i / k;
    if tile_x < config.tiles_x && tile_y < config.tiles_y {
        return cell_ranges[cell_key(config, tile_x, tile_y, slice)];
    }
    return vec2<u32>(0u, 0u);
}

// One invocation fills the slice table (at most 16 tiles: cheaper than a parallel scan's
// barriers). Call between barriers.
fn fill_slice_table(group_x: u32, group_y: u32, slice: u32) {
    var total = 0u;
    var pending = 0u;
    for (var i = 0u; i < config.tiles_per_group * config.tiles_per_group; i++) {
        let range = group_cell_range(group_x, group_y, i, slice);
        let tile_pending = atomicLoad(&pending_rays[i]);
        let length = select(0u, range.y - range.x, tile_pending > 0u);
        cell_start[i] = range.x;
        cell_length[i] = length;
        cell_first[i] = total;
        total += length;
        pending += tile_pending;
    }
    slice_table = SliceTable(total, pending);
}

@compute @workgroup_size(GROUP_PIXELS)
fn trace(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let group = linear_workgroup_id(wid, nwg);
    if group >= config.groups_x * config.groups_y {
        return;
    }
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

    // Every in-image ray starts pending. Counted per tile here, before the barrier, so that
    // later reads can only see too many pending rays (stale), never too few.
    if lid < group_tiles {
        let tile_x = group_x * k + lid % k;
        let tile_y = group_y * k + lid / k;
        let columns = min(tile_size, camera.width - min(camera.width, tile_x * tile_size));
        let rows = min(tile_size, camera.height - min(camera.height, tile_y * tile_size));
        atomicStore(&pending_rays[lid], columns * rows);
    }
    workgroupBarrier();
    let dir = pixel_ray(camera, x, y);
    let ray = watertight_ray(camera.eye, dir);
    let depth_per_t = depth_per_unit_t(camera, dir);
    let t_min = config.near_clip / depth_per_t;
    var best = ray_miss();
    var tested = 0u;
    var done = !in_image || bounds.visible == 0u;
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
                    fill_slice_table(group_x, group_y, slice);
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
                        let position = batch_start + j;
                        if position < table.total {
                            // The tile whose run of the concatenation holds this position.
                            var tile = 0u;
                            while position >= cell_first[tile] + cell_length[tile] {
                                tile++;
                            }
                            let triangle = pair_triangles[cell_start[tile] + position - cell_first[tile]];
                            batch_p0[j] = triangle_vertices[3u * triangle];
                            batch_p1[j] = triangle_vertices[3u * triangle + 1u];
                            batch_p2[j] = triangle_vertices[3u * triangle + 2u];
                            batch_triangle[j] = triangle;
                            batch_cull[j] = select(1u, 0u, (triangle_flags[triangle] & TRIANGLE_DOUBLE_SIDED) != 0u);
                        }
                    }
                    workgroupBarrier();
                    if !done {
                        let first = max(my_first, batch_start);
                        let end = min(my_end, batch_start + BATCH);
                        for (var q = first; q < end; q++) {
                            let j = q - batch_start;
                            let hit = intersect_triangle(
                                ray,
                                batch_p0[j].xyz,
                                batch_p1[j].xyz,
                                batch_p2[j].xyz,
                                t_min,
                                f32_infinity(),
                                batch_cull[j] != 0u,
                            );
                            offer_hit(&best, batch_triangle[j], hit);
                            tested++;
                        }
                    }
                }
            }
            // Final once the hit's slice has been searched: anything at smaller or equal
            // depth starts in a slice no later than it.
            if !done && best.triangle != NO_TRIANGLE && slice_of(config, bounds, mul(best.t, depth_per_t)) <= slice {
                done = true;
                atomicSub(&pending_rays[my_tile], 1u);
            }
        }
    }
    if in_image {
        let pixel = y * camera.width + x;
        hits[pixel] = best;
        triangles_tested[pixel] = tested;
    }
}
