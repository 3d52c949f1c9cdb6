// Light grid fitting, per light (`shadow::light_grid_fit`; the rays' CPU model is
// `reference::shadow::shadow_ray`, and tests/shadows.rs checks the fitted grids end to end
// against the CPU BVH): `begin_light` resets the reductions, `generate_rays` makes each
// primary hit's shadow ray (or none) and sums the rays' directions from the light (through
// the camera grid, `begin_tile_light` and `generate_tile_rays` do the same over its occupied
// tiles only), `fit_frame` turns the mean direction into the light grid's forward axis (the
// paper's fix for the pole singularity: the rays gather around azimuth 0, elevation 0),
// `bound_rays` reduces the rays' azimuth, elevation and distance in that frame (keeping each
// ray's angles for the reorder's `map_rays`, which would otherwise compute them again), and
// `fit_light` writes the light grid's camera: the angular window of the rays and a depth
// limit just past the farthest one. Spot lights need no extra clamp: points outside the
// outer cone cast no ray, so the window lies inside the cone. Reductions are integer atomics
// (fixed-point sums, min/max of order-preserving bits), so results do not depend on the
// order invocations run in.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/shadow_ray.wgsl"
#import "shared/triangle_corners.wgsl"

const GROUP_SIZE: u32 = 256u;
// Pixels (rays) per invocation of `generate_rays` and `bound_rays`, striped: a workgroup
// covers GROUP_SIZE * ITEMS consecutive ones. Each invocation reduces its own items first, so
// the shared atomic words take ITEMS times fewer atomics (on lavapipe ~8 contended atomics
// per ray cost more than the rest of the fit).
const ITEMS: u32 = 16u;

// Words of `fit_atomics`.
const SUM_X: u32 = 0u;
const AZIMUTH_MIN: u32 = 3u;
const AZIMUTH_MAX: u32 = 4u;
const ELEVATION_MIN: u32 = 5u;
const ELEVATION_MAX: u32 = 6u;
const DISTANCE_MAX: u32 = 7u;

// Angular padding of the window: 1/256 of its span plus 2^-12 radians.
const WINDOW_PAD_RELATIVE: f32 = 0.00390625;
const WINDOW_PAD: f32 = 0.000244140625;
// The depth limit lies this fraction beyond the farthest ray origin.
const DEPTH_LIMIT_PAD: f32 = 0.0001;

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> params: ShadowParams;
@group(0) @binding(2) var<storage, read> hits: array<RayHitWords>;
@group(0) @binding(3) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
// Per pixel: the shadow ray's origin (w unused), valid where `wanted` is 1.
@group(0) @binding(4) var<storage, read_write> rays: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> wanted: array<u32>;
// Per light word and pixel: bit set = the light reaches the point and (after the trace)
// nothing occludes it.
@group(0) @binding(6) var<storage, read_write> shadow_mask: array<u32>;
@group(0) @binding(7) var<storage, read_write> fit_atomics: array<atomic<u32>>;
@group(0) @binding(8) var<storage, read> ray_count: array<u32>;
// The pixels that cast a ray, in increasing order (the compaction of `wanted`).
@group(0) @binding(9) var<storage, read> ray_pixels: array<u32>;
@group(0) @binding(10) var<storage, read_write> light_camera: GpuCamera;
@group(0) @binding(11) var<storage, read_write> dispatch_args: array<u32>;
// Per ray (in the order of `ray_pixels`): its azimuth and elevation in the light grid's frame.
@group(0) @binding(13) var<storage, read_write> ray_angles: array<vec2<f32>>;

// f32 to u32 with the same order (negative floats reversed below the positive ones).
fn ordered_bits(f: f32) -> u32 {
    let b = bitcast<u32>(f);
    return select(b | 0x80000000u, ~b, (b & 0x80000000u) != 0u);
}

fn from_ordered_bits(o: u32) -> f32 {
    return bitcast<f32>(select(~o, o & 0x7fffffffu, (o & 0x80000000u) != 0u));
}

fn reset_reductions() {
    for (var i = 0u; i < 3u; i++) {
        atomicStore(&fit_atomics[SUM_X + i], 0u);
    }
    atomicStore(&fit_atomics[AZIMUTH_MIN], 0xffffffffu);
    atomicStore(&fit_atomics[AZIMUTH_MAX], 0u);
    atomicStore(&fit_atomics[ELEVATION_MIN], 0xffffffffu);
    atomicStore(&fit_atomics[ELEVATION_MAX], 0u);
    atomicStore(&fit_atomics[DISTANCE_MAX], 0u);
}

@compute @workgroup_size(1)
fn begin_light() {
    reset_reductions();
}

// Adds an invocation's summed ray directions (fixed point) to the light's.
fn add_direction_sum(sum: vec3<i32>) {
    if any(sum != vec3<i32>(0)) {
        for (var i = 0u; i < 3u; i++) {
            atomicAdd(&fit_atomics[SUM_X + i], bitcast<u32>(sum[i]));
        }
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn generate_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let first = linear_workgroup_id(wid, nwg) * GROUP_SIZE * ITEMS + lid;
    var sum = vec3<i32>(0);
    for (var item = 0u; item < ITEMS; item++) {
        let pixel = first + item * GROUP_SIZE;
        if pixel < camera.width * camera.height {
            sum += generate_ray(pixel);
        }
    }
    add_direction_sum(sum);
}

// With the camera grid's tile lists (`LightGridFit::record` given `TileLists`): the pixels of
// its tiles with pairs only, from the front of `tile_lists`. The other tiles are all misses,
// whose `wanted` words `Shadows::prepare_fit` cleared and whose mask bits the frame's first
// light cleared: what `generate_ray` writes for a miss. On lavapipe the whole-image kernel's
// misses cost nearly what its hits do (an early return for them saved 5%), so the empty
// tiles are not dispatched at all (BENCHMARKS.md). TILE_SIZE invocations a tile, one per
// column, each down its column (adjacent lanes read and write adjacent pixels),
// TILE_GROUP_TILES tiles a workgroup.
override TILE_SIZE: u32 = 8u;
override TILE_GROUP_TILES: u32 = GROUP_SIZE / TILE_SIZE;
// Every tile (column, row) once, those with pairs first (`GpuCameraGrid::tile_lists`).
@group(0) @binding(14) var<storage, read> tile_lists: array<vec2<u32>>;
// Word 0: the tiles with pairs this frame (`GpuCameraGrid::tile_list_lens`).
@group(0) @binding(15) var<storage, read> tile_list_lens: array<u32>;
// Words 9..12 of `dispatch_args`: `generate_tile_rays`' workgroups.
const TILE_RAYS_DISPATCH: u32 = 9u;

// `begin_light`, and `generate_tile_rays`' dispatch over this frame's tiles with pairs.
@compute @workgroup_size(1)
fn begin_tile_light() {
    reset_reductions();
    let args = fold_dispatch(div_ceil(tile_list_lens[0], TILE_GROUP_TILES));
    dispatch_args[TILE_RAYS_DISPATCH] = args.x;
    dispatch_args[TILE_RAYS_DISPATCH + 1u] = args.y;
    dispatch_args[TILE_RAYS_DISPATCH + 2u] = args.z;
}

@compute @workgroup_size(TILE_SIZE * TILE_GROUP_TILES)
fn generate_tile_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let entry = linear_workgroup_id(wid, nwg) * TILE_GROUP_TILES + lid / TILE_SIZE;
    if entry >= tile_list_lens[0] {
        return;
    }
    let tile = tile_lists[entry];
    let x = tile.x * TILE_SIZE + lid % TILE_SIZE;
    var sum = vec3<i32>(0);
    if x < camera.width {
        for (var row = 0u; row < TILE_SIZE; row++) {
            let y = tile.y * TILE_SIZE + row;
            if y < camera.height {
                sum += generate_ray(y * camera.width + x);
            }
        }
    }
    add_direction_sum(sum);
}

// One pixel's shadow ray, mask bit and `wanted` flag; returns the ray direction's fixed-point
// summand (0 without a ray).
fn generate_ray(pixel: u32) -> vec3<i32> {
    var summand = vec3<i32>(0);
    let hit = ray_hit_from_words(hits[pixel]);
    var want = false;
    if hit.triangle != NO_TRIANGLE {
        let v0 = triangle_corner(hit.triangle, 0u).xyz;
        let v1 = triangle_corner(hit.triangle, 1u).xyz;
        let v2 = triangle_corner(hit.triangle, 2u).xyz;
        let point = surface_point(v0, v1, v2, hit.u, hit.v);
        var facing = unit_normal(v0, v1, v2);
        // The renderer's camera is a pinhole (`pixel_ray` would also pay for the spherical
        // code under lane masks on lavapipe).
        let view = pinhole_pixel_ray(camera, pixel % camera.width, pixel / camera.width);
        if dot3(facing, view) > 0.0 {
            facing = -facing;
        }
        want = light_reaches(params.light_position, params.light_kind, params.light_direction, params.light_range, params.cos_outer, point, facing);
        if want {
            let origin = offset_ray_origin(point, facing);
            rays[pixel] = vec4<f32>(origin, 0.0);
            let q = origin - params.light_position;
            let direction = q / sqrt(dot3(q, q));
            // Two's complement sums wrap like i32 sums (in any order); |sum| < 2^30 by the
            // scale.
            summand = vec3<i32>(round(direction * params.direction_scale));
        }
    }
    wanted[pixel] = select(0u, 1u, want);
    let word = params.mask_offset + pixel;
    shadow_mask[word] = select(shadow_mask[word] & ~params.mask_bit, shadow_mask[word] | params.mask_bit, want);
    return summand;
}

// The light grid's axes: forward along the mean ray direction (any axis when the rays
// surround the light and cancel out), right and up completing an orthonormal frame.
@compute @workgroup_size(1)
fn fit_frame() {
    contraction_guard = params.contraction_guard;
    let sum = vec3<f32>(
        f32(bitcast<i32>(atomicLoad(&fit_atomics[SUM_X]))),
        f32(bitcast<i32>(atomicLoad(&fit_atomics[SUM_X + 1u]))),
        f32(bitcast<i32>(atomicLoad(&fit_atomics[SUM_X + 2u]))),
    );
    let count = ray_count[0];
    // A mean direction shorter than 1/64 points nowhere in particular. Selects, not
    // branches: see `tests/common/uniform_branches.rs`.
    let mean_length = sqrt(dot3(sum, sum)) / (params.direction_scale * f32(max(count, 1u)));
    let fallback = select(vec3<f32>(0.0, 0.0, 1.0), params.light_direction, params.light_kind == LIGHT_SPOT);
    let forward = select(fallback, unit3(sum), mean_length > 0.015625);
    let helper = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(forward.y) < 0.9);
    let right = unit3(cross3(forward, helper));
    let up = cross3(right, forward);
    let window = vec4<f32>(-PI, PI, -HALF_PI, HALF_PI);
    light_camera = GpuCamera(params.light_position, PROJECTION_SPHERICAL, forward, 0.0, right, params.light_grid_width, up, params.light_grid_height, window, f32_infinity(), 0u, 0u, 0u);
    // Per ray (words 0..3, also the reorder's) and per ITEMS rays (`bound_rays`, words 6..9;
    // words 3..6 are the shadow trace's, 9..12 `generate_tile_rays`').
    let args = fold_dispatch(div_ceil(count, GROUP_SIZE));
    dispatch_args[0] = args.x;
    dispatch_args[1] = args.y;
    dispatch_args[2] = args.z;
    let item_args = fold_dispatch(div_ceil(count, GROUP_SIZE * ITEMS));
    dispatch_args[6] = item_args.x;
    dispatch_args[7] = item_args.y;
    dispatch_args[8] = item_args.z;
}

@compute @workgroup_size(GROUP_SIZE)
fn bound_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let first = linear_workgroup_id(wid, nwg) * GROUP_SIZE * ITEMS + lid;
    let count = ray_count[0];
    if first >= count {
        return;
    }
    let frame = light_camera;
    // Ordered bits of azimuth min, max, elevation min, max; distance bits.
    var lo = vec2<u32>(0xffffffffu);
    var hi = vec2<u32>(0u);
    var distance = 0u;
    for (var item = 0u; item < ITEMS; item++) {
        let i = first + item * GROUP_SIZE;
        if i < count {
            let q = rays[ray_pixels[i]].xyz - params.light_position;
            let angles = spherical_angles(frame, q);
            ray_angles[i] = angles;
            let bits = vec2<u32>(ordered_bits(angles.x), ordered_bits(angles.y));
            lo = min(lo, bits);
            hi = max(hi, bits);
            // Distances are positive: their bits order like them.
            distance = max(distance, bitcast<u32>(sqrt(dot3(q, q))));
        }
    }
    atomicMin(&fit_atomics[AZIMUTH_MIN], lo.x);
    atomicMax(&fit_atomics[AZIMUTH_MAX], hi.x);
    atomicMin(&fit_atomics[ELEVATION_MIN], lo.y);
    atomicMax(&fit_atomics[ELEVATION_MAX], hi.y);
    atomicMax(&fit_atomics[DISTANCE_MAX], distance);
}

fn padded_range(lo: f32, hi: f32, limit: f32) -> vec2<f32> {
    let pad = mul(hi - lo, WINDOW_PAD_RELATIVE) + WINDOW_PAD;
    return vec2<f32>(max(lo - pad, -limit), min(hi + pad, limit));
}

// The window of the rays, padded (so it never has zero width), within the sphere; without
// rays, a depth limit below every triangle so the grid stays empty.
@compute @workgroup_size(1)
fn fit_light() {
    contraction_guard = params.contraction_guard;
    if ray_count[0] == 0u {
        light_camera.depth_limit = -1.0;
        return;
    }
    let azimuth = padded_range(
        from_ordered_bits(atomicLoad(&fit_atomics[AZIMUTH_MIN])),
        from_ordered_bits(atomicLoad(&fit_atomics[AZIMUTH_MAX])),
        PI,
    );
    let elevation = padded_range(
        from_ordered_bits(atomicLoad(&fit_atomics[ELEVATION_MIN])),
        from_ordered_bits(atomicLoad(&fit_atomics[ELEVATION_MAX])),
        HALF_PI,
    );
    light_camera.window = vec4<f32>(azimuth, elevation);
    let farthest = bitcast<f32>(atomicLoad(&fit_atomics[DISTANCE_MAX]));
    light_camera.depth_limit = farthest + mul(farthest, DEPTH_LIMIT_PAD);
}
