// Uniform grid build, phase 3 (CPU mirror: `uniform_grid::cpu`): after the sort by cell,
// `clear_cells` empties every cell and `find_cell_ranges` marks where each cell's run of
// sorted pairs starts and ends (boundary detection) and where the rejected candidates
// begin, which is the number of (cell, triangle) pairs. The enforced-coherence tracer uses
// the same kernels for its sorted (cell, ray) pairs.

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid.wgsl"

@group(0) @binding(0) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(1) var<storage, read> pair_len: array<u32>;
@group(0) @binding(2) var<storage, read> pair_keys: array<u32>;
// Per cell: [start, end) into the sorted pairs.
@group(0) @binding(3) var<storage, read_write> cell_ranges: array<vec2<u32>>;
// [pairs that are not rejected candidates]
@group(0) @binding(4) var<storage, read_write> valid_pairs: array<u32>;

@compute @workgroup_size(GROUP_SIZE)
fn clear_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    let cell = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if cell == 0u {
        valid_pairs[0] = pair_len[0];
    }
    if cell < grid.cell_count {
        cell_ranges[cell] = vec2<u32>(0u, 0u);
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn find_cell_ranges(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    let i = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    let n = pair_len[0];
    if i >= n {
        return;
    }
    let key = pair_keys[i];
    let starts = i == 0u || pair_keys[i - 1u] != key;
    if key >= grid.cell_count {
        if starts {
            valid_pairs[0] = i;
        }
        return;
    }
    if starts {
        cell_ranges[key].x = i;
    }
    if i + 1u == n || pair_keys[i + 1u] != key {
        cell_ranges[key].y = i + 1u;
    }
}
