// Camera grid build, emission (CPU model: `stages::emit_pairs`): one invocation per pair finds
// its triangle by binary search of the pair index in the scanned counts, so a triangle that
// covers thousands of cells is spread over thousands of invocations. Each triangle's pairs
// come out in tile row, tile column order, one per tile in its first slice, as on the CPU.
// Each pair also takes its rank in its cell from the cell's counter (the counting sort's
// histogram, `camera_grid_cells.wgsl`): ranks follow scheduling, so a cell's triangles are
// placed in no fixed order, and every consumer's result must not depend on it.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> triangle_len: array<u32>;
@group(0) @binding(2) var<storage, read> pair_len: array<u32>;
@group(0) @binding(3) var<storage, read> pair_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> spans: array<GpuCellSpan>;
@group(0) @binding(5) var<storage, read_write> emitted_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> emitted_triangles: array<u32>;
// Per pair: its place among its cell's pairs.
@group(0) @binding(7) var<storage, read_write> emitted_ranks: array<u32>;
// Per cell key: pairs so far (cleared by `clear_cells`).
@group(0) @binding(8) var<storage, read_write> cell_counts: array<atomic<u32>>;

@compute @workgroup_size(GROUP_SIZE)
fn emit_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let pair = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if pair >= pair_len[0] {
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
    let span = spans[triangle];
    let tile = pair - pair_offsets[triangle];
    let column_count = span.tile_x1 - span.tile_x0 + 1u;
    let tile_x = span.tile_x0 + tile % column_count;
    let tile_y = span.tile_y0 + tile / column_count;
    let key = cell_key(config, tile_x, tile_y, span.slice0);
    emitted_keys[pair] = key;
    emitted_triangles[pair] = triangle;
    emitted_ranks[pair] = atomicAdd(&cell_counts[key], 1u);
}
