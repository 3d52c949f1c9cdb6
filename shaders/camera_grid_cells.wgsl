// Camera grid build, the counting sort of the pairs by cell (CPU model:
// `stages::sort_pairs_by_cell`): `clear_cells` zeroes the per-cell counters that
// `count_cells` (`camera_grid_bin.wgsl`) increments, an exclusive scan of the counts gives
// every cell its first sorted slot, and `finish_cells`, one invocation per tile (its cells are
// contiguous: keys are tile-major), writes every cell's range [start, start + count), sets
// the cell's counter to its start (the cursor `camera_grid_emit.wgsl` places pairs at), writes
// the tile's range, counts the non-empty cells and the largest, and flags the frame when a tile
// holds more than `config.stable_tile_pairs` pairs; `prepare_stable_sort` then sizes the
// stable path, which runs only in flagged frames (0 workgroups and 0 elements in the others):
// the scan of the pair counts, the emission in pair order, the stable radix sort and
// `copy_sorted_pairs`.
//
// Why the flag: a tile longer than one run (`config.work_item_pairs`) is traced in runs that
// cut its cells, so which of a cut cell's triangles fall in which run, and with it each run's
// early exit and test count (the heat AOV), would follow the placement's scheduling. In such a
// frame the stable radix sort orders each cell by triangle id, as the CPU model does. Grids
// whose consumers never depend on the order (light grids: any-hit) set the limit to u32::MAX.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"

// Words of `stable_sort`.
const STABLE_SORT_LEN: u32 = 0u;
const STABLE_SORT_NEEDED: u32 = 1u;

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> pair_len: array<u32>;
// Per cell key: its pairs (counted by `count_cells`), then the cell's placement cursor.
@group(0) @binding(2) var<storage, read_write> cell_counts: array<u32>;
// Exclusive scan of `cell_counts`.
@group(0) @binding(3) var<storage, read> cell_starts: array<u32>;
// Per cell key: [start, end) into the sorted pairs.
@group(0) @binding(4) var<storage, read_write> cell_ranges: array<vec2<u32>>;
// Per tile (tile_y * tiles_x + tile_x): [start, end) into the sorted pairs.
@group(0) @binding(5) var<storage, read_write> tile_ranges: array<vec2<u32>>;
@group(0) @binding(6) var<storage, read_write> counters: array<atomic<u32>>;
// Word 0: pairs the stable sort sorts (0 unless needed); word 1: 1 when it is needed.
@group(0) @binding(7) var<storage, read_write> stable_sort: array<atomic<u32>>;
// The emission's pairs in pair order, stably sorted in place (flagged frames only).
@group(0) @binding(8) var<storage, read> emitted_keys: array<u32>;
@group(0) @binding(9) var<storage, read> emitted_triangles: array<u32>;
// Word 0: triangles whose pair counts the stable path scans (0 unless needed).
@group(0) @binding(10) var<storage, read_write> stable_scan_len: array<u32>;
// The pairs sorted by cell key.
@group(0) @binding(11) var<storage, read_write> pair_keys: array<u32>;
@group(0) @binding(12) var<storage, read_write> pair_triangles: array<u32>;
@group(0) @binding(13) var<storage, read> triangle_len: array<u32>;
@group(0) @binding(14) var<storage, read_write> dispatch_args: array<u32>;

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
        cell_counts[cell] = 0u;
    }
    if cell == 0u {
        atomicStore(&stable_sort[STABLE_SORT_NEEDED], 0u);
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn finish_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = global_index(lid, wid, nwg);
    if tile >= config.tiles_x * config.tiles_y {
        return;
    }
    let first = tile * config.slices;
    var non_empty = 0u;
    var largest = 0u;
    // Keys are tile-major: the tile's pairs run from its first cell's start to its last's end.
    var range = vec2<u32>(cell_starts[first], 0u);
    for (var cell = first; cell < first + config.slices; cell++) {
        let count = cell_counts[cell];
        let start = cell_starts[cell];
        range.y = start + count;
        cell_ranges[cell] = vec2<u32>(start, range.y);
        cell_counts[cell] = start;
        non_empty += select(0u, 1u, count > 0u);
        largest = max(largest, count);
    }
    tile_ranges[tile] = range;
    // One atomic of each kind per tile with pairs, not per cell.
    if non_empty > 0u {
        atomicAdd(&counters[COUNTER_NON_EMPTY_CELLS], non_empty);
        atomicMax(&counters[COUNTER_LARGEST_CELL], largest);
    }
    if range.y - range.x > config.stable_tile_pairs {
        atomicStore(&stable_sort[STABLE_SORT_NEEDED], 1u);
    }
}

// Sizes the stable path: the pair-count scan, the emission and copy dispatches and the sort,
// all empty unless `finish_cells` flagged the frame.
@compute @workgroup_size(1)
fn prepare_stable_sort() {
    let needed = atomicLoad(&stable_sort[STABLE_SORT_NEEDED]) != 0u;
    let pairs = select(0u, pair_len[0], needed);
    atomicStore(&stable_sort[STABLE_SORT_LEN], pairs);
    stable_scan_len[0] = select(0u, triangle_len[0], needed);
    let args = fold_dispatch(div_ceil(pairs, GROUP_SIZE));
    dispatch_args[DISPATCH_PER_PAIR] = args.x;
    dispatch_args[DISPATCH_PER_PAIR + 1u] = args.y;
    dispatch_args[DISPATCH_PER_PAIR + 2u] = args.z;
}

// The stable path's last step: the sorted pairs into the grid's pair buffers.
@compute @workgroup_size(GROUP_SIZE)
fn copy_sorted_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let pair = global_index(lid, wid, nwg);
    if pair >= atomicLoad(&stable_sort[STABLE_SORT_LEN]) {
        return;
    }
    pair_keys[pair] = emitted_keys[pair];
    pair_triangles[pair] = emitted_triangles[pair];
}
