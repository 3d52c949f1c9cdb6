// Camera grid trace (CPU model: `CameraGrid::trace`). One workgroup traces
// tiles_per_group x tiles_per_group grid tiles, one invocation per pixel ("indirect mapping"
// when tiles_per_group > 1: small tiles bin tightly, and the workgroup still loads many
// triangles at once). Slice by slice, front to back, the workgroup loads the triangles of its
// tiles' cells in that slice into workgroup memory in batches, and every ray tests the
// entries of its own tile's cell. A ray's hit is final once `slice_of(depth)` is at most the
// slice just searched; cells of tiles whose rays are all final are not loaded, and the
// workgroup stops when all its rays are final. No workgroup waits on another.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"

// (tiles_per_group * tile_size)^2, at most 256.
override GROUP_PIXELS: u32 = 64u;
// Triangles per workgroup-memory batch (3 KiB of transforms).
const BATCH: u32 = 64u;
// tiles_per_group is at most 4.
const MAX_GROUP_TILES: u32 = 16u;

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<storage, read> slice_bounds: SliceBounds;
@group(0) @binding(3) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> pair_triangles: array<u32>;
@group(0) @binding(5) var<storage, read> transforms: array<TriangleTransform>;
@group(0) @binding(6) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(7) var<storage, read_write> hits: array<RayHit>;
@group(0) @binding(8) var<storage, read_write> triangles_tested: array<u32>;

var<workgroup> batch_row0: array<vec4<f32>, BATCH>;
var<workgroup> batch_row1: array<vec4<f32>, BATCH>;
var<workgroup> batch_row2: array<vec4<f32>, BATCH>;
var<workgroup> batch_triangle: array<u32, BATCH>;
var<workgroup> batch_cull: array<u32, BATCH>;
// Rays not yet final, per tile of the workgroup.
var<workgroup> pending_rays: array<atomic<u32>, MAX_GROUP_TILES>;
var<workgroup> pending_snapshot: array<u32, MAX_GROUP_TILES>;

@compute @workgroup_size(GROUP_PIXELS)
fn trace(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let group = linear_workgroup_id(wid, nwg);
    if group >= config.groups_x * config.groups_y {
        return;
    }
    let k = config.tiles_per_group;
    let group_tiles = k * k;
    let tile_size = config.tile_size;
    let side = k * tile_size;
    let group_x = group % config.groups_x;
    let group_y = group / config.groups_x;
    let local_x = lid % side;
    let local_y = lid / side;
    let my_tile = (local_y / tile_size) * k + local_x / tile_size;
    let x = group_x * side + local_x;
    let y = group_y * side + local_y;
    let in_image = x < camera.width && y < camera.height;
    let bounds = slice_bounds;

    if lid < group_tiles {
        atomicStore(&pending_rays[lid], 0u);
    }
    workgroupBarrier();
    let dir = pixel_ray(camera, x, y);
    let depth_per_t = depth_per_unit_t(camera, dir);
    let t_min = config.near_clip / depth_per_t;
    var best = ray_miss();
    var tested = 0u;
    var done = !in_image || bounds.visible == 0u;
    if !done {
        atomicAdd(&pending_rays[my_tile], 1u);
    }
    if bounds.visible != 0u {
        for (var slice = 0u; slice < config.slices; slice++) {
            // This slice's cells of the workgroup's tiles, concatenated in tile order.
            var starts: array<u32, MAX_GROUP_TILES>;
            var lens: array<u32, MAX_GROUP_TILES>;
            var total = 0u;
            for (var i = 0u; i < group_tiles; i++) {
                let tile_x = group_x * k + i % k;
                let tile_y = group_y * k + i / k;
                var range = vec2<u32>(0u, 0u);
                if tile_x < config.tiles_x && tile_y < config.tiles_y {
                    range = cell_ranges[cell_key(config, tile_x, tile_y, slice)];
                }
                starts[i] = range.x;
                lens[i] = range.y - range.x;
                total += lens[i];
            }
            if total > 0u {
                // Orders earlier slices' finality updates before the snapshot, and frees the
                // batch memory.
                workgroupBarrier();
                if lid < group_tiles {
                    pending_snapshot[lid] = atomicLoad(&pending_rays[lid]);
                }
                let pending = workgroupUniformLoad(&pending_snapshot);
                var pending_total = 0u;
                total = 0u;
                for (var i = 0u; i < group_tiles; i++) {
                    pending_total += pending[i];
                    if pending[i] == 0u {
                        lens[i] = 0u;
                    }
                    total += lens[i];
                }
                if pending_total == 0u {
                    break;
                }
                var my_first = 0u;
                for (var i = 0u; i < my_tile; i++) {
                    my_first += lens[i];
                }
                let my_end = my_first + lens[my_tile];
                for (var batch_start = 0u; batch_start < total; batch_start += BATCH) {
                    if batch_start > 0u {
                        workgroupBarrier();
                    }
                    for (var j = lid; j < BATCH; j += GROUP_PIXELS) {
                        var rest = batch_start + j;
                        if rest < total {
                            var i = 0u;
                            while rest >= lens[i] {
                                rest -= lens[i];
                                i++;
                            }
                            let triangle = pair_triangles[starts[i] + rest];
                            let transform = transforms[triangle];
                            batch_row0[j] = transform.rows[0];
                            batch_row1[j] = transform.rows[1];
                            batch_row2[j] = transform.rows[2];
                            batch_triangle[j] = triangle;
                            batch_cull[j] = select(1u, 0u, (triangle_flags[triangle] & TRIANGLE_DOUBLE_SIDED) != 0u);
                        }
                    }
                    workgroupBarrier();
                    if !done {
                        let first = max(my_first, batch_start);
                        let end = min(my_end, batch_start + BATCH);
                        for (var q = first; q < end; q++) {
                            let j = q - batch_start;
                            let hit = intersect_triangle(
                                batch_row0[j],
                                batch_row1[j],
                                batch_row2[j],
                                camera.eye,
                                dir,
                                t_min,
                                f32_infinity(),
                                batch_cull[j] != 0u,
                            );
                            offer_hit(&best, batch_triangle[j], hit);
                            tested++;
                        }
                    }
                }
            }
            // Final once the hit's slice has been searched: anything at smaller or equal
            // depth starts in a slice no later than it.
            if !done && best.triangle != NO_TRIANGLE && slice_of(config, bounds, mul(best.t, depth_per_t)) <= slice {
                done = true;
                atomicSub(&pending_rays[my_tile], 1u);
            }
        }
    }
    if in_image {
        let pixel = y * camera.width + x;
        hits[pixel] = best;
        triangles_tested[pixel] = tested;
    }
}
