// Uniform grid build, phase 1 (after Kalojanov & Slusallek; CPU mirror:
// `uniform_grid::cpu`): `resolve` shapes about lambda x N cells to the scene box the triangle
// setup reduced, `count_candidates` counts the cells of each triangle's widened bounding box
// (each is then tested for overlap by the emit phase).

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid.wgsl"
#import "shared/intersect.wgsl"

struct UniformGridParams {
    triangle_count: u32,
    // Cells wanted (lambda x N, at least 1) and the most the buffers hold.
    target_cells: u32,
    max_cells: u32,
    // Cells per axis when non-zero (a fixed n^3 grid), else from the density.
    fixed_resolution: u32,
    max_axis_cells: u32,
    pair_capacity: u32,
    contraction_guard: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: UniformGridParams;
@group(0) @binding(1) var<storage, read> scene_bounds: array<u32, 6>;
@group(0) @binding(2) var<storage, read_write> grid_out: UniformGridInfo;
@group(0) @binding(3) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(4) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(5) var<storage, read> triangle_bounds: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> candidate_counts: array<u32>;
// The candidates' total as 64 bits (low, high): the scan's u32 total could wrap.
@group(0) @binding(7) var<storage, read_write> candidate_sum: array<atomic<u32>, 2>;

fn key_to_f32(key: u32) -> f32 {
    return bitcast<f32>(select(~key, key & 0x7fffffffu, (key & 0x80000000u) != 0u));
}

@compute @workgroup_size(1)
fn resolve() {
    contraction_guard = params.contraction_guard;
    var lo = vec3<f32>(key_to_f32(scene_bounds[0]), key_to_f32(scene_bounds[1]), key_to_f32(scene_bounds[2]));
    var hi = vec3<f32>(key_to_f32(scene_bounds[3]), key_to_f32(scene_bounds[4]), key_to_f32(scene_bounds[5]));
    // No hittable triangle: a one-cell grid anywhere.
    if !all(lo <= hi) {
        lo = vec3<f32>(0.0);
        hi = vec3<f32>(0.0);
    }
    let extent = hi - lo;
    let max_extent = max(max(extent.x, extent.y), extent.z);
    let magnitude = max(max(max(abs(lo.x), abs(lo.y)), max(abs(lo.z), abs(hi.x))), max(abs(hi.y), abs(hi.z)));
    // The padding keeps every triangle strictly inside and gives flat axes a width.
    let pad = max(max(max_extent * (1.0 / 1024.0), magnitude * (1.0 / 65536.0)), 1e-20);
    let origin = lo - vec3<f32>(pad);
    let size = extent + vec3<f32>(2.0 * pad);
    var dims = vec3<u32>(params.fixed_resolution);
    if params.fixed_resolution == 0u {
        // Cells of equal size s on the axes wider than one cell, lambda x N in all; an axis
        // narrower than a cell gets one and the others share the count (flat scenes).
        var wide = vec3<bool>(true);
        var per_unit = 0.0;
        let log_size = log2(size);
        let log_target = log2(f32(params.target_cells));
        for (var iteration = 0u; iteration < 3u; iteration++) {
            let k = f32(u32(wide.x) + u32(wide.y) + u32(wide.z));
            if k == 0.0 {
                break;
            }
            let log_volume = select(0.0, log_size.x, wide.x) + select(0.0, log_size.y, wide.y) + select(0.0, log_size.z, wide.z);
            per_unit = exp2((log_target - log_volume) / k);
            let narrow = wide & (size * per_unit < vec3<f32>(1.0));
            if !any(narrow) {
                break;
            }
            wide = wide & !narrow;
        }
        let wanted = floor(size * per_unit);
        dims = vec3<u32>(max(min(wanted, vec3<f32>(f32(params.max_axis_cells))), vec3<f32>(1.0)));
        dims = select(vec3<u32>(1u), dims, wide);
    }
    dims = min(max(dims, vec3<u32>(1u)), vec3<u32>(params.max_axis_cells));
    // Never more cells than the buffers hold: halve the largest axis.
    for (var i = 0u; i < 64u && dims.x * dims.y * dims.z > params.max_cells; i++) {
        if dims.x >= dims.y && dims.x >= dims.z {
            dims.x = max(dims.x / 2u, 1u);
        } else if dims.y >= dims.z {
            dims.y = max(dims.y / 2u, 1u);
        } else {
            dims.z = max(dims.z / 2u, 1u);
        }
    }
    let cell_size = size / vec3<f32>(dims);
    var out: UniformGridInfo;
    out.origin = origin;
    out.cell_count = dims.x * dims.y * dims.z;
    out.cell_size = cell_size;
    out.triangle_count = params.triangle_count;
    out.inv_cell_size = vec3<f32>(1.0) / cell_size;
    out.margin_abs = magnitude * (1.0 / 524288.0);
    out.dims = dims;
    out.invalid_key = 0xffffffffu >> countLeadingZeros(params.max_cells);
    grid_out = out;
    atomicStore(&candidate_sum[0], 0u);
    atomicStore(&candidate_sum[1], 0u);
}

@compute @workgroup_size(GROUP_SIZE)
fn count_candidates(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    let i = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if i >= params.triangle_count {
        return;
    }
    if (triangle_flags[i] & TRIANGLE_VALID) == 0u {
        candidate_counts[i] = 0u;
        return;
    }
    let margin = cell_margin(grid);
    let c0 = cell_of(grid, triangle_bounds[2u * i].xyz - margin);
    let c1 = cell_of(grid, triangle_bounds[2u * i + 1u].xyz + margin);
    let span = c1 - c0 + vec3<u32>(1u);
    let count = span.x * span.y * span.z;
    candidate_counts[i] = count;
    let old = atomicAdd(&candidate_sum[0], count);
    if old + count < old {
        atomicAdd(&candidate_sum[1], 1u);
    }
}
