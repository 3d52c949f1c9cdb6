// Spawning one bounce's secondary rays: each live hit of the parent list gets its children
// (`children_of`: reflection, then refraction), counted, exclusively scanned and written in
// parent order, so the rays of a pixel stay contiguous and the list is the same whatever the
// scheduling. A list that would exceed the capacity records the count it needed and holds no
// rays (the renderer grows and redoes the frame). The first bounce's parents are the primary
// rays, one per pixel, rebuilt from the camera (`parent_ray`).

#import "shared/bounce.wgsl"

@group(0) @binding(0) var<uniform> params: ShadeParams;
@group(0) @binding(1) var<uniform> camera: GpuCamera;
@group(0) @binding(2) var<uniform> bounce: BounceParams;
@group(0) @binding(3) var<storage, read> triangles: array<Triangle>;
// Texture coordinates, one per vertex.
@group(0) @binding(4) var<storage, read> uvs: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> normals: array<vec4<f32>>;
// World positions, one per vertex: the corners of the triangles `surface_at` meets.
@group(0) @binding(6) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(8) var<storage, read> textures: array<TextureInfo>;
@group(0) @binding(9) var<storage, read> texels: array<u32>;
@group(0) @binding(10) var<storage, read> parent_rays: array<Ray>;
@group(0) @binding(11) var<storage, read> parent_paths: array<PathInfo>;
@group(0) @binding(12) var<storage, read> parent_hits: array<RayHitWords>;
@group(0) @binding(13) var<storage, read> parent_count: array<u32, 4>;
@group(0) @binding(14) var<storage, read_write> child_counts: array<u32>;
@group(0) @binding(15) var<storage, read> child_offsets: array<u32>;
@group(0) @binding(16) var<storage, read_write> child_rays: array<Ray>;
@group(0) @binding(17) var<storage, read_write> child_paths: array<PathInfo>;
// Word 0: the list's length; words 1-3: the workgroups of a dispatch over it.
@group(0) @binding(18) var<storage, read_write> child_count: array<u32, 4>;
@group(0) @binding(19) var<storage, read_write> stats: array<atomic<u32>>;
// Per pixel: the first secondary ray's triangle and distance (bitcast), written by the first
// bounce's accumulation.
@group(0) @binding(20) var<storage, read_write> bounce1_out: array<vec2<u32>>;

fn element(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> u32 {
    return linear_workgroup_id(wid, nwg) * BOUNCE_GROUP_SIZE + lid;
}

// Clears the frame's statistics and the bounce1 AOV (before the first bounce).
@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn begin_frame(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let p = element(wid, nwg, lid);
    if p == 0u {
        for (var k = 0u; k < arrayLength(&stats); k++) {
            atomicStore(&stats[k], 0u);
        }
    }
    if p < bounce.pixel_count {
        bounce1_out[p] = vec2<u32>(NO_TRIANGLE, bitcast<u32>(f32_infinity()));
    }
}

// Parent `i`: the previous bounce's ray `i`, or for the first bounce pixel `i`'s primary
// ray (weight 1), whose hit is the pixel's.
fn parent_ray(i: u32) -> Ray {
    if bounce.depth == 1u {
        return Ray(camera.eye, 0.0, pixel_ray(camera, i % camera.width, i / camera.width), f32_infinity());
    }
    return parent_rays[i];
}

fn parent_path(i: u32) -> PathInfo {
    if bounce.depth == 1u {
        return PathInfo(vec3<f32>(1.0), i);
    }
    return parent_paths[i];
}

fn set_child_count(n: u32) {
    let groups = fold_dispatch(div_ceil(n, BOUNCE_GROUP_SIZE));
    child_count = array<u32, 4>(n, groups.x, groups.y, groups.z);
}

// Parents whose material neither mirrors nor transmits (most pixels of most scenes) have no
// children whatever their surface: they skip the surface and the ray.
fn parent_children(i: u32) -> Children {
    let hit = ray_hit_from_words(parent_hits[i]);
    if !may_spawn_children(hit) {
        return Children();
    }
    let d = unit3(parent_ray(i).direction);
    return children_of(d, parent_path(i).weight, surface_shape_at(hit, d));
}

@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn count_children(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = bounce.contraction_guard;
    let i = element(wid, nwg, lid);
    if i >= parent_count[0] {
        return;
    }
    child_counts[i] = parent_children(i).count;
}

// Empties the bounce's list before its parents are counted, in a dispatch of its own: over
// an empty parent list the dispatches above run no workgroup, and the list would keep the
// count an earlier frame left in it.
@compute @workgroup_size(1)
fn begin_bounce() {
    set_child_count(0u);
}

@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn emit_children(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = bounce.contraction_guard;
    let i = element(wid, nwg, lid);
    let parents = parent_count[0];
    if i >= parents || (i + 1u < parents && !may_spawn_children(ray_hit_from_words(parent_hits[i]))) {
        return;
    }
    let c = parent_children(i);
    let first = child_offsets[i];
    // No wrap-around: at most two children a parent.
    let end = first + c.count;
    // The last parent's end is the list's length (read from the scan, not `child_counts`:
    // a binding fewer, as devices may allow only 16 storage buffers a stage).
    if i == parents - 1u {
        if end > bounce.capacity {
            atomicMax(&stats[STAT_NEEDED], end);
        } else {
            set_child_count(end);
            atomicStore(&stats[STAT_RAYS + bounce.depth - 1u], end);
        }
    }
    if end > bounce.capacity {
        return;
    }
    let pixel = parent_path(i).pixel;
    // Constant indices: the children stay in registers (an indexed local array would live
    // in per-invocation memory, written for every parent).
    if c.count > 0u {
        child_rays[first] = c.rays[0];
        child_paths[first] = PathInfo(c.weights[0], pixel);
    }
    if c.count > 1u {
        child_rays[first + 1u] = c.rays[1];
        child_paths[first + 1u] = PathInfo(c.weights[1], pixel);
    }
}
