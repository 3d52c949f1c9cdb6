// LBVH traversal: closest hit or any hit of every ray of a ray buffer, depth first with a
// stack, nearer child first, with the watertight triangle test and the shared hit rule
// (smaller t, then smaller triangle id; the box test is inclusive and conservative, so the
// result does not depend on the order), as `reference::Bvh`.
//
// Bounds (lavapipe runs at most 65535 loop iterations per invocation): the stack holds at
// most one pending sibling per level, LBVH_MAX_HEIGHT entries. An invocation visits at most
// STEPS_PER_ROUND nodes; a ray that needs more saves its state (next node, its depth, and
// which levels have a pending sibling: the stack's entries are siblings of the next node's
// ancestors, one per level, so a 64-bit mask and the parent links rebuild it) and its hit so
// far, and joins the pending list of the next round. A depth-first walk visits each of the
// 2n - 1 nodes at most once, so ceil((2n - 1) / STEPS_PER_ROUND) rounds finish every ray;
// the Rust side records that many, each sized on the GPU by the previous one's pending count.

#import "shared/ray.wgsl"
#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/lbvh.wgsl"
#import "shared/triangle_corners.wgsl"

// Rays per workgroup.
const TRACE_GROUP_SIZE: u32 = 64u;
// lavapipe charges about two of its 65535 loop iterations per node (`lbvh::STEPS_PER_ROUND`).
override STEPS_PER_ROUND: u32 = 16384u;
// The rounds after the first resume saved traversals. Compiled in, not read from
// `params.round`: a branch on a uniform alone would have lavapipe compile the kernel again at
// every dispatch (`tests/common/uniform_branches.rs`).
override RESUMED: bool = false;

// One ray (`lbvh::Ray`).

struct TraceParams {
    // 0: every ray; r > 0: the rays left pending by round r - 1.
    round: u32,
    ray_capacity: u32,
    // The face of single-sided triangles the test ignores (CULL_*): back faces for primary
    // rays, front faces for shadow rays towards a light.
    culled_face: u32,
    contraction_guard: u32,
}

@group(0) @binding(0) var<uniform> params: TraceParams;
@group(0) @binding(1) var<storage, read> ray_count: array<u32>;
// Three words per round: its dispatch.
@group(0) @binding(2) var<storage, read_write> dispatch_args: array<u32>;
// [0]: the ray count of a call beyond the capacity (sticky; the caller clears it).
@group(0) @binding(3) var<storage, read_write> overflow: array<u32>;
// [0]: rays traced this call; [1], [2]: pending counts of even and odd rounds.
@group(0) @binding(4) var<storage, read_write> trace_counts: array<atomic<u32>, 3>;
@group(0) @binding(5) var<storage, read> rays: array<Ray>;
@group(0) @binding(6) var<storage, read> leaf_count: array<u32>;
@group(0) @binding(7) var<storage, read> nodes: array<LbvhNode>;
@group(0) @binding(8) var<storage, read> parents: array<u32>;
@group(0) @binding(9) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(15) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read> triangle_flags: array<u32>;
// Ray ids pending after even rounds, then after odd rounds (2 * ray_capacity).
@group(0) @binding(11) var<storage, read_write> pending: array<u32>;
// Per pending ray: next node, its depth, pending-level mask (low, high word).
@group(0) @binding(12) var<storage, read_write> trace_state: array<vec4<u32>>;
@group(0) @binding(13) var<storage, read_write> hits: array<RayHitWords>;
// Any hit: 1 when something lies between t_min and t_max.
@group(0) @binding(14) var<storage, read_write> occluded: array<u32>;

fn write_dispatch(round: u32, rays: u32) {
    let args = fold_dispatch(div_ceil(rays, TRACE_GROUP_SIZE));
    dispatch_args[3u * round] = args.x;
    dispatch_args[3u * round + 1u] = args.y;
    dispatch_args[3u * round + 2u] = args.z;
}

@compute @workgroup_size(1)
fn prepare_trace() {
    var n = ray_count[0];
    if n > params.ray_capacity {
        overflow[0] = n;
        n = 0u;
    }
    atomicStore(&trace_counts[0], n);
    atomicStore(&trace_counts[1], 0u);
    write_dispatch(0u, n);
}

// Before round r > 0: its size from round r - 1's pending count, and its own list cleared.
@compute @workgroup_size(1)
fn prepare_round() {
    let r = params.round;
    write_dispatch(r, atomicLoad(&trace_counts[1u + (r + 1u) % 2u]));
    atomicStore(&trace_counts[1u + r % 2u], 0u);
}

fn finite_abs(t: f32) -> f32 {
    return select(0.0, abs(t), abs(t) <= F32_MAX);
}

// The ray's [near, far] interval across one pair of slabs folded into `interval`; a parallel
// ray (d = 0, or 1 / d not finite) is bounded only when its origin lies outside the slab:
// then the interval becomes empty (+inf, -inf).
fn clip_slab(interval: vec2<f32>, lo: f32, hi: f32, o: f32, d: f32, inv_d: f32) -> vec2<f32> {
    if d == 0.0 || abs(inv_d) > F32_MAX {
        if o < lo || o > hi {
            return vec2<f32>(f32_infinity(), -f32_infinity());
        }
        return interval;
    }
    let a = (lo - o) * inv_d;
    let b = (hi - o) * inv_d;
    return vec2<f32>(max(interval.x, min(a, b)), min(interval.y, max(a, b)));
}

// The entry t of the ray into a box, widened for rounding as `reference::Bvh`'s box test
// (relative slack 1e-4) and clipped to [t_min, limit], in x; y = 1 when the ray reaches it.
// No loop: lavapipe counts every loop iteration against its limit.
fn enter_box(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, d: vec3<f32>, inv_d: vec3<f32>, t_min: f32, limit: f32) -> vec2<f32> {
    if lo.x > hi.x {
        return vec2<f32>(0.0);
    }
    var interval = vec2<f32>(-f32_infinity(), f32_infinity());
    interval = clip_slab(interval, lo.x, hi.x, o.x, d.x, inv_d.x);
    interval = clip_slab(interval, lo.y, hi.y, o.y, d.y, inv_d.y);
    interval = clip_slab(interval, lo.z, hi.z, o.z, d.z, inv_d.z);
    let slack = 1e-4 * max(finite_abs(interval.x), finite_abs(interval.y));
    let enter = max(interval.x - slack, t_min);
    let exit = min(interval.y + slack, limit);
    return vec2<f32>(enter, select(0.0, 1.0, enter <= exit));
}

struct Traversal {
    best: RayHit,
    // Any hit: something was hit.
    found: bool,
    // The step budget ran out: the state was saved.
    pending: bool,
}

// `best`: the closest hit of the rounds before (a miss in round 0 and for any hit).
fn traverse(ray_id: u32, resume: bool, any_hit: bool, best: RayHit) -> Traversal {
    var best_hit = best;
    let n = leaf_count[0];
    if n == 0u {
        return Traversal(best_hit, false, false);
    }
    let ray = rays[ray_id];
    let o = ray.origin;
    let d = ray.direction;
    let inv_d = vec3<f32>(1.0) / d;
    let tested = watertight_ray(o, d);
    var stack: array<u32, LBVH_MAX_HEIGHT>;
    var depths: array<u32, LBVH_MAX_HEIGHT>;
    var top = 0u;
    var node = 0u;
    var depth = 0u;
    var limit = min(ray.t_max, best.t);
    if resume {
        let state = trace_state[ray_id];
        node = state.x;
        depth = state.y;
        // The pending siblings, deepest first while climbing; entry k sits above the pending
        // levels shallower than it.
        var child = node;
        for (var level = depth; level > 0u; level--) {
            let parent = parents[child];
            let bit = level - 1u;
            let word = select(state.z, state.w, bit >= 32u);
            if ((word >> (bit % 32u)) & 1u) != 0u {
                let below_lo = select(state.z & ((1u << bit) - 1u), state.z, bit >= 32u);
                let below_hi = select(0u, state.w & ((1u << (bit % 32u)) - 1u), bit >= 32u);
                let slot = countOneBits(below_lo) + countOneBits(below_hi);
                let p = nodes[parent];
                stack[slot] = select(p.left, p.right, p.left == child);
                depths[slot] = level;
                top = max(top, slot + 1u);
            }
            child = parent;
        }
    }
    // Whether `node` still needs its box tested: not when its parent just tested it.
    var check = true;
    var steps = 0u;
    loop {
        if steps == STEPS_PER_ROUND {
            var mask = vec2<u32>(0u);
            for (var k = 0u; k < top; k++) {
                let bit = depths[k] - 1u;
                if bit >= 32u {
                    mask.y |= 1u << (bit - 32u);
                } else {
                    mask.x |= 1u << bit;
                }
            }
            trace_state[ray_id] = vec4<u32>(node, depth, mask.x, mask.y);
            return Traversal(best_hit, false, true);
        }
        steps++;
        let current = nodes[node];
        var descend = false;
        if !check || enter_box(current.bounds_min, current.bounds_max, o, d, inv_d, ray.t_min, limit).y != 0.0 {
            if current.right == LBVH_LEAF {
                let triangle = current.left;
                let flags = triangle_flags[triangle];
                if (flags & TRIANGLE_VALID) != 0u {
                    let cull = select(params.culled_face, CULL_NEITHER, (flags & TRIANGLE_DOUBLE_SIDED) != 0u);
                    let hit = intersect_triangle_culled(tested, triangle_corner(triangle, 0u).xyz, triangle_corner(triangle, 1u).xyz, triangle_corner(triangle, 2u).xyz, ray.t_min, ray.t_max, cull);
                    if any_hit && hit.w != 0.0 {
                        return Traversal(best_hit, true, false);
                    }
                    offer_hit(&best_hit, triangle, hit);
                    limit = min(limit, best_hit.t);
                }
            } else {
                let a = nodes[current.left];
                let b = nodes[current.right];
                let enter_a = enter_box(a.bounds_min, a.bounds_max, o, d, inv_d, ray.t_min, limit);
                let enter_b = enter_box(b.bounds_min, b.bounds_max, o, d, inv_d, ray.t_min, limit);
                if enter_a.y != 0.0 && enter_b.y != 0.0 {
                    let a_first = enter_a.x <= enter_b.x;
                    stack[top] = select(current.left, current.right, a_first);
                    depths[top] = depth + 1u;
                    top++;
                    node = select(current.right, current.left, a_first);
                    depth++;
                    descend = true;
                } else if enter_a.y != 0.0 || enter_b.y != 0.0 {
                    node = select(current.right, current.left, enter_a.y != 0.0);
                    depth++;
                    descend = true;
                }
            }
        }
        if descend {
            check = false;
            continue;
        }
        if top == 0u {
            break;
        }
        top--;
        node = stack[top];
        depth = depths[top];
        check = true;
    }
    return Traversal(best_hit, false, false);
}

// The ray of this invocation, or NO_TRIANGLE past the end of this round's rays.
fn round_ray(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> u32 {
    let index = linear_workgroup_id(wid, nwg) * TRACE_GROUP_SIZE + lid;
    let r = params.round;
    if !RESUMED {
        return select(NO_TRIANGLE, index, index < atomicLoad(&trace_counts[0]));
    }
    let list = (r + 1u) % 2u;
    if index >= atomicLoad(&trace_counts[1u + list]) {
        return NO_TRIANGLE;
    }
    return pending[list * params.ray_capacity + index];
}

fn defer_ray(ray_id: u32) {
    let list = params.round % 2u;
    let slot = atomicAdd(&trace_counts[1u + list], 1u);
    pending[list * params.ray_capacity + slot] = ray_id;
}

@compute @workgroup_size(TRACE_GROUP_SIZE)
fn closest_hit(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let ray_id = round_ray(wid, nwg, lid);
    if ray_id == NO_TRIANGLE {
        return;
    }
    var best = ray_miss();
    if RESUMED {
        best = ray_hit_from_words(hits[ray_id]);
    }
    let result = traverse(ray_id, RESUMED, false, best);
    hits[ray_id] = ray_hit_words(result.best);
    if result.pending {
        defer_ray(ray_id);
    }
}

@compute @workgroup_size(TRACE_GROUP_SIZE)
fn any_hit(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let ray_id = round_ray(wid, nwg, lid);
    if ray_id == NO_TRIANGLE {
        return;
    }
    let result = traverse(ray_id, RESUMED, true, ray_miss());
    occluded[ray_id] = select(0u, 1u, result.found);
    if result.pending {
        defer_ray(ray_id);
    }
}
