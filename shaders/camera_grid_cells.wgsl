// Camera grid build, cell ranges (CPU model: `stages::find_cell_ranges`): `clear_cells`
// empties every cell, `find_cell_ranges` marks where each cell's run of sorted pairs starts
// and ends (boundary detection), and so does each tile's run of pairs (its cells are
// contiguous: keys are tile-major), `cell_stats` counts non-empty cells and the largest cell.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> pair_len: array<u32>;
@group(0) @binding(2) var<storage, read> pair_keys: array<u32>;
// Per cell key: [start, end) into the sorted pairs.
@group(0) @binding(3) var<storage, read_write> cell_ranges: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read_write> counters: array<atomic<u32>>;
// Per tile (tile_y * tiles_x + tile_x): [start, end) into the sorted pairs.
@group(0) @binding(5) var<storage, read_write> tile_ranges: array<vec2<u32>>;

fn global_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
}

@compute @workgroup_size(GROUP_SIZE)
fn clear_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let cell = global_index(lid, wid, nwg);
    if cell < config.cell_count {
        cell_ranges[cell] = vec2<u32>(0u, 0u);
    }
    // cell_count >= tile count.
    if cell < config.tiles_x * config.tiles_y {
        tile_ranges[cell] = vec2<u32>(0u, 0u);
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn find_cell_ranges(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = global_index(lid, wid, nwg);
    let n = pair_len[0];
    if i >= n {
        return;
    }
    let key = pair_keys[i];
    if i == 0u || pair_keys[i - 1u] != key {
        cell_ranges[key].x = i;
    }
    if i + 1u == n || pair_keys[i + 1u] != key {
        cell_ranges[key].y = i + 1u;
    }
    let tile = key / config.slices;
    if i == 0u || pair_keys[i - 1u] / config.slices != tile {
        tile_ranges[tile].x = i;
    }
    if i + 1u == n || pair_keys[i + 1u] / config.slices != tile {
        tile_ranges[tile].y = i + 1u;
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn cell_stats(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let cell = global_index(lid, wid, nwg);
    if cell >= config.cell_count {
        return;
    }
    let range = cell_ranges[cell];
    if range.y > range.x {
        atomicAdd(&counters[COUNTER_NON_EMPTY_CELLS], 1u);
        atomicMax(&counters[COUNTER_LARGEST_CELL], range.y - range.x);
    }
}
