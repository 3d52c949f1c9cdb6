// Camera grid build, emission: the counting sort's placement (CPU model:
// `stages::sort_pairs_by_cell`) and, in frames that sort stably, the emission in pair order
// (`stages::emit_pairs`).
//
// `place_pairs` (one invocation per triangle, its first chunk of `config.chunk_tiles` tiles)
// and `place_rest_pairs` (one per listed further chunk, `camera_grid_bin.wgsl`) walk a
// triangle's tiles in tile row, tile column order, one pair per tile in its first slice, and
// put each pair at its cell's cursor (`finish_cells` set it to the cell's start), taken with
// an atomic add: ranks follow scheduling, so a cell's triangles are placed in no fixed order,
// and every consumer's result must not depend on it.
//
// In a frame with a tile longer than one trace run (`camera_grid_cells.wgsl`) they place
// nothing: `emit_pairs` (one invocation per pair, which finds its triangle by binary search of
// the pair index in the scanned pair counts, so a triangle that covers thousands of cells is
// spread over thousands of invocations) writes every triangle's pairs from its offset on,
// and the stable sort orders them by cell with ids ascending, as the CPU model.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"

// Words of `stable_sort` (`camera_grid_cells.wgsl`).
const STABLE_SORT_LEN: u32 = 0u;
const STABLE_SORT_NEEDED: u32 = 1u;

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> triangle_len: array<u32>;
@group(0) @binding(2) var<storage, read> stable_sort: array<u32>;
@group(0) @binding(3) var<storage, read> pair_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> spans: array<GpuCellSpan>;
@group(0) @binding(5) var<storage, read_write> emitted_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> emitted_triangles: array<u32>;
// Per triangle: its pairs (0: culled).
@group(0) @binding(7) var<storage, read> pair_counts: array<u32>;
// Per cell key: the next free slot of the cell (set to its start by `finish_cells`).
@group(0) @binding(8) var<storage, read_write> cell_cursors: array<atomic<u32>>;
// Word 0: pairs of the frame (0 after an overflow).
@group(0) @binding(9) var<storage, read> pair_len: array<u32>;
@group(0) @binding(10) var<storage, read> rest_len: array<u32>;
@group(0) @binding(11) var<storage, read> rest_chunks: array<vec2<u32>>;
// The pairs sorted by cell key.
@group(0) @binding(12) var<storage, read_write> pair_keys: array<u32>;
@group(0) @binding(13) var<storage, read_write> pair_triangles: array<u32>;

// Places tiles [tiles.x, tiles.y) of `triangle`'s span at their cells' cursors.
fn place_tiles(triangle: u32, tiles: vec2<u32>) {
    let span = spans[triangle];
    for (var tile = tiles.x; tile < tiles.y; tile++) {
        let key = span_cell_key(config, span, tile);
        let slot = atomicAdd(&cell_cursors[key], 1u);
        pair_keys[slot] = key;
        pair_triangles[slot] = triangle;
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn place_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let triangle = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if triangle >= triangle_len[0] || pair_len[0] == 0u || stable_sort[STABLE_SORT_NEEDED] != 0u {
        return;
    }
    let count = pair_counts[triangle];
    if count != 0u {
        place_tiles(triangle, chunk_tiles(config, count, 0u));
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn place_rest_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let entry = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if entry >= rest_len[0] || stable_sort[STABLE_SORT_NEEDED] != 0u {
        return;
    }
    let chunk = rest_chunks[entry];
    place_tiles(chunk.x, chunk_tiles(config, pair_counts[chunk.x], chunk.y));
}

@compute @workgroup_size(GROUP_SIZE)
fn emit_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let pair = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if pair >= stable_sort[STABLE_SORT_LEN] {
        return;
    }
    // The last triangle whose first slot is <= pair: triangles emitting nothing share their
    // successor's offset, which is larger than any of the emitting triangle's slots.
    var lo = 0u;
    var hi = triangle_len[0];
    while hi - lo > 1u {
        let mid = lo + (hi - lo) / 2u;
        if pair_offsets[mid] <= pair {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let triangle = lo;
    emitted_keys[pair] = span_cell_key(config, spans[triangle], pair - pair_offsets[triangle]);
    emitted_triangles[pair] = triangle;
}
