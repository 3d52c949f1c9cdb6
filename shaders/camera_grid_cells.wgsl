// Camera grid build, the counting sort of the pairs by cell (CPU model:
// `stages::sort_pairs_by_cell`): the emission (`camera_grid_emit.wgsl`) increments the
// per-cell counters, an exclusive scan of the counts gives every cell its first sorted slot,
// and `finish_cells`, one invocation per tile (its cells are contiguous: keys are
// tile-major), writes every cell's range [start, start + count) and the tile's (with one tile
// per tracing group, the group's work items too), counts the non-empty cells and the
// largest, clears the tile's counters for the next frame (the grid's buffers start zeroed),
// and flags the frame when a tile holds more than `config.stable_tile_pairs` pairs: by giving
// the stable sort the frame's pairs to sort (`finish_depth_extent` set it to 0 and sized
// the scatter) where the frame records it, else by the `OVERFLOW_UNSORTED` word, and the
// frame is redone with the sort (recorded in every later frame, as grown capacities stay:
// the sort's 13-17 dispatches cost 0.4-0.6 ms even at length 0); `scatter_pairs` then puts
// each pair's triangle at its cell's start plus its rank, or, in a frame that sorted, copies
// the stably sorted ones.
//
// Why the flag: a tile longer than one run (`config.work_item_pairs`) is traced in runs that
// cut its cells, so which of a cut cell's triangles fall in which run, and with it each run's
// early exit and test count (the heat AOV), would follow the emission's scheduling. In such a
// frame the stable radix sort orders each cell by triangle id, as the CPU model does. Grids
// whose consumers never depend on the order (light grids: any-hit) set the limit to u32::MAX.

#import "shared/camera_grid.wgsl"

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> pair_len: array<u32>;
// Per cell key: its pairs (counted by the emission; cleared here for the next frame).
@group(0) @binding(2) var<storage, read_write> cell_counts: array<u32>;
// Exclusive scan of `cell_counts`.
@group(0) @binding(3) var<storage, read> cell_starts: array<u32>;
// Per cell key: [start, end) into the sorted pairs.
@group(0) @binding(4) var<storage, read_write> cell_ranges: array<vec2<u32>>;
// Per tile (tile_y * tiles_x + tile_x): [start, end) into the sorted pairs.
@group(0) @binding(5) var<storage, read_write> tile_ranges: array<vec2<u32>>;
@group(0) @binding(6) var<storage, read_write> counters: array<atomic<u32>>;
// Word 0: pairs the stable sort sorts (0 unless a tile is crowded).
@group(0) @binding(7) var<storage, read_write> stable_sort: array<atomic<u32>>;
// The emission's pairs in pair order (stably sorted in place in a flagged frame).
@group(0) @binding(8) var<storage, read> emitted_keys: array<u32>;
@group(0) @binding(9) var<storage, read> emitted_triangles: array<u32>;
@group(0) @binding(10) var<storage, read> emitted_ranks: array<u32>;
// The pairs' triangles sorted by cell key (`cell_ranges` gives each cell's).
@group(0) @binding(12) var<storage, read_write> pair_triangles: array<u32>;
// Per tile group: its work items (`camera_grid_work_items.wgsl`), written here when a group
// is one tile.
@group(0) @binding(14) var<storage, read_write> group_items: array<u32>;
@group(0) @binding(15) var<storage, read_write> overflow: array<atomic<u32>>;
// Every tile (column, row) once, those with pairs from the front and the others (all misses)
// from the back, each part in no fixed order, and the two counts (reset by `begin_frame`): per-pixel
// passes after the trace treat the parts apart.
@group(0) @binding(16) var<storage, read_write> tile_lists: array<vec2<u32>>;
@group(0) @binding(17) var<storage, read_write> tile_list_lens: array<atomic<u32>>;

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
        cell_counts[cell] = 0u;
        non_empty += select(0u, 1u, count > 0u);
        largest = max(largest, count);
    }
    tile_ranges[tile] = range;
    if config.list_tiles != 0u {
        // Listed by column and row: their readers then divide by nothing.
        let column_row = vec2<u32>(tile % config.tiles_x, tile / config.tiles_x);
        if range.y > range.x {
            tile_lists[atomicAdd(&tile_list_lens[LISTED_OCCUPIED_TILES], 1u)] = column_row;
        } else {
            tile_lists[config.tiles_x * config.tiles_y - 1u - atomicAdd(&tile_list_lens[LISTED_EMPTY_TILES], 1u)] = column_row;
        }
    }
    // One tile per group: the group's longest tile is this one, so its work items are
    // counted here rather than by `count_work_items`, one pass over the tiles fewer.
    if config.tiles_per_group == 1u {
        group_items[tile] = group_work_items(config, range.y - range.x);
    }
    // One atomic of each kind per tile with pairs, not per cell.
    if non_empty > 0u {
        atomicAdd(&counters[COUNTER_NON_EMPTY_CELLS], non_empty);
        atomicMax(&counters[COUNTER_LARGEST_CELL], largest);
    }
    if range.y - range.x > config.stable_tile_pairs {
        if config.stable_sort_recorded != 0u {
            atomicStore(&stable_sort[0], pair_len[0]);
        } else {
            atomicStore(&overflow[OVERFLOW_UNSORTED], 1u);
        }
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn scatter_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let pair = global_index(lid, wid, nwg);
    if pair >= pair_len[0] {
        return;
    }
    var slot = pair;
    // A crowded tile has more than one pair: a sorted frame's length is not 0.
    if atomicLoad(&stable_sort[0]) == 0u {
        slot = cell_starts[emitted_keys[pair]] + emitted_ranks[pair];
    }
    pair_triangles[slot] = emitted_triangles[pair];
}
