// Camera grid build, emission (CPU model: `stages::emit_pairs`): one invocation per pair finds
// its triangle by binary search of the pair index in the scanned counts, so a triangle that
// covers thousands of cells is spread over thousands of invocations. Each triangle's pairs
// come out in tile row, tile column order, one per tile in its first slice, as on the CPU.

#import "shared/dispatch.wgsl"
#import "shared/camera_grid.wgsl"

@group(0) @binding(0) var<uniform> config: GridConfig;
@group(0) @binding(1) var<storage, read> triangle_len: array<u32>;
@group(0) @binding(2) var<storage, read> pair_len: array<u32>;
@group(0) @binding(3) var<storage, read> pair_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> spans: array<GpuCellSpan>;
@group(0) @binding(5) var<storage, read_write> pair_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> pair_triangles: array<u32>;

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
    pair_keys[pair] = cell_key(config, tile_x, tile_y, span.slice0);
    pair_triangles[pair] = triangle;
}
