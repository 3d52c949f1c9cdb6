// Enforced Coherence (the paper's Algorithm 3), step 1: enumerate each ray's cells into
// (cell, ray) pairs. `count_cells` runs the 3D-DDA of each ray through the grid and counts
// the cells it crosses (and resets the ray's reduction words); after the exclusive scan of
// the counts, `prepare_pairs` checks the total against the capacity and `emit_cells` runs the
// same walk again, writing the pairs. A walk crosses at most dims.x + dims.y + dims.z cells,
// so each invocation's loop is bounded by the grid, never by the scene.

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid_trace.wgsl"
#import "shared/triangle_corners.wgsl"

struct EcParams {
    // Rays the tracer holds: a batch's count is clamped to it.
    ray_capacity: u32,
    // 0: closest t, 1: lowest id at that t, 2: any hit.
    mode: u32,
    // The face of single-sided triangles the test ignores (CULL_*).
    culled_face: u32,
    contraction_guard: u32,
    pair_capacity: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: EcParams;
@group(0) @binding(1) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(2) var<storage, read> rays: array<Ray>;
@group(0) @binding(3) var<storage, read_write> ray_cell_counts: array<u32>;
@group(0) @binding(4) var<storage, read> ray_cell_offsets: array<u32>;
@group(0) @binding(5) var<storage, read_write> best_keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> best_ids: array<u32>;
@group(0) @binding(7) var<storage, read_write> pair_len: array<u32>;
// Workgroups over the pairs (cell ranges).
@group(0) @binding(8) var<storage, read_write> dispatch_args: array<u32, 3>;
@group(0) @binding(9) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(10) var<storage, read_write> pair_cells: array<u32>;
@group(0) @binding(11) var<storage, read_write> pair_rays: array<u32>;
// Declared for `shared/uniform_grid_trace.wgsl`; no kernel here tests triangles.
@group(0) @binding(12) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read> triangle_flags: array<u32>;
// Word 0: the batch's rays (written by the caller or by the stage that made them).
@group(0) @binding(15) var<storage, read> ray_count: array<u32>;
// The batch's rays, at most the capacity, as every later kernel and the scan read them.
@group(0) @binding(16) var<storage, read_write> ray_len: array<u32>;
// Workgroups over the batch's rays.
@group(0) @binding(17) var<storage, read_write> ray_args: array<u32, 3>;

// The cells a walk may cross: each step leaves one cell along one axis.
fn max_walk_cells(grid: UniformGridInfo) -> u32 {
    return grid.dims.x + grid.dims.y + grid.dims.z + 1u;
}

// Walks ray `r` through the grid from its entry to its exit (or t_max); writes its cells
// from `base` when `emit`, and returns how many it crossed.
fn walk_cells(grid: UniformGridInfo, r: u32, emit: bool, base: u32) -> u32 {
    let ray = rays[r];
    let span = clip_to_grid(grid, ray);
    if !(span.x <= span.y) {
        return 0u;
    }
    var cell = cell_of(grid, ray.origin + ray.direction * span.x);
    var exits = cell_exits(grid, ray, cell);
    var n = 0u;
    let limit = max_walk_cells(grid);
    for (var step = 0u; step < limit; step++) {
        if emit {
            pair_cells[base + n] = linear_cell(grid, cell);
            pair_rays[base + n] = r;
        }
        n += 1u;
        let t_exit = min(min(exits.x, exits.y), exits.z);
        if t_exit >= span.y {
            break;
        }
        var axis = 2u;
        if exits.x <= exits.y && exits.x <= exits.z {
            axis = 0u;
        } else if exits.y <= exits.z {
            axis = 1u;
        }
        if ray.direction[axis] > 0.0 {
            if cell[axis] + 1u >= grid.dims[axis] {
                break;
            }
            cell[axis] += 1u;
        } else {
            if cell[axis] == 0u {
                break;
            }
            cell[axis] -= 1u;
        }
        exits[axis] = cell_exit(grid, ray, cell, axis);
    }
    return n;
}

// The batch's count and the dispatches over its rays, from the count on the GPU.
@compute @workgroup_size(1)
fn begin_batch() {
    let n = min(ray_count[0], params.ray_capacity);
    ray_len[0] = n;
    let groups = fold_dispatch(div_ceil(n, GROUP_SIZE));
    ray_args = array<u32, 3>(groups.x, groups.y, groups.z);
}

@compute @workgroup_size(GROUP_SIZE)
fn count_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    contraction_guard = params.contraction_guard;
    let r = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if r >= ray_len[0] {
        return;
    }
    ray_cell_counts[r] = walk_cells(grid, r, false, 0u);
    best_keys[r] = 0xffffffffu;
    best_ids[r] = NO_TRIANGLE;
}

@compute @workgroup_size(1)
fn prepare_pairs() {
    var total = 0u;
    let rays = ray_len[0];
    if rays > 0u {
        let last = rays - 1u;
        total = ray_cell_offsets[last] + ray_cell_counts[last];
    }
    var len = total;
    if total > params.pair_capacity {
        overflow[0] = max(overflow[0], total);
        len = 0u;
    }
    pair_len[0] = len;
    let groups = fold_dispatch(div_ceil(len, GROUP_SIZE));
    dispatch_args = array<u32, 3>(groups.x, groups.y, groups.z);
}

@compute @workgroup_size(GROUP_SIZE)
fn emit_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let grid = grid_info;
    contraction_guard = params.contraction_guard;
    let r = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if r >= ray_len[0] || pair_len[0] == 0u {
        return;
    }
    walk_cells(grid, r, true, ray_cell_offsets[r]);
}
