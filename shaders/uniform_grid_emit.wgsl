// Uniform grid build, phase 2 (CPU mirror: `uniform_grid::cpu`): `prepare_emit` checks the
// candidate total against the capacity and sizes the dispatches; `emit_pairs` runs one
// invocation per candidate (a cell of a triangle's widened bounding box; its triangle by
// binary search in the scanned counts) and keys it by its cell when the triangle overlaps
// the widened cell box, else by `invalid_key`, which sorts after every cell.

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid.wgsl"
#import "shared/triangle_corners.wgsl"

struct UniformGridParams {
    triangle_count: u32,
    target_cells: u32,
    max_cells: u32,
    fixed_resolution: u32,
    max_axis_cells: u32,
    pair_capacity: u32,
    contraction_guard: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: UniformGridParams;
@group(0) @binding(1) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(2) var<storage, read> candidate_counts: array<u32>;
@group(0) @binding(3) var<storage, read> candidate_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> candidate_sum: array<u32, 2>;
// [candidates to emit and sort]
@group(0) @binding(5) var<storage, read_write> pair_len: array<u32>;
// Workgroups: emit and cell ranges (per candidate), then clearing (per cell).
@group(0) @binding(6) var<storage, read_write> dispatch_args: array<u32, 6>;
// The candidate count a build needed beyond capacity (u32::MAX past 2^32); sticky.
@group(0) @binding(7) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(8) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> pair_keys: array<u32>;
@group(0) @binding(10) var<storage, read_write> pair_triangles: array<u32>;

@compute @workgroup_size(1)
fn prepare_emit() {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    var total = candidate_sum[0];
    if candidate_sum[1] != 0u {
        total = 0xffffffffu;
    }
    var len = total;
    if total > params.pair_capacity {
        overflow[0] = max(overflow[0], total);
        len = 0u;
    }
    pair_len[0] = len;
    let pairs = fold_dispatch(div_ceil(len, GROUP_SIZE));
    let cells = fold_dispatch(div_ceil(grid.cell_count, GROUP_SIZE));
    dispatch_args = array<u32, 6>(pairs.x, pairs.y, pairs.z, cells.x, cells.y, cells.z);
}

@compute @workgroup_size(GROUP_SIZE)
fn emit_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    contraction_guard = params.contraction_guard;
    let pair = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if pair >= pair_len[0] {
        return;
    }
    // The last triangle whose first slot is <= pair (triangles with no candidates share
    // their successor's offset).
    var lo = 0u;
    var hi = params.triangle_count;
    while hi - lo > 1u {
        let mid = lo + (hi - lo) / 2u;
        if candidate_offsets[mid] <= pair {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let triangle = lo;
    let a = triangle_corner(triangle, 0u).xyz;
    let b = triangle_corner(triangle, 1u).xyz;
    let c = triangle_corner(triangle, 2u).xyz;
    let margin = cell_margin(grid);
    let c0 = cell_of(grid, min(min(a, b), c) - margin);
    let c1 = cell_of(grid, max(max(a, b), c) + margin);
    let span = c1 - c0 + vec3<u32>(1u);
    let local = pair - candidate_offsets[triangle];
    let cell = c0 + vec3<u32>(local % span.x, (local / span.x) % span.y, local / (span.x * span.y));
    let box_lo = cell_min_corner(grid, cell);
    let half = grid.cell_size * 0.5 + margin;
    let centre = box_lo + grid.cell_size * 0.5;
    var key = grid.invalid_key;
    if triangle_overlaps_box(a, b, c, centre, half) {
        key = linear_cell(grid, cell);
    }
    pair_keys[pair] = key;
    pair_triangles[pair] = triangle;
}
