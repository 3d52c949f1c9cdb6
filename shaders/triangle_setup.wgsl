// Per-frame triangle setup: each triangle's world-space corners (what every tracer tests;
// all zero, never hit, for an invalid triangle), its flags and its bounds, plus the scene
// bounds reduced on the GPU. CPU mirror: `frame_setup::cpu::setup_triangles`.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/ordered_float.wgsl"
#import "shared/scene_types.wgsl"

struct SetupParams {
    triangle_count: u32,
    vertex_count: u32,
    material_count: u32,
    // 0; see `shared/exact_math.wgsl`.
    contraction_guard: u32,
}

@group(0) @binding(0) var<uniform> params: SetupParams;
@group(0) @binding(1) var<storage, read> triangles: array<Triangle>;
@group(0) @binding(2) var<storage, read> positions: array<vec4<f32>>;
// Per material: 1 when double-sided.
@group(0) @binding(3) var<storage, read> material_double_sided: array<u32>;
// Two windows of one buffer, as `shared/triangle_corners.wgsl` reads them.
@group(0) @binding(4) var<storage, read_write> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> triangle_flags: array<u32>;
// Per triangle: min corner, max corner.
@group(0) @binding(6) var<storage, read_write> triangle_bounds: array<vec4<f32>>;
// Scene bounds as order-preserving u32 keys: min xyz, max xyz.
@group(0) @binding(7) var<storage, read_write> scene_bounds: array<atomic<u32>, 6>;

// The write of `triangle_corner` (`shared/triangle_corners.wgsl`).
fn store_triangle_corner(t: u32, k: u32, corner: vec4<f32>) {
    let first = arrayLength(&triangle_vertices) / 3u;
    if t < first {
        triangle_vertices[3u * t + k] = corner;
    } else {
        triangle_vertices_high[3u * (t - first) + k] = corner;
    }
}

@compute @workgroup_size(1)
fn reset_bounds() {
    for (var axis = 0u; axis < 3u; axis++) {
        atomicStore(&scene_bounds[axis], KEY_POSITIVE_INFINITY);
        atomicStore(&scene_bounds[3u + axis], KEY_NEGATIVE_INFINITY);
    }
}

var<workgroup> group_min: array<atomic<u32>, 3>;
var<workgroup> group_max: array<atomic<u32>, 3>;

@compute @workgroup_size(256)
fn setup(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    if lid < 3u {
        atomicStore(&group_min[lid], KEY_POSITIVE_INFINITY);
        atomicStore(&group_max[lid], KEY_NEGATIVE_INFINITY);
    }
    workgroupBarrier();
    let i = linear_workgroup_id(wid, nwg) * 256u + lid;
    if i < params.triangle_count {
        let triangle = triangles[i];
        let ids = triangle.indices;
        var corners = array<vec3<f32>, 3>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
        let indices_ok = ids.x < params.vertex_count && ids.y < params.vertex_count
            && ids.z < params.vertex_count;
        if indices_ok {
            corners = array<vec3<f32>, 3>(positions[ids.x].xyz, positions[ids.y].xyz, positions[ids.z].xyz);
        }
        let valid = indices_ok && triangle.material < params.material_count
            && triangle_is_valid(corners[0], corners[1], corners[2]);
        if !valid {
            corners = array<vec3<f32>, 3>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
        }
        var flags = 0u;
        if valid {
            flags = TRIANGLE_VALID | select(0u, TRIANGLE_DOUBLE_SIDED, material_double_sided[triangle.material] != 0u);
        }
        for (var k = 0u; k < 3u; k++) {
            store_triangle_corner(i, k, vec4<f32>(corners[k], 1.0));
        }
        triangle_flags[i] = flags;
        let lo = min(min(corners[0], corners[1]), corners[2]);
        let hi = max(max(corners[0], corners[1]), corners[2]);
        triangle_bounds[2u * i] = vec4<f32>(lo, 0.0);
        triangle_bounds[2u * i + 1u] = vec4<f32>(hi, 0.0);
        // Only triangles that can be hit count towards the scene bounds.
        if valid {
            for (var axis = 0u; axis < 3u; axis++) {
                atomicMin(&group_min[axis], ordered_key(lo[axis]));
                atomicMax(&group_max[axis], ordered_key(hi[axis]));
            }
        }
    }
    workgroupBarrier();
    // One global atomic per workgroup and axis; min and max do not depend on order, so the
    // result is deterministic.
    if lid < 3u {
        atomicMin(&scene_bounds[lid], atomicLoad(&group_min[lid]));
        atomicMax(&scene_bounds[3u + lid], atomicLoad(&group_max[lid]));
    }
}
