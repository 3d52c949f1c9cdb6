// Independent Voxel Walk (the paper's Algorithm 2) over the uniform grid: per ray a 3D-DDA
// (Amanatides & Woo) from its entry into the grid, testing each cell's triangles and
// stopping once the closest hit lies inside the current cell (any-hit: at the first hit).
// One invocation takes at most `STEP_BUDGET` steps (a triangle test or a cell step), then saves
// the walk (cell, position in its triangle list, best hit) and appends the ray to the next
// round's list, which the next indirect dispatch continues: lavapipe ends every loop after
// 65535 iterations per invocation, so the work of one invocation is bounded by design.
// The result of a ray does not depend on the order rays are appended in.

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid_trace.wgsl"
#import "shared/triangle_corners.wgsl"

struct IvwParams {
    any_hit: u32,
    // The face of single-sided triangles the test ignores (CULL_*).
    culled_face: u32,
    contraction_guard: u32,
    _pad0: u32,
}

// `IvwTracer`'s step budget, compiled in (not a uniform: see
// `tests/common/uniform_branches.rs`).
override STEP_BUDGET: u32 = 1u;

// A paused walk: the current cell, the next entry of its triangle list, the best hit so far.
struct WalkState {
    cell: vec3<u32>,
    cursor: u32,
    best: RayHit,
}

@group(0) @binding(0) var<uniform> params: IvwParams;
@group(0) @binding(1) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(2) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> pair_triangles: array<u32>;
@group(0) @binding(4) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(15) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(6) var<storage, read> rays: array<Ray>;
@group(0) @binding(7) var<storage, read_write> states: array<WalkState>;
@group(0) @binding(8) var<storage, read_write> hits: array<RayHitWords>;
@group(0) @binding(9) var<storage, read> active_in: array<u32>;
@group(0) @binding(10) var<storage, read> count_in: array<u32>;
@group(0) @binding(11) var<storage, read_write> active_out: array<u32>;
@group(0) @binding(12) var<storage, read_write> count_out: array<atomic<u32>>;
@group(0) @binding(13) var<storage, read_write> round_args: array<u32, 3>;
// Word 0: the rays of the batch (written on the GPU by the stage that made them, or by the
// caller), at most the length of `states`.
@group(0) @binding(14) var<storage, read> ray_count: array<u32>;

fn batch_size() -> u32 {
    return min(ray_count[0], arrayLength(&states));
}

// Sizes the start dispatch from the batch's count and zeroes the first round's list.
@compute @workgroup_size(1)
fn begin_walks() {
    let groups = fold_dispatch(div_ceil(batch_size(), GROUP_SIZE));
    round_args = array<u32, 3>(groups.x, groups.y, groups.z);
    atomicStore(&count_out[0], 0u);
}

// Clips each ray to the grid: a ray that misses the grid box is a miss, the others start a
// walk in the cell where they enter and join the first round.
@compute @workgroup_size(GROUP_SIZE)
fn start_walks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    contraction_guard = params.contraction_guard;
    let r = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if r >= batch_size() {
        return;
    }
    let ray = rays[r];
    let span = clip_to_grid(grid, ray);
    if !(span.x <= span.y) {
        hits[r] = ray_hit_words(ray_miss());
        return;
    }
    let cell = cell_of(grid, ray.origin + ray.direction * span.x);
    states[r] = WalkState(cell, cell_ranges[linear_cell(grid, cell)].x, ray_miss());
    active_out[atomicAdd(&count_out[0], 1u)] = r;
}

// Sizes the next round from the rays the last one left, and empties the list it fills.
@compute @workgroup_size(1)
fn prepare_round() {
    let groups = fold_dispatch(div_ceil(count_in[0], GROUP_SIZE));
    round_args = array<u32, 3>(groups.x, groups.y, groups.z);
    atomicStore(&count_out[0], 0u);
}

@compute @workgroup_size(GROUP_SIZE)
fn walk(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    // A local copy: naga 30 fails to pass a storage struct to a function.
    let grid = grid_info;
    contraction_guard = params.contraction_guard;
    let i = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if i >= count_in[0] {
        return;
    }
    let r = active_in[i];
    let ray = rays[r];
    var s = states[r];
    let cull = params.culled_face;
    let wray = watertight_ray(ray.origin, ray.direction);
    let t_end = clip_to_grid(grid, ray).y;
    var end = cell_ranges[linear_cell(grid, s.cell)].y;
    var exits = cell_exits(grid, ray, s.cell);
    var best = s.best;
    var done = false;
    // Each iteration finishes the cell when its list is done (stepping to the next cell),
    // then tests one triangle of the cell it is in: entering a non-empty cell costs no
    // iteration of its own, so a walk takes about (tests + empty cells) iterations, and the
    // lanes of a SIMD group, which run both halves whenever some lane needs each, waste less.
    for (var step = 0u; step < STEP_BUDGET; step++) {
        if s.cursor >= end {
            // The cell is done: every triangle the ray meets before it leaves the cell has
            // been tested (triangles are binned into widened cells), so a hit before the exit
            // is final.
            let t_exit = min(min(exits.x, exits.y), exits.z);
            if best.t <= t_exit || t_exit >= t_end {
                done = true;
                break;
            }
            var axis = 2u;
            if exits.x <= exits.y && exits.x <= exits.z {
                axis = 0u;
            } else if exits.y <= exits.z {
                axis = 1u;
            }
            if ray.direction[axis] > 0.0 {
                if s.cell[axis] + 1u >= grid.dims[axis] {
                    done = true;
                    break;
                }
                s.cell[axis] += 1u;
            } else {
                if s.cell[axis] == 0u {
                    done = true;
                    break;
                }
                s.cell[axis] -= 1u;
            }
            exits[axis] = cell_exit(grid, ray, s.cell, axis);
            let range = cell_ranges[linear_cell(grid, s.cell)];
            s.cursor = range.x;
            end = range.y;
            if s.cursor >= end {
                continue;
            }
        }
        let triangle = pair_triangles[s.cursor];
        s.cursor += 1u;
        let hit = test_triangle(triangle, wray, ray, cull);
        offer_hit(&best, triangle, hit);
        if (params.any_hit != 0u) & (hit.w != 0.0) {
            done = true;
            break;
        }
    }
    if done {
        hits[r] = ray_hit_words(best);
    } else {
        s.best = best;
        states[r] = s;
        active_out[atomicAdd(&count_out[0], 1u)] = r;
    }
}
