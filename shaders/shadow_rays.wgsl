// Shadow rays for the object-space accelerators (`--accel uniform|bvh`,
// `render::accel::shadow_rays`), between the light's ray generation (`light_grid_fit.wgsl`'s
// `generate_rays` and the compaction of the pixels that cast one) and the shading.
// `make_shadow_rays` writes the light's i-th shadow ray as a batch ray, as
// `reference::shadow` defines it: from the offset origin towards the light,
// origin + t (light - origin) for 0 < t < SHADOW_T_MAX. After the any-hit trace,
// `apply_occluding_hits` (a hit of the uniform grid's walk) or `apply_occluded_flags` (the
// LBVH's flags) clears the light's mask bit of each occluded pixel and records the light's
// counters; after a walk, the rays it left unfinished are folded into the frame's status (the
// renderer raises the walk's rounds and redoes the frame when any are left). Each pixel has at most one ray per light and lights run one after the other, so
// plain stores suffice.

#import "shared/dispatch.wgsl"
#import "shared/ray.wgsl"
#import "shared/shadow_ray.wgsl"

const GROUP_SIZE: u32 = 256u;

// Words of `light_stats`, as `shadow_trace.wgsl`: overflow words, then a row per light
// (rays, light-grid pairs, light cells, chunks).
const STATS_ROW_START: u32 = 2u;
const STATS_ROW: u32 = 4u;

@group(0) @binding(0) var<uniform> params: ShadowParams;
@group(0) @binding(1) var<storage, read> ray_count: array<u32>;
@group(0) @binding(2) var<storage, read> ray_pixels: array<u32>;
// Per pixel: the shadow ray's origin (w unused), from `generate_rays`.
@group(0) @binding(3) var<storage, read> origins: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> batch_rays: array<Ray>;
@group(0) @binding(5) var<storage, read> hits: array<RayHitWords>;
@group(0) @binding(6) var<storage, read> occluded: array<u32>;
@group(0) @binding(7) var<storage, read_write> shadow_mask: array<u32>;
@group(0) @binding(8) var<storage, read_write> light_stats: array<u32>;
// Word 0: the rays the walk left unfinished after its rounds.
@group(0) @binding(9) var<storage, read> walks_left: array<u32>;
// `render::accel` status words; SHADOW_WALKS_LEFT: the most any light's walk left.
@group(0) @binding(10) var<storage, read_write> accel_status: array<u32>;

const SHADOW_WALKS_LEFT: u32 = 1u;

fn ray_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
}

@compute @workgroup_size(GROUP_SIZE)
fn make_shadow_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let i = ray_index(lid, wid, nwg);
    if i >= ray_count[0] {
        return;
    }
    let origin = origins[ray_pixels[i]].xyz;
    batch_rays[i] = Ray(origin, 0.0, params.light_position - origin, SHADOW_T_MAX);
}

fn clear_light_bit(i: u32) {
    let word = params.mask_offset + ray_pixels[i];
    shadow_mask[word] &= ~params.mask_bit;
}

fn record_light_stats(i: u32) {
    if i == 0u {
        let row = STATS_ROW_START + STATS_ROW * params.light_index;
        light_stats[row] = ray_count[0];
        light_stats[row + 1u] = 0u;
        light_stats[row + 2u] = 0u;
        light_stats[row + 3u] = 0u;
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn apply_occluding_hits(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = ray_index(lid, wid, nwg);
    record_light_stats(i);
    if i == 0u {
        accel_status[SHADOW_WALKS_LEFT] = max(accel_status[SHADOW_WALKS_LEFT], walks_left[0]);
    }
    if i < ray_count[0] && ray_hit_from_words(hits[i]).triangle != NO_TRIANGLE {
        clear_light_bit(i);
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn apply_occluded_flags(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = ray_index(lid, wid, nwg);
    record_light_stats(i);
    if i < ray_count[0] && occluded[i] != 0u {
        clear_light_bit(i);
    }
}
