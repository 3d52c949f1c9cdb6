// Enforced Coherence, step 2: after the sort by cell and the cell ranges of the (cell, ray)
// pairs, split crowded cells into work items as Algorithm 1 does: a cell with R rays and T
// triangles gets ceil(R / CHUNK_RAYS) x ceil(T / CHUNK_TRIANGLES) items (chunks of rays
// against ranges of triangles, so no workgroup's loops grow with the scene). `count_items`
// counts per cell; after the scan, `prepare_items` sizes the one-workgroup-per-item dispatch.

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid.wgsl"

// Rays of a chunk (the tracing workgroup's size) and triangles of a range.
const CHUNK_RAYS: u32 = 64u;
const CHUNK_TRIANGLES: u32 = 4096u;

@group(0) @binding(0) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(1) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(2) var<storage, read> ray_cell_ranges: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> item_counts: array<u32>;
@group(0) @binding(4) var<storage, read> item_offsets: array<u32>;
@group(0) @binding(5) var<storage, read_write> item_args: array<u32, 4>;
// [cells], the length of the scan of the item counts.
@group(0) @binding(6) var<storage, read_write> item_len: array<u32>;

fn cell_items(cell: u32) -> u32 {
    let rays = ray_cell_ranges[cell].y - ray_cell_ranges[cell].x;
    let triangles = cell_ranges[cell].y - cell_ranges[cell].x;
    return div_ceil(rays, CHUNK_RAYS) * div_ceil(triangles, CHUNK_TRIANGLES);
}

@compute @workgroup_size(GROUP_SIZE)
fn count_items(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let cell = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if cell == 0u {
        item_len[0] = grid_info.cell_count;
    }
    if cell < grid_info.cell_count {
        item_counts[cell] = cell_items(cell);
    }
}

// item_args: the dispatch (x, y, z), then the item count.
@compute @workgroup_size(1)
fn prepare_items() {
    let last = grid_info.cell_count - 1u;
    let total = item_offsets[last] + cell_items(last);
    let groups = fold_dispatch(total);
    item_args = array<u32, 4>(groups.x, groups.y, groups.z, total);
}
